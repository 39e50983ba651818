"""Dimensionless groups of journal bearings (the only module that defines them)."""

from __future__ import annotations

import numpy as np

from ._validation import finite, positive
from .geometry import BearingGeometry


def specific_load(geom: BearingGeometry, load: float) -> float:
    """P = W / (B D), Pa."""
    return positive("load", load) / (geom.width * geom.diameter)


def sommerfeld_number(geom: BearingGeometry, oil, speed: float, load: float, temperature=None) -> float:
    """Sommerfeld number S = (R/c)^2 eta N / P, N = omega / (2 pi) in rev/s, P = W / (B D).

    Parameters
    ----------
    oil : Lubricant
        Its viscosity at ``temperature`` (and zero pressure, zero shear) is used.
    speed : float
        Journal angular speed, rad/s.
    load : float
        Load magnitude, N.
    """
    eta = float(np.asarray(oil.viscosity(temperature=temperature)))
    N = abs(finite("speed", speed)) / (2 * np.pi)
    return (geom.radius / geom.radial_clearance) ** 2 * eta * N / specific_load(geom, load)


def eccentricity_ratio(geom: BearingGeometry, eccentricity) -> float:
    """``|e| / c``."""
    return float(np.hypot(*np.asarray(eccentricity, dtype=float)) / geom.radial_clearance)


def pressure_scale(geom: BearingGeometry, viscosity: float, speed: float) -> float:
    """Hydrodynamic pressure scale 6 eta omega (R/c)^2, Pa."""
    return 6.0 * viscosity * abs(speed) * (geom.radius / geom.radial_clearance) ** 2


def load_scale(geom: BearingGeometry, viscosity: float, speed: float) -> float:
    """Load scale eta omega R B (R/c)^2 (so W / load_scale = 1 / (pi S) (B/D)... ), N."""
    return viscosity * abs(speed) * geom.radius * geom.width * (geom.radius / geom.radial_clearance) ** 2


def petroff_friction_coefficient(geom: BearingGeometry, oil, speed: float, load: float,
                                 temperature=None) -> float:
    """Petroff's friction coefficient of the concentric full film, mu = 2 pi^2 (R/c) S."""
    return 2 * np.pi**2 * (geom.radius / geom.radial_clearance) * sommerfeld_number(
        geom, oil, speed, load, temperature)


def attitude_angle(load, eccentricity) -> float:
    """Angle between the load line and the eccentricity vector, rad in [0, pi]."""
    w = np.asarray(load, dtype=float)
    e = np.asarray(eccentricity, dtype=float)
    c = np.dot(w, e) / (np.linalg.norm(w) * np.linalg.norm(e))
    return float(np.arccos(np.clip(c, -1.0, 1.0)))
