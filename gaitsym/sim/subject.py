"""Per-subject parameters of the simulated subject (physical and behavioural, never metrics).

Every simulated subject is drawn from population distributions (docs/simulation.md, table
"Subject parameters") with ``numpy.random.default_rng([seed, index])``, so subject ``i`` of a
study seeded ``seed`` is the same whatever the number of subjects. Anthropometry follows the
paper's cohort (height 168 +- 3 cm, mass 60.8 +- 4.8 kg) and Winter (2009) segment ratios.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from gaitsym.errors import ConfigError
from gaitsym.vocabulary import SIDES


@dataclass(frozen=True)
class SubjectParams:
    """One simulated subject. Lengths in m, masses in kg, angles in rad unless named."""

    subject_id: str
    index: int
    seed: int
    height_m: float
    body_mass_kg: float
    impaired_side: str
    # anthropometry a lab measures (Plug-in Gait subject parameters)
    leg_length_m: float
    knee_width_m: float
    ankle_width_m: float
    asis_width_m: float
    # nominal gait at 0.8 m/s
    stride_time_s: float
    stride_time_cv: float
    amplitude_cv: float
    offset_sd_rad: float
    phase_jitter_sd: float
    hip_rom_scale: float
    natural_asym_amp: float
    """Relative hip-amplitude difference of the designated-impaired leg (leg dominance)."""
    natural_asym_phase: float
    """Phase lead (cycles) of the designated-impaired leg's nominal trajectory."""
    # human hip control (impaired leg) and adaptation
    leg_inertia_kgm2: float
    hip_stiffness_nm_per_rad: float
    hip_damping_ratio: float
    adapt_forgetting: float
    """Emken et al. (2007) retention factor f of the feedforward (1 - effort weight)."""
    adapt_gain_nm_per_rad: float
    """Emken et al. (2007) error gain g (N m of next-stride feedforward per rad of error)."""
    # artificial impairment (elastic rope)
    rope_stiffness_n_per_m: float
    rope_moment_arm_m: float
    rope_slack_rad: float
    coupling: float
    """Healthy-leg extension lost per unit of impaired-leg flexion lost (step-length coupling)."""
    # sensors
    imu_noise_rad: float
    imu_bias_left_rad: float
    imu_bias_right_rad: float

    def __post_init__(self) -> None:
        if self.impaired_side not in SIDES:
            raise ConfigError(
                f"subject {self.subject_id}: impaired_side = {self.impaired_side!r}; expected left or right"
            )
        for name in (
            "height_m",
            "body_mass_kg",
            "leg_length_m",
            "stride_time_s",
            "leg_inertia_kgm2",
            "hip_stiffness_nm_per_rad",
            "rope_stiffness_n_per_m",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ConfigError(
                    f"subject {self.subject_id}: {name} = {v!r}; expected a finite value > 0"
                )
        if not 0.0 <= self.adapt_forgetting < 1.0:
            raise ConfigError(
                f"subject {self.subject_id}: adapt_forgetting = {self.adapt_forgetting}; expected [0, 1)"
            )

    @property
    def rope_stiffness_nm_per_rad(self) -> float:
        """Rotational stiffness of the rope about the hip, k r^2."""
        return self.rope_stiffness_n_per_m * self.rope_moment_arm_m**2

    @property
    def hip_damping_nms_per_rad(self) -> float:
        return (
            2.0
            * self.hip_damping_ratio
            * math.sqrt(self.hip_stiffness_nm_per_rad * self.leg_inertia_kgm2)
        )

    @property
    def healthy_side(self) -> str:
        return "right" if self.impaired_side == "left" else "left"

    def to_dict(self) -> dict[str, object]:
        return asdict(self)


def _trunc(rng: np.random.Generator, mean: float, sd: float, lo: float, hi: float) -> float:
    """A normal draw clipped to [lo, hi] (keeps every subject physically plausible)."""
    return float(min(max(rng.normal(mean, sd), lo), hi))


def subject_id(index: int) -> str:
    """The id of simulated subject ``index`` (0-based): SIM01, SIM02, ..."""
    return f"SIM{index + 1:02d}"


def draw_subject(index: int, seed: int) -> SubjectParams:
    """Subject ``index`` (0-based) of the study seeded ``seed``."""
    if index < 0 or seed < 0:
        raise ConfigError(f"draw_subject: index = {index}, seed = {seed}; both must be >= 0")
    rng = np.random.default_rng([seed, index])
    height = _trunc(rng, 1.68, 0.03, 1.58, 1.78)
    # mass correlated with height (BMI ~21.5 +- 1.5)
    bmi = _trunc(rng, 21.5, 1.5, 18.5, 25.0)
    mass = round(bmi * height**2, 1)
    leg = 0.53 * height  # ASIS-to-medial-malleolus ~ 0.53 H (Winter 2009, Fig. 4.1)
    side = SIDES[int(rng.integers(0, 2))]
    strength = _trunc(rng, 1.0, 0.15, 0.7, 1.3)
    # Winter (2009) Table 4.1: total leg 0.161 M, radius of gyration about the hip 0.560 of its
    # length; the swing knee is flexed, which shortens it to ~0.45 (docs/simulation.md).
    inertia = 0.161 * mass * (0.45 * leg) ** 2
    return SubjectParams(
        subject_id=subject_id(index),
        index=index,
        seed=seed,
        height_m=round(height, 3),
        body_mass_kg=mass,
        impaired_side=side,
        leg_length_m=round(leg, 3),
        knee_width_m=round(_trunc(rng, 0.100, 0.006, 0.085, 0.115), 3),
        ankle_width_m=round(_trunc(rng, 0.070, 0.004, 0.060, 0.080), 3),
        asis_width_m=round(_trunc(rng, 0.235, 0.012, 0.20, 0.27), 3),
        stride_time_s=1.13 * math.sqrt(leg / 0.89) * _trunc(rng, 1.0, 0.02, 0.95, 1.05),
        stride_time_cv=_trunc(rng, 0.015, 0.003, 0.008, 0.025),
        amplitude_cv=_trunc(rng, 0.04, 0.008, 0.02, 0.06),
        offset_sd_rad=math.radians(_trunc(rng, 0.8, 0.15, 0.4, 1.2)),
        phase_jitter_sd=_trunc(rng, 0.008, 0.0015, 0.004, 0.012),
        hip_rom_scale=_trunc(rng, 1.0, 0.06, 0.85, 1.15),
        natural_asym_amp=_trunc(rng, 0.0, 0.03, -0.07, 0.07),
        natural_asym_phase=_trunc(rng, 0.0, 0.005, -0.012, 0.012),
        leg_inertia_kgm2=inertia,
        hip_stiffness_nm_per_rad=strength * 0.10 * mass,
        hip_damping_ratio=_trunc(rng, 0.7, 0.08, 0.5, 0.9),
        adapt_forgetting=_trunc(rng, 0.80, 0.04, 0.70, 0.90),
        adapt_gain_nm_per_rad=_trunc(rng, 1.0, 0.2, 0.5, 1.5) * 0.02 * mass,
        rope_stiffness_n_per_m=2800.0,
        rope_moment_arm_m=_trunc(rng, 0.19, 0.01, 0.16, 0.22),
        rope_slack_rad=math.radians(_trunc(rng, 0.0, 1.5, -3.0, 3.0)),
        coupling=_trunc(rng, 0.7, 0.08, 0.5, 0.9),
        imu_noise_rad=math.radians(0.2),
        imu_bias_left_rad=math.radians(_trunc(rng, 0.0, 0.3, -0.8, 0.8)),
        imu_bias_right_rad=math.radians(_trunc(rng, 0.0, 0.3, -0.8, 0.8)),
    )


def draw_subjects(n: int, seed: int) -> list[SubjectParams]:
    """The first ``n`` subjects of the study seeded ``seed``."""
    if not isinstance(n, int) or n < 1:
        raise ConfigError(f"draw_subjects: n = {n!r}; expected an integer >= 1")
    return [draw_subject(i, seed) for i in range(n)]
