"""Helpers shared by the features, train and predict entry points: the config,
the log file and the thread count."""

from __future__ import annotations

from pathlib import Path

import torch

from ..config import load_config
from ..logs import log_to


def read_config(value: str) -> dict:
    """The config as rules pass it (JSON of its sections) or a YAML file."""
    return load_config(value)


def setup_logging(log_file: str | Path | None) -> None:
    """Log to stderr and append to `log_file` (a resumed training keeps its history)."""
    log_to(log_file, mode="a")


def set_threads(threads: int | None) -> None:
    if threads:
        torch.set_num_threads(int(threads))


def add_common(parser) -> None:
    parser.add_argument("--config", required=True, help="config YAML file, or its sections as JSON")
    parser.add_argument("--log", default=None, help="append the log here")
    parser.add_argument("--threads", type=int, default=None, help="torch CPU threads")
