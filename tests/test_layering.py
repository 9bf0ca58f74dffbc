"""Meta-tests over the package: the controller is pure, public functions are documented."""

from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
from pathlib import Path

import gaitsym

CONTROL = Path(gaitsym.__file__).parent / "control"
FORBIDDEN_IMPORTS = {
    "gaitsym.hardware",
    "gaitsym.logs",
    "gaitsym.sim",
    "gaitsym.biomech",
    "time",
    "datetime",
    "os",
    "io",
    "pathlib",
    "shutil",
    "socket",
    "random",
    "logging",
    "tempfile",
    "subprocess",
    "matplotlib",
}
FORBIDDEN_CALLS = {"open", "print", "input"}


def _imports(tree):
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            yield node.module


def test_controller_package_does_no_io_and_reads_no_clock():
    offenders = []
    for path in sorted(CONTROL.glob("*.py")):
        tree = ast.parse(path.read_text())
        for name in _imports(tree):
            if any(name == f or name.startswith(f + ".") for f in FORBIDDEN_IMPORTS):
                offenders.append(f"{path.name} imports {name}")
        for node in ast.walk(tree):
            if (
                isinstance(node, ast.Call)
                and isinstance(node.func, ast.Name)
                and node.func.id in FORBIDDEN_CALLS
            ):
                offenders.append(f"{path.name}:{node.lineno} calls {node.func.id}()")
            if (
                isinstance(node, ast.Attribute)
                and node.attr in {"random", "seed"}
                and isinstance(node.value, ast.Attribute)
                and node.value.attr == "random"
            ):
                offenders.append(f"{path.name}:{node.lineno} uses global numpy random state")
    assert not offenders, offenders


def test_every_public_function_and_class_is_documented():
    missing = []
    for mod in pkgutil.walk_packages(gaitsym.__path__, "gaitsym."):
        if mod.name.startswith("gaitsym.cli"):
            continue
        module = importlib.import_module(mod.name)
        if not module.__doc__:
            missing.append(mod.name)
        for name, obj in vars(module).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
                continue
            if (inspect.isfunction(obj) or inspect.isclass(obj)) and not inspect.getdoc(obj):
                missing.append(f"{mod.name}.{name}")
    assert not missing, missing


def test_every_package_is_installed():
    """pyproject.toml lists the packages explicitly (cli/ is installed as gaitsym.cli): a new
    sub-package missing from the list would be left out of a regular install."""
    import tomllib

    root = Path(gaitsym.__file__).parents[1]
    listed = set(
        tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]
    )
    found = {
        ".".join(init.parent.relative_to(root).parts)
        for init in (root / "gaitsym").rglob("__init__.py")
    } | {"gaitsym.cli"}
    assert found - listed == set(), f"add to [tool.setuptools] packages: {sorted(found - listed)}"


def test_the_version_is_written_once():
    """pyproject.toml reads the version from gaitsym/_version.py, and CITATION.cff agrees."""
    import tomllib

    root = Path(gaitsym.__file__).parents[1]
    project = tomllib.loads((root / "pyproject.toml").read_text())
    assert "version" not in project["project"] and "version" in project["project"]["dynamic"]
    assert (
        project["tool"]["setuptools"]["dynamic"]["version"]["attr"]
        == "gaitsym._version.__version__"
    )
    cff = (root / "CITATION.cff").read_text()
    assert f"\nversion: {gaitsym.__version__}\n" in cff


# Which parts of gaitsym each part may import (docs/architecture.md draws the same layers).
# Function-level imports count too: a lazy import is still a dependency.
BASE = {"errors", "vocabulary", "_version", "_lazy"}
ALLOWED = {
    "errors": set(),
    "vocabulary": set(),
    "_version": set(),
    "_lazy": set(),
    "fileio": {"errors"},
    # runs independent tasks in-process, in local processes or on Dask; knows no task
    "execution": BASE,
    "control": BASE,
    "configfile": BASE | {"control", "fileio"},
    "logs": BASE | {"fileio"},
    "hardware": BASE | {"control", "logs"},
    "biomech": BASE | {"fileio"},
    "replay": BASE | {"control", "hardware", "logs", "configfile", "fileio"},
    "analysis": BASE | {"control", "logs", "biomech", "configfile", "fileio", "execution"},
    "sim": BASE
    | {"control", "hardware", "logs", "biomech", "analysis", "configfile", "fileio"}
    | {"execution"},
    # many replays as tasks: replay's inputs and results, the execution layer, results files
    "batch": BASE | {"control", "replay", "configfile", "fileio", "execution"},
    "synthetic": BASE | {"control", "hardware", "logs"},
    "export": BASE | {"control", "logs", "biomech", "analysis", "configfile", "fileio"},
    "cli": BASE
    | {"control", "hardware", "logs", "biomech", "replay", "analysis", "sim", "configfile"}
    | {"export", "batch", "execution"}
    | {"fileio", "gaitsym"},
}


def _part(module: str) -> str:
    parts = module.split(".")
    return "gaitsym" if len(parts) == 1 else parts[1]


def _module_imports(path: Path, top_level_only: bool) -> set[str]:
    tree = ast.parse(path.read_text())
    nodes = tree.body if top_level_only else list(ast.walk(tree))
    names = set()
    for node in nodes:
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("gaitsym"):
            names.add(node.module)
        elif isinstance(node, ast.Import):
            names |= {a.name for a in node.names if a.name.startswith("gaitsym")}
    return names


def _package_files() -> dict[str, Path]:
    root = Path(gaitsym.__file__).parent
    files = {}
    for path in root.rglob("*.py"):
        rel = path.relative_to(root.parent).with_suffix("")
        name = ".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)
        files[name] = path
    for path in (root.parent / "cli").glob("*.py"):
        files["gaitsym.cli" if path.stem == "__init__" else f"gaitsym.cli.{path.stem}"] = path
    return files


def test_each_part_imports_only_the_layers_below_it():
    offenders = []
    for module, path in sorted(_package_files().items()):
        part = _part(module)
        if part == "gaitsym":
            continue
        for imported in _module_imports(path, top_level_only=False):
            other = _part(imported)
            if other != part and other not in ALLOWED[part]:
                offenders.append(f"{module} imports {imported}")
    assert not offenders, offenders


def test_no_import_cycle_at_module_level():
    files = _package_files()
    graph = {
        m: {i for i in _module_imports(p, top_level_only=True) if i in files and i != m}
        for m, p in files.items()
    }
    # a package's __init__ is imported before any of its modules: a module importing its own
    # package's __init__ is the usual pattern, not a cycle
    for m in graph:
        graph[m] = {i for i in graph[m] if not m.startswith(i + ".")}
    state: dict[str, int] = {}
    cycles = []

    def visit(m: str, trail: list[str]) -> None:
        state[m] = 1
        for i in sorted(graph[m]):
            if state.get(i) == 1:
                cycles.append(trail[trail.index(i) :] + [i] if i in trail else [m, i])
            elif state.get(i) is None:
                visit(i, trail + [i])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert not cycles, cycles


def test_every_public_module_is_in_the_api_reference():
    """docs/api/*.rst name every module (a module missing there has no reference page)."""
    root = Path(gaitsym.__file__).parents[1]
    listed = set()
    for page in (root / "docs" / "api").glob("*.rst"):
        listed |= {
            line.split("::", 1)[1].strip()
            for line in page.read_text().splitlines()
            if line.startswith(".. automodule::")
        }
    public = {
        m
        for m in _package_files()
        if not m.startswith("gaitsym.cli") and not any(p.startswith("_") for p in m.split("."))
    }
    assert public - listed == set(), (
        f"run python docs/gen_api.py: {sorted(public - listed)} missing from docs/api"
    )
