"""Loading the workflow configuration outside Snakemake, and building its sections.

Rules pass each stage its config sections as a JSON string; by hand a stage
can be given the YAML file instead. Both go through the same schema, which
fills defaults and names a bad key. The schema is package data
(``config.schema.yaml`` here), which the workflow validates against too.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

import yaml

from .builder import ConfigError, build, build_section
from .digest import code_digest

__all__ = ["ConfigError", "build", "build_section", "code_digest", "load_config", "schema", "schema_path"]

SCHEMA = "config.schema.yaml"


def schema_path() -> str:
    """The packaged schema as a file path (what ``snakemake.utils.validate`` takes)."""
    return str(resources.files(__name__).joinpath(SCHEMA))


def schema() -> dict:
    """The packaged schema, parsed."""
    return yaml.safe_load(resources.files(__name__).joinpath(SCHEMA).read_text())


def load_config(value: str) -> dict:
    """A config from a JSON string (as rules pass it) or a YAML file path, checked against the schema."""
    text = value.strip()
    if text.startswith("{"):
        config = json.loads(text)
    else:
        path = Path(value)
        if not path.exists():
            raise FileNotFoundError(f"{path}: config file not found")
        config = yaml.safe_load(path.read_text()) or {}
    from snakemake.exceptions import WorkflowError
    from snakemake.utils import validate

    try:
        validate(config, schema_path(), set_default=True)
    except WorkflowError as err:
        raise ConfigError(_first_error(config) or str(err)) from None
    return config


def _first_error(config: dict) -> str | None:
    """The schema's first complaint about `config`, with the section it is in."""
    import jsonschema

    for error in jsonschema.Draft202012Validator(schema()).iter_errors(config):
        where = ".".join(str(p) for p in error.absolute_path) or "top level"
        return f"config section '{where}': {error.message}"
    return None
