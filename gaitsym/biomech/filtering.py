"""Zero-lag low-pass filtering shared by markers and force-plate signals."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.signal import butter, sosfiltfilt

from gaitsym.errors import ConfigError

__all__ = ["lowpass", "check_filter", "DEFAULT_CUTOFF_HZ", "DEFAULT_ORDER"]

DEFAULT_CUTOFF_HZ = 6.0
DEFAULT_ORDER = 4


def _design(rate_hz: float, cutoff_hz: float, order: int):
    if order < 2 or order % 2:
        raise ConfigError(
            f"filter order must be an even number >= 2 (the two passes of filtfilt), found {order}"
        )
    if not 0 < cutoff_hz < rate_hz / 2:
        raise ConfigError(
            f"filter cutoff_hz must be in (0, {rate_hz / 2:g}) for a "
            f"{rate_hz:g} Hz signal, found {cutoff_hz:g}"
        )
    # Winter's correction: the two passes of an order/2 filter put -3 dB at cutoff_hz.
    n = order // 2
    corr = (2.0 ** (1.0 / n) - 1.0) ** 0.25
    wn = min(cutoff_hz / corr / (rate_hz / 2.0), 0.99)
    return _butter_sos(n, wn).copy()  # a copy: scipy's sosfilt needs a writeable array


@lru_cache(maxsize=64)
def _butter_sos(n: int, wn: float) -> np.ndarray:
    """The Butterworth design, made once per (order, normalised cutoff): a study filters
    every marker of every trial at the same few rates, and the design (scipy's pole
    placement and pairing) costs more than filtering one marker. Read-only: it is shared."""
    sos = butter(n, wn, output="sos")
    sos.flags.writeable = False
    return sos


def check_filter(rate_hz: float, cutoff_hz: float, order: int = DEFAULT_ORDER) -> None:
    """Raise ConfigError unless ``cutoff_hz`` and ``order`` suit a ``rate_hz`` signal."""
    _design(rate_hz, cutoff_hz, order)


def lowpass(
    x: np.ndarray, rate_hz: float, cutoff_hz: float = DEFAULT_CUTOFF_HZ, order: int = DEFAULT_ORDER
) -> np.ndarray:
    """Zero-lag Butterworth low-pass along axis 0 (``order`` = overall order of the two
    passes, -3 dB at ``cutoff_hz``). NaN gaps split a column into runs filtered apart;
    runs too short to filter are kept unfiltered."""
    sos = _design(rate_hz, cutoff_hz, order)
    arr = np.asarray(x, dtype=float)
    shape = arr.shape
    flat = arr.reshape(shape[0], -1)
    out = np.array(flat, copy=True)
    nan = np.isnan(flat)
    padlen = 3 * (2 * len(sos) + 1)
    clean = ~nan.any(axis=0)
    if clean.any() and shape[0] > padlen:
        out[:, clean] = sosfiltfilt(sos, flat[:, clean], axis=0)
    for j in np.flatnonzero(~clean):
        good = ~nan[:, j]
        edges = np.diff(np.concatenate([[0], good.astype(np.int8), [0]]))
        for s, e in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)):
            if e - s > padlen:
                out[s:e, j] = sosfiltfilt(sos, flat[s:e, j])
    return out.reshape(shape)
