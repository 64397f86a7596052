"""Build the report from a results folder: tables, figures, the HTML page.

``ReportInputs`` names every input file; a file that is absent means that
experiment was not run, and its tables say so. ``write_result_tables`` and
``write_figures`` write fixed file names (``names.TABLES``, ``names.FIGURES``)
so the workflow can list them; ``write_report_page`` reads those files back.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from ..io import schema
from ..io.dataset import Dataset
from . import figures
from . import paper_numbers as paper
from . import result_tables as rt
from .generalisation import scaling_caption, scaling_display
from .names import EXTRA_FIGURES, EXTRA_TABLES, FIGURES, TABLES
from .page import Section, report_page, write_page
from .results import load_metrics
from .tables import write_tables
from .targets import targets_table

log = logging.getLogger(__name__)


@dataclass
class ReportConfig:
    """The config's ``report`` section."""

    qualitative_variant: str = "assemblydyno"
    qualitative_setting: str = "gt_order"
    qualitative_assemblies: int = 3
    qualitative_max_steps: int = 6
    manual_links: int = 5
    split: str = "test"
    viewer_variant: str = "assemblydyno"
    viewer_setting: str = "gt_order"
    viewer_split: str = "test"
    viewer_max_faces: int = 1500
    viewer_max_error: float = 0.005


@dataclass
class ReportInputs:
    """Where everything the report reads lives; None or an absent file means not run."""

    metrics_dir: Path
    variants: list[str]
    gt_sim: Path | None = None
    gt_sim_exceptions: Path | None = None
    text_effects: list[Path] = field(default_factory=list)
    friction: Path | None = None
    postprocess: Path | None = None
    classical: Path | None = None
    training_curves: list[Path] = field(default_factory=list)
    dataset: Path | None = None
    manuals: Path | None = None
    predictions: Path | None = None
    rollouts: Path | None = None
    sim_config: dict = field(default_factory=dict)
    step_bin_edges: list[int] | None = None
    ci_level: float = 0.95  # metrics.ci_level: the level of the metrics' confidence bands


def _exists(path) -> bool:
    return path is not None and Path(path).exists()


def _read(path, table_schema=None) -> pd.DataFrame | None:
    """A table, or None if the file is absent (not run)."""
    if not _exists(path):
        if path is not None:
            log.info("%s: absent; reported as not run", path)
        return None
    return schema.read_table(path, table_schema)


def variant_names(variants_tsv: str | Path) -> list[str]:
    """The `name` column of config/variants.tsv."""
    frame = pd.read_csv(variants_tsv, sep="\t", dtype=str, keep_default_na=False)
    if "name" not in frame.columns:
        raise ValueError(f"{variants_tsv}: no 'name' column; one row per variant with its name")
    return list(frame["name"])


def _metrics(inputs: ReportInputs) -> dict:
    wanted = list(dict.fromkeys([*inputs.variants, *paper.VARIANT_LABELS]))
    return load_metrics(inputs.metrics_dir, wanted)


def result_tables(inputs: ReportInputs) -> dict[str, pd.DataFrame]:
    """Every result table, by file stem."""
    metrics = _metrics(inputs)
    gt_sim = _read(inputs.gt_sim, schema.METRICS)
    exceptions = _read(inputs.gt_sim_exceptions, schema.GT_SIM_EXCEPTIONS)
    return {
        "main": rt.main_table(metrics),
        "targets": targets_table(metrics),
        "rollout_starts": rt.start_table(metrics, gt_sim),
        "per_category": rt.category_table(metrics),
        "loss_ablation": rt.ablation_table(metrics, variants=inputs.variants),
        "masked_diagrams": rt.masked_table(metrics),
        "classical_planning": rt.classical_table(_read(inputs.classical), str(inputs.classical)),
        "simulator_sanity": rt.simulator_table(gt_sim, exceptions, _read(inputs.friction), _read(inputs.postprocess),
                                               {"friction": str(inputs.friction), "postprocess": str(inputs.postprocess)}),
        "simulator_settings": rt.simulator_settings_table(inputs.sim_config),
    }


def write_result_tables(inputs: ReportInputs, out_dir: str | Path) -> list[Path]:
    """<out_dir>/<stem>.md, .csv and .tex for every table of ``TABLES``."""
    out_dir = Path(out_dir)
    written = []
    for stem, frame in result_tables(inputs).items():
        title = TABLES[stem][0]
        note = rt.sim_subset_note(frame) if stem == "main" else ""
        write_tables(frame, out_dir / f"{stem}.md", out_dir / f"{stem}.csv", out_dir / f"{stem}.tex", title=title, caption=note)
        written += [out_dir / f"{stem}.{ext}" for ext in ("md", "csv", "tex")]
        log.info("table %s: %d rows", stem, len(frame))
    return written


def qualitative_assemblies(poses: pd.DataFrame | None, dataset: Dataset, split: str, n: int) -> list[str]:
    """A few assemblies with a trajectory for every step: one with an insertion first (as the paper shows), then by id."""
    if poses is None or n <= 0:
        return []
    assemblies = dataset.assemblies
    ids = set(assemblies[assemblies.split == split].assembly_id) & set(poses.assembly_id)
    steps = dataset.steps[dataset.steps.assembly_id.isin(ids)]
    has_insertion = steps.groupby("assembly_id").category.agg(lambda c: bool(c.isin(["insertion", "insert+rotate"]).any()))
    ordered = sorted(ids, key=lambda a: (not has_insertion.get(a, False), a))
    return ordered[:n]


def qualitative_poses(inputs: ReportInputs, cfg: ReportConfig) -> tuple[pd.DataFrame | None, str]:
    """The rollouts of the qualitative variant if given, else its predictions; one setting."""
    for path, table_schema, what in ((inputs.rollouts, schema.ROLLOUTS, "executed in the simulator"),
                                     (inputs.predictions, schema.PREDICTIONS, "predicted")):
        frame = _read(path, table_schema)
        if frame is not None:
            frame = frame[(frame.variant == cfg.qualitative_variant) & (frame.setting == cfg.qualitative_setting)]
            if len(frame):
                return frame, what
    return None, ""


def write_figures(inputs: ReportInputs, cfg: ReportConfig, out_dir: str | Path) -> list[Path]:
    """<out_dir>/<stem>.png and .pdf for every figure of ``FIGURES``."""
    out_dir = Path(out_dir)
    metrics = _metrics(inputs)
    written = []
    written += figures.plot_steps(metrics, out_dir / "steps_pa_sr.png", bin_edges=inputs.step_bin_edges,
                                  level=inputs.ci_level)
    written += figures.plot_translation_error(metrics, out_dir / "translation_error.png")
    written += figures.plot_approach(metrics, out_dir / "approach.png")
    effects = [schema.read_table(p, schema.TEXT_EFFECT) for p in inputs.text_effects if _exists(p)]
    written += figures.plot_text_effect(pd.concat(effects, ignore_index=True) if effects else None, out_dir / "text_effect.png")

    poses, what = qualitative_poses(inputs, cfg)
    dataset = Dataset(inputs.dataset) if _exists(inputs.dataset) and _exists(Path(inputs.dataset) / "assemblies.parquet") else None
    manual_steps = _read(Path(inputs.manuals) / "steps.parquet", schema.STEPS) if inputs.manuals is not None else None
    if dataset is not None and poses is not None:
        ids = qualitative_assemblies(poses, dataset, cfg.split, cfg.qualitative_assemblies)
        steps = manual_steps if manual_steps is not None else dataset.steps
        written += figures.plot_qualitative(dataset, poses, steps, inputs.manuals or ".", ids, out_dir / "qualitative.png",
                                            cfg.qualitative_max_steps)
        log.info("qualitative figure: %s trajectories of %s", what, ids)
    else:
        written += figures.plot_qualitative_missing(out_dir / "qualitative.png")

    written += figures.plot_friction(_read(inputs.friction), out_dir / "friction.png")
    curves = {}
    for p in inputs.training_curves:
        frame = _read(p)
        if frame is not None:
            curves[Path(p).parent.name + "/" + Path(p).stem] = frame
    written += figures.plot_training_curves(curves, out_dir / "training_curves.png")
    return written


def manual_links(manuals_dir: Path | None, page_dir: Path, preferred: list[str], n: int) -> list[tuple[str, str]]:
    """(label, relative href) of up to n manual pages, the preferred assemblies first."""
    if manuals_dir is None or not (Path(manuals_dir) / "pages").is_dir():
        return []
    pages = {p.stem: p for p in sorted((Path(manuals_dir) / "pages").glob("*.html"))}
    chosen = [a for a in preferred if a in pages] + [a for a in pages if a not in preferred]
    return [(f"manual of {a}", os.path.relpath(pages[a], page_dir)) for a in chosen[:n]]


def _read_csv_table(path: Path) -> pd.DataFrame | None:
    return pd.read_csv(path, dtype=str, keep_default_na=False) if path.exists() else None


def write_report_page(tables_dir: str | Path, figures_dir: str | Path, page: str | Path, manuals_dir: str | Path | None = None,
                      preferred_manuals: list[str] | None = None, n_manuals: int = 5, title: str = "AssemblyBench results",
                      viewers: list[dict] | None = None) -> Path:
    """The HTML page with every table of ``TABLES`` and figure of ``FIGURES`` (and the dataset statistics and the
    data-scaling study when present);
    `viewers`: the 3D viewer pages to link (``viewer_index.viewer_links``), None when they were not built."""
    tables_dir, figures_dir, page = Path(tables_dir), Path(figures_dir), Path(page)
    sections = []
    for stem, (head, caption) in {**EXTRA_TABLES, **TABLES}.items():
        frame = _read_csv_table(tables_dir / f"{stem}.csv")
        if frame is None and stem in TABLES:
            raise FileNotFoundError(f"{tables_dir / stem}.csv: table missing; run `assemblybench report --only tables` first")
        if frame is not None:
            note = rt.sanity_callout(frame) if stem == "main" and "Note" in frame.columns else ""
            if stem == "main":  # a simulated subset changes what the numbers are over
                caption = " ".join(c for c in (caption, rt.sim_subset_note(frame)) if c)
            sections.append(Section(head, caption, table=frame, note=note))
    for stem, (head, caption) in {**EXTRA_FIGURES, **FIGURES}.items():
        png = figures_dir / f"{stem}.png"
        if not png.exists() and stem in FIGURES:
            raise FileNotFoundError(f"{png}: figure missing; run `assemblybench report --only figures` first")
        if png.exists():
            sections.append(Section(f"Figure: {head}", caption, figure=png))
    # the data-scaling study (target `scaling`, not in the default run): shown when the run has it
    scaling_csv, scaling_png = tables_dir / "data_scaling.csv", figures_dir / "data_scaling.png"
    if scaling_csv.exists():
        frame = pd.read_csv(scaling_csv)
        sections.append(Section("Data scaling", scaling_caption(frame), table=scaling_display(frame),
                                figure=scaling_png if scaling_png.exists() else None))
    links = manual_links(Path(manuals_dir) if manuals_dir else None, page.parent, preferred_manuals or [], n_manuals)
    intro = ("Every number of the paper's experiments and appendix, ours beside the paper's (in parentheses). "
             "Chamfer distances in 1e-3 normalised units, PA / SR in %.")
    write_page(page, report_page(title, intro, sections, links, viewers))
    return page
