"""Walk a simulated subject over a grid of region A and map the HIL objective.

    python examples/objective_landscape.py [SUBJECT_INDEX] [OUT_DIR]

Simulated subject SUBJECT_INDEX (default 0) of the study seeded 1 walks with the rope on in
mode ``fixed`` at every grid point of region A (gaitsym.sim.calibration.objective_landscape):
20 gait cycles to adapt, then one HIL episode, scored as the schedule scores it. This is
the landscape the Bayesian optimisation searches; change the controller configuration to
see how a change moves the optimum before trying it on a person. Writes landscape.csv and
landscape.png/.pdf into OUT_DIR (default ./landscape_out).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from gaitsym.analysis import objective_landscape_figure
from gaitsym.sim import draw_subject, objective_landscape


def main(argv: list[str]) -> int:
    index = int(argv[1]) if len(argv) > 1 and argv[1] else 0
    out = Path(argv[2]) if len(argv) > 2 else Path("landscape_out")
    out.mkdir(parents=True, exist_ok=True)
    subject = draw_subject(index, seed=1)
    frame = objective_landscape(
        subject, np.linspace(0.5, 2.0, 4), np.linspace(0.0, 1.5, 3), windows=1
    )
    frame.to_csv(out / "landscape.csv", index=False, float_format="%.6g")
    best = frame.loc[frame.objective.idxmax()]
    objective_landscape_figure(
        frame,
        title=f"{subject.subject_id} (seed 1): best K_theta {best.k_theta:.2f}, K_varphi {best.k_varphi:.2f}",
        path_stem=out / "landscape",
    )
    print(frame.round(3).to_string(index=False))
    print(
        f"best: K_theta {best.k_theta:.3f} N m/deg, K_varphi {best.k_varphi:.3f}, O_AAN {best.objective:.3f}"
    )
    print(f"wrote {out}/landscape.csv and landscape.png/.pdf")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
