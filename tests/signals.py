"""Synthetic hip-angle signals with known frequency, phase and landmarks (test inputs)."""

from __future__ import annotations

import math

import numpy as np

from gaitsym.hardware.synthetic import hip_waveform_rad, stamps_ns  # noqa: F401 (re-exported)


def cycle_phase(t_s: np.ndarray, stride_s) -> np.ndarray:
    """Accumulated cycle count at times t_s for a (possibly time-varying) stride period."""
    stride = np.broadcast_to(np.asarray(stride_s, dtype=float), t_s.shape)
    dt = np.diff(t_s, prepend=t_s[0])
    return np.cumsum(dt / stride)


def two_legs(t_s: np.ndarray, stride_s: float = 1.13, offset: float = 0.5, imp_scale: float = 1.0):
    """Left and right hip angles (rad), right lagging by ``offset`` cycles; left scaled."""
    p = cycle_phase(t_s, stride_s)
    left = imp_scale * hip_waveform_rad(p)
    right = hip_waveform_rad(p - offset)
    return left, right, p


def deg(x: float) -> float:
    return math.degrees(x)
