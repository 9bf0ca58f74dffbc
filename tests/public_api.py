"""What "the public API" is, for the tests that hold examples and docs to it.

**Public namespaces** are ``gaitsym`` and every sub-package of it whose ``__init__`` defines
``__all__`` (found by walking the package, so a sub-package that gains ``__all__`` joins).
**Public names** are the names in a public namespace's ``__all__``.

A piece of code (an example script, a runnable block in the docs) uses only the public API
when every gaitsym import in it is one of

- ``import gaitsym`` or ``import gaitsym.P`` (``as`` any name) with ``gaitsym.P`` public;
- ``from gaitsym import N`` or ``from gaitsym.P import N`` where ``N`` is a public name of
  that namespace, or a public sub-namespace of it (``from gaitsym.analysis import stats``);

and every attribute read from a name bound to a public namespace (``gaitsym.replay_log``,
``stats.analyze``) is a public name of it (or a public sub-namespace). What comes back
from those (results, their methods and fields) may be used freely; other libraries too.
"""

from __future__ import annotations

import ast
import functools
import importlib
import pkgutil

import gaitsym


@functools.cache
def _walk() -> tuple[str, ...]:
    found = ["gaitsym"]
    for info in pkgutil.walk_packages(gaitsym.__path__, "gaitsym."):
        if info.ispkg and "__all__" in vars(importlib.import_module(info.name)):
            found.append(info.name)
    return tuple(sorted(found))


def public_packages() -> list[str]:
    """``gaitsym`` and every sub-package whose ``__init__`` defines ``__all__``."""
    return list(_walk())


def _names(package: str) -> set[str]:
    """What may be read from ``package``: its ``__all__`` and its public sub-packages."""
    public = set(public_packages())
    subs = {p[len(package) + 1 :] for p in public if p.startswith(package + ".")}
    subs = {s for s in subs if "." not in s}
    names = (
        set(getattr(importlib.import_module(package), "__all__", ()))
        if package in public
        else set()
    )
    return names | subs


def private_uses(source: str, filename: str = "<code>") -> list[str]:
    """Every use of a non-public gaitsym name in ``source``, as ``"line N: what"``."""
    public = set(public_packages())
    tree = ast.parse(source, filename)
    bound: dict[str, str] = {}  # local name -> the public namespace it is bound to
    found: list[str] = []

    def namespace(dotted: str) -> bool:
        return dotted in public or dotted == "gaitsym"

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] != "gaitsym":
                    continue
                if not namespace(alias.name):
                    found.append(f"line {node.lineno}: import {alias.name}")
                elif alias.asname:
                    bound[alias.asname] = alias.name
                else:
                    bound["gaitsym"] = "gaitsym"
        elif isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "gaitsym":
            module = node.module or ""
            if node.level or not namespace(module):
                found.append(f"line {node.lineno}: from {module} import ...")
                continue
            allowed = _names(module)
            for alias in node.names:
                if alias.name not in allowed:
                    found.append(f"line {node.lineno}: from {module} import {alias.name}")
                elif namespace(f"{module}.{alias.name}"):
                    bound[alias.asname or alias.name] = f"{module}.{alias.name}"
    for node in ast.walk(tree):
        chain: list[str] = []
        inner: ast.expr = node if isinstance(node, ast.Attribute) else ast.Constant(None)
        while isinstance(inner, ast.Attribute):
            chain.insert(0, inner.attr)
            inner = inner.value
        if not (isinstance(inner, ast.Name) and inner.id in bound):
            continue
        package = bound[inner.id]
        for attr in chain:  # gaitsym.analysis.stats.analyze: each step public
            if attr not in _names(package):
                found.append(f"line {node.lineno}: {package}.{attr}")
                break
            if not namespace(f"{package}.{attr}"):
                break  # a public object: what it has is its own business
            package = f"{package}.{attr}"
    return sorted(set(found), key=lambda s: int(s.split()[1].rstrip(":")))
