"""`assemblybench oracle-final-poses`: predictions with every final pose the true one and the
variant's own approach (``experiments.oracle_poses``), for the simulate stage to run as usual."""

from __future__ import annotations

import logging

from ..experiments.oracle_poses import APPROACHES, onto_true_final
from ..io import schema
from ..io.dataset import Dataset
from ..logs import log_to

log = logging.getLogger(__name__)


def register(subparsers) -> None:
    p = subparsers.add_parser("oracle-final-poses", help="true final poses with the variant's own approach (GT order)")
    p.add_argument("--dataset", required=True, help="dataset folder")
    p.add_argument("--predictions", required=True, help="predictions table (PREDICTIONS schema)")
    p.add_argument("--approach", required=True, choices=APPROACHES,
                   help="predicted: the predicted motion carried onto the true pose; heuristic: the paper's heuristic path")
    p.add_argument("--offset", type=float, default=0.0,
                   help="displace every final pose after the first by this share of the assembly size (default 0)")
    p.add_argument("--seed", type=int, default=0, help="seed of the displacements' directions")
    p.add_argument("--out", required=True, help="PREDICTIONS table to write")
    p.add_argument("--log", help="log file (progress also goes to stderr)")
    p.set_defaults(func=run)


def run(args) -> int:
    log_to(args.log)
    predictions = schema.read_table(args.predictions, schema.PREDICTIONS)
    predictions = predictions[predictions.setting == "gt_order"]
    if predictions.empty:
        raise ValueError(f"{args.predictions}: no gt_order predictions; oracle final poses need that setting")
    out = onto_true_final(predictions, Dataset(args.dataset), args.approach, args.offset, args.seed)
    schema.write_table(out, args.out, schema.PREDICTIONS)
    log.info("%d assemblies on their true final poses (offset %g of the size), %s approach -> %s",
             out.assembly_id.nunique(), args.offset, args.approach, args.out)
    return 0
