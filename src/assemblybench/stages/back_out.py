"""`assemblybench back-out-starts`: predictions with every intersecting start backed out along
its approach (``experiments.back_out``), for the simulate stage to run as usual."""

from __future__ import annotations

import logging
from pathlib import Path

from ..experiments.back_out import BackOut, back_out_predictions
from ..io import schema
from ..io.dataset import Dataset
from ..logs import log_to

log = logging.getLogger(__name__)


def register(subparsers) -> None:
    defaults = BackOut()
    p = subparsers.add_parser("back-out-starts", help="move intersecting commanded starts out along their approach")
    p.add_argument("--dataset", required=True, help="dataset folder")
    p.add_argument("--predictions", required=True, help="predictions table (PREDICTIONS schema)")
    p.add_argument("--setting", choices=["standard", "gt_order"], help="this setting only")
    p.add_argument("--out", required=True, help="PREDICTIONS table to write")
    p.add_argument("--moves", required=True, help="CSV of each step's start gap and how far it moved")
    p.add_argument("--margin", type=float, default=defaults.margin, help="clearance a start needs (share of the assembly size)")
    p.add_argument("--step", type=float, default=defaults.step, help="search increment (share of the assembly size)")
    p.add_argument("--max-distance", type=float, default=defaults.max_distance, help="farthest move (share of the assembly size)")
    p.add_argument("--log", help="log file (progress also goes to stderr)")
    p.set_defaults(func=run)


def run(args) -> int:
    log_to(args.log)
    settings = BackOut(margin=args.margin, step=args.step, max_distance=args.max_distance)
    predictions = schema.read_table(args.predictions, schema.PREDICTIONS)
    if args.setting:
        predictions = predictions[predictions.setting == args.setting]
    if predictions.empty:
        raise ValueError(f"{args.predictions}: no predictions{' for setting ' + args.setting if args.setting else ''}")
    out, moves = back_out_predictions(predictions, Dataset(args.dataset), settings)
    schema.write_table(out, args.out, schema.PREDICTIONS)
    Path(args.moves).parent.mkdir(parents=True, exist_ok=True)
    moves.to_csv(args.moves, index=False)
    moved = moves[moves.moved_by > 0]
    log.info("%d of %d starts with earlier parts to clear moved (median %.3f of the assembly size), %d still within "
             "the margin at the largest move -> %s", len(moved), len(moves), moved.moved_by.median() if len(moved) else 0.0,
             int((~moves.cleared).sum()), args.out)
    return 0
