"""`assemblybench readme-results`: the README's results block from a results folder (report/readme.py)."""

from __future__ import annotations

import logging
from pathlib import Path

from ..logs import log_to
from ..report.readme import MarkersMissing, update_readme

log = logging.getLogger(__name__)


def register(subparsers) -> None:
    p = subparsers.add_parser("readme-results", help="replace the README's results block with one from a results folder")
    p.add_argument("--results", required=True, help="results folder (results/<name>) with tables/, figures/, dataset/")
    p.add_argument("--readme", default="README.md", help="README with the lines <!-- results:begin --> and <!-- results:end -->")
    p.add_argument("--docs", default="docs", help="folder the README's figures are copied into and linked from")
    p.add_argument("--name", help="config name shown in the README (default: the results folder's name)")
    p.add_argument("--benchmarks", help="the run's benchmarks folder (benchmarks/<name>): adds its per-rule times")
    p.add_argument("--stamp", help="file to write the generated block to, for the workflow")
    p.add_argument("--log", help="log file")
    p.set_defaults(func=run_readme)


def run_readme(args) -> int:
    log_to(args.log)
    try:
        update = update_readme(args.results, args.readme, args.docs, args.name, args.benchmarks)
    except MarkersMissing as error:
        log.error("%s", error)
        return 2
    if args.stamp:
        Path(args.stamp).parent.mkdir(parents=True, exist_ok=True)
        Path(args.stamp).write_text(update.block)
    log.info("%s: results block from %s (figures: %s); %s", args.readme, args.results, ", ".join(update.figures) or "none",
             "wrote " + ", ".join(map(str, update.changed)) if update.changed else "nothing changed")
    return 0
