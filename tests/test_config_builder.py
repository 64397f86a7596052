"""One config builder: every section's dataclass agrees with the schema, unknown keys are named
with their section, the schema applies to JSON input as to YAML, and packaged data matches the
workflow's files."""

from __future__ import annotations

import json
from dataclasses import MISSING, asdict, fields, is_dataclass
from pathlib import Path

import pytest
import yaml

from assemblybench.config import ConfigError, build, build_section, load_config, schema
from assemblybench.config.builder import SECTIONS, section_class

REPO = Path(__file__).resolve().parents[1]
# keys a dataclass has that its section does not: set by the caller (the workflow's top-level seed)
CALLER_KEYS = {"seed"}


def _schema_of(name: str) -> dict:
    node = schema()
    for part in name.split("."):
        node = node["properties"][part]
    return node


def _default(f):
    value = f.default_factory() if f.default_factory is not MISSING else f.default
    if is_dataclass(value):
        return asdict(value)
    return list(value) if isinstance(value, tuple) else value  # YAML has lists only


@pytest.mark.parametrize("name", sorted(SECTIONS))
def test_each_section_dataclass_has_the_schema_keys_and_defaults(name):
    cls, props = section_class(name), _schema_of(name)["properties"]
    nested = {n.rpartition(".")[2] for n in SECTIONS if n.startswith(name + ".")}
    names = {f.name for f in fields(cls)} - CALLER_KEYS
    assert names == set(props) - ({"distributed"} if name == "train" else set()), name  # train.distributed: its own class
    for f in fields(cls):
        if f.name in props and f.name not in nested:
            assert _default(f) == props[f.name]["default"], f"{name}.{f.name}"


def test_every_object_section_of_the_schema_has_a_dataclass():
    top = schema()["properties"]
    sections = {k for k, v in top.items() if v.get("type") == "object"}
    assert sections - set(SECTIONS) == {"scaling", "seeds", "diagnosis"}  # read by the workflow's rules only, never by a stage


@pytest.mark.parametrize("name,bad", [("sim", {"substep": 60}), ("trajectory.categories", {"rotation": 45}),
                                      ("manuals.llm", {"modle": "x"}), ("train.distributed", {"gpus": 2}),
                                      ("model", {"dims": 8}), ("features.image_encoder", {"nam": "x"})])
def test_an_unknown_key_is_an_error_naming_it_and_its_section(name, bad):
    top, _, leaf = name.partition(".")
    config = {top: {leaf: bad}} if leaf else {top: bad}
    with pytest.raises(ConfigError, match=rf"config section '{name}': unknown keys \['{next(iter(bad))}'\]"):
        build_section(config, name if top == "train" else top)  # train.distributed is built apart from train


def test_nested_sections_become_their_dataclasses():
    cfg = build_section({"trajectory": {"n_poses": 12, "categories": {"rotation_deg": 45}}}, "trajectory")
    assert type(cfg.categories).__name__ == "CategoryConfig" and cfg.categories.rotation_deg == 45
    assert build(section_class("manuals"), {}, "manuals", seed=3).seed == 3


def test_json_input_goes_through_the_schema(tmp_path):
    config = load_config(json.dumps({"sim": {"split": "val"}}))
    assert config["sim"]["split"] == "val" and config["sim"]["workers"] == _schema_of("sim")["properties"]["workers"]["default"]
    with pytest.raises(ConfigError, match="config section 'dataset.n_points': -5 is less than the minimum"):
        load_config(json.dumps({"dataset": {"n_points": -5}}))
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump({"sim": {"split": "val"}}))
    assert load_config(str(path))["sim"] == config["sim"]


def test_packaged_data_is_the_workflows():
    from importlib import resources

    from assemblybench.bench.training import PAPER

    assert PAPER.read_bytes() == (REPO / "config" / "paper.yaml").read_bytes()
    assert resources.files("assemblybench.config").joinpath("config.schema.yaml").is_file()
    assert "schema_path()" in (REPO / "workflow" / "rules" / "common.smk").read_text()
