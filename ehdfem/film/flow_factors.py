r"""Patir-Cheng flow factors of rough films, continued through contact. Pure functions.

The averaged Reynolds equation (Patir and Cheng 1978, 1979) with the JFO fill
fraction theta:

.. math::

    \nabla\cdot\Big(\frac{1}{12\eta}\,\mathrm{diag}(k_x, k_z)\,\nabla p\Big)
    = \frac{U}{2}\frac{\partial(\theta h_T)}{\partial x}
    + \frac{U_s}{2}\,\sigma\frac{\partial(\theta\phi_s)}{\partial x}
    + \frac{\partial(\theta h_T)}{\partial t},

with H = h / sigma the NOMINAL gap h over the combined rms roughness sigma,
h_T = sigma F_1(-H) the mean film thickness of the Gaussian heights
(``ContactModel.film_gap``), U the sum of the surface speeds, U_s the sliding speed
of surface 1 against surface 2 and

- the Poiseuille conductances k_x = phi_x h^3, k_z = phi_z h^3
  (:func:`poiseuille_conductance`): Patir and Cheng's pressure flow factors
  (:func:`pressure_flow_factors`) go with the nominal gap cubed, not h_T^3;
- the shear flow factor phi_s = (Vr1 - Vr2) Phi_s(H, gamma)
  (:func:`shear_flow_factor_pc`), Vr_i = sigma_i^2 / sigma^2.

Coefficients
------------
N. Patir and H. S. Cheng, An average flow model for determining effects of
three-dimensional roughness on partial hydrodynamic lubrication, ASME J. Lubr.
Technol. 100 (1978) 12-17 (C, r of phi_x for gamma = 1/9 ... 9) and Application of
average flow model to lubrication between rough sliding surfaces, ASME J. Lubr.
Technol. 101 (1979) 220-229 (A1, alpha1..3, A2 of Phi_s). gamma is Peklenik's
surface pattern parameter of the combined roughness; between the tabulated values
the factors are interpolated linearly in log(gamma). The fits hold for H above
0.5 (phi_x: above 1 for gamma = 1/9 and 1/6, 0.75 for 1/3).

Below the fits: continuation through contact
--------------------------------------------
The nominal-gap form cannot be used through contact (h^3 -> 0 and turns negative
where the mean planes interpenetrate). Below the fits' lower end both the
conductances and Phi_s are continued in terms of the mean gap h_T, matched in
value and slope where the fits end (the conductances as a power of h_T, Phi_s as a
quadratic in h_T): they stay positive, defined for any nominal
gap, and vanish as the film closes (h_T -> 0), the percolation-limited behaviour
of flow factors written in the mean gap. The Couette and storage terms use h_T
itself, and d h_T / dh = F_0(-H) is Wu and Zheng's contact factor (S. R. Wu and
L. Q. Zheng, An average Reynolds equation for partial film lubrication with a
contact factor, ASME J. Tribol. 111 (1989) 188-191): (U/2) d h_T/dx =
(U/2) phi_c dh/dx. The power-law continuation itself is this module's choice;
Wu and Zheng's own fits of phi_x and phi_s below H = 0.5 are not used.

Mass conservation with JFO
--------------------------
The transport terms are in conservation form with theta multiplying the mean gap
h_T in the Couette and storage terms and the shear flow sigma phi_s: the p-theta
(Elrod/JFO) mass-conserving average-flow model, as in the mass-conserving
average-flow formulations of rough films with cavitation (e.g. D. Harp and R. F.
Salant, An average flow model of rough surface lubrication with inter-asperity
cavitation, ASME J. Tribol. 123 (2001) 134-143; the p-theta formulation of
L. Bertocchi et al., Tribol. Int. 67 (2013) 61-71). Full film (p > 0) forces
theta = 1; in the cavity p = 0 and theta h_T is transported.

The first functions (:func:`pressure_flow_factor`, :func:`shear_flow_factor`) are
the isotropic fits with H clamped at 0.5 that the film solve uses today.
Sign: a rough moving surface (Vr1 > Vr2) drags extra flow along; a rough
stationary one (Vr2 > Vr1) holds it back.
"""

from __future__ import annotations

import numpy as np
from scipy import special

from .._validation import positive
from ..friction import PEKLENIK_NUMBERS, peklenik_weights

H_MIN = 0.5


def _clamped(H):
    H = np.asarray(H, dtype=float)
    return np.maximum(H, H_MIN), (H > H_MIN).astype(float)


def pressure_flow_factor(H):
    """phi_x(H) and d phi_x / dH (zero below the clamp)."""
    Hc, live = _clamped(H)
    e = np.exp(-0.56 * Hc)
    return 1.0 - 0.90 * e, 0.504 * e * live


def shear_flow_factor(H):
    """Phi_s(H) (gamma = 1) and d Phi_s / dH (zero below the clamp)."""
    Hc, live = _clamped(H)
    low = Hc <= 5.0
    Hl = np.minimum(Hc, 5.0)  # the polynomial branch only where it applies (no overflow)
    a = 1.899 * Hl**0.98 * np.exp(-0.92 * Hl + 0.05 * Hl**2)
    da = a * (0.98 / Hl - 0.92 + 0.10 * Hl)
    b = 1.126 * np.exp(-0.25 * Hc)
    db = -0.25 * b
    return np.where(low, a, b), np.where(low, da, db) * live


def variance_ratios(sigma_journal: float, sigma_shell: float) -> tuple[float, float]:
    """(Vr1, Vr2) = (sigma_1^2, sigma_2^2) / (sigma_1^2 + sigma_2^2)."""
    s2 = sigma_journal**2 + sigma_shell**2
    return sigma_journal**2 / s2, sigma_shell**2 / s2


# ----------------------------------------------------------------------------- any gamma
#
# Patir and Cheng (1978) Table 1 (pressure flow factor) and Patir and Cheng (1979)
# Table 1 (shear flow factor), in the order of PEKLENIK_NUMBERS. gamma is Peklenik's
# surface pattern parameter (the ratio of the correlation lengths along x and
# across it: gamma < 1 transverse ridges, gamma > 1 longitudinal ones).

# phi_x = 1 - C exp(-r H) (gamma <= 1), 1 + C H^-r (gamma > 1), for H > H_fit
_PRESSURE_C = (1.48, 1.38, 1.18, 0.90, 0.225, 0.520, 0.870)
_PRESSURE_R = (0.42, 0.42, 0.42, 0.56, 1.5, 1.5, 1.5)
_PRESSURE_H_FIT = (1.0, 1.0, 0.75, 0.5, 0.5, 0.5, 0.5)
# Phi_s = A1 H^a1 exp(-a2 H + a3 H^2) (0.5 < H <= 5), A2 exp(-0.25 H) (H > 5)
_SHEAR_A1 = (2.046, 1.962, 1.858, 1.899, 1.560, 1.290, 1.011)
_SHEAR_ALPHA1 = (1.12, 1.08, 1.01, 0.98, 0.85, 0.62, 0.54)
_SHEAR_ALPHA2 = (0.78, 0.77, 0.76, 0.92, 1.13, 1.09, 1.07)
_SHEAR_ALPHA3 = (0.03, 0.03, 0.03, 0.05, 0.08, 0.08, 0.08)
_SHEAR_A2 = (1.856, 1.754, 1.561, 1.126, 0.556, 0.388, 0.295)
_SHEAR_H_FIT = 0.5
_SHEAR_H_BRANCH = 5.0
# Below this H the mean gap h_T = sigma F_1(-H) is evaluated in scaled form (it
# underflows near H = -38); below -1e3 the scaled form loses its last digits, and the
# continued factors are 0 to double precision long before.
_H_FLOOR = -1.0e3

_SQRT_2PI = np.sqrt(2.0 * np.pi)


def _blend(fun, i: int, j: int, w: float, H):
    """(1 - w) fun(i, H) + w fun(j, H) for the value and its derivative."""
    v, d = fun(i, H)
    if w == 0.0:
        return v, d
    v2, d2 = fun(j, H)
    return (1.0 - w) * v + w * v2, (1.0 - w) * d + w * d2


def _phi_x_table(k: int, H):
    """phi_x and d phi_x / dH of the tabulated gamma number k, H > 0."""
    c, r = _PRESSURE_C[k], _PRESSURE_R[k]
    if PEKLENIK_NUMBERS[k] <= 1.0:
        e = c * np.exp(-r * H)
        return 1.0 - e, r * e
    p = c * H**-r
    return 1.0 + p, -r * p / H


def _phi_s_table(k: int, H):
    """Phi_s and d Phi_s / dH of the tabulated gamma number k, H > 0."""
    H = np.asarray(H, dtype=float)
    b = _SHEAR_A2[k] * np.exp(-0.25 * H)
    value, slope = np.array(b, dtype=float), np.array(-0.25 * b, dtype=float)
    low = H <= _SHEAR_H_BRANCH
    if np.any(low):  # the power-law branch only where it applies (the film near contact)
        Hl = H[low]
        a = _SHEAR_A1[k] * Hl ** _SHEAR_ALPHA1[k] * np.exp(-_SHEAR_ALPHA2[k] * Hl + _SHEAR_ALPHA3[k] * Hl**2)
        value[low] = a
        slope[low] = a * (_SHEAR_ALPHA1[k] / Hl - _SHEAR_ALPHA2[k] + 2.0 * _SHEAR_ALPHA3[k] * Hl)
    return value, slope


def pressure_fit_range(gamma: float = 1.0) -> float:
    """Lower end H_fit of the Patir-Cheng fit of phi_x (and phi_z) at ``gamma``.

    1 for gamma = 1/9 and 1/6, 0.75 for 1/3, 0.5 from gamma = 1 on (Patir and Cheng
    1978, Table 1; phi_z(gamma) = phi_x(1/gamma) holds where both fits hold). Between
    tabulated values the larger of the two neighbours' limits.
    """
    i, j, w = peklenik_weights(gamma)
    ranges = [_PRESSURE_H_FIT[i], _PRESSURE_H_FIT[j], _PRESSURE_H_FIT[-1 - i], _PRESSURE_H_FIT[-1 - j]]
    return float(max(ranges))


def pressure_flow_factors(H, gamma: float = 1.0) -> tuple:
    """Patir-Cheng pressure flow factors phi_x, phi_z and their H-derivatives.

    .. math::

        \\phi_x = 1 - C e^{-rH} \\;(\\gamma \\le 1), \\qquad
        \\phi_x = 1 + C H^{-r} \\;(\\gamma > 1), \\qquad
        \\phi_z(H, \\gamma) = \\phi_x(H, 1/\\gamma),

    with Patir and Cheng's (1978) C and r (module table). They multiply the NOMINAL
    gap cubed, q_x = -phi_x h^3/(12 eta) dp/dx. Between the tabulated gammas the
    factors are interpolated linearly in log(gamma).

    Parameters
    ----------
    H : array_like, any shape
        Nominal gap over the combined rms roughness, h / sigma.
    gamma : float
        Peklenik number of the combined roughness, in [1/9, 9] (1: isotropic).

    Returns
    -------
    phi_x, phi_z, dphi_x_dH, dphi_z_dH : ndarray, shape of ``H``
        The factors (dimensionless) and their derivatives in H. Below
        :func:`pressure_fit_range` the fits do not hold: the values there are those
        at the range's lower end and the derivatives are 0. The Reynolds
        coefficient through contact is :func:`poiseuille_conductance`.
    """
    H = np.asarray(H, dtype=float)
    h_fit = pressure_fit_range(gamma)
    live = (H > h_fit).astype(float)
    Hc = np.maximum(H, h_fit)
    i, j, w = peklenik_weights(gamma)
    px, dpx = _blend(_phi_x_table, i, j, w, Hc)
    iz, jz, wz = peklenik_weights(1.0 / gamma)
    pz, dpz = _blend(_phi_x_table, iz, jz, wz, Hc)
    return px, pz, dpx * live, dpz * live


def _mean_gap_ratio(H):
    """(ln t, d ln t / dH) of t = h_T / sigma = F_1(-H), the Gaussian mean gap.

    t = phi(H) + H Phi(H), dt/dH = Phi(H); for H < 0 both carry the factor
    exp(-H^2/2) in front (erfcx), so ln t does not underflow.
    """
    H = np.maximum(np.asarray(H, dtype=float), _H_FLOOR)
    neg = H < 0.0
    Hn = np.where(neg, H, 0.0)
    Hp = np.where(neg, 0.0, H)
    cdf_scaled = 0.5 * special.erfcx(-Hn / np.sqrt(2.0))  # Phi(H) exp(H^2/2), H < 0
    bracket = 1.0 / _SQRT_2PI + Hn * cdf_scaled
    log_t_neg = -0.5 * Hn * Hn + np.log(bracket)
    dlog_neg = cdf_scaled / bracket
    cdf = special.ndtr(Hp)
    t_pos = np.exp(-0.5 * Hp * Hp) / _SQRT_2PI + Hp * cdf
    log_t = np.where(neg, log_t_neg, np.log(t_pos))
    dlog = np.where(neg, dlog_neg, cdf / t_pos)
    return log_t, dlog


def _continued(value_j, dlog_j, H_j, H):
    """value_j (t(H) / t(H_j))^m with m matching d ln(value)/dH at H_j; and d/dH."""
    log_t, dlog_t = _mean_gap_ratio(H)
    log_tj, dlog_tj = _mean_gap_ratio(H_j)
    m = dlog_j / dlog_tj
    v = value_j * np.exp(m * (log_t - log_tj))
    return v, m * dlog_t * v


def poiseuille_conductance(gap, sigma: float, gamma: float = 1.0) -> tuple:
    """Poiseuille conductances k_x, k_z of the rough film (m^3) and d k / d gap (m^2).

    The averaged flux is q_x = -(k_x / (12 eta)) dp/dx, q_z = -(k_z / (12 eta)) dp/dz
    with, for H = gap / sigma at or above the fits' lower end H_fit
    (:func:`pressure_fit_range`),

    .. math::

        k_x = \\phi_x(H, \\gamma)\\, h^3 ,\\qquad k_z = \\phi_z(H, \\gamma)\\, h^3

    (Patir and Cheng 1978: the NOMINAL gap h cubed). Below H_fit, down through
    contact and interpenetration of the mean planes (h < 0), each conductance is
    continued as a power of the Gaussian mean gap h_T = sigma F_1(-H):

    .. math::

        k(h) = k(h_{fit}) \\left(\\frac{h_T(h)}{h_T(h_{fit})}\\right)^{m},\\qquad
        m = \\frac{d\\ln k/dh}{d\\ln h_T/dh}\\Big|_{h_{fit}},

    continuous in value and slope at H_fit, positive, monotone, and going to 0 as the
    film closes (h_T -> 0), the percolation-limited behaviour of the flow factors
    in terms of the mean gap. The exponent is 7.3 for gamma = 1 (H_fit = 0.5), so
    k(H = 0) is 1.7 % of k(H = 0.5).

    Parameters
    ----------
    gap : array_like, any shape (e.g. (n_elements, n_quad))
        Nominal gap (mean-plane separation), m; may be zero or negative.
    sigma : float
        Combined rms roughness, m.
    gamma : float
        Peklenik number in [1/9, 9].

    Returns
    -------
    k_x, k_z, dk_x_dgap, dk_z_dgap : ndarray, shape of ``gap``
        Conductances (m^3) and their derivatives in the gap (m^2). k underflows to 0
        deep in contact (H below about -12 at gamma = 1); a solver that needs a
        positive coefficient there adds its own floor.
    """
    sig = positive("sigma", sigma)
    shape = np.shape(gap)
    H = np.atleast_1d(np.asarray(gap, dtype=float) / sig)
    h_fit = pressure_fit_range(gamma)
    below = H < h_fit
    Hb = H[below]  # the continued branch only where it applies (the few points in contact)
    out = []
    for g in (gamma, 1.0 / gamma):
        if out and gamma == 1.0 / gamma:  # isotropic: k_z = k_x
            out.append(out[0])
            break
        i, j, w = peklenik_weights(g)
        Hc = np.maximum(H, h_fit)
        phi, dphi = _blend(_phi_x_table, i, j, w, Hc)
        kappa = phi * Hc**3
        dkappa = dphi * Hc**3 + 3.0 * phi * Hc**2
        phi_j, dphi_j = _blend(_phi_x_table, i, j, w, np.float64(h_fit))
        k_j = phi_j * h_fit**3
        dlog_j = (dphi_j * h_fit**3 + 3.0 * phi_j * h_fit**2) / k_j
        kappa[below], dkappa[below] = _continued(k_j, dlog_j, h_fit, Hb)
        out.append((kappa * sig**3, dkappa * sig**2))
    (kx, dkx), (kz, dkz) = out
    if kz is kx:  # two arrays, as the caller may change one in place
        kz, dkz = kx.copy(), dkx.copy()
    return tuple(a.reshape(shape) for a in (kx, kz, dkx, dkz))


def shear_flow_factor_pc(H, gamma: float = 1.0, variance_ratio_difference: float = 1.0) -> tuple:
    """Patir-Cheng shear flow factor phi_s = (Vr1 - Vr2) Phi_s(H, gamma) and d phi_s / dH.

    .. math::

        \\Phi_s = A_1 H^{\\alpha_1} e^{-\\alpha_2 H + \\alpha_3 H^2} \\;(H \\le 5),\\qquad
        \\Phi_s = A_2 e^{-0.25 H} \\;(H > 5),

    with Patir and Cheng's (1979) A1, alpha1..3, A2 (module table; the two branches
    meet at H = 5 to better than 0.1 % for every tabulated gamma). The fits hold
    for H > 0.5; below it Phi_s is continued as a quadratic in the mean gap
    t = h_T / sigma = F_1(-H),

    .. math::

        \\Phi_s = t\\,(a + b\\,t),

    with a, b matching the value and slope at H = 0.5 (a = 0.79, b = 0.13 for
    gamma = 1; a lies in [0.46, 1.14] over the tables). It stays defined through
    contact, goes to 0 with the film, and deep in contact tends to a h_T / sigma,
    near the limit sigma Phi_s -> h_T of a film carried entirely in the valleys of
    the moving rough surface (a = 1). Between tabulated gammas Phi_s is
    interpolated linearly in log(gamma).

    The shear flow enters the averaged Reynolds equation as (U_s / 2) sigma
    d phi_s / dx, U_s the sliding speed of surface 1 against surface 2.

    Parameters
    ----------
    H : array_like, any shape
        Nominal gap over the combined rms roughness, h / sigma (any real value).
    gamma : float
        Peklenik number in [1/9, 9].
    variance_ratio_difference : float
        Vr1 - Vr2 = (sigma_1^2 - sigma_2^2) / sigma^2, in [-1, 1]; surface 1 moves
        with U_s (the journal). 1 gives Phi_s itself.

    Returns
    -------
    phi_s, dphi_s_dH : ndarray, shape of ``H``
        Dimensionless factor and its derivative in H.
    """
    vr = float(variance_ratio_difference)
    if not -1.0 <= vr <= 1.0:
        raise ValueError(f"variance_ratio_difference must lie in [-1, 1], got {variance_ratio_difference!r}")
    shape = np.shape(H)
    H = np.atleast_1d(np.asarray(H, dtype=float))
    i, j, w = peklenik_weights(gamma)
    Hc = np.maximum(H, _SHEAR_H_FIT)
    v, d = _blend(_phi_s_table, i, j, w, Hc)
    vj, dj = _blend(_phi_s_table, i, j, w, np.float64(_SHEAR_H_FIT))
    below = H < _SHEAR_H_FIT
    # the continued branch only where it applies (the few points in contact)
    log_t, dlog_t = _mean_gap_ratio(H[below])
    log_tj, dlog_tj = _mean_gap_ratio(np.float64(_SHEAR_H_FIT))
    tj, dtj = np.exp(log_tj), dlog_tj * np.exp(log_tj)
    # t (a + b t): value vj and slope dj at t_j (dPhi/dH = (a + 2 b t) dt/dH)
    b = (dj / dtj - vj / tj) / tj
    a = vj / tj - b * tj
    t = np.exp(log_t)
    v, d = np.array(v, dtype=float), np.array(d, dtype=float)
    v[below] = t * (a + b * t)
    d[below] = (a + 2.0 * b * t) * dlog_t * t
    return (vr * v).reshape(shape), (vr * d).reshape(shape)
