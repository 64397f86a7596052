"""Helpers shared by the features, train and predict entry points: the config
file, the log file and the thread count."""

from __future__ import annotations

import logging
from pathlib import Path

import torch
import yaml


def read_config(path: str | Path) -> dict:
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: config file not found")
    with open(path) as fh:
        config = yaml.safe_load(fh) or {}
    if not isinstance(config, dict):
        raise ValueError(f"{path}: expected a mapping at the top level")
    return config


def setup_logging(log_file: str | Path | None) -> None:
    handlers: list[logging.Handler] = [logging.StreamHandler()]
    if log_file:
        Path(log_file).parent.mkdir(parents=True, exist_ok=True)
        handlers.append(logging.FileHandler(log_file, mode="a"))
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s", handlers=handlers, force=True)


def set_threads(threads: int | None) -> None:
    if threads:
        torch.set_num_threads(int(threads))


def add_common(parser) -> None:
    parser.add_argument("--config", required=True, help="workflow config YAML")
    parser.add_argument("--log", default=None, help="append the log here")
    parser.add_argument("--threads", type=int, default=None, help="torch CPU threads")
