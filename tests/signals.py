"""Synthetic hip-angle signals with known frequency, phase and landmarks (test inputs)."""

from __future__ import annotations

import math

import numpy as np


def hip_waveform_rad(p: np.ndarray) -> np.ndarray:
    """A 3-harmonic hip-angle waveform over the cycle phase p (cycles), in radians.

    Mean 5 deg, fundamental 20 deg, harmonics 5 and 2 deg: a typical sagittal hip angle.
    """
    w = 2.0 * np.pi * p
    return np.radians(5.0 + 20.0 * np.cos(w) + 5.0 * np.cos(2.0 * w + 1.0) + 2.0 * np.sin(3.0 * w))


def stamps_ns(rate_hz: float, duration_s: float) -> np.ndarray:
    """Integer-nanosecond sample stamps at ``rate_hz``."""
    n = int(round(duration_s * rate_hz))
    return np.round(np.arange(n) * (1e9 / rate_hz)).astype(np.int64)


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
