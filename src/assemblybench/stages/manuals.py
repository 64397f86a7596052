"""`assemblybench manuals`: render the instruction manuals of a dataset folder."""

from __future__ import annotations

import argparse
import logging
import sys
import time

from ..config import load_config
from ..logs import log_to


def run(args: argparse.Namespace) -> int:
    from ..manuals.build import build_manuals
    from ..manuals.config import ManualsConfig

    log_to(args.log)
    config = load_config(args.config) if args.config else {}
    cfg = ManualsConfig.from_dict(config.get("manuals"), seed=int(config.get("seed", 0)))
    start = time.perf_counter()
    tables = build_manuals(args.dataset, args.out, cfg, progress=not args.no_progress,
                           workers=args.workers or cfg.workers)
    steps = tables["steps"]
    logging.getLogger("assemblybench.manuals").info(
        "%d assemblies, %d steps, %d flagged steps, %d rejects in %.1f s -> %s",
        steps.assembly_id.nunique(), len(steps), int(steps.flag.notna().sum()), len(tables["rejects"]),
        time.perf_counter() - start, args.out,
    )  # fmt: skip
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("manuals", help="render diagrams, choose cameras, name parts, write step texts and pages")
    p.add_argument("--dataset", required=True, help="dataset folder (assemblies.parquet, parts.parquet, ...)")
    p.add_argument("--out", required=True, help="manuals folder to write")
    p.add_argument("--config", default=None, help="config YAML file, or its sections as JSON; `seed` and `manuals:` are used")
    p.add_argument("--log", default=None, help="log file (progress also goes to stderr)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--workers", type=int, default=0, help="processes, each with its own GL context (default: manuals.workers)")
    p.set_defaults(func=run)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="assemblybench")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
