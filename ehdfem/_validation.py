"""Input checks shared by the modules: every error names the parameter and its value."""

from __future__ import annotations

import numpy as np


class ConvergenceError(RuntimeError):
    """A solver did not converge; ``history`` holds its residual history."""

    def __init__(self, message: str, history=None):
        super().__init__(message)
        self.history = history


def positive(name: str, value, *, allow_zero: bool = False) -> float:
    """Return ``value`` as float after checking it is finite and positive."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(v) or v < 0.0 or (v == 0.0 and not allow_zero):
        kind = "non-negative" if allow_zero else "positive"
        raise ValueError(f"{name} must be a finite {kind} number, got {value!r}")
    return v


def count(name: str, value, minimum: int = 1) -> int:
    """Return ``value`` as int after checking it is an integer (not a bool) >= ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def finite(name: str, value) -> float:
    """Return ``value`` as float after checking it is finite."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def finite_array(name: str, value, shape=None) -> np.ndarray:
    """Return ``value`` as a float array after checking finiteness (and shape)."""
    a = np.asarray(value, dtype=float)
    if shape is not None and a.shape != tuple(shape):
        raise ValueError(f"{name} must have shape {tuple(shape)}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        bad = np.flatnonzero(~np.isfinite(a.ravel()))[:5]
        raise ValueError(f"{name} must be finite; non-finite entries at flat indices {bad.tolist()}")
    return a


def choice(name: str, value, options) -> str:
    """Check that ``value`` is one of ``options``."""
    if value not in options:
        raise ValueError(f"{name} must be one of {sorted(options)}, got {value!r}")
    return value
