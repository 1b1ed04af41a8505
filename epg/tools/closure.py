"""The project files a module runs: the transitive closure of its imports of ``epg`` and ``pipeline``.

Every ``import`` statement counts, at module level or inside a function (a function's import runs when it is
called). Packages contribute their ``__init__.py`` when it holds code (a docstring alone does not count). Imports
made by name at run time (``importlib``, the methods registry's ``"module:function"`` references) are not seen
here: whoever knows those names adds them as roots (``epg.tools.pipeline_yaml`` does for each row).
"""

from __future__ import annotations

import ast
from functools import cache
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("epg", "pipeline")


def module_file(name: str, root: Path = ROOT) -> Path | None:
    """The file of module ``name`` (a package: its ``__init__.py``), or None if it is not a project module."""
    if name.split(".")[0] not in PACKAGES:
        return None
    base = root.joinpath(*name.split("."))
    for p in (base.with_suffix(".py"), base / "__init__.py"):
        if p.is_file():
            return p
    return None


def _has_code(path: Path) -> bool:
    body = ast.parse(path.read_text()).body
    return any(not (isinstance(n, ast.Expr) and isinstance(n.value, ast.Constant)) for n in body)


@cache
def _imports(path: Path, root: Path) -> tuple[str, ...]:
    """The project modules one file imports (``from a import b``: ``a.b`` where that is a module, else ``a``)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = ".".join(path.relative_to(root).with_suffix("").parts)
    if path.name != "__init__.py":
        package = package.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(parts + ([base] if base else []))
            out.append(base)
            out += [f"{base}.{a.name}" for a in node.names if module_file(f"{base}.{a.name}", root)]
    return tuple(m for m in out if module_file(m, root))


def import_closure(modules: list[str] | tuple[str, ...], root: Path = ROOT) -> list[str]:
    """Sorted repository-relative paths of every project file that importing ``modules`` runs."""
    seen: set[Path] = set()
    todo = list(modules)
    while todo:
        name = todo.pop()
        parts = name.split(".")
        for i in range(1, len(parts) + 1):  # importing a.b.c runs a/__init__.py and a/b/__init__.py first
            f = module_file(".".join(parts[:i]), root)
            if f is None:
                if i == len(parts):
                    raise ValueError(f"{name}: no such module in {root} (packages {PACKAGES})")
                continue
            if f in seen:
                continue
            seen.add(f)
            todo += _imports(f, root)
    return sorted(p.relative_to(root).as_posix() for p in seen if p.name != "__init__.py" or _has_code(p))
