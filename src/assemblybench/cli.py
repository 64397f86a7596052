"""`assemblybench <stage> ...`: one subcommand per workflow job; Snakemake rules call these.

Only the module that owns the requested subcommand is imported, so a job does
not pay for torch, warp and the renderer when it needs none of them.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

# subcommand -> the stage module that registers it, in the pipeline's order
COMMANDS = {
    "dataset": "dataset", "dataset-stats": "dataset",
    "manuals": "manuals",
    "features": "features",
    "train": "train",
    "predict": "predict",
    "simulate": "simulate", "simulate-gt": "simulate",
    "simulate-gt-arm": "sim_experiments", "friction-table": "sim_experiments", "postprocess": "sim_experiments",
    "evaluate": "evaluate", "evaluate-gt-sim": "evaluate", "evaluate-text-effect": "evaluate",
    "classical": "classical",
    "report": "report", "fit-table": "generalisation", "scaling-table": "generalisation",
    "readme-results": "readme",
    "bench-dataset": "bench", "bench-render": "bench", "bench-rollouts": "bench", "bench-training": "bench",
}
STAGE_MODULES = list(dict.fromkeys(f"assemblybench.stages.{m}" for m in COMMANDS.values()))


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser with every stage's subcommands, or only `command`'s stage."""
    parser = argparse.ArgumentParser(prog="assemblybench", description=__doc__)
    subparsers = parser.add_subparsers(dest="command", required=True)
    modules = [f"assemblybench.stages.{COMMANDS[command]}"] if command in COMMANDS else STAGE_MODULES
    for name in modules:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    command = argv[0] if argv and not argv[0].startswith("-") else None
    args = build_parser(command).parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
