"""`assemblybench report`: the result tables, the figures and the HTML report of a results folder.

Every input path defaults to its place under ``--results`` (the workflow's
layout) and can be given explicitly; an absent input is reported as "not run".
``--only`` picks the parts to build (the workflow runs tables, figures and the
page as separate jobs); the page reads the tables and figures back from disk.

Defaults under RESULTS::

    metrics/<variant>/<setting>.parquet          METRICS of each variant
    metrics/ground_truth_sim.parquet             true trajectories in the simulator
    tables/ground_truth_sim_exceptions.parquet
    metrics/text_effect/*.parquet                TEXT_EFFECT
    dataset/  manuals/                           for the qualitative figure and manual links
    variants/<qualitative variant>/predictions.parquet
    tables/  figures/  report/index.html         outputs
"""

from __future__ import annotations

import logging
from pathlib import Path

from ..config import build_section, load_config
from ..io.dataset import Dataset
from ..logs import log_to
from ..report.build import (
    ReportConfig,
    ReportInputs,
    qualitative_assemblies,
    qualitative_poses,
    variant_names,
    write_figures,
    write_report_page,
    write_result_tables,
)
from ..report.viewer_index import viewer_links

log = logging.getLogger(__name__)
PARTS = ("tables", "figures", "page")


def register(subparsers) -> None:
    p = subparsers.add_parser("report", help="result tables, figures and the HTML report of a results folder")
    p.add_argument("--results", required=True, help="results folder (results/<name>)")
    p.add_argument("--only", nargs="+", choices=PARTS, default=list(PARTS), help="parts to build (default: all)")
    p.add_argument("--variants", default="config/variants.tsv", help="variants table (a 'name' column)")
    p.add_argument("--metrics", help="folder of <variant>/<setting>.parquet METRICS tables (default RESULTS/metrics)")
    p.add_argument("--gt-sim", help="METRICS of the true trajectories in the simulator")
    p.add_argument("--gt-sim-exceptions", help="GT_SIM_EXCEPTIONS table")
    p.add_argument("--text-effect", nargs="*", help="TEXT_EFFECT tables (default RESULTS/metrics/text_effect/*.parquet)")
    p.add_argument("--friction", help="friction ablation (metric, value) table")
    p.add_argument("--postprocess", help="physics post-processing (metric, value) table")
    p.add_argument("--classical", help="classical planning (algorithm, time_limit_s, success_rate) table")
    p.add_argument("--training-curves", nargs="*", default=[], help="training curve tables (TRAINING_CURVE or wide)")
    p.add_argument("--dataset", help="dataset folder (default RESULTS/dataset)")
    p.add_argument("--manuals", help="manuals folder (default RESULTS/manuals)")
    p.add_argument("--predictions", help="PREDICTIONS of the qualitative variant (default RESULTS/variants/<variant>/predictions.parquet)")
    p.add_argument("--rollouts", help="ROLLOUTS of the qualitative variant; shown instead of the predictions when given")
    p.add_argument("--tables", help="output folder for tables (default RESULTS/tables)")
    p.add_argument("--figures", help="output folder for figures (default RESULTS/figures)")
    p.add_argument("--page", help="output HTML page (default RESULTS/report/index.html)")
    p.add_argument("--viewer", help="folder of 3D viewer pages (`assemblybench viewer`) that the page links")
    p.add_argument("--config", default="{}", help="config YAML file, or its report/metrics/sim sections as JSON")
    p.add_argument("--log", help="log file")
    p.set_defaults(func=run_report)


def _path(value, default: Path) -> Path:
    return Path(value) if value else default


def inputs_from_args(args, config: dict, cfg: ReportConfig) -> ReportInputs:
    results = Path(args.results)
    text_effect = args.text_effect if args.text_effect else sorted((results / "metrics" / "text_effect").glob("*.parquet"))
    return ReportInputs(
        metrics_dir=_path(args.metrics, results / "metrics"),
        variants=variant_names(args.variants) if Path(args.variants).exists() else [],
        gt_sim=_path(args.gt_sim, results / "metrics" / "ground_truth_sim.parquet"),
        gt_sim_exceptions=_path(args.gt_sim_exceptions, results / "tables" / "ground_truth_sim_exceptions.parquet"),
        text_effects=[Path(p) for p in text_effect],
        friction=Path(args.friction) if args.friction else None,
        postprocess=Path(args.postprocess) if args.postprocess else None,
        classical=Path(args.classical) if args.classical else None,
        training_curves=[Path(p) for p in args.training_curves],
        dataset=_path(args.dataset, results / "dataset"),
        manuals=_path(args.manuals, results / "manuals"),
        predictions=_path(args.predictions, results / "variants" / cfg.qualitative_variant / "predictions.parquet"),
        rollouts=Path(args.rollouts) if args.rollouts else None,
        sim_config=dict(config.get("sim") or {}),
        step_bin_edges=(config.get("metrics") or {}).get("step_bin_edges"),
        ci_level=float((config.get("metrics") or {}).get("ci_level", 0.95)),
    )


def run_report(args) -> int:
    log_to(args.log)
    config = load_config(args.config)
    cfg = build_section(config, "report")
    inputs = inputs_from_args(args, config, cfg)
    results = Path(args.results)
    tables = _path(args.tables, results / "tables")
    figures = _path(args.figures, results / "figures")
    page = _path(args.page, results / "report" / "index.html")
    if "tables" in args.only:
        written = write_result_tables(inputs, tables)
        log.info("wrote %d table files under %s", len(written), tables)
    if "figures" in args.only:
        written = write_figures(inputs, cfg, figures)
        log.info("wrote %d figure files under %s", len(written), figures)
    if "page" in args.only:
        preferred = []
        if inputs.dataset is not None and (inputs.dataset / "assemblies.parquet").exists():
            poses, _ = qualitative_poses(inputs, cfg)
            preferred = qualitative_assemblies(poses, Dataset(inputs.dataset), cfg.split, cfg.qualitative_assemblies)
        viewers = viewer_links(args.viewer, page.parent) if args.viewer else None
        write_report_page(tables, figures, page, inputs.manuals, preferred, cfg.manual_links, viewers=viewers)
        log.info("wrote %s", page)
    return 0
