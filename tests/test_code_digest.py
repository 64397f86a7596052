"""Code digests: a rule's digest follows every module its command imports, and nothing else."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from assemblybench.cli import COMMANDS
from assemblybench.config.digest import PACKAGE_DIR, stage_digest, stage_files

RULES = Path(__file__).resolve().parents[1] / "workflow" / "rules"

# A small package under the real name: `simulate` and `simulate-gt` share stages/simulate.py,
# each handler reaching its own modules through every import form the digest must follow.
TOY = {
    "__init__.py": "",
    "cli.py": "",
    "stages/__init__.py": "",
    "stages/simulate.py": """
        from ..absolute_user import helper
        from . import shared_stage_helper

        def register(subparsers):
            p = subparsers.add_parser("simulate")
            p.set_defaults(func=run)
            p = subparsers.add_parser("simulate-gt")
            p.set_defaults(func=run_gt)

        def run(args):
            return _prepare(args)

        def _prepare(args):
            from ..pkg import sub  # lazy, one call away from the handler
            return sub

        def run_gt(args):
            from .. import gt_only
            return gt_only
    """,
    "stages/shared_stage_helper.py": "",
    "absolute_user.py": """
        import assemblybench.deep.leaf

        def helper():
            from assemblybench.pkg.other import name
    """,
    "deep/__init__.py": "",
    "deep/leaf.py": "",
    "pkg/__init__.py": "from .init_dep import thing\n",
    "pkg/init_dep.py": "thing = 1\n",
    "pkg/sub.py": "def f():\n    from .lazy_in_sub import g\n",
    "pkg/lazy_in_sub.py": "def g():\n    pass\n",
    "pkg/other.py": "name = 1\n",
    "gt_only.py": "",
    "unused.py": "import assemblybench.pkg.sub\n",
}
SIMULATE_NEEDS = set(TOY) - {"gt_only.py", "unused.py"}


@pytest.fixture
def toy(tmp_path) -> Path:
    root = tmp_path / "assemblybench"
    for name, text in TOY.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))
    return root


@pytest.fixture
def package(tmp_path) -> Path:
    """A copy of the real package, to edit."""
    root = tmp_path / "assemblybench"
    shutil.copytree(PACKAGE_DIR, root, ignore=shutil.ignore_patterns("__pycache__"))
    return root


def edited(path: Path):
    """Append a comment to `path` for the duration of a with-block."""

    class Edit:
        def __enter__(self):
            self.text = path.read_text()
            path.write_text(self.text + "\n# edited\n")

        def __exit__(self, *exc):
            path.write_text(self.text)

    return Edit()


def names(files: list[Path], root: Path) -> set[str]:
    return {f.relative_to(root).as_posix() for f in files}


def test_toy_closure_follows_every_import_form_and_only_the_handler(toy):
    assert names(stage_files("simulate", toy), toy) == SIMULATE_NEEDS
    gt_needs = SIMULATE_NEEDS - {"pkg/sub.py", "pkg/lazy_in_sub.py"} | {"gt_only.py"}
    assert names(stage_files("simulate-gt", toy), toy) == gt_needs


@pytest.mark.parametrize("name", sorted(TOY))
def test_toy_digest_changes_exactly_when_an_imported_module_changes(toy, name):
    before = stage_digest("simulate", toy)
    with edited(toy / name):
        assert (stage_digest("simulate", toy) != before) == (name in SIMULATE_NEEDS)
    assert stage_digest("simulate", toy) == before


def test_the_digest_does_not_depend_on_where_the_package_lies(toy, tmp_path):
    moved = tmp_path / "elsewhere" / "assemblybench"
    shutil.copytree(toy, moved)
    assert stage_digest("simulate", moved) == stage_digest("simulate", toy)


def test_an_import_of_a_missing_package_module_is_an_error(toy):
    (toy / "gt_only.py").write_text("from .missing import x\n")
    with pytest.raises(ModuleNotFoundError, match="assemblybench.missing"):
        stage_files("simulate-gt", toy)


def test_an_unknown_command_is_an_error():
    with pytest.raises(KeyError, match="no-such-stage"):
        stage_digest("no-such-stage")


@pytest.mark.parametrize("command", ["predict", "train", "dataset"])
def test_editing_any_module_of_a_real_stage_changes_its_digest(package, command):
    before = stage_digest(command, package)
    for path in stage_files(command, package):
        with edited(path):
            assert stage_digest(command, package) != before, f"{path.relative_to(package)} left {command} unchanged"
    assert stage_digest(command, package) == before


def test_another_subcommand_in_the_cli_table_leaves_a_stage_digest(package):
    cli = package / "cli.py"
    before, train = stage_digest("predict", package), stage_digest("train", package)
    text = cli.read_text()
    cli.write_text(text.replace('"predict": "predict",', '"predict": "predict", "predict-more": "predict",'))
    assert '"predict-more"' in cli.read_text()
    assert stage_digest("predict", package) == before and stage_digest("train", package) == train
    cli.write_text(text.replace('"predict": "predict",', '"predict": "train",'))  # its own entry counts
    assert stage_digest("predict", package) != before
    cli.write_text(text + "\n# edited\n")  # and so does the rest of the CLI
    assert stage_digest("predict", package) != before and stage_digest("train", package) != train


def test_editing_a_module_a_real_stage_does_not_import_leaves_its_digest(package):
    outside = package / "report" / "figures.py"
    assert outside not in stage_files("predict", package)
    before, report = stage_digest("predict", package), stage_digest("report", package)
    with edited(outside):
        assert stage_digest("predict", package) == before
        assert stage_digest("report", package) != report


def test_real_closures_hold_the_modules_the_hand_kept_lists_missed():
    def closure(command):
        return names(stage_files(command), PACKAGE_DIR)

    predict = closure("predict")
    assert {"stages/predict.py", "models/predict.py", "models/checkpoint.py", "baselines/heuristic.py", "geometry/transforms.py",
            "models/__init__.py", "models/trajectory.py", "models/order.py", "cli.py", "__init__.py"} <= predict
    assert {"stages/features.py", "features/cache.py"} <= closure("features")
    assert {"stages/train.py", "training/distributed.py", "training/loop.py", "models/losses.py"} <= closure("train")
    for command in ("evaluate", "simulate", "report"):
        assert "geometry/transforms.py" in closure(command), command
    # a stage module of two commands: each follows its own handler
    assert "report/dataset_stats.py" not in closure("dataset") and "planning/search.py" in closure("dataset")
    assert "planning/search.py" not in closure("dataset-stats")


def test_every_rule_digests_the_command_it_runs():
    for path in sorted(RULES.glob("*.smk")):
        text = path.read_text()
        assert "code_digest" not in text, path.name
        for rule, body in re.findall(r"^rule (\w+):\n(.*?)(?=^rule |\Z)", text, flags=re.S | re.M):
            digests = re.findall(r'code=stage_digest\("([\w-]+)"\)', body)
            if "shell:" in body and re.search(r"(assemblybench|TRAIN_LAUNCH\}) ", body):
                (command,) = digests
                assert command in COMMANDS and re.search(rf"(assemblybench|TRAIN_LAUNCH\}}) {command} ", body), rule


def test_digests_import_no_stage():
    """The workflow computes digests while it parses: that must not load torch, warp or any stage."""
    code = ("import sys; from assemblybench.cli import COMMANDS; from assemblybench.config.digest import stage_digest; "
            "[stage_digest(c) for c in COMMANDS]; "
            "print(sorted(m for m in sys.modules if m.startswith('assemblybench')))")
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert loaded.strip() == ("['assemblybench', 'assemblybench.cli', 'assemblybench.config', 'assemblybench.config.builder', "
                              "'assemblybench.config.digest']")
