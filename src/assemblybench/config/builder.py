"""One way to build a typed config from a config section.

Every section of the workflow config has one dataclass (``SECTIONS``); its
fields, their types and their defaults are the schema's (the test
``tests/test_config_builder.py`` holds the two together). ``build`` makes the
dataclass from a section: a nested section becomes its own dataclass, and a key
that no field names is an error naming the key and its section, nested or not.
"""

from __future__ import annotations

import importlib
import sys
from dataclasses import fields, is_dataclass

# section (dotted for a nested one) -> "module:Class", imported on use: the classes of
# the model and simulator sections sit in modules that import torch or warp around them
SECTIONS = {
    "dataset": "assemblybench.io.build:DatasetConfig",
    "bench": "assemblybench.bench:BenchConfig",
    "planner": "assemblybench.planning.config:PlannerConfig",
    "trajectory": "assemblybench.planning.config:TrajectoryConfig",
    "trajectory.categories": "assemblybench.planning.config:CategoryConfig",
    "manuals": "assemblybench.manuals.config:ManualsConfig",
    "manuals.llm": "assemblybench.manuals.writers:ChatConfig",
    "features": "assemblybench.features.cache:FeaturesConfig",
    "features.image_encoder": "assemblybench.features.image_encoder:ImageEncoderConfig",
    "features.text_encoder": "assemblybench.features.text_encoder:TextEncoderConfig",
    "model": "assemblybench.models.config:ModelConfig",
    "train": "assemblybench.models.config:TrainConfig",
    "train.distributed": "assemblybench.training.distributed:DistributedConfig",
    "sim": "assemblybench.sim.config:SimConfig",
    "sim_experiments": "assemblybench.experiments:SimExperimentsConfig",
    "metrics": "assemblybench.metrics.config:MetricsConfig",
    "classical": "assemblybench.baselines.classical:ClassicalConfig",
    "report": "assemblybench.report.build:ReportConfig",
}


class ConfigError(ValueError):
    """A config section that does not fit its dataclass."""


def section_class(name: str) -> type:
    """The dataclass of config section `name` (``SECTIONS``)."""
    module, _, cls = SECTIONS[name].partition(":")
    return getattr(importlib.import_module(module), cls)


def build(cls: type, section: dict | None, name: str, **given):
    """Dataclass `cls` from config section `name` (dotted for a nested one).

    A field whose type is a dataclass is built from its sub-section the same way.
    `given`: fields the caller sets, which the section may not (the workflow's seed
    where the section has no seed key).
    """
    section = dict(section or {})
    known = [f.name for f in fields(cls) if f.name not in given]
    unknown = sorted(set(section) - set(known))
    if unknown:
        raise ConfigError(f"config section '{name}': unknown keys {unknown}; known keys are {sorted(known)}")
    types = _field_types(cls)
    for key, value in section.items():
        sub = types.get(key)
        if isinstance(sub, type) and is_dataclass(sub) and (value is None or isinstance(value, dict)):
            section[key] = build(sub, value, f"{name}.{key}")
    return cls(**section, **given)


def build_section(config: dict, name: str, **given):
    """The dataclass of section `name` of a whole config (``SECTIONS``); a missing section has every default."""
    section = config
    for part in name.split("."):
        section = (section or {}).get(part)
    return build(section_class(name), section, name, **given)


def _field_types(cls: type) -> dict:
    """Field name -> its type, for the fields whose annotation resolves at run time."""
    namespace = vars(sys.modules[cls.__module__])
    types = {}
    for f in fields(cls):
        try:
            types[f.name] = eval(f.type, namespace) if isinstance(f.type, str) else f.type
        except Exception:  # a name only type checkers see: not a nested section
            continue
    return types
