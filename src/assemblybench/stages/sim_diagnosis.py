"""`assemblybench sim-diagnosis-table`: the validation split's diagnosis of simulated success
(``experiments.sim_diagnosis``), from the simulated and evaluated cases of target `diagnosis`."""

from __future__ import annotations

import logging
from pathlib import Path

from ..config import load_config
from ..experiments.sim_diagnosis import (
    comparison_rows,
    diagnosis_figure,
    diagnosis_markdown,
    diagnosis_rows,
    final_offsets,
    precision_figure,
    read_case,
    split_case,
)
from ..io.dataset import Dataset
from ..logs import log_to
from ..report import paper_numbers as paper
from .generalisation import _pairs, _stats_kw

log = logging.getLogger(__name__)


def _keyed(items: list[str] | None, flag: str) -> dict[str, str]:
    """CASE=PATH items -> {case: path}, each case a SOURCE/STARTS name."""
    pairs = dict(_pairs(items or [], flag))
    for case in pairs:
        split_case(case)
    return pairs


def register(subparsers) -> None:
    p = subparsers.add_parser("sim-diagnosis-table",
                              help="simulated success with the starts backed out and on the true final poses")
    p.add_argument("--dataset", required=True, help="dataset folder (the assemblies' scales)")
    p.add_argument("--metrics", nargs="+", required=True, help="SOURCE/STARTS=METRICS of each case")
    p.add_argument("--rollouts", nargs="+", required=True, help="SOURCE/STARTS=ROLLOUTS of each case")
    p.add_argument("--predictions", nargs="+", required=True, help="SOURCE/STARTS=PREDICTIONS each case simulated")
    p.add_argument("--moves", nargs="*", help="SOURCE/backed_out=MOVES CSV of back-out-starts")
    p.add_argument("--reference", required=True, help="the model the others are compared with")
    p.add_argument("--out-md", required=True)
    p.add_argument("--out-csv", required=True, help="one row per case")
    p.add_argument("--out-paired-csv", required=True, help="one row per paired comparison")
    p.add_argument("--figure", required=True, help="figure path without extension (.png and .pdf are written)")
    p.add_argument("--precision-figure", help="figure path without extension: sim PA and SR against the displacement "
                                               "of the true final poses (needs oracle_predicted/as_predicted)")
    p.add_argument("--config", required=True, help="config YAML file, or its sections as JSON")
    p.add_argument("--log", default=None)
    p.set_defaults(func=run)


def run(args) -> int:
    log_to(args.log)
    kw = _stats_kw(load_config(args.config))
    keyed = {flag: _keyed(getattr(args, flag), flag) for flag in ("metrics", "rollouts", "predictions", "moves")}
    cases = {}
    for name, metrics in keyed["metrics"].items():
        missing = [flag for flag in ("rollouts", "predictions") if name not in keyed[flag]]
        if name.endswith("/backed_out") and name not in keyed["moves"]:
            missing.append("moves")
        if missing:
            raise ValueError(f"case {name}: no --{' / --'.join(missing)} given for it")
        cases[name] = read_case(metrics, keyed["rollouts"][name], keyed["predictions"][name], keyed["moves"].get(name))
    dataset = Dataset(args.dataset)
    scales = dataset.assemblies.set_index("assembly_id").scale
    offsets = {name: final_offsets(case.predictions, dataset.trajectories, dataset.parts) for name, case in cases.items()}
    rows = diagnosis_rows(cases, scales, offsets)
    comparisons = comparison_rows(cases, args.reference, **kw)
    Path(args.out_csv).parent.mkdir(parents=True, exist_ok=True)
    rows.to_csv(args.out_csv, index=False)
    comparisons.to_csv(args.out_paired_csv, index=False)
    labels = {s: paper.label(s) for s in rows.source} | {"reference": paper.label(args.reference)}
    n = int(rows.n_assemblies.max())
    Path(args.out_md).write_text(
        f"GT part order, all {n} assemblies of the validation split simulated (the test split is not used here). "
        f"Each row commands other trajectories to the same simulator and metrics: a model's own predictions or, as "
        f"oracle, every final pose the true one with the reference model's motion carried onto it or with the "
        f"paper's heuristic path (true final poses), or the true final poses each displaced by a share of the "
        f"assembly's longest side in a seeded random direction with the reference's motion or the heuristic's "
        f"path (the base part stays); "
        f"starts as predicted, or backed out (back-out-starts at its defaults: every start closer than 1 % of the "
        f"assembly's longest side to a placed part moved out along its own approach by the first multiple of 2 % "
        f"that clears that margin, at most once the size; starts moved, median in the CSV). Statically correct, stopped in sim: parts within PA's threshold statically that end "
        f"outside it in Newton without blowing up; distance: from their last simulated position to the commanded "
        f"final one, in % of the assembly's longest side. Offset: from a statically correct part's final "
        f"position to the nearest true one among the parts identical to it. The second table pairs the "
        f"reference with each other trajectory source of the same final poses and starts, and the reference's "
        f"motion on the true final poses with it on the displaced ones "
        f"({kw['level']:.0%} bootstrap interval over assemblies; "
        f"exact sign test on the assemblies only one of the two assembled).\n\n"
        + diagnosis_markdown(rows, comparisons, labels, kw["level"]))
    diagnosis_figure(rows, labels, Path(args.figure))
    if args.precision_figure:
        precision_figure(rows, labels, Path(args.precision_figure))
    log.info("simulation diagnosis: %d cases -> %s", len(rows), args.out_md)
    return 0
