"""Write docs/api/*.rst: one automodule per public module of gaitsym, grouped by part.

Run from the repository root after adding a module: ``python docs/gen_api.py``
(tests/test_layering.py fails while a public module is missing from docs/api).
"""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "gaitsym"
OUT = ROOT / "docs" / "api"

PARTS = {
    "control": "The controller (gaitsym.control)",
    "hardware": "The hardware layer and the control loop (gaitsym.hardware)",
    "logs": "Session logs (gaitsym.logs)",
    "replay": "Replay (gaitsym.replay)",
    "biomech": "Biomechanics: C3D to hip moments (gaitsym.biomech)",
    "analysis": "Analysis: metrics, statistics, studies, figures (gaitsym.analysis)",
    "sim": "The simulated subject and study (gaitsym.sim)",
    "batch": "Batch replays and sweeps (gaitsym.batch)",
    "export": "Bridges to other tools (gaitsym.export)",
}


def _section(module: str, package: bool) -> list[str]:
    """One module's heading and automodule (a package documents only its docstring: its
    names are documented where they are defined)."""
    lines = [module, "-" * len(module), "", f".. automodule:: {module}"]
    if package:
        lines.append("   :no-members:")
    return [*lines, ""]


def _modules(folder: Path) -> list[tuple[str, bool]]:
    found = []
    for path in sorted(folder.rglob("*.py")):
        rel = path.relative_to(ROOT).with_suffix("")
        if any(part.startswith("_") and part != "__init__" for part in rel.parts):
            continue
        is_package = rel.name == "__init__"
        found.append((".".join(rel.parts[:-1] if is_package else rel.parts), is_package))
    return sorted(found, key=lambda m: (not m[1], m[0]))


def _page(title: str, sections: list[tuple[str, bool]]) -> str:
    lines = [title, "=" * len(title), ""]
    for module, package in sections:
        lines += _section(module, package)
    return "\n".join(lines)


def main() -> None:
    parts = {p.name for p in PACKAGE.iterdir() if (p / "__init__.py").exists()}
    if parts - set(PARTS):
        raise SystemExit(f"give {sorted(parts - set(PARTS))} a page title in docs/gen_api.py")
    for part, title in PARTS.items():
        (OUT / f"{part}.rst").write_text(_page(title, _modules(PACKAGE / part)))
    shared = [("gaitsym", True)] + [
        (f"gaitsym.{p.stem}", False)
        for p in sorted(PACKAGE.glob("*.py"))
        if not p.stem.startswith("_")
    ]
    (OUT / "shared.rst").write_text(_page("Shared modules (gaitsym)", shared))


if __name__ == "__main__":
    main()
