"""Tutorial: from a session log to one trial to Table I, with the top-level API only.

    python examples/tutorial.py [STUDY_DIR] [OUT_DIR]

STUDY_DIR defaults to data/cohort (the simulated five-subject study shipped with gaitsym,
docs/study-layout.md), OUT_DIR to ./tutorial_out. Every gaitsym name used here is in
``gaitsym.__all__``; docs/getting-started.md walks through the same three steps.

1. Replay a session log: the controller re-runs on the logged IMU and encoder streams and
   every tick is compared bit for bit with the logged one (verdict ``match``).
2. Analyse one C3D trial: hip angles, gait events, strides and inverse-dynamics hip
   moments; the per-side stride means.
3. The study's metrics per subject and condition (SAP, TAP, SI_ROM, SI_TOA, HPI; eqs.
   43-48), the statistics of section IV-E and Table I, written to OUT_DIR/table1.md.
"""

from __future__ import annotations

import sys
from pathlib import Path

import gaitsym


def main(argv: list[str]) -> int:
    root = (
        Path(argv[1])
        if len(argv) > 1 and argv[1]
        else Path(__file__).resolve().parents[1] / "data" / "cohort"
    )
    out = Path(argv[2]) if len(argv) > 2 else Path("tutorial_out")
    out.mkdir(parents=True, exist_ok=True)

    # 1. Replay the first session log of the study (whichever subject and session ships).
    logs = sorted(root.glob("*/sessions/*.mcap"))
    if not logs:
        print(f"no session log under {root}/*/sessions/", file=sys.stderr)
        return 2
    log = logs[0]
    result = gaitsym.replay_log(log)
    print(f"1. {log.relative_to(root)}: verdict {result.verdict}, {result.duration_s:.1f} s")
    print(f"   stride frequency (Hz): {result.stride_frequency_hz}")
    if result.optimization is not None:  # a session-2 log: the Bayesian optimisation
        print(f"   optimisation: {result.optimization}")

    # 2. One trial of the same subject: its C3D as read, then analysed.
    subject_dir = log.parents[1]
    subject = gaitsym.load_subject(subject_dir / "subject.toml")
    c3d = sorted((subject_dir / "trials" / "IMPAIRED").glob("*.c3d"))[0]
    raw = gaitsym.read_trial(c3d)
    print(
        f"2. {c3d.relative_to(root)}: {raw.points.shape[0]} frames at "
        f"{raw.point_rate_hz:g} Hz, {len(raw.plates)} force plates"
    )
    trial = gaitsym.analyse_trial(c3d, subject=subject)
    print(trial.summary()[["side", "usable", "peak_flexion_deg", "rom_deg"]].to_string())

    # 3. Table I of the whole study.
    study = gaitsym.load_study(root)  # checks every folder before computing anything
    metrics = gaitsym.compute_metrics(study, jobs=2)
    mine = metrics.table[metrics.table["subject"] == subject_dir.name]
    print(f"3. {subject_dir.name}:")
    print(mine[["condition", "SAP_fle", "SI_ROM", "HPI"]].to_string(index=False))
    report = gaitsym.kruskal_posthoc(metrics.values())  # Kruskal-Wallis + post-hoc
    table = gaitsym.table_one(report)
    (out / "table1.md").write_text(table, encoding="utf-8")
    print(table)
    print(f"wrote {out / 'table1.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
