"""Greenwood-Tripp asperity contact of two nominally flat rough surfaces.

Pure functions on arrays of the local film thickness (the gap, m) at
quadrature points. The model (J. A. Greenwood and J. H. Tripp, The contact
of two nominally flat rough surfaces, Proc. Instn Mech. Engrs 185 (1970)
625-633, doi:10.1243/PIME_PROC_1970_185_069_02) is

.. math::

    p_c(h) = K E^* F_{5/2}(h/\\sigma), \\qquad
    K = \\frac{16\\sqrt{2}\\,\\pi}{15} (\\eta\\beta\\sigma)^2 \\sqrt{\\sigma/\\beta},

    A_c/A = \\pi^2 (\\eta\\beta\\sigma)^2 F_2(h/\\sigma),

with :math:`\\sigma` the combined rms roughness of the two surfaces,
:math:`\\eta` the summit density, :math:`\\beta` the summit radius and

.. math::

    F_n(\\lambda) = \\frac{1}{\\sqrt{2\\pi}} \\int_\\lambda^\\infty
    (s - \\lambda)^n e^{-s^2/2}\\, ds .

Modulus convention
------------------
The prefactor :math:`16\\sqrt{2}\\pi/15` goes with the *contact* modulus
:math:`E^*`, :math:`1/E^* = (1-\\nu_1^2)/E_1 + (1-\\nu_2^2)/E_2` (the
modulus of the Hertz law :math:`P = \\tfrac{4}{3} E^* R^{1/2} \\delta^{3/2}`).
Much of the EHL literature writes :math:`(8\\sqrt{2}\\pi/15)\\, E'` with
:math:`E' = 2E^*`; that is the same pressure. Using the prefactor
:math:`16\\sqrt{2}\\pi/15` together with :math:`E'` gives twice the pressure.
See ``docs/contact.md`` for the derivation of the prefactor from the Hertz
law of summit pairs.

Evaluation of F_n
-----------------
To full double precision, no fits. With :math:`\\lambda > 0` and
:math:`z = \\lambda^2/4`, the parabolic-cylinder representation
:math:`F_n(\\lambda) = \\Gamma(n+1)/\\sqrt{2\\pi}\\, e^{-\\lambda^2/4}
U(n+\\tfrac12, \\lambda)` reduces for :math:`n = \\mp 1/2` to modified Bessel
functions of order 1/4 and 3/4 (DLMF 12.7.10 and its derivative), which
scipy evaluates to full precision (``kve``; ``ive`` for :math:`\\lambda < 0`,
by analytic continuation). Integer orders start from
:math:`F_0 = Q(\\lambda)`, :math:`F_1 = \\varphi(\\lambda) - \\lambda Q(\\lambda)`.
Higher orders follow from the exact recurrence (integration by parts)

.. math::

    F_{n+1}(\\lambda) = n F_{n-1}(\\lambda) - \\lambda F_n(\\lambda),

and the derivative is :math:`dF_n/d\\lambda = -n F_{n-1}` (``n > 0``;
:math:`dF_0/d\\lambda = -\\varphi`). The upward recurrence loses about
:math:`\\lambda^2` per step for large :math:`\\lambda`, so from
:math:`\\lambda = 2` on the ratios :math:`F_k/F_{k-1}` come from their
(stable, backward-evaluated) continued fraction instead, and the factor
:math:`e^{-\\lambda^2/2}` is applied last. The continued fraction needs 40 to
120 terms; so that a film's quadrature points do not pay them at every Newton
step, its values on [2, 40) are interpolated once per order:
:math:`\\log(F_n e^{\\lambda^2/2})` is smooth in :math:`\\log\\lambda`, and 64 equal
pieces of :math:`\\log\\lambda`, each a polynomial of degree 5 through the
continued fraction's values at its Chebyshev points, reproduce them to 1e-13
(3.3 to 3.5 times faster to evaluate). Measured against 40-digit mpmath
values: relative error below 4e-13 for :math:`\\lambda` in [-10, 37] and
n <= 5 (below 6e-14 on [2, 37], the interpolant and the continued fraction
alike); :math:`F_n` underflows to 0 near :math:`\\lambda = 38.6`. For
comparison, scipy's ``pbdv`` (the same function through D_v) was found off by
up to 3.4e-9 near :math:`\\lambda = 5.8` for half-integer orders, which is why it
is not used.

Plastic summits and the model's range
-------------------------------------
:func:`asperity_pressure_elastic_plastic` replaces the Hertz law of the summit
pairs by Zhao, Maietta and Chang's (2000) elastic-plastic one (hardness H of the
softer surface) in the same Greenwood-Tripp integral; it equals
:func:`asperity_pressure` as H -> infinity and H times the contact area ratio when
every summit is plastic. :func:`plasticity_index` gives (E*/H) sqrt(sigma/beta).
:func:`greenwood_tripp_range` reports where the real contact area ratio exceeds
about 0.1, where the independent-summit model leaves its range.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy import special

from ._validation import positive

__all__ = [
    "Roughness",
    "asperity_pressure",
    "asperity_pressure_and_derivative",
    "asperity_pressure_derivative",
    "asperity_pressure_elastic_plastic",
    "composite_modulus",
    "contact_area_ratio",
    "contact_area_ratio_elastic_plastic",
    "greenwood_tripp_F",
    "greenwood_tripp_F_derivative",
    "greenwood_tripp_K",
    "greenwood_tripp_range",
    "hardness_coefficient",
    "plasticity_index",
]

# Above this lam every F_n underflows to 0 (exp(-lam^2/2) < 1e-347).
_LAM_ZERO = 40.0
# From this lam on, F_n comes from the continued fraction of F_k / F_{k-1}
# (the upward recurrence loses about lam^2 per step there).
_LAM_CF = 2.0
# On [_LAM_CF, _LAM_ZERO) F_{n-1} and F_n come from an interpolant of the continued
# fraction's values: log(F e^{lam^2/2}) is smooth in log(lam), and 64 equal pieces of
# log(lam) of degree 5 meet the continued fraction to 7e-14 relative (n = 5/2; the
# continued fraction itself is within 1.7e-14 of 40-digit values). Evaluated by Horner,
# 3.5 times faster than the continued fraction's 40 terms above lam = 4.5, 3.3 times
# than its 120 terms below (2e4 points).
_TAIL_PIECES = 64
_TAIL_DEGREE = 5
_LOG_LAM_CF = math.log(_LAM_CF)
_LOG_LAM_ZERO = math.log(_LAM_ZERO)
# Below this lam, F_n comes from its expansion in 1/lam^2 (scipy's ive fails
# for arguments beyond about 1e11, i.e. lam < -6e5).
_LAM_ASYMPTOTIC = -1e4
# |lam| below this: use the exact value at lam = 0 (the error is O(lam), < 1e-30).
_LAM_TINY = 1e-30
# Highest order accepted (the model needs 5/2; tested to 5).
_MAX_ORDER = 10.0
# At and below this lam, F_0 = 1 and F_1 = -lam exactly in double precision: the
# recurrence's q = ndtr(-lam) rounds to 1 and phi(lam) (below 8e-23) to nothing beside -lam
# (checked on 2e6 random lam in each of [-10, -9], [-1e2, -10] and [-1e4, -10]; at -8.5 F_1
# is an ulp off). The film's mean gap h_T = sigma F_1(-g / sigma) meets these wherever the
# film is open by more than 10 sigma (on the test rig about three quarters of the film).
_LAM_OPEN = -10.0

_SQRT_2PI = math.sqrt(2.0 * math.pi)
_SQRT_PI = math.sqrt(math.pi)
_GT_PREFACTOR = 16.0 * math.sqrt(2.0) * math.pi / 15.0


def _check_order(n: float) -> int:
    """Return 2n as an int after checking that n is an integer or half-integer in range."""
    try:
        twice = 2.0 * float(n)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"n must be a number, got {n!r}") from exc
    if not math.isfinite(twice) or twice != round(twice):
        raise ValueError(f"n must be an integer or half-integer (0, 1/2, 1, 3/2, ...), got {n!r}")
    if twice < -1 or twice > 2 * _MAX_ORDER:
        raise ValueError(f"n must lie in [-1/2, {_MAX_ORDER:g}], got {n!r}")
    return int(round(twice))


def _integer_base(lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """F_0 and F_1 for finite lam (closed forms)."""
    q = special.ndtr(-lam)  # upper tail of the standard normal, accurate to underflow
    phi = np.exp(-0.5 * lam * lam) / _SQRT_2PI
    return q, phi - lam * q


def _half_integer_base(lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """F_{-1/2} and F_{1/2} for finite lam with |lam| >= _LAM_TINY (Bessel forms).

    lam > 0 (z = lam^2/4, scaled kve = K e^z):
        F_{-1/2} = sqrt(lam)/(2 sqrt(pi)) e^{-lam^2/2} kve(1/4, z)
        F_{1/2}  = lam^{3/2}/(4 sqrt(pi)) e^{-lam^2/2} [kve(3/4, z) - kve(1/4, z)]
    lam < 0 (x = -lam, scaled ive = I e^{-z}; all terms positive, no cancellation):
        F_{-1/2} = sqrt(pi x)/(2 sqrt(2)) [ive(-1/4, z) + ive(1/4, z)]
        F_{1/2}  = x^{3/2} sqrt(pi)/(4 sqrt(2)) [ive(-3/4, z) + ive(3/4, z)
                                                 + ive(-1/4, z) + ive(1/4, z)]
    """
    x = np.abs(lam)
    z = 0.25 * x * x
    f_m = np.empty_like(lam)
    f_p = np.empty_like(lam)
    pos = lam > 0.0
    if np.any(pos):
        xp, zp = x[pos], z[pos]
        damp = np.exp(-0.5 * xp * xp)
        k14 = special.kve(0.25, zp)
        k34 = special.kve(0.75, zp)
        f_m[pos] = np.sqrt(xp) / (2.0 * _SQRT_PI) * damp * k14
        f_p[pos] = xp**1.5 / (4.0 * _SQRT_PI) * damp * (k34 - k14)
    neg = ~pos
    if np.any(neg):
        xn, zn = x[neg], z[neg]
        i14 = special.ive(-0.25, zn) + special.ive(0.25, zn)
        i34 = special.ive(-0.75, zn) + special.ive(0.75, zn)
        f_m[neg] = np.sqrt(math.pi * xn) / (2.0 * math.sqrt(2.0)) * i14
        f_p[neg] = xn**1.5 * _SQRT_PI / (4.0 * math.sqrt(2.0)) * (i34 + i14)
    return f_m, f_p


def _value_at_zero(n: float) -> float:
    """F_n(0) = 2^{(n-1)/2} Gamma((n+1)/2) / sqrt(2 pi)."""
    return 2.0 ** (0.5 * (n - 1.0)) * math.gamma(0.5 * (n + 1.0)) / _SQRT_2PI


def _forward(twice_n: int, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F_{n-1}, F_n) by the upward recurrence; stable for lam < _LAM_CF (any negative lam)."""
    if twice_n % 2 == 0:
        f_prev, f_cur = _integer_base(lam)  # F_0, F_1
        order = 1.0
        if twice_n == 0:
            return np.exp(-0.5 * lam * lam) / _SQRT_2PI, f_prev
    else:
        f_prev, f_cur = np.empty_like(lam), np.empty_like(lam)  # F_{-1/2}, F_{1/2}
        tiny = np.abs(lam) < _LAM_TINY
        f_prev[tiny], f_cur[tiny] = _value_at_zero(-0.5), _value_at_zero(0.5)
        f_prev[~tiny], f_cur[~tiny] = _half_integer_base(lam[~tiny])
        order = 0.5
        if twice_n == -1:
            return np.full_like(lam, np.nan), f_prev
    target = 0.5 * twice_n
    while order < target:
        f_prev, f_cur = f_cur, order * f_prev - lam * f_cur
        order += 1.0
    return f_prev, f_cur


def _continued_fraction(twice_n: int, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F_{n-1}, F_n) for lam >= _LAM_CF from the continued fraction (see
    :func:`_scaled_continued_fraction`), the factor exp(-lam^2/2) applied in log space,
    so that results near underflow are correctly rounded."""
    scaled_prev, scaled = _scaled_continued_fraction(twice_n, lam)
    half_sq = 0.5 * lam * lam
    return np.exp(np.log(scaled_prev) - half_sq), np.exp(np.log(scaled) - half_sq)


def _scaled_continued_fraction(twice_n: int, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F_{n-1}, F_n) e^{lam^2/2} for lam >= _LAM_CF from the ratios r_k = F_k / F_{k-1}.

    The recurrence gives r_k = k / (lam + r_{k+1}), evaluated downwards from
    r_{n + depth + 1} = 0 (F_n is the minimal solution, so this is stable). The
    depth 20 + 400 / lam_min^2 was measured to give full double precision
    (110 terms suffice at lam = 2, 55 at 3, 40 at 4, 25 at 6). The
    start values are taken without their factor exp(-lam^2/2):
    F_0 e^{lam^2/2} = erfcx(lam/sqrt2)/2, F_{-1/2} e^{lam^2/2} =
    sqrt(lam)/(2 sqrt(pi)) kve(1/4, lam^2/4), phi e^{lam^2/2} = 1/sqrt(2 pi).
    """
    target = 0.5 * twice_n
    if twice_n % 2 == 0:
        base_order, base = 0.0, 0.5 * special.erfcx(lam / math.sqrt(2.0))
    else:
        base_order = -0.5
        base = np.sqrt(lam) / (2.0 * _SQRT_PI) * special.kve(0.25, 0.25 * lam * lam)
    ratios = {}
    r = np.zeros_like(lam)
    depth = math.ceil(20.0 + 400.0 / float(np.min(lam)) ** 2)
    k = target + depth
    while k > base_order:
        r = k / (lam + r)
        if k <= target:
            ratios[k] = r
        k -= 1.0
    scaled_prev = np.full_like(lam, 1.0 / _SQRT_2PI) if twice_n == 0 else None
    scaled = base
    k = base_order + 1.0
    while k <= target:
        scaled_prev, scaled = scaled, scaled * ratios[k]
        k += 1.0
    if twice_n == -1:
        scaled_prev = np.full_like(lam, np.nan)
    return scaled_prev, scaled


@functools.cache
def _tail_table(twice_n: int) -> np.ndarray:
    """The tail's interpolant of order n: coefficients, shape (d + 1, 2, pieces).

    On each of :data:`_TAIL_PIECES` equal pieces of log(lam) over [_LAM_CF, _LAM_ZERO],
    log(F_{n-1} e^{lam^2/2}) and log(F_n e^{lam^2/2}) are interpolated at the
    :data:`_TAIL_DEGREE` + 1 Chebyshev points of the piece by a polynomial in the
    piece's local coordinate x in [-1, 1] (power basis, highest power first), the
    values from the continued fraction. Built once per order, in about a millisecond.
    """
    d, pieces = _TAIL_DEGREE, _TAIL_PIECES
    nodes = np.cos(np.pi * (np.arange(d + 1) + 0.5) / (d + 1))  # Chebyshev points in [-1, 1]
    width = (_LOG_LAM_ZERO - _LOG_LAM_CF) / pieces
    centres = _LOG_LAM_CF + width * (np.arange(pieces) + 0.5)
    coef = np.empty((d + 1, 2, pieces))
    for piece in range(pieces):
        lam = np.exp(centres[piece] + 0.5 * width * nodes)
        scaled = _scaled_continued_fraction(twice_n, lam)
        for which in (0, 1):
            if twice_n == -1 and which == 0:
                coef[:, 0, piece] = np.nan  # F_{-3/2} is not defined
                continue
            cheb = np.polynomial.chebyshev.chebfit(nodes, np.log(scaled[which]), d)
            coef[:, which, piece] = np.polynomial.chebyshev.cheb2poly(cheb)[::-1]
    return coef


def _tail(twice_n: int, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F_{n-1}, F_n) for lam in [_LAM_CF, _LAM_ZERO) from :func:`_tail_table` (Horner).

    Each coefficient is gathered from its own contiguous row of the table by a 1-D
    ``np.take`` (numpy's advanced indexing of a (2, pieces) block by the pieces took five
    times as long, 5.2 against 1.0 ms on 3.2e4 points)."""
    coef = _tail_table(twice_n)
    t = (np.log(lam) - _LOG_LAM_CF) * (_TAIL_PIECES / (_LOG_LAM_ZERO - _LOG_LAM_CF))
    piece = np.minimum(t.astype(np.intp), _TAIL_PIECES - 1)
    x = 2.0 * (t - piece) - 1.0
    half_sq = 0.5 * lam * lam
    out = []
    for which in (0, 1):
        y = np.take(coef[0, which], piece)
        for k in range(1, _TAIL_DEGREE + 1):
            y *= x
            y += np.take(coef[k, which], piece)
        y -= half_sq
        out.append(np.exp(y))
    return out[0], out[1]


def _orders(twice_n: int, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F_{n-1}, F_n) for finite lam < _LAM_ZERO; F_{n-1} is phi(lam) for n = 0.

    The upward recurrence below _LAM_CF, the continued fraction's interpolant
    (:func:`_tail`) from there on.
    """
    low = lam < _LAM_CF
    if not low.any():  # (the usual case: every point in the tail, no gather or scatter)
        return _tail(twice_n, lam)
    if low.all():
        return _forward(twice_n, lam)
    f_prev = np.empty_like(lam)
    f_cur = np.empty_like(lam)
    f_prev[low], f_cur[low] = _forward(twice_n, lam[low])
    high = ~low
    f_prev[high], f_cur[high] = _tail(twice_n, lam[high])
    return f_prev, f_cur


def _deep_negative(order: float, mu: np.ndarray) -> np.ndarray:
    """F_n(-mu) for mu >= 1e4: E[(X + mu)^n] = mu^n sum_k C(n, 2k) (2k-1)!! mu^{-2k}.

    The neglected terms (and the tail P(X < -mu)) are below 1e-24 relative.
    """
    m = order
    inv2 = (1.0 / mu) ** 2  # no overflow for mu up to inf
    c1 = m * (m - 1.0) / 2.0  # C(n, 2) * 1
    c2 = c1 * (m - 2.0) * (m - 3.0) / 4.0  # C(n, 4) * 3
    c3 = c2 * (m - 4.0) * (m - 5.0) / 6.0  # C(n, 6) * 15
    with np.errstate(over="ignore"):  # mu^n beyond 1e308 is inf, correctly
        return mu**m * (1.0 + inv2 * (c1 + inv2 * (c2 + inv2 * c3)))


def _evaluate_pair(twice_n: int, lam) -> tuple:
    """(F_{n-1}, F_n) (F_{n-1} is phi for n = 0, NaN for n = -1/2) from one pass: the
    recurrence and the continued fraction give both at the cost of one."""
    lam = np.asarray(lam, dtype=float)
    if twice_n == 2 and lam.ndim:
        rest = ~(lam <= _LAM_OPEN)  # NaN included
        if not rest.all():
            # (F_0, F_1) = (1, -lam) in the open film, the values the recurrence rounds to
            f0, f1 = np.ones(lam.shape), -lam
            if rest.any():
                f0[rest], f1[rest] = _evaluate_pair(2, lam[rest])
            return f0, f1
    # lam >= _LAM_ZERO (and +inf) underflows to 0: the zeros everything else overwrites
    outs = (np.zeros(lam.shape), np.zeros(lam.shape))
    flat_lam = lam.reshape(-1)
    live = np.flatnonzero((flat_lam >= _LAM_ASYMPTOTIC) & (flat_lam < _LAM_ZERO))  # not NaN
    pair = _orders(twice_n, flat_lam[live]) if live.size else None
    deep = flat_lam < _LAM_ASYMPTOTIC  # includes -inf
    any_deep = bool(deep.any())
    nan = np.isnan(flat_lam)
    any_nan = bool(nan.any())
    for which, out in enumerate(outs):
        flat_out = out.reshape(-1)
        if pair is not None:
            flat_out[live] = pair[which]
        if any_deep:
            order = 0.5 * twice_n - (1.0 - which)
            if order >= 0.0:  # (phi(lam), the derivative of F_0, stays 0 there)
                flat_out[deep] = _deep_negative(order, -flat_lam[deep])
        if any_nan:  # NaN stays NaN
            flat_out[nan] = np.nan
    return outs[0][()], outs[1][()]


def _evaluate(twice_n: int, lam, which: int) -> np.ndarray | np.float64:
    """Shared driver: which = 1 gives F_n, which = 0 gives F_{n-1} (phi for n = 0)."""
    return _evaluate_pair(twice_n, lam)[which]


def greenwood_tripp_F(n: float, lam) -> np.ndarray | np.float64:
    """Greenwood-Tripp (Gaussian) integral F_n.

    .. math::

        F_n(\\lambda) = \\frac{1}{\\sqrt{2\\pi}} \\int_\\lambda^\\infty
        (s - \\lambda)^n e^{-s^2/2}\\, ds

    Parameters
    ----------
    n : float
        Order; an integer or half-integer in [-1/2, 10] (the model uses 0, 1,
        3/2, 2 and 5/2).
    lam : array_like, any shape
        Dimensionless separation lambda = gap / sigma. Negative values
        (interpenetration) are allowed; the integral is defined for all lam.

    Returns
    -------
    ndarray or numpy.float64, shape of ``lam``
        F_n(lam), dimensionless. Relative error below 4e-13 for lam in
        [-10, 37] (measured against 40-digit values, n <= 5); the value
        underflows gradually to 0 near lam = 38.6 and is 0 from lam = 40 on.
        For lam < -1e4 an expansion in 1/lam^2 is used (exact to rounding).
        NaN propagates; +inf gives 0 and -inf gives inf.

    Examples
    --------
    >>> float(greenwood_tripp_F(2, 0.0))
    0.5
    >>> round(float(greenwood_tripp_F(2.5, 0.0)), 6)
    0.616634
    """
    return _evaluate(_check_order(n), lam, which=1)


def greenwood_tripp_F_derivative(n: float, lam) -> np.ndarray | np.float64:
    """Derivative dF_n/dlam = -n F_{n-1}(lam) (exact; dF_0/dlam = -phi(lam)).

    Parameters
    ----------
    n : float
        Order; an integer or half-integer in [0, 10].
    lam : array_like, any shape
        Dimensionless separation gap / sigma.

    Returns
    -------
    ndarray or numpy.float64, shape of ``lam``
        dF_n/dlam, dimensionless (negative: F_n decreases with the gap).
    """
    twice_n = _check_order(n)
    if twice_n < 0:
        raise ValueError(f"the derivative needs n >= 0 (F_{{-3/2}} diverges), got n={n!r}")
    if twice_n == 0:
        return -_evaluate(0, lam, which=0)
    return -0.5 * twice_n * _evaluate(twice_n - 2, lam, which=1)


# ----------------------------------------------------------------------------- parameters


def _poisson(name: str, value: float) -> float:
    """Return a Poisson ratio as a float; it must lie in (-1, 0.5]."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a number, got {value!r}") from None
    if not (-1.0 < number <= 0.5):  # also rejects NaN
        raise ValueError(f"{name} must be a number in (-1, 0.5], got {value!r}")
    return number


def composite_modulus(E1: float, nu1: float, E2: float, nu2: float) -> float:
    """Contact (composite) modulus E* of two elastic bodies, Pa.

    Convention: ``1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2``, the modulus of
    the Hertz law (steel on steel, E = 210 GPa, nu = 0.3: E* = 115.4 GPa).
    Sources writing E' = 2 E* pair it with half our Greenwood-Tripp prefactor.

    Parameters
    ----------
    E1, E2 : float
        Young's moduli of the two bodies, Pa (positive).
    nu1, nu2 : float
        Poisson ratios, dimensionless, in (-1, 0.5].

    Returns
    -------
    float
        E*, Pa.
    """
    E1 = positive("E1", E1)
    E2 = positive("E2", E2)
    nu1 = _poisson("nu1", nu1)
    nu2 = _poisson("nu2", nu2)
    return 1.0 / ((1.0 - nu1 * nu1) / E1 + (1.0 - nu2 * nu2) / E2)


@dataclass(frozen=True)
class Roughness:
    """Statistical roughness of the two contacting surfaces (per bearing).

    Parameters
    ----------
    sigma : float
        Combined rms roughness sqrt(sigma1^2 + sigma2^2), m.
    eta_beta_sigma : float
        Roughness parameter eta * beta * sigma (summit density times summit
        radius times sigma), dimensionless; about 0.03-0.07 for machined
        metal surfaces.
    sigma_over_beta : float
        sigma / beta (rms roughness over summit radius), dimensionless; about
        1e-4 to 1e-2.

    Raises
    ------
    ValueError
        If a parameter is not a positive finite number (the message names it).
    """

    sigma: float
    eta_beta_sigma: float
    sigma_over_beta: float

    def __post_init__(self) -> None:
        for name in ("sigma", "eta_beta_sigma", "sigma_over_beta"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))

    @classmethod
    def from_surfaces(
        cls, sigma1: float, sigma2: float, eta_beta_sigma: float, sigma_over_beta: float
    ) -> Roughness:
        """Combine the rms roughnesses of two surfaces, sigma = sqrt(sigma1^2 + sigma2^2).

        Parameters
        ----------
        sigma1, sigma2 : float
            Rms roughness of each surface, m (positive).
        eta_beta_sigma, sigma_over_beta : float
            As in the class, dimensionless, for the combined surface.
        """
        sigma1 = positive("sigma1", sigma1)
        sigma2 = positive("sigma2", sigma2)
        return cls(
            sigma=math.hypot(sigma1, sigma2),
            eta_beta_sigma=eta_beta_sigma,
            sigma_over_beta=sigma_over_beta,
        )

    # The brief asks for the modulus beside the roughness it is used with.
    composite_modulus = staticmethod(composite_modulus)

    @property
    def summit_radius(self) -> float:
        """Summit radius beta = sigma / (sigma/beta), m."""
        return self.sigma / self.sigma_over_beta

    @property
    def summit_density(self) -> float:
        """Summit density eta = (eta beta sigma) / (beta sigma), 1/m^2."""
        return self.eta_beta_sigma / (self.summit_radius * self.sigma)


def greenwood_tripp_K(roughness: Roughness) -> float:
    """Greenwood-Tripp prefactor K = (16 sqrt2 pi / 15) (eta beta sigma)^2 sqrt(sigma/beta).

    Dimensionless; multiplied by the contact modulus E* (not E' = 2 E*) and
    F_{5/2} it gives the asperity pressure.

    Parameters
    ----------
    roughness : Roughness
        The surfaces' roughness.

    Returns
    -------
    float
        K, dimensionless.
    """
    return _GT_PREFACTOR * roughness.eta_beta_sigma**2 * math.sqrt(roughness.sigma_over_beta)


def asperity_pressure(gap, roughness: Roughness, modulus: float) -> np.ndarray | np.float64:
    """Greenwood-Tripp asperity contact pressure p_c = K E* F_{5/2}(gap / sigma).

    Parameters
    ----------
    gap : array_like, any shape (e.g. (n_elements, n_quad))
        Local nominal film thickness (mean-plane separation), m. May be
        negative (interpenetration of the mean planes).
    roughness : Roughness
        Combined roughness of the two surfaces.
    modulus : float
        Contact modulus E*, Pa, with 1/E* = (1-nu1^2)/E1 + (1-nu2^2)/E2 (see
        :func:`composite_modulus`; do not pass E' = 2 E*).

    Returns
    -------
    ndarray or numpy.float64, shape of ``gap``
        Asperity pressure, Pa (nominal, i.e. contact force per unit
        apparent area). A new array; ``gap`` is not changed.
    """
    modulus = positive("modulus", modulus)
    lam = np.asarray(gap, dtype=float) / roughness.sigma
    return greenwood_tripp_K(roughness) * modulus * greenwood_tripp_F(2.5, lam)


def asperity_pressure_derivative(
    gap, roughness: Roughness, modulus: float
) -> np.ndarray | np.float64:
    """Derivative of the asperity pressure with respect to the gap, Pa/m.

    ``d p_c / d gap = -(5/2) K E* F_{3/2}(gap/sigma) / sigma`` (negative).

    Parameters
    ----------
    gap : array_like, any shape
        Local film thickness, m.
    roughness : Roughness
        Combined roughness.
    modulus : float
        Contact modulus E*, Pa.

    Returns
    -------
    ndarray or numpy.float64, shape of ``gap``
        d p_c / d gap, Pa/m.
    """
    modulus = positive("modulus", modulus)
    lam = np.asarray(gap, dtype=float) / roughness.sigma
    dF = greenwood_tripp_F_derivative(2.5, lam)
    return greenwood_tripp_K(roughness) * modulus * dF / roughness.sigma


def asperity_pressure_and_derivative(gap, roughness: Roughness, modulus: float) -> tuple:
    """(:func:`asperity_pressure`, :func:`asperity_pressure_derivative`) from one
    evaluation of F_{3/2} and F_{5/2} (the recurrence and the continued fraction give
    both), Pa and Pa/m; the same numbers to a few roundings."""
    modulus = positive("modulus", modulus)
    lam = np.asarray(gap, dtype=float) / roughness.sigma
    f32, f52 = _evaluate_pair(5, lam)
    k = greenwood_tripp_K(roughness) * modulus
    return k * f52, k * (-2.5 * f32) / roughness.sigma  # the operations of the two calls


def contact_area_ratio(gap, roughness: Roughness) -> np.ndarray | np.float64:
    """Real-to-apparent contact area ratio A_c/A = pi^2 (eta beta sigma)^2 F_2(gap/sigma).

    Greenwood & Tripp (1970): with Hertzian summit pairs the contact area
    per pair is pi (beta/2) delta; integrating over the pair offsets and the
    Gaussian heights gives this ratio. It is not capped at 1: it is only
    meaningful while it is small (well below about 0.1).

    Parameters
    ----------
    gap : array_like, any shape
        Local film thickness, m.
    roughness : Roughness
        Combined roughness.

    Returns
    -------
    ndarray or numpy.float64, shape of ``gap``
        A_c / A, dimensionless.
    """
    lam = np.asarray(gap, dtype=float) / roughness.sigma
    return math.pi**2 * roughness.eta_beta_sigma**2 * greenwood_tripp_F(2, lam)


# ----------------------------------------------------------------------------- plasticity
#
# Zhao, Maietta and Chang (2000): elastic (Hertz) up to omega_1, fully plastic
# (mean pressure H on the area 2 pi R omega) from omega_2 = 54 omega_1, and between
# them the mean pressure interpolated in log(omega) from K H to H and the area
# joined by a cubic with zero slope at both ends.
_ZMC_FULLY_PLASTIC = 54.0
# Quadrature of the plastic correction: Gauss-Legendre panels at most this wide in
# t = omega / sigma (F_0 varies on the scale 1), and log-spaced panels in [t_1, t_2]
# (the logarithm of the mean pressure varies on the scale t_1 there).
_EP_PANEL = 0.5
_EP_NODES = 8
_EP_LOG_PANELS = 12
# Deeper interpenetration than this (gap / sigma below -60) is evaluated at -60 in
# the correction; the Gaussian model has long left its range there.
_EP_LAM_MIN = -60.0
_EP_CHUNK = 2048
_GL_X, _GL_W = np.polynomial.legendre.leggauss(_EP_NODES)


def hardness_coefficient(poisson: float = 0.3) -> float:
    """K = 0.454 + 0.41 nu, the mean contact pressure at yield inception over H.

    Chang, Etsion and Bogy (1987), used by Zhao, Maietta and Chang (2000); 0.577 for
    nu = 0.3. Dimensionless.
    """
    return 0.454 + 0.41 * _poisson("poisson", poisson)


def plasticity_index(modulus: float, hardness: float, sigma: float, beta: float) -> float:
    """Plasticity index psi = (E*/H) sqrt(sigma / beta) (Greenwood and Williamson 1966).

    Parameters
    ----------
    modulus : float
        Contact modulus E*, Pa (1/E* = (1-nu1^2)/E1 + (1-nu2^2)/E2, as everywhere in
        this module; Greenwood and Williamson's E' is this E*).
    hardness : float
        Hardness H of the softer surface, Pa.
    sigma : float
        Rms height, m. Greenwood and Williamson use the std of the SUMMIT heights;
        passing the surface rms (the Greenwood-Tripp sigma of :class:`Roughness`)
        gives a larger index by sqrt(sigma / sigma_s) (sigma_s is about 0.5 to 0.9
        sigma for machined surfaces). State which one you use.
    beta : float
        Summit radius, m.

    Returns
    -------
    float
        psi, dimensionless: below about 0.6 the contact is mostly elastic, above
        about 1 most summits in contact deform plastically.
    """
    E = positive("modulus", modulus)
    Hd = positive("hardness", hardness)
    return E / Hd * math.sqrt(positive("sigma", sigma) / positive("beta", beta))


def _ep_parameters(roughness: Roughness, modulus: float, hardness: float, K: float):
    """(a, t1, t2): a = (3 pi / 4)(H/E*) sqrt(R/sigma) with the pair radius R = beta/2,
    t1 = omega_1 / sigma = (K a)^2 (omega_1 = (3 pi K H / (4 E*))^2 R), t2 = 54 t1."""
    a = 0.75 * math.pi * hardness / modulus * math.sqrt(0.5 / roughness.sigma_over_beta)
    t1 = (K * a) ** 2
    return a, t1, _ZMC_FULLY_PLASTIC * t1


def _pair_law(t: np.ndarray, a: float, K: float, t1: float, t2: float):
    """Per summit pair at interference sigma t: (load - Hertz load, area / Hertz area - 1),
    the load in units of the Hertz coefficient (4/3) E* R^(1/2) sigma^(3/2), for t >= t1."""
    x = np.clip((t - t1) / (t2 - t1), 0.0, 1.0)
    g = 1.0 - 2.0 * x**3 + 3.0 * x**2
    mean_p = 1.0 - (1.0 - K) * np.log(t2 / np.minimum(t, t2)) / math.log(t2 / t1)
    plastic = t >= t2
    load = np.where(plastic, 2.0 * a * t, a * mean_p * t * g)
    area = np.where(plastic, 2.0, g)
    return load - t**1.5, area - 1.0


def _ep_nodes(t1: float, t2: float, t_top: float):
    """Gauss-Legendre nodes and weights on [t1, t_top], with panel ends at t2 (the
    kink of the fully plastic onset), log-spaced in [t1, max(t2, 1)] and at most
    _EP_PANEL wide."""
    # log-spaced up to t = 1 at least: t^(3/2) is not smooth at 0, so panels near a
    # small t1 must be graded (uniform ones lose 1e-8 relative there)
    t_log = max(t2, 1.0)
    n_log = max(_EP_LOG_PANELS, math.ceil(4.0 * math.log10(t_log / t1)))
    ends = [np.geomspace(t1, t_log, n_log + 1), np.arange(t1, t_top, _EP_PANEL), [t2, t_top]]
    ends = np.unique(np.clip(np.concatenate(ends), t1, t_top))
    lo, hi = ends[:-1, None], ends[1:, None]
    t = 0.5 * (lo + hi) + 0.5 * (hi - lo) * _GL_X[None, :]
    w = 0.5 * (hi - lo) * _GL_W[None, :]
    return t.ravel(), w.ravel()


def _ep_corrections(lam: np.ndarray, a: float, K: float, t1: float, t2: float):
    """int_{t1}^inf (load - Hertz)(t) {F_0, phi}(t + lam) dt and int (area/Hertz - 1) t F_0,
    for a flat array of finite lam (zeros where the plastic range is out of reach)."""
    c_load = np.zeros_like(lam)
    c_slope = np.zeros_like(lam)
    c_area = np.zeros_like(lam)
    reach = lam + t1 < _LAM_ZERO  # beyond: F_0(t + lam) underflows for every t >= t1
    if not np.any(reach):
        return c_load, c_slope, c_area
    lam_r = np.maximum(lam[reach], _EP_LAM_MIN)
    t, w = _ep_nodes(t1, t2, max(t1, _LAM_ZERO - float(lam_r.min())))
    d_load, d_area = _pair_law(t, a, K, t1, t2)
    out = [np.empty_like(lam_r) for _ in range(3)]
    for s in range(0, lam_r.size, _EP_CHUNK):
        arg = t[None, :] + lam_r[s:s + _EP_CHUNK, None]
        tail = special.ndtr(-arg)
        dens = np.exp(-0.5 * arg * arg) / _SQRT_2PI
        out[0][s:s + _EP_CHUNK] = tail @ (w * d_load)
        out[1][s:s + _EP_CHUNK] = dens @ (w * d_load)
        out[2][s:s + _EP_CHUNK] = tail @ (w * d_area * t)
    c_load[reach], c_slope[reach], c_area[reach] = out
    return c_load, c_slope, c_area


def _elastic_plastic(gap, roughness: Roughness, modulus: float, hardness: float, K: float):
    """(p_c, d p_c / d gap, A_c / A) of the Zhao-Maietta-Chang summit pairs."""
    modulus = positive("modulus", modulus)
    hardness = positive("hardness", hardness)
    K = positive("hardness_coefficient", K)
    if K >= 1.0:
        raise ValueError(f"hardness_coefficient must lie in (0, 1), got {K!r}")
    lam = np.asarray(gap, dtype=float) / roughness.sigma
    f32, f52 = _evaluate_pair(5, lam)
    f2 = greenwood_tripp_F(2, lam)
    a, t1, t2 = _ep_parameters(roughness, modulus, hardness, K)
    flat = lam.reshape(-1)
    finite_lam = np.isfinite(flat)
    c_load = np.zeros(flat.shape)
    c_slope = np.zeros(flat.shape)
    c_area = np.zeros(flat.shape)
    if np.any(finite_lam):
        c_load[finite_lam], c_slope[finite_lam], c_area[finite_lam] = _ep_corrections(
            flat[finite_lam], a, K, t1, t2)
    shape = lam.shape
    k = greenwood_tripp_K(roughness) * modulus
    p = k * (f52 + 2.5 * c_load.reshape(shape))
    dp = -2.5 * k * (f32 + c_slope.reshape(shape)) / roughness.sigma
    area = math.pi**2 * roughness.eta_beta_sigma**2 * (f2 + 2.0 * c_area.reshape(shape))
    return p[()], dp[()], area[()]


def asperity_pressure_elastic_plastic(gap, roughness: Roughness, modulus: float, hardness: float,
                                      hardness_coefficient: float = 0.577) -> tuple:
    """Elastic-plastic asperity pressure and its gap derivative (Zhao-Maietta-Chang pairs).

    The Greenwood-Tripp model of :func:`asperity_pressure` with each summit pair
    (radius R = beta/2, interference omega) following Zhao, Maietta and Chang (Y.
    Zhao, D. M. Maietta and L. Chang, An asperity microcontact model incorporating
    the transition from elastic deformation to fully plastic flow, ASME J. Tribol.
    122 (2000) 86-93) instead of Hertz:

    - omega <= omega_1 = (3 pi K H / (4 E*))^2 R: Hertz, P = (4/3) E* R^(1/2) omega^(3/2),
      area pi R omega (mean pressure K H at omega_1: the load is continuous there);
    - omega >= omega_2 = 54 omega_1: fully plastic, P = H 2 pi R omega;
    - between: mean pressure H [1 - (1 - K) ln(omega_2/omega) / ln(omega_2/omega_1)],
      area pi R omega (1 - 2 x^3 + 3 x^2), x = (omega - omega_1)/(omega_2 - omega_1).

    Integrated over the pair offsets and the Gaussian heights exactly as Greenwood
    and Tripp do (their F_{5/2} is the elastic case):

    .. math::

        p_c = K_{GT} E^* \\Big[F_{5/2}(\\lambda) + \\tfrac52 \\int_{t_1}^\\infty
        (\\pi(t) - t^{3/2})\\, F_0(t + \\lambda)\\, dt\\Big],

    pi(t) the pair load over the Hertz coefficient (4/3) E* R^(1/2) sigma^(3/2),
    t = omega / sigma, lambda = gap / sigma; the correction is integrated by
    Gauss-Legendre panels (relative error below 1e-9 measured against adaptive
    quadrature). As H -> infinity it vanishes and p_c is :func:`asperity_pressure`;
    as H -> 0 every pair is plastic and p_c = H A_c (the area then twice the
    elastic one). p_c never exceeds H A_c, decreases monotonically with the gap and
    is continuously differentiable in it.

    Note: omega_1 uses Zhao, Maietta and Chang's 3 pi / 4 with K the MEAN pressure
    factor; the Chang-Etsion-Bogy form (pi K H / (2 E*))^2 R (K on the maximum Hertz
    pressure) is 0.44 times smaller. The fully plastic onset is ZMC's 54 omega_1
    (Kogut and Etsion's finite-element fits put it at 110 omega_c, their first
    elastic-plastic range ending at 6 omega_c).

    Parameters
    ----------
    gap : array_like, any shape (e.g. (n_elements, n_quad))
        Nominal gap (mean-plane separation), m; may be negative.
    roughness : Roughness
        Combined roughness.
    modulus : float
        Contact modulus E*, Pa (as in :func:`asperity_pressure`).
    hardness : float
        Hardness H of the softer surface, Pa (about 2.8 times its yield stress).
    hardness_coefficient : float
        K in (0, 1), the mean contact pressure at yield inception over H;
        :func:`hardness_coefficient` gives 0.454 + 0.41 nu (0.577 for nu = 0.3).

    Returns
    -------
    p_c, dp_c_dgap : ndarray or numpy.float64, shape of ``gap``
        Nominal asperity pressure, Pa, and its derivative in the gap, Pa/m. Gaps
        below -60 sigma are evaluated at -60 sigma in the plastic correction.
    """
    p, dp, _ = _elastic_plastic(gap, roughness, modulus, hardness, hardness_coefficient)
    return p, dp


def contact_area_ratio_elastic_plastic(gap, roughness: Roughness, modulus: float, hardness: float,
                                       hardness_coefficient: float = 0.577) -> np.ndarray | np.float64:
    """Real-to-apparent contact area ratio of the Zhao-Maietta-Chang summit pairs.

    The same integral as :func:`asperity_pressure_elastic_plastic` with the pair
    areas: pi^2 (eta beta sigma)^2 [F_2(lambda) + 2 int_{t1}^inf t (g(t) - 1)
    F_0(t + lambda) dt], g the pair area over the Hertz area pi R omega (1 elastic,
    2 fully plastic). Equals :func:`contact_area_ratio` as H -> infinity.

    Parameters and units as :func:`asperity_pressure_elastic_plastic`; returns A_c / A,
    dimensionless, shape of ``gap``.
    """
    return _elastic_plastic(gap, roughness, modulus, hardness, hardness_coefficient)[2]


#: The largest real contact area ratio A_c / A of the Greenwood-Tripp model's range.
GREENWOOD_TRIPP_AREA_LIMIT = 0.1


def greenwood_tripp_range(gap, roughness: Roughness, limit: float = GREENWOOD_TRIPP_AREA_LIMIT) -> tuple:
    """Where the Greenwood-Tripp model leaves its range: the real contact area ratio above ``limit``.

    The model treats the summit contacts as independent Hertz contacts of a thin
    upper tail of the heights; it is meaningful while A_c / A is small (below about
    0.1). A pure function: it reports, it does not warn.

    Parameters
    ----------
    gap : array_like, any shape
        Nominal gap, m.
    roughness : Roughness
        Combined roughness.
    limit : float
        Largest acceptable A_c / A (default 0.1).

    Returns
    -------
    outside : ndarray of bool, shape of ``gap``
        True where :func:`contact_area_ratio` exceeds ``limit``.
    max_ratio : float
        The largest A_c / A over ``gap`` (0 for an empty array).
    """
    limit = positive("limit", limit)
    ratio = np.asarray(contact_area_ratio(gap, roughness), dtype=float)
    return ratio > limit, float(ratio.max()) if ratio.size else 0.0


@dataclass(frozen=True)
class ContactModel:
    """Greenwood-Tripp mixed lubrication of a bearing: roughness, modulus, boundary friction.

    Parameters
    ----------
    roughness : Roughness
        Combined roughness of journal and shell.
    modulus : float
        Contact modulus E*, Pa, with 1/E* = (1-nu1^2)/E1 + (1-nu2^2)/E2 (the
        convention that goes with the prefactor 16 sqrt(2) pi / 15).
    boundary_friction : float
        Boundary friction coefficient mu_b (asperity shear = mu_b p_c).
    film_gap_model : {"mean", "nominal"}
        The gap the Reynolds equation sees. "mean" (default): the mean film
        thickness of the rough film over Gaussian heights,
        h_T = E[max(g - s, 0)] = sigma F_1(-g / sigma) (Patir and Cheng's h_T), which
        equals g to 1e-6 relative beyond g = 4 sigma and stays positive where the
        mean planes touch or interpenetrate (h_T(0) = 0.399 sigma), consistent
        with the Gaussian heights of the Greenwood-Tripp model. "nominal": g
        itself (the journal must then never touch).
    flow_factors : bool
        Patir-Cheng pressure and shear flow factors in the Reynolds equation
        (:mod:`ehdfem.film.flow_factors`, isotropic roughness).
    variance_ratio_difference : float
        Vr1 - Vr2 = (sigma_journal^2 - sigma_shell^2) / sigma^2, the sign and
        weight of the shear flow factor (set by :meth:`from_surfaces`).
    hardness : float or None
        Hardness H of the softer surface, Pa. None (default): elastic
        Greenwood-Tripp summits. A number: Zhao-Maietta-Chang elastic-plastic
        summits (:func:`asperity_pressure_elastic_plastic`) in :meth:`pressure`,
        :meth:`pressure_derivative` and :meth:`pressure_and_derivative`.
    hardness_coefficient : float
        K, the mean contact pressure at yield inception over H (0.454 + 0.41 nu,
        :func:`hardness_coefficient`; 0.577 for nu = 0.3). Used with ``hardness``.
    peklenik_number : float
        Peklenik number gamma in [1/9, 9] of the combined roughness, for the flow
        and shear stress factors of any orientation
        (:func:`ehdfem.film.flow_factors.poiseuille_conductance`); 1: isotropic.
    """

    roughness: Roughness
    modulus: float
    boundary_friction: float = 0.02
    film_gap_model: str = "mean"
    flow_factors: bool = False
    variance_ratio_difference: float = 0.0
    hardness: float | None = None
    hardness_coefficient: float = 0.577
    peklenik_number: float = 1.0

    def __post_init__(self) -> None:
        if not isinstance(self.roughness, Roughness):
            raise TypeError(f"roughness must be a Roughness, got {type(self.roughness).__name__}")
        positive("modulus", self.modulus)
        positive("boundary_friction", self.boundary_friction, allow_zero=True)
        if self.film_gap_model not in ("mean", "nominal"):
            raise ValueError(f"film_gap_model must be 'mean' or 'nominal', got {self.film_gap_model!r}")
        if not -1.0 <= float(self.variance_ratio_difference) <= 1.0:
            raise ValueError("variance_ratio_difference must lie in [-1, 1], got "
                             f"{self.variance_ratio_difference!r}")
        if self.hardness is not None:
            positive("hardness", self.hardness)
        if not 0.0 < float(self.hardness_coefficient) < 1.0:
            raise ValueError(f"hardness_coefficient must lie in (0, 1), got {self.hardness_coefficient!r}")
        if not 1.0 / 9.0 - 1e-12 <= float(self.peklenik_number) <= 9.0 + 1e-12:
            raise ValueError(f"peklenik_number must lie in [1/9, 9], got {self.peklenik_number!r}")

    @classmethod
    def from_surfaces(cls, sigma_journal: float, sigma_shell: float, eta_beta_sigma: float,
                      sigma_over_beta: float, E_journal: float, nu_journal: float,
                      E_shell: float, nu_shell: float, boundary_friction: float = 0.02,
                      film_gap_model: str = "mean", flow_factors: bool = False) -> ContactModel:
        """From the two surfaces' rms roughness (m) and elastic constants (Pa, -)."""
        r = Roughness.from_surfaces(sigma_journal, sigma_shell, eta_beta_sigma, sigma_over_beta)
        vr = (sigma_journal**2 - sigma_shell**2) / (sigma_journal**2 + sigma_shell**2)
        return cls(roughness=r, modulus=composite_modulus(E_journal, nu_journal, E_shell, nu_shell),
                   boundary_friction=boundary_friction, film_gap_model=film_gap_model,
                   flow_factors=bool(flow_factors), variance_ratio_difference=vr)

    def pressure(self, gap):
        """Asperity pressure p_c(gap), Pa (elastic-plastic when ``hardness`` is set)."""
        if self.hardness is not None:
            return self.pressure_and_derivative(gap)[0]
        return asperity_pressure(gap, self.roughness, self.modulus)

    def pressure_derivative(self, gap):
        """d p_c / d gap, Pa/m."""
        if self.hardness is not None:
            return self.pressure_and_derivative(gap)[1]
        return asperity_pressure_derivative(gap, self.roughness, self.modulus)

    def pressure_and_derivative(self, gap):
        """(p_c, d p_c / d gap) from one evaluation of F_{3/2} and F_{5/2}, Pa and Pa/m."""
        if self.hardness is not None:
            return asperity_pressure_elastic_plastic(gap, self.roughness, self.modulus, self.hardness,
                                                     self.hardness_coefficient)
        return asperity_pressure_and_derivative(gap, self.roughness, self.modulus)

    def area_ratio(self, gap):
        """Real-to-apparent contact area ratio A_c / A (elastic-plastic when ``hardness`` is set)."""
        if self.hardness is not None:
            return contact_area_ratio_elastic_plastic(gap, self.roughness, self.modulus, self.hardness,
                                                      self.hardness_coefficient)
        return contact_area_ratio(gap, self.roughness)

    def area_ratio_range(self, gap, limit: float = GREENWOOD_TRIPP_AREA_LIMIT) -> tuple:
        """(outside, max_ratio) of :func:`greenwood_tripp_range` with :meth:`area_ratio`
        (the elastic-plastic area when ``hardness`` is set): where A_c / A exceeds
        ``limit``, bool array of the shape of ``gap`` (m), and the largest A_c / A."""
        limit = positive("limit", limit)
        ratio = np.asarray(self.area_ratio(gap), dtype=float)
        return ratio > limit, float(ratio.max()) if ratio.size else 0.0

    def film_gap(self, gap):
        """(hydrodynamic gap, its derivative d g_film / d gap).

        For "mean": h_T = sigma F_1(-g/sigma), dh_T/dg = F_0(-g/sigma) (the
        probability that the local film is open).
        """
        g = np.asarray(gap, dtype=float)
        if self.film_gap_model == "nominal":
            return g.copy(), np.ones_like(g)
        sig = self.roughness.sigma
        lam = -g / sig
        # + 1e-6 sigma: h_T underflows to 0 deep in contact; a picometre keeps the
        # Reynolds coefficients finite and changes nothing measurable
        f0, f1 = _evaluate_pair(2, lam)
        return sig * (f1 + 1e-6), f0
