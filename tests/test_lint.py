"""`ruff check` (configured in pyproject.toml) is clean on the sources and the tests,
and its ban on module-level heavy imports (TID253) covers every module that parsing
the workflow or building the CLI's parser imports."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "src" / "assemblybench"


def ruff(*args: str, stdin: str | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ruff", *args], cwd=REPO, input=stdin,
                          capture_output=True, text=True)


def test_ruff_is_clean():
    result = ruff("check", "src", "tests")
    assert result.returncode == 0, f"ruff check src tests:\n{result.stdout}{result.stderr}"


def _file(module: str) -> Path:
    base = PACKAGE.parent.joinpath(*module.split("."))
    return base / "__init__.py" if base.is_dir() else base.with_suffix(".py")


def _module_level_imports(module: str) -> set[str]:
    """Package modules that `module` imports at module level (its parent packages included)."""
    tree = ast.parse(_file(module).read_text())
    package = module if _file(module).name == "__init__.py" else module.rpartition(".")[0]
    found = set()
    for node in tree.body:
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parent = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                base = f"{parent}.{base}" if base else parent
            found.add(base)
            found |= {f"{base}.{a.name}" for a in node.names if _file(f"{base}.{a.name}").is_file()}
    found = {m for m in found if m.split(".")[0] == "assemblybench" and _file(m).is_file()}
    return {".".join(m.split(".")[:i]) for m in found for i in range(1, m.count(".") + 2)}


def light_modules() -> set[str]:
    """The CLI and what the rule files import, with everything these import at module level."""
    starts = {"assemblybench.cli"}
    for rules in (REPO / "workflow").rglob("*.smk"):
        starts |= set(re.findall(r"^(?:from|import) (assemblybench[\w.]*)", rules.read_text(), re.M))
    todo = {p for m in starts for p in (".".join(m.split(".")[:i]) for i in range(1, m.count(".") + 2))}
    seen: set[str] = set()
    while todo:
        module = todo.pop()
        if module not in seen:
            seen.add(module)
            todo |= _module_level_imports(module)
    return seen


def test_heavy_module_level_imports_are_banned_where_the_workflow_parses():
    modules = light_modules()
    assert {"assemblybench.config.digest", "assemblybench.models.config", "assemblybench.report.names"} <= modules
    probe = "import torch\n\nprint(torch)\n"
    unbanned = []
    for module in sorted(modules):
        name = _file(module).relative_to(REPO).as_posix()
        result = ruff("check", "--no-cache", "--output-format", "concise", "--stdin-filename", name, "-", stdin=probe)
        if "TID253" not in result.stdout:
            unbanned.append(name)
    assert not unbanned, f"TID253 does not apply to {unbanned}: list them in pyproject.toml's per-file-ignores pattern"
