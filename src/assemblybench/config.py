"""Loading the workflow configuration outside Snakemake, and the code digests of in-package caches.

Rules pass each stage its config sections as a JSON string; by hand a stage
can be given the YAML file instead. Both go through the same schema, which
fills defaults and names a bad key.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import fields
from pathlib import Path

import yaml

PACKAGE_DIR = Path(__file__).resolve().parent
SCHEMA_PATH = PACKAGE_DIR.parents[1] / "workflow" / "schemas" / "config.schema.yaml"


def load_config(value: str) -> dict:
    """A config from a JSON string (as rules pass it) or a YAML file path."""
    text = value.strip()
    if text.startswith("{"):
        return json.loads(text)
    path = Path(value)
    if not path.exists():
        raise FileNotFoundError(f"{path}: config file not found")
    config = yaml.safe_load(path.read_text()) or {}
    if SCHEMA_PATH.exists():
        from snakemake.utils import validate

        validate(config, str(SCHEMA_PATH), set_default=True)
    return config


def dataclass_from(cls, section: dict | None):
    """Build config dataclass `cls` from a config section, refusing unknown keys."""
    section = dict(section or {})
    names = {f.name for f in fields(cls)}
    unknown = sorted(set(section) - names)
    if unknown:
        raise ValueError(f"{cls.__name__}: unknown config keys {unknown}; known: {sorted(names)}")
    return cls(**section)


def code_digest(*modules: str) -> str:
    """sha256 over the source of the named modules/subpackages of assemblybench.

    Caches inside a stage (dataset, manuals, rollouts) key on it, so new code
    never reuses an old result. Rules use `digest.stage_digest`, which follows
    the imports instead of a list.
    """
    digest = hashlib.sha256()
    for name in sorted(modules):
        target = PACKAGE_DIR / name
        files = sorted(target.rglob("*.py")) if target.is_dir() else [target.with_suffix(".py")]
        for f in files:
            digest.update(str(f.relative_to(PACKAGE_DIR)).encode())
            digest.update(f.read_bytes())
    return digest.hexdigest()[:16]
