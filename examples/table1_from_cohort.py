"""Regenerate Table I and the paper's bar figure from a study folder with the library API.

    python examples/table1_from_cohort.py [STUDY_DIR] [OUT_DIR]

STUDY_DIR defaults to data/cohort (the simulated five-subject study, docs/study-layout.md),
OUT_DIR to ./table1_out. Writes table1.md, table1.tex, metrics.csv, table1_bars.png/.pdf
and hip_angles.png/.pdf.
"""

from __future__ import annotations

import sys
from pathlib import Path

from gaitsym.analysis import hip_angle_figure, stats, study, table1_bar_figure


def main(argv: list[str]) -> int:
    root = (
        Path(argv[1])
        if len(argv) > 1 and argv[1]
        else Path(__file__).resolve().parents[1] / "data" / "cohort"
    )
    out = Path(argv[2]) if len(argv) > 2 else Path("table1_out")
    out.mkdir(parents=True, exist_ok=True)

    spec = study.discover_study(root)  # validates the whole folder first
    result = study.compute_study(
        spec, phase_source="mocap", jobs=2
    )  # per subject x condition metrics
    report = stats.analyze(result.values())  # Kruskal-Wallis + post-hoc

    table_md = stats.render_table1(report.summary, fmt="markdown")
    (out / "table1.md").write_text(table_md + "\n" + stats.render_significance_summary(report))
    (out / "table1.tex").write_text(stats.render_table1(report.summary, fmt="latex"))
    result.table.to_csv(out / "metrics.csv", index=False)
    table1_bar_figure(
        report.summary,
        report.posthoc,
        report.values,
        alpha=report.alpha,
        path_stem=out / "table1_bars",
    )
    hip_angle_figure(result.curves, result.phase_source, path_stem=out / "hip_angles")
    print(table_md)
    print(
        f"wrote {out}/table1.md, table1.tex, metrics.csv, table1_bars.png/.pdf, hip_angles.png/.pdf"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
