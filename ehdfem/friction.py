"""Friction of the film: hydrodynamic shear and boundary (asperity) friction. Pure functions.

On the moving surface (the journal, y = gap) of a film with surface speeds 0 and
U_slide, the shear stress is

    tau = theta_c eta U_slide / gap + (gap / 2) dp/dx,

the Couette part weighted with the fill fraction theta in the cavitated zone
(the striated film shears only where there is oil) plus the Poiseuille part;
boundary friction adds mu_b p_c where the asperities touch (DESIGN.md section 5).
"""

from __future__ import annotations

import numpy as np

from ._validation import positive


def couette_shear(viscosity, sliding_speed, gap, fill_fraction=1.0):
    """theta eta U / gap, Pa (arrays at quadrature points)."""
    return np.asarray(fill_fraction) * np.asarray(viscosity) * sliding_speed / np.asarray(gap)


def poiseuille_shear(gap, dpdx):
    """(gap / 2) dp/dx on the moving surface, Pa."""
    return 0.5 * np.asarray(gap) * np.asarray(dpdx)


def boundary_shear(contact_pressure, boundary_friction: float, sliding_speed: float = 1.0):
    """mu_b p_c, signed with the sliding speed, Pa."""
    mu = positive("boundary_friction", boundary_friction, allow_zero=True)
    return mu * np.asarray(contact_pressure) * np.sign(sliding_speed)


def friction_coefficient(friction_force: float, load: float) -> float:
    """``|F_friction| / |W|``."""
    return abs(float(friction_force)) / positive("load", abs(load))


def dissipated_power(friction_force: float, sliding_speed: float) -> float:
    """F_friction U_slide, W."""
    return float(friction_force) * float(sliding_speed)
