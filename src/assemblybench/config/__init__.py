"""Loading the workflow configuration outside Snakemake, and building its sections.

Rules pass each stage its config sections as a JSON string; by hand a stage
can be given the YAML file instead. Both go through the same schema, which
fills defaults and names a bad key. The schema is package data
(``config.schema.yaml`` here), which the workflow validates against too.

Also the checks of the dataset section that the schema cannot make and that need no
geometry (split fractions summing to 1, import paths, the files an import reads):
the workflow makes them while it parses, so a bad config stops before any job runs,
and the dataset build calls the same functions.
"""

from __future__ import annotations

import hashlib
import json
import math
from importlib import resources
from pathlib import Path

import yaml

from .builder import ConfigError, build, build_section
from .digest import code_digest

__all__ = ["ConfigError", "build", "build_section", "check_splits", "code_digest", "folder_digest", "import_files",
           "import_folders", "load_config", "schema", "schema_path"]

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


SPLIT_NAMES = ("train", "val", "test")


def check_splits(fractions: dict) -> None:
    """Raise `ConfigError` unless `fractions` gives train, val and test shares >= 0 that sum to 1."""
    names = sorted(fractions)
    if names != sorted(SPLIT_NAMES):
        raise ConfigError(f"config dataset.splits: needs exactly the keys {list(SPLIT_NAMES)}, got {names}")
    values = [float(fractions[n]) for n in SPLIT_NAMES]
    if any(not math.isfinite(v) or v < 0 for v in values) or not math.isclose(sum(values), 1.0, abs_tol=1e-6):
        raise ConfigError(f"config dataset.splits: fractions {dict(fractions)} sum to {sum(values):g}; "
                          "they must be >= 0 and sum to 1")


def _has_parts(folder: Path) -> bool:
    return any(folder.glob("*.obj")) or (folder / "config.json").is_file()


def import_folders(path: str | Path, where: str = "config dataset.imports") -> list[Path]:
    """The assembly folders of one import path: the folder itself when it holds part files, else its subfolders.

    A path that does not exist, is a file, or holds neither part files nor subfolders
    is an error naming it and the fix.
    """
    root = Path(path)
    if not root.exists():
        raise FileNotFoundError(f"{where}: {root} does not exist; fix the path")
    if not root.is_dir():
        raise ConfigError(f"{where}: {root} is a file, not a folder; give the folder that holds the part OBJs "
                          "(one assembly) or one folder per assembly")
    if _has_parts(root):
        return [root]
    folders = sorted(p for p in root.iterdir() if p.is_dir())
    if not folders:
        raise ConfigError(f"{where}: {root} is an empty folder (no part OBJs, no config.json, no subfolders); "
                          "expected part OBJs or one folder per assembly")
    return folders


def folder_files(folder: str | Path) -> list[Path]:
    """The files an import reads from one assembly folder (every plain file in it, sorted)."""
    return sorted(p for p in Path(folder).iterdir() if p.is_file())


def folder_digest(folder: str | Path) -> str:
    """sha256 of the folder's files: each file's name and the sha256 of its bytes."""
    digest = hashlib.sha256()
    for path in folder_files(folder):
        digest.update(path.name.encode() + b"\0" + hashlib.sha256(path.read_bytes()).hexdigest().encode() + b"\n")
    return digest.hexdigest()


def import_files(imports: list[dict]) -> list[str]:
    """Every file the imports of a dataset section read, sorted: the dataset build's inputs."""
    files = []
    for i, entry in enumerate(imports):
        for folder in import_folders(entry["path"], f"config dataset.imports[{i}].path"):
            files.extend(str(p) for p in folder_files(folder))
    return sorted(files)
