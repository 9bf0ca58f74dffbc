"""Sphinx configuration of gaitsym's user guide and API reference (docs/, built strictly:
``sphinx-build -W --keep-going -n -b html docs docs/_build/html``; docs/dependencies.md says
why Sphinx)."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import gaitsym  # noqa: E402

project = "gaitsym"
author = "the gaitsym contributors"
copyright = "2026, the gaitsym contributors"
version = release = gaitsym.__version__

extensions = [
    "myst_parser",  # the Markdown pages in docs/
    "sphinx.ext.autodoc",  # the API reference from the docstrings
    "sphinx.ext.autosummary",
    "sphinx.ext.viewcode",
]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "gen_api.py"]
myst_heading_anchors = 3
suppress_warnings = ["myst.header"]  # pages start at any heading level

autodoc_default_options = {"members": True, "undoc-members": True, "show-inheritance": False}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_preserve_defaults = True
autosummary_generate = False

# Cross-references to gaitsym's own objects must resolve (-n); the other libraries' objects
# are not linked (no network for their inventories), so references to them are not checked.
nitpick_ignore_regex = [
    (
        "py:.*",
        r"(numpy|np|pandas|pd|scipy|matplotlib|pyarrow|ezc3d|mcap|mcap_ros2|pingouin|dask|distributed|opensim|os|typing|collections|pathlib|datetime|types|struct|io|contextlib)(\..*)?",
    ),
    (
        "py:.*",
        r"(ArrayLike|NDArray|Path|PathLike|Any|Callable|Iterable|Iterator|Mapping|Sequence|TypeVar|Protocol|NamedTuple)",
    ),
    (
        "py:.*",
        r"(int|float|str|bool|bytes|dict|list|tuple|set|object|None|type|Exception|ValueError)",
    ),
]

html_theme = "alabaster"
html_title = f"gaitsym {release}"
html_static_path: list[str] = []


def _import_path(path: str):
    """The object at dotted ``path`` (a module attribute chain), or None."""
    import importlib

    parts = path.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        try:
            for attr in parts[i:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return None
        return obj
    return None


def _resolve_reexport(app, env, node, contnode):
    """Resolve a reference to a name a package re-exports (``gaitsym.analysis.stats.analyze``,
    or ``analyze`` inside that package's docstring) to where it is documented: its defining
    module. Each object is documented once, at home; packages list their names lazily."""
    from sphinx.util.nodes import make_refnode

    if node.get("refdomain") != "py":
        return None
    target = node["reftarget"]
    module = node.get("py:module")
    domain = env.get_domain("py")
    candidates = ([f"{module}.{target}"] if module else []) + [target]
    for candidate in candidates:
        obj = _import_path(candidate)
        home = getattr(obj, "__module__", None)
        qualname = getattr(obj, "__qualname__", None)
        if home and qualname and f"{home}.{qualname}" in domain.objects:
            entry = domain.objects[f"{home}.{qualname}"]
            return make_refnode(
                app.builder, node["refdoc"], entry.docname, entry.node_id, contnode, candidate
            )
    # a dataclass field or a module constant without a docstring of its own: link to the
    # class or module that documents it (the name must exist there)
    for candidate in candidates:
        owner, _, name = candidate.rpartition(".")
        parent = _import_path(owner) if owner else None
        if (
            parent is None
            or not hasattr(parent, name)
            and name not in getattr(parent, "__dataclass_fields__", {})
        ):
            continue
        home = getattr(parent, "__module__", None)
        qualname = getattr(parent, "__qualname__", None)
        full = f"{home}.{qualname}" if home and qualname else getattr(parent, "__name__", "")
        if full in domain.objects:
            entry = domain.objects[full]
            return make_refnode(
                app.builder, node["refdoc"], entry.docname, entry.node_id, contnode, candidate
            )
        modules = domain.data.get("modules", {})
        if full in modules:
            entry = modules[full]
            return make_refnode(
                app.builder, node["refdoc"], entry.docname, entry.node_id, contnode, candidate
            )
    return None


def setup(app):
    app.connect("missing-reference", _resolve_reexport)
