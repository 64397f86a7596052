"""Code digests for the workflow: a rule re-runs when the code its command runs changes.

A rule's `code` param is the digest of the sources its `assemblybench <command>`
can execute: the CLI, the stage module that owns the command, and everything
these import within the package, directly or transitively, at module level or
inside a function (lazy imports count). The closure is read from the sources
with `ast`, never by importing them, so parsing the workflow stays free of
torch, warp and the like.

A stage module that owns several commands is narrowed to the command's own
handler: its module-level imports count, and so do the imports of every
function or class of the module that the handler reaches by name. Editing the
dataset statistics then leaves the dataset build alone. Where the handler is
not found (no `set_defaults(func=name)` on the command's parser), the whole
module counts.
"""

from __future__ import annotations

import ast
import hashlib
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parents[1]


def stage_digest(command: str, root: Path = PACKAGE_DIR) -> str:
    """16 hex digits over the sources `assemblybench <command>` can run; the CLI's table of
    subcommands counts only with `command`'s own entry (``_cli_source``)."""
    return files_digest(stage_files(command, root), root, command)


def stage_files(command: str, root: Path = PACKAGE_DIR) -> list[Path]:
    """The source files `assemblybench <command>` can run, within the package at `root`."""
    from ..cli import COMMANDS  # the CLI's own table: a new subcommand needs no second list here

    if command not in COMMANDS:
        raise KeyError(f"{command}: not an assemblybench subcommand; known: {sorted(COMMANDS)}")
    package = root.name
    stage = f"{package}.stages.{COMMANDS[command]}"
    tree = ast.parse(module_file(stage, root).read_bytes())
    # the stage's own file counts whole, its imports only as far as the command reaches
    reached = _imports(_command_nodes(tree, command), stage, False, root)
    starts = {f"{package}.cli", *_with_parents(stage)[:-1]} | reached
    modules = import_closure(starts, root) | {stage}
    return sorted((module_file(m, root) for m in modules), key=lambda f: _relative(f, root))


def files_digest(files: list[Path], root: Path = PACKAGE_DIR, command: str | None = None) -> str:
    """sha256 of each file's name ("assemblybench/...") and bytes, in name order; with `command`,
    the CLI's bytes as ``_cli_source`` cuts them.

    Names, not paths: a checkout elsewhere gives the same digest."""
    digest = hashlib.sha256()
    for f in sorted(files, key=lambda f: _relative(f, root)):
        name = _relative(f, root)
        digest.update(name.encode() + b"\0")
        digest.update(_cli_source(f, command) if command and name == f"{root.name}/cli.py" else f.read_bytes())
    return digest.hexdigest()[:16]


def _cli_source(cli: Path, command: str) -> bytes:
    """The CLI's source with its ``COMMANDS`` table cut to `command`'s entry: adding, renaming or
    moving another subcommand then re-runs no rule."""
    source = cli.read_text()
    table = next((n for n in ast.parse(source).body if isinstance(n, ast.Assign)
                  and any(isinstance(t, ast.Name) and t.id == "COMMANDS" for t in n.targets)), None)
    if table is None:
        return source.encode()
    own = {k: v for k, v in ast.literal_eval(table.value).items() if k == command}
    lines = source.splitlines(keepends=True)
    return "".join([*lines[: table.lineno - 1], f"COMMANDS = {own!r}\n", *lines[table.end_lineno :]]).encode()


def import_closure(modules, root: Path = PACKAGE_DIR) -> set[str]:
    """The named modules, every package module they import transitively, and their parent packages."""
    seen: set[str] = set()
    todo = [p for m in modules for p in _with_parents(m)]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        todo.extend(p for m in _module_imports(name, root) for p in _with_parents(m))
    return seen


def module_file(name: str, root: Path = PACKAGE_DIR) -> Path:
    """The source of module `name` (dotted, starting with the package's name) under `root`."""
    base = root.parent.joinpath(*name.split("."))
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    raise ModuleNotFoundError(f"{name}: no {base}.py nor {base}/__init__.py")


def _imports(nodes, module: str, is_package: bool, root: Path) -> set[str]:
    """Package modules imported anywhere inside `nodes` (function bodies included) of `module`."""
    package = root.name
    found: set[str] = set()
    for node in (n for top in nodes for n in ast.walk(top)):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = _from_base(node, module, is_package)
            found.add(base)
            # `from .a import b` imports submodule a.b when there is one, else only a name of a
            found |= {f"{base}.{a.name}" for a in node.names if _exists(f"{base}.{a.name}", root)}
    return {m for m in found if m == package or m.startswith(package + ".")}


def _from_base(node: ast.ImportFrom, module: str, is_package: bool) -> str:
    """The module a `from ... import` reads from, relative forms resolved against `module`."""
    if not node.level:
        return node.module
    parts = module.split(".") if is_package else module.split(".")[:-1]
    parts = parts[: len(parts) - (node.level - 1)]
    return ".".join(parts + ([node.module] if node.module else []))


def _command_nodes(tree: ast.Module, command: str) -> list[ast.AST]:
    """The parts of a stage module that `command` runs: module-level code and what its handler reaches."""
    defs = {n.name: n for n in tree.body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))}
    handler = _handler(tree, command)
    if handler not in defs:
        return [tree]  # the handler is not found by name: count the whole module
    nodes = [n for n in tree.body if n not in defs.values()]
    todo, reached = [handler], set()
    while todo:
        name = todo.pop()
        if name in reached:
            continue
        reached.add(name)
        nodes.append(defs[name])
        todo.extend(n.id for n in ast.walk(defs[name]) if isinstance(n, ast.Name) and n.id in defs)
    return nodes


def _handler(tree: ast.Module, command: str) -> str | None:
    """The function given as `func=` to set_defaults on the parser that `add_parser(command)` made."""
    # in source order, so a variable reused for the next parser is followed
    nodes = sorted((n for n in ast.walk(tree) if hasattr(n, "lineno")), key=lambda n: (n.lineno, n.col_offset))
    commands: dict[str, str] = {}  # parser variable -> the command it was made for
    for node in nodes:
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
            commands[node.targets[0].id] = _parser_command(node.value)
        elif _is_call(node, "set_defaults"):
            owner = node.func.value
            made_for = commands.get(owner.id) if isinstance(owner, ast.Name) else _parser_command(owner)
            func = next((k.value for k in node.keywords if k.arg == "func"), None)
            if made_for == command and isinstance(func, ast.Name):
                return func.id
    return None


def _parser_command(node: ast.AST) -> str | None:
    """"x" for `subparsers.add_parser("x", ...)`, else None."""
    if _is_call(node, "add_parser") and node.args and isinstance(node.args[0], ast.Constant):
        return node.args[0].value
    return None


def _is_call(node: ast.AST, method: str) -> bool:
    return isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == method


def _with_parents(name: str) -> list[str]:
    """a.b.c -> a, a.b, a.b.c: importing a module runs every package __init__ on the way."""
    parts = name.split(".")
    return [".".join(parts[: i + 1]) for i in range(len(parts))]


def _exists(name: str, root: Path) -> bool:
    try:
        module_file(name, root)
    except ModuleNotFoundError:
        return False
    return True


def _module_imports(name: str, root: Path) -> set[str]:
    """Package modules imported anywhere in module `name`, remembered per source text."""
    path = module_file(name, root)
    source = path.read_bytes()
    key = (name, str(root), source)  # keyed by the text itself: an edit is never answered from the cache
    if key not in _IMPORTS:
        _IMPORTS[key] = _imports([ast.parse(source, filename=str(path))], name, path.name == "__init__.py", root)
    return _IMPORTS[key]


# the workflow asks for about twenty digests over mostly the same modules: parse each once
_IMPORTS: dict[tuple[str, str, bytes], set[str]] = {}


def _relative(path: Path, root: Path) -> str:
    return path.relative_to(root.parent).as_posix()


def code_digest(*modules: str) -> str:
    """sha256 over the source of the named modules/subpackages of assemblybench.

    Caches inside a stage (dataset, manuals, rollouts) key on it, so new code
    never reuses an old result. Rules use `stage_digest`, which follows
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
