"""`assemblybench viewer`: the interactive 3D viewer pages of a run (report/viewer.py).

One page ``<out>/<assembly_id>.html`` for every assembly of ``report.viewer_split``: its
part meshes animated along the true trajectories, ``report.viewer_variant``'s predicted
ones in ``report.viewer_setting`` and their Newton rollouts, beside the manual. An input
that is not given is a track left out (the variant not run, not simulated); an input
that is given must exist.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

from ..config import build_section, load_config
from ..logs import log_to

log = logging.getLogger(__name__)


def register(subparsers) -> None:
    p = subparsers.add_parser("viewer", help="interactive 3D viewer pages of true, predicted and simulated assembly")
    p.add_argument("--dataset", required=True, help="dataset folder (results/<name>/dataset)")
    p.add_argument("--manuals", help="manuals folder: steps (diagrams, texts), part names, camera ranking")
    p.add_argument("--predictions", help="PREDICTIONS of the viewer's variant (variants/<variant>/predictions.parquet)")
    p.add_argument("--rollouts", help="ROLLOUTS of the variant in the viewer's setting (variants/<variant>/rollouts_<setting>.parquet)")
    p.add_argument("--metrics", help="METRICS of the variant in the viewer's setting (metrics/<variant>/<setting>.parquet)")
    p.add_argument("--up-axis", choices=("x", "y", "z"), default="z", help="the manuals' up axis (manuals.up_axis)")
    p.add_argument("--out", required=True, help="output folder (results/<name>/report/viewer)")
    p.add_argument("--config", default="{}", help="config YAML file, or its report section as JSON")
    p.add_argument("--log", help="log file")
    p.set_defaults(func=run_viewer)


# what builds each input, for the error when a given one is missing
MAKES = {
    "--dataset": "the dataset stage (snakemake <results>/dataset/assemblies.parquet)",
    "--manuals": "the manuals stage (snakemake <results>/manuals/steps.parquet)",
    "--predictions": "the predict stage (snakemake <results>/variants/<variant>/predictions.parquet)",
    "--rollouts": "the simulate stage (snakemake <results>/variants/<variant>/rollouts_<setting>.parquet), "
                  "or leave --rollouts out for pages without the simulated track",
    "--metrics": "the evaluate stage (snakemake <results>/metrics/<variant>/<setting>.parquet)",
}


def _given(flag: str, value: str | None, is_dir: bool = False) -> Path | None:
    if value is None:
        return None
    path = Path(value)
    if not (path.is_dir() if is_dir else path.is_file()):
        raise FileNotFoundError(f"{path}: {flag} names a {'folder' if is_dir else 'table'} that does not exist; "
                                f"build it with {MAKES[flag]}")
    return path


def run_viewer(args) -> int:
    from ..report.viewer import write_viewers
    from ..report.viewer_data import ViewerData, ViewerSources

    log_to(args.log)
    config = load_config(args.config)
    cfg = build_section(config, "report")
    rollouts = _given("--rollouts", args.rollouts)
    rejects = rollouts.with_name(rollouts.stem + "_rejects.parquet") if rollouts else None
    sources = ViewerSources(
        dataset=_given("--dataset", args.dataset, is_dir=True),
        manuals=_given("--manuals", args.manuals, is_dir=True),
        predictions=_given("--predictions", args.predictions),
        rollouts=rollouts,
        rollout_rejects=rejects if rejects is not None and rejects.exists() else None,
        metrics=_given("--metrics", args.metrics),
        variant=cfg.viewer_variant,
        setting=cfg.viewer_setting,
        up_axis=args.up_axis,
        max_faces=cfg.viewer_max_faces,
        max_error=cfg.viewer_max_error,
    )
    if sources.predictions is None:
        log.warning("no predictions of %s given: the pages show the ground truth alone", cfg.viewer_variant)
    start = time.perf_counter()
    ids = ViewerData(sources).ids(cfg.viewer_split)
    if not ids:
        raise ValueError(f"{sources.dataset}: no assemblies in split {cfg.viewer_split!r}; set report.viewer_split")
    write_viewers(sources, ids, args.out)
    log.info("viewer pages of %d assemblies in %.1f s", len(ids), time.perf_counter() - start)
    return 0
