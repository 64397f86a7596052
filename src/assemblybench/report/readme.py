"""The README's results section, generated from a results folder.

Everything between the lines ``<!-- results:begin -->`` and ``<!-- results:end -->``
is replaced by a block built from the run: its size (from the dataset tables),
the main results table as the report wrote it (``tables/main.md``) and the
targets it is held to (``tables/targets.md``), the rollout-starts, fit-vs-generalisation,
validation, training-seeds, simulation-diagnosis and data-scaling tables where the run has
them, the steps, translation-error, approach and dataset figures (``README_FIGURES``) and the
studies' figures, copied into the docs folder so the README links files in the repository,
and the per-rule times of its benchmark files when given. Tables are read back, never
recomputed, so the README shows what the report shows. An optional file that is
absent is left out.

Writing is idempotent: the README and a docs figure are only written when their
bytes change.
"""

from __future__ import annotations

import filecmp
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from ..bench.machine import FILE_NAME as MACHINE_SPEED_FILE
from ..bench.machine import summary as machine_speed_summary
from ..io import schema
from .build import EXTRA_FIGURES, FIGURES, TABLES
from .generalisation import scaling_caption, scaling_display
from .result_tables import sim_subset_note
from .rule_times import rule_times
from .tables import to_markdown

BEGIN = "<!-- results:begin -->"
END = "<!-- results:end -->"
# linked below the tables, in this order; data_scaling goes with its table
README_FIGURES = ("steps_pa_sr", "translation_error", "approach", "dataset_stats")
SCALING = "data_scaling"
SEEDS = "seeds"  # the seeds study's table and figure (target `seeds`)
DIAGNOSIS = "sim_diagnosis"  # why simulated success lags static success (target `diagnosis`)
PRECISION = "sim_precision"  # the same target's precision curve, shown with its table
STUDY_FIGURES = {SEEDS: ("Training seeds", "Each training seed of the main variants as a dot, their mean as a bar."),
                 DIAGNOSIS: ("Simulated PA by final poses, trajectory and starts",
                             "Validation split, GT order: each source's simulated PA with its starts as predicted "
                             "and backed out (assembled count on each bar), its static PA dashed."),
                 PRECISION: ("Simulated success against the displacement of the true final poses",
                             "Validation split, GT order: the reference's motion (solid) and the heuristic's path "
                             "(dashed) on the true final poses displaced by a share of the assembly size; dotted, "
                             "each model's median offset of its statically correct parts."),
                 SCALING: ("Data scaling", "Test split, GT order, against the number of training assemblies (log "
                           "axis): static PA with its interval and the sanity baselines, SCD, the share of starts "
                           "inside placed parts and, on a log axis, the final positions' median error with its "
                           "interquartile band, the seated tolerance dotted.")}
SPLIT_ORDER = ("train", "val", "test")


class MarkersMissing(ValueError):
    """The README has no (or no well-formed) pair of result markers."""


@dataclass
class ReadmeUpdate:
    """What one update did: `changed` lists the files written (none on a second run)."""

    block: str
    figures: list[str] = field(default_factory=list)
    changed: list[Path] = field(default_factory=list)


def update_readme(results: str | Path, readme: str | Path, docs: str | Path, name: str | None = None,
                  benchmarks: str | Path | None = None) -> ReadmeUpdate:
    """Replace the README's results block with one generated from `results` (and the run's
    `benchmarks` folder, if given); copy its figures into `docs`."""
    results, readme, docs = Path(results), Path(readme), Path(docs)
    text = readme.read_text() if readme.exists() else ""
    begin, end = marker_lines(text, readme)  # before any copying: a README without markers changes nothing
    figures = [f for f in (*README_FIGURES, SCALING, SEEDS, DIAGNOSIS, PRECISION)
               if (results / "figures" / f"{f}.png").exists()]
    changed = [p for f in figures if (p := _copy_if_changed(results / "figures" / f"{f}.png", docs / f"{f}.png"))]
    links = {f: Path(os.path.relpath(docs / f"{f}.png", readme.parent)).as_posix() for f in figures}
    block = results_block(results, links, name, benchmarks)
    lines = text.splitlines(keepends=True)
    new_text = "".join(lines[: begin + 1]) + block + "".join(lines[end:])
    if new_text != text:
        readme.write_text(new_text)
        changed.append(readme)
    return ReadmeUpdate(block, figures, changed)


def marker_lines(text: str, readme: Path) -> tuple[int, int]:
    """Line numbers of the begin and end markers; each must stand alone on one line, once, begin first."""
    lines = [line.strip() for line in text.splitlines()]
    found = {m: [i for i, line in enumerate(lines) if line == m] for m in (BEGIN, END)}
    for marker, at in found.items():
        if len(at) != 1:
            what = "no" if not at else f"{len(at)}"
            raise MarkersMissing(f"{readme}: {what} '{marker}' line; the results block goes between a line "
                                 f"'{BEGIN}' and a later line '{END}'")
    begin, end = found[BEGIN][0], found[END][0]
    if end < begin:
        raise MarkersMissing(f"{readme}: '{END}' comes before '{BEGIN}'")
    return begin, end


def results_block(results: Path, links: dict[str, str], name: str | None = None,
                  benchmarks: str | Path | None = None) -> str:
    """The Markdown between the markers: run size, the main table and where its rollouts fail, the
    other tables, figures, per-rule times."""
    tables = results / "tables"
    main = tables / "main.md"
    if not main.exists():
        raise FileNotFoundError(f"{main}: the main results table is missing; build it with `snakemake --cores 2` first")
    parts = [f"<!-- generated by `assemblybench readme-results` from {_shown(results)}; edits here are overwritten -->",
             run_sentence(results, name),
             _table(main, "main")]
    targets = tables / "targets.md"
    if targets.exists():
        parts.append(_table(targets, "targets"))
    starts = tables / "rollout_starts.md"
    if starts.exists():
        parts.append(_table(starts, "rollout_starts"))
    fit = tables / "fit_generalisation.md"
    if fit.exists():
        parts.append(_table(fit, "fit_generalisation", "Fit vs generalisation"))
    validation = tables / "validation.md"
    if validation.exists():  # target validation, where the run has it
        parts.append(_table(validation, "validation", "Validation split"))
    diagnosis = tables / f"{DIAGNOSIS}.md"
    if diagnosis.exists():  # target diagnosis, where the run has it
        parts.append(_table(diagnosis, DIAGNOSIS, "Why simulated success lags static success"))
        for figure in (DIAGNOSIS, PRECISION):
            if figure in links:
                parts.append(_figure(figure, links[figure]))
    seeds = tables / f"{SEEDS}.md"
    if seeds.exists():
        parts.append(_table(seeds, SEEDS, "Training seeds"))
        if SEEDS in links:
            parts.append(_figure(SEEDS, links[SEEDS]))
    scaling_csv = tables / f"{SCALING}.csv"
    if scaling_csv.exists() or SCALING in links:
        parts.append("### Data scaling")
        if scaling_csv.exists():
            frame = pd.read_csv(scaling_csv)
            parts.append(to_markdown(scaling_display(frame)).rstrip())
            parts.append(scaling_caption(frame))
        if SCALING in links:
            parts.append(_figure(SCALING, links[SCALING]))
    parts += [_figure(f, links[f]) for f in README_FIGURES if f in links]
    if benchmarks is not None:
        parts.append(_rule_times(Path(benchmarks)))
    # blank lines around it, so a table never runs into the end marker
    return "\n" + "\n\n".join(p.strip("\n") for p in parts) + "\n\n"


def run_sentence(results: Path, name: str | None = None) -> str:
    """"The `default` config's run (`results/default`): 60 assemblies (48 train, 6 val, 6 test)."""
    assemblies = schema.read_table(results / "dataset" / "assemblies.parquet", schema.ASSEMBLIES)
    counts = assemblies.split.value_counts()
    order = [s for s in SPLIT_ORDER if s in counts] + sorted(set(counts.index) - set(SPLIT_ORDER))
    splits = ", ".join(f"{counts[s]} {s}" for s in order)
    return (f"The `{name or results.name}` config's run (`{_shown(results)}`): "
            f"{len(assemblies)} assemblies ({splits}).")


def _table(path: Path, stem: str, title: str | None = None) -> str:
    """A table file as the report wrote it, its caption below; a heading added when the file has none."""
    text = path.read_text().strip("\n")
    if not text.startswith("#"):
        text = f"### {TABLES.get(stem, (title or stem,))[0]}\n\n{text}"
    caption = TABLES.get(stem, (None, ""))[1]
    csv = path.with_suffix(".csv")
    if stem == "main" and csv.exists():  # the report's caption sentence on a simulated subset
        caption = " ".join(c for c in (caption, sim_subset_note(pd.read_csv(csv, dtype=str, keep_default_na=False))) if c)
    return f"{text}\n\n{caption}" if caption else text


def _rule_times(benchmarks: Path) -> str:
    if not benchmarks.is_dir():
        raise FileNotFoundError(f"{benchmarks}: no benchmarks folder; run the workflow (it writes one file per job) "
                                "or leave out --benchmarks")
    table = rule_times(benchmarks)
    shown = benchmarks.as_posix() if not benchmarks.is_absolute() else f"benchmarks/{benchmarks.name}"
    return ("### Per-rule times\n\n" + to_markdown(table).rstrip() + "\n\n"
            f"From the run's benchmark files (`{shown}`), jobs of the default target only: total adds up "
            "the jobs' wall times, CPU their processor seconds over all cores a job used, as Snakemake samples them "
            "(every 0.5 s for a job's first 15 s, every 30 s after; what a job used after its last sample is not "
            "counted, up to 30 s of it); peak memory is one job's largest resident set."
            + (f" {speed}" if (speed := machine_speed_summary(benchmarks / MACHINE_SPEED_FILE)) else ""))


def _figure(stem: str, link: str) -> str:
    title, caption = {**EXTRA_FIGURES, **FIGURES, **STUDY_FIGURES}.get(stem, (stem.replace("_", " ").capitalize(), ""))
    return f"![{title}]({link})" + (f"\n\n{caption}" if caption else "")


def _copy_if_changed(source: Path, target: Path) -> Path | None:
    """Copy `source` to `target` unless it already holds the same bytes; the path written, or None."""
    if target.exists() and filecmp.cmp(source, target, shallow=False):
        return None
    target.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(source, target)
    return target


def _shown(results: Path) -> str:
    """The results folder as the README shows it: as given when relative, else results/<name>."""
    return results.as_posix() if not results.is_absolute() else f"results/{results.name}"
