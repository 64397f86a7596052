"""`assemblybench seeds-table`: the main comparison over several training seeds, from METRICS
tables (``report.seeds``)."""

from __future__ import annotations

import logging
from pathlib import Path

from ..config import load_config
from ..logs import log_to
from ..report.seeds import (
    POWER,
    paired_assemblies,
    paper_gap_power,
    seed_summary,
    seed_table,
    seeds_figure,
    seeds_markdown,
)
from .generalisation import _numbered_runs, _stats_kw

log = logging.getLogger(__name__)


def run_seeds_table(args) -> None:
    log_to(args.log)
    kw = _stats_kw(load_config(args.config))
    runs = _numbered_runs(args.run, "SEED")
    table = seed_table(runs, args.setting, **kw)
    summary = seed_summary(table, args.reference)
    pairs = paper_gap_power(paired_assemblies(runs, args.reference, args.setting, **kw), args.reference, args.setting,
                            kw["level"])
    Path(args.out_csv).parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.out_csv, index=False)
    summary.to_csv(Path(args.out_csv).with_name(Path(args.out_csv).stem + "_summary.csv"), index=False)
    pairs.to_csv(Path(args.out_csv).with_name(Path(args.out_csv).stem + "_pairs.csv"), index=False)
    n_test = int(table.n_assemblies.max())
    n_sim = table.n_sim_assemblies.max()
    if n_sim != n_sim:  # NaN: no run was simulated
        sim = "no simulated metrics"
    elif int(n_sim) == n_test:
        sim = "simulated metrics on all of them"
    else:
        sim = f"simulated metrics on a seeded {int(n_sim)} of them"
    Path(args.out_md).write_text(
        f"Training seeds, {args.setting} setting, test split: static metrics on {n_test} assemblies, {sim}. "
        f"Every seed trains the trajectory model again (initial weights, dropout, batch order, the points drawn "
        f"per part); the test inputs and the order model stay those of the default run. Sample standard "
        f"deviation over the seeds; the paired difference compares two variants trained with the same seed, and "
        f"the third table pools every (seed, test assembly) pair of the two (bootstrap over the pairs). "
        f"Starts inside placed parts: the share of test steps whose commanded start intersects a part placed "
        f"before it (most of those rollouts fail; table rollout_starts). The fourth table says what the pairs can "
        f"tell: the smallest true mean difference that a paired test at {kw['level']:.0%} over that many pairs, with "
        f"the spread of their differences, finds with {POWER:.0%} power (normal approximation), the paper's own "
        f"gap between the two rows (its Table 2) and how many pairs at this spread that gap needs.\n\n"
        + seeds_markdown(table, summary, args.reference, kw["level"], pairs))
    seeds_figure(table, Path(args.figure))
    log.info("seeds: %d runs of %d variants -> %s, %s.png", len(table), table.variant.nunique(), args.out_md, args.figure)


def register(subparsers) -> None:
    s = subparsers.add_parser("seeds-table", help="test metrics of the main variants over several training seeds")
    s.add_argument("--run", nargs="+", required=True, help="SEED:VARIANT=METRICS of a model trained with that seed")
    s.add_argument("--reference", required=True, help="variant the others are compared with, seed by seed")
    s.add_argument("--setting", default="gt_order", choices=["standard", "gt_order"])
    s.add_argument("--out-md", required=True, help="tables/seeds.md")
    s.add_argument("--out-csv", required=True, help="tables/seeds.csv (seeds_summary.csv and seeds_pairs.csv go beside it)")
    s.add_argument("--figure", required=True, help="figure path without extension (.png and .pdf are written)")
    s.add_argument("--config", required=True, help="config YAML file, or its sections as JSON")
    s.add_argument("--log", default=None)
    s.set_defaults(func=run_seeds_table)
