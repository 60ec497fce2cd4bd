"""Time wrapped onto circles: the one place hypertime features are computed."""

from __future__ import annotations

import numpy as np


def angles(times: np.ndarray, periods: np.ndarray) -> np.ndarray:
    """2 pi t / T for every (t, T), shape (n, P), reduced modulo T first.

    Reducing before scaling keeps full float64 precision for unix times (~1.5e9 s), where
    2 pi t / T alone would lose ~1e-7 rad.
    """
    t = np.asarray(times, dtype=np.float64)[:, None]
    T = np.asarray(periods, dtype=np.float64)[None, :]
    return (2 * np.pi) * (np.fmod(t, T) / T)


def hypertime_features(times: np.ndarray, periods: np.ndarray, scale: float = 1.0) -> np.ndarray:
    """(cos 2 pi t/T_1, sin 2 pi t/T_1, cos 2 pi t/T_2, ...) * scale, shape (n, 2P)."""
    phi = angles(times, periods)
    out = np.empty((phi.shape[0], 2 * phi.shape[1]))
    np.cos(phi, out=out[:, 0::2])
    np.sin(phi, out=out[:, 1::2])
    if scale != 1.0:
        out *= scale
    return out
