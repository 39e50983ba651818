"""Friction of the film: hydrodynamic shear and boundary (asperity) friction. Pure functions.

On the moving surface (the journal, y = gap) of a smooth film with surface speeds 0
and U_slide, the shear stress is

    tau = theta_c eta U_slide / gap + (gap / 2) dp/dx,

the Couette part weighted with the fill fraction theta in the cavitated zone
(the striated film shears only where there is oil) plus the Poiseuille part
(:func:`couette_shear`, :func:`poiseuille_shear`); boundary friction adds
mu_b p_c where the asperities touch (:func:`boundary_shear`).

For a rough film in the mixed regime, :func:`mixed_shear_stress` applies Patir and
Cheng's shear stress factors (:func:`shear_stress_factors`; N. Patir and H. S.
Cheng, ASME J. Lubr. Technol. 101 (1979) 220-229) with the nominal gap, finite
through contact: tau = theta (eta U / h)(phi_f - phi_fs) + phi_fp (h/2) dp/dx.
"""

from __future__ import annotations

import numpy as np
from scipy import special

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


# ----------------------------------------------------------------------------- rough films
#
# Patir and Cheng (1979), Table 2 (shear stress factor Phi_fs, fitted for 0.5 < H < 7)
# and Table 3 (phi_fp = 1 - D exp(-s H), H > 0.5), in the order of PEKLENIK_NUMBERS.

#: The Peklenik numbers gamma of the published tables.
PEKLENIK_NUMBERS = (1.0 / 9.0, 1.0 / 6.0, 1.0 / 3.0, 1.0, 3.0, 6.0, 9.0)
_LOG_GAMMAS = np.log(PEKLENIK_NUMBERS)
_FS_A3 = (14.1, 13.4, 12.3, 11.1, 9.8, 10.1, 8.7)
_FS_ALPHA4 = (2.45, 2.42, 2.32, 2.31, 2.25, 2.25, 2.15)
_FS_ALPHA5 = (2.30, 2.30, 2.30, 2.38, 2.80, 2.90, 2.97)
_FS_ALPHA6 = (0.10, 0.10, 0.10, 0.11, 0.18, 0.18, 0.18)
_FS_H_MAX = 7.0
_FP_D = (1.51, 1.51, 1.47, 1.40, 0.98, 0.97, 0.73)
_FP_S = (0.52, 0.54, 0.58, 0.66, 0.79, 0.91, 0.91)
_FP_H_FIT = 0.5
# phi_f: Patir and Cheng's polynomial height density (35/32)(1 - t^2)^3 on -1 <= t <= 1,
# t = delta / (3 sigma), and their cut-off of the local gap at eps* = 1/300 of 3 sigma
_EPS_STAR = 1.0 / 300.0
# above z = H/3 = 2 the closed form cancels (terms ~ z^5); its series in 1/z^2 is used
_Z_SERIES = 2.0
_N_SERIES = 24
_SQRT_2PI = np.sqrt(2.0 * np.pi)


def _polynomial_moments(n_terms: int) -> np.ndarray:
    """E[t^(2k)], k = 0..n-1, of the density (35/32)(1 - t^2)^3 on [-1, 1]."""
    k = np.arange(n_terms)[:, None]
    j = np.arange(4)[None, :]
    binom = np.array([1.0, -3.0, 3.0, -1.0])
    return 35.0 / 16.0 * np.sum(binom / (2 * k + 2 * j + 1), axis=1)


_MOMENTS = _polynomial_moments(_N_SERIES)


def peklenik_weights(gamma: float) -> tuple[int, int, float]:
    """Indices (i, j) of the tabulated Peklenik numbers around ``gamma`` and the weight
    of j: Patir and Cheng's factors are interpolated linearly in log(gamma) between the
    two neighbouring tables (exact at a tabulated gamma, where i = j). Shared by the
    shear stress factors here and the flow factors of :mod:`ehdfem.film.flow_factors`."""
    g = positive("gamma", gamma)
    lg = np.log(g)
    if lg < _LOG_GAMMAS[0] - 1e-12 or lg > _LOG_GAMMAS[-1] + 1e-12:
        raise ValueError(f"gamma must lie in [1/9, 9] (Patir and Cheng's tables), got {gamma!r}")
    j = int(np.clip(np.searchsorted(_LOG_GAMMAS, lg), 1, len(_LOG_GAMMAS) - 1))
    i = j - 1
    w = min(max(float((lg - _LOG_GAMMAS[i]) / (_LOG_GAMMAS[j] - _LOG_GAMMAS[i])), 0.0), 1.0)
    if w < 1e-12:
        return i, i, 0.0
    if w > 1.0 - 1e-12:
        return j, j, 0.0
    return i, j, w


def couette_stress_factor(H) -> np.ndarray:
    """psi_f = phi_f / H = sigma E[1/h_local] over the wetted area, dimensionless.

    Patir and Cheng's (1979) closed form of phi_f = E[h / h_local] for their
    polynomial height density (35/32)(1 - t^2)^3, t = delta / (3 sigma), on
    -3 sigma <= delta <= 3 sigma, with z = H/3:

    .. math::

        \\phi_f = \\tfrac{35}{32} z \\Big\\{(1 - z^2)^3 \\ln\\frac{z + 1}{\\epsilon^*}
        + \\tfrac{1}{60}\\big[-55 + z(132 + z(345 + z(-160 + z(-405 + z(60 + 147 z)))))\\big]\\Big\\}
        \\quad (z \\le 1),

        \\phi_f = \\tfrac{35}{32} z \\Big\\{(1 - z^2)^3 \\ln\\frac{z + 1}{z - 1}
        + \\tfrac{z}{15}\\big[66 + z^2 (30 z^2 - 80)\\big]\\Big\\} \\quad (z > 1),

    epsilon* = 1/300 (the local film cut off at sigma/100), the two branches equal at
    H = 3 (both 7/6). Returned divided by H, which is finite at H = 0 (1.745) and,
    since the derivation holds for any z > -1, continues through contact down to
    H = -3 where the wetted area vanishes (psi_f = 0 below). Beyond z = 2 the
    series sum_k E[t^2k] / z^2k of E[z / (z - t)] replaces the cancelling closed
    form; psi_f -> 1/H, phi_f -> 1 for the smooth film.

    Parameters
    ----------
    H : array_like, any shape
        Nominal gap over the combined rms roughness, h / sigma.

    Returns
    -------
    ndarray, shape of ``H``
        psi_f >= 0.
    """
    H = np.asarray(H, dtype=float)
    z = H / 3.0
    psi = np.zeros_like(z)  # 0 below z = -1 (no wetted area); each branch on its points only
    low = np.flatnonzero((z > -1.0) & (z <= 1.0))
    zl = z.ravel()[low]
    poly = -55.0 + zl * (132.0 + zl * (345.0 + zl * (-160.0 + zl * (-405.0 + zl * (60.0 + 147.0 * zl)))))
    # the log term only where the wetted band is wider than the cut-off (exact: 0 else)
    log_cut = np.log(np.maximum((zl + 1.0) / _EPS_STAR, 1.0))
    flat = psi.reshape(-1)
    flat[low] = 35.0 / 96.0 * ((1.0 - zl * zl) ** 3 * log_cut + poly / 60.0)
    mid = np.flatnonzero((z > 1.0) & (z <= _Z_SERIES))
    zm = z.ravel()[mid]
    log_mid = np.log((zm + 1.0) / (zm - 1.0))
    tail = zm / 15.0 * (66.0 + zm * zm * (30.0 * zm * zm - 80.0))
    flat[mid] = 35.0 / 96.0 * ((1.0 - zm * zm) ** 3 * log_mid + tail)
    high = np.flatnonzero(z > _Z_SERIES)
    zs = z.ravel()[high]
    inv2 = 1.0 / (zs * zs)
    series = np.zeros_like(zs)
    for m in _MOMENTS[::-1]:
        series = series * inv2 + m
    flat[high] = series / (3.0 * zs)
    flat[np.isnan(z.ravel())] = np.nan
    return np.maximum(psi, 0.0)


def shear_stress_factors(H, gamma: float = 1.0, variance_ratio_difference: float = 1.0) -> tuple:
    """Patir-Cheng (1979) shear stress factors phi_f, phi_fs, phi_fp of a rough film.

    - phi_f = H psi_f (:func:`couette_stress_factor`, closed form, any H; 0 at H = 0
      and below H = -3);
    - phi_fs = (Vr1 - Vr2) A3 H^alpha4 exp(-alpha5 H + alpha6 H^2), the published fit
      for 0.5 < H < 7 with A3, alpha4..6 per gamma; 0 for H >= 7 as in the paper
      (the step there is below 0.023 for every tabulated gamma); between 0 and 0.5
      the fit is used as it stands (it goes to 0 as H^alpha4, alpha4 > 2) and it is
      0 for H <= 0;
    - phi_fp = 1 - D exp(-s H), the published fit with D, s per gamma, for H >= 0.5;
      below it held at its value at 0.5 (:func:`mixed_shear_stress` scales the
      pressure-driven part with the mean gap there).

    Between tabulated gammas each factor is interpolated linearly in log(gamma).

    Parameters
    ----------
    H : array_like, any shape
        Nominal gap over the combined rms roughness, h / sigma.
    gamma : float
        Peklenik number in [1/9, 9].
    variance_ratio_difference : float
        Vr1 - Vr2 in [-1, 1] (1 returns Phi_fs itself).

    Returns
    -------
    phi_f, phi_fs, phi_fp : ndarray, shape of ``H``
        Dimensionless factors; smooth limit (H -> infinity) 1, 0, 1.
    """
    H = np.asarray(H, dtype=float)
    vr = float(variance_ratio_difference)
    if not -1.0 <= vr <= 1.0:
        raise ValueError(f"variance_ratio_difference must lie in [-1, 1], got {variance_ratio_difference!r}")
    i, j, w = peklenik_weights(gamma)
    live = (H > 0.0) & (H < _FS_H_MAX)
    Hs = np.clip(H, 1e-300, _FS_H_MAX)
    Hp = np.maximum(H, _FP_H_FIT)
    phi_fs = np.zeros_like(H)
    phi_fp = np.zeros_like(H)
    for k, wk in ((i, 1.0 - w), (j, w)):
        if wk == 0.0:
            continue
        fit = _FS_A3[k] * Hs ** _FS_ALPHA4[k] * np.exp(-_FS_ALPHA5[k] * Hs + _FS_ALPHA6[k] * Hs * Hs)
        phi_fs = phi_fs + wk * np.where(live, fit, 0.0)
        phi_fp = phi_fp + wk * (1.0 - _FP_D[k] * np.exp(-_FP_S[k] * Hp))
    return H * couette_stress_factor(H), vr * phi_fs, phi_fp


def _mean_gap(H) -> np.ndarray:
    """h_T / sigma = F_1(-H) = phi(H) + H Phi(H) of Gaussian heights (>= 0)."""
    H = np.asarray(H, dtype=float)
    return np.maximum(np.exp(-0.5 * H * H) / _SQRT_2PI + H * special.ndtr(H), 0.0)


def mixed_shear_stress(viscosity, sliding_speed, gap, sigma: float, dpdx, fill_fraction=1.0,
                       gamma: float = 1.0, variance_ratio_difference: float = 0.0) -> np.ndarray:
    """Mean hydrodynamic shear stress on surface 1 (the journal) of a rough film, Pa.

    .. math::

        \\tau = \\theta\\,\\frac{\\eta U}{h}\\,(\\phi_f - \\phi_{fs})
        + \\phi_{fp}\\,\\frac{h}{2}\\frac{\\partial p}{\\partial x}
        = \\theta\\,\\frac{\\eta U}{\\sigma}\\Big(\\psi_f - \\frac{\\phi_{fs}}{H}\\Big)
        + \\phi_{fp}\\,\\frac{h}{2}\\frac{\\partial p}{\\partial x},

    (Patir and Cheng 1979) with h the NOMINAL gap, H = h / sigma, phi_fs =
    (Vr1 - Vr2) Phi_fs, the Couette part weighted with the fill fraction theta (the
    striated film shears only where there is oil) as in :func:`couette_shear`, and
    the sign convention of :func:`poiseuille_shear` (surface 1 at y = h moving with
    U). The Couette part is evaluated as (eta U / sigma) psi_f, never as
    eta U / h or eta U / h_T: it is finite at h = 0 (1.745 eta U / sigma with the
    polynomial heights), falls as the film closes and is 0 from h = -3 sigma on.
    Below H = 0.5 the pressure-driven part is phi_fp(0.5) (0.5 sigma / 2) dp/dx
    scaled by the mean gap, h_T(h) / h_T(0.5 sigma) (continuous, -> 0 with the film).

    Sign of phi_fs: for 1-D roughness the averaged shear stress is larger than
    phi_f eta U / h on the smoother surface and smaller on the rougher one (the
    roughness flanks carry the difference as pressure); with phi_fs scaled by
    Vr1 - Vr2 surface 1 gets phi_f - phi_fs. For surface 2, pass
    -variance_ratio_difference and flip the sign of the Poiseuille part. Boundary
    friction mu_b p_c is :func:`boundary_shear`, added separately.

    Parameters
    ----------
    viscosity : array_like
        Dynamic viscosity, Pa s (scalar or per quadrature point).
    sliding_speed : float or array_like
        U, speed of surface 1 relative to surface 2, m/s.
    gap : array_like, shape (n_elements, n_quad) or any
        Nominal gap h (mean-plane separation), m; may be zero or negative.
    sigma : float
        Combined rms roughness, m.
    dpdx : array_like, shape of ``gap``
        Pressure gradient along the sliding direction, Pa/m.
    fill_fraction : array_like, shape of ``gap``
        JFO fill fraction theta in [0, 1].
    gamma : float
        Peklenik number in [1/9, 9].
    variance_ratio_difference : float
        Vr1 - Vr2 = (sigma_1^2 - sigma_2^2) / sigma^2 in [-1, 1].

    Returns
    -------
    ndarray, shape of ``gap``
        tau, Pa. A new array.
    """
    sig = positive("sigma", sigma)
    H = np.asarray(gap, dtype=float) / sig
    _, phi_fs, phi_fp = shear_stress_factors(H, gamma, variance_ratio_difference)
    psi_fs = np.where(H > 0.0, phi_fs / np.where(H > 0.0, H, 1.0), 0.0)
    couette = (np.asarray(fill_fraction) * np.asarray(viscosity) * sliding_speed / sig
               * (couette_stress_factor(H) - psi_fs))
    arm = np.where(H >= _FP_H_FIT, phi_fp * H,
                   phi_fp * _FP_H_FIT * _mean_gap(H) / _mean_gap(_FP_H_FIT))
    return couette + 0.5 * sig * arm * np.asarray(dpdx)
