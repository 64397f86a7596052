"""`assemblybench <stage> ...`: one subcommand per workflow job; Snakemake rules call these."""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

# Each module registers its own subcommands; the order is the pipeline's.
STAGE_MODULES = [
    "assemblybench.stages.dataset",
    "assemblybench.stages.manuals",
    "assemblybench.stages.features",
    "assemblybench.stages.train",
    "assemblybench.stages.predict",
    "assemblybench.stages.simulate",
    "assemblybench.stages.evaluate",
    "assemblybench.stages.report",
    "assemblybench.stages.bench",
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="assemblybench", description=__doc__)
    subparsers = parser.add_subparsers(dest="command", required=True)
    for name in STAGE_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
