"""Where a job's log goes: stderr (Snakemake shows it) and the rule's `log:` file."""

from __future__ import annotations

import logging
import os
from pathlib import Path

FORMAT = "%(asctime)s %(levelname)s %(name)s: %(message)s"


def log_to(path: str | Path | None, mode: str = "w") -> None:
    """Send INFO and above to stderr and to `path`, replacing earlier handlers.

    `force=True` makes a second call in one process (tests) start a fresh file
    instead of adding handlers; in a torchrun job only rank 0 writes the file.
    """
    handlers: list[logging.Handler] = [logging.StreamHandler()]
    if path and os.environ.get("RANK", "0") == "0":
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        handlers.append(logging.FileHandler(path, mode=mode))
    logging.basicConfig(level=logging.INFO, format=FORMAT, handlers=handlers, force=True)
