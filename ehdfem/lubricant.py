"""Lubricant viscosity and density laws (pure functions on arrays).

The laws, each a pure function that broadcasts over array arguments:

================================  ===========================================
function                          law
================================  ===========================================
:func:`vogel`                     eta = a exp(b / (T + c)), T in degC
:func:`vogel_from_points`         a, b, c through three (T, eta) points
:func:`walther`                   ASTM D341 (Walther/MacCoull), kinematic
:func:`barus`                     eta = eta0 exp(alpha p)
:func:`roelands`                  eta = eta0 exp[(ln eta0 + 9.67)((1 + p/p_r)^Z - 1)]
:func:`cross`                     eta = eta_inf + (eta0 - eta_inf) / (1 + (K gdot)^m)
:func:`dowson_higginson_density`  rho = rho0 (1 + 0.6e-9 p / (1 + 1.7e-9 p))
================================  ===========================================

:class:`Lubricant` combines them: the low-shear viscosity at zero pressure
eta0(T) from the temperature law, times the pressure factor, then Cross
thinning between eta_inf = r eta(T, p) and that value:

.. math::

    \\eta(T, p, \\dot\\gamma) = \\eta_0(T)\\, f(p, T)
    \\left[r + \\frac{1 - r}{1 + (K |\\dot\\gamma|)^m}\\right].

Units: SI (Pa s, Pa, kg/m^3, 1/s), except temperatures, which are in degC as
oil data sheets give them, and the Walther input viscosities, in mm^2/s
(cSt), as ASTM D341 defines its constants for them.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ._validation import choice, finite, positive

__all__ = [
    "DENSITY_LAWS",
    "PRESSURE_LAWS",
    "ROELANDS_P_R",
    "Lubricant",
    "barus",
    "barus_derivative",
    "cross",
    "dowson_higginson_density",
    "dowson_higginson_density_derivative",
    "roelands",
    "roelands_alpha_star",
    "roelands_derivative",
    "roelands_z_from_alpha",
    "vogel",
    "vogel_from_points",
    "walther",
]

PRESSURE_LAWS = ("none", "barus", "roelands")
DENSITY_LAWS = ("constant", "dowson_higginson")

#: Roelands reference pressure, Pa.
ROELANDS_P_R = 1.96e8
#: -ln(6.31e-5): the Roelands constant for viscosities in Pa s.
_ROELANDS_LN = 9.67
#: degC -> K.
_KELVIN = 273.15


# ----------------------------------------------------------------------------- helpers


def _no_nan(name: str, value) -> np.ndarray:
    """Return value as a float array, raising ValueError (naming it) if it holds NaN."""
    a = np.asarray(value, dtype=float)
    if np.isnan(a).any():
        bad = np.flatnonzero(np.isnan(a.ravel()))[:5]
        raise ValueError(f"{name} must not be NaN; NaN at flat indices {bad.tolist()} of {name}")
    return a


def _scalar_out(a: np.ndarray) -> np.ndarray | np.float64:
    """0-d arrays become numpy scalars; others are returned as they are."""
    return a[()]


# ----------------------------------------------------------------------------- temperature


def vogel(temperature, a: float, b: float, c: float) -> np.ndarray | np.float64:
    """Vogel law eta = a exp(b / (T + c)).

    Parameters
    ----------
    temperature : array_like, any shape
        Temperature T, **degC** (the law's b and c are then in degC too).
        Must satisfy T + c > 0.
    a : float
        Viscosity scale, Pa s (positive).
    b : float
        Temperature scale, degC (= K), positive.
    c : float
        Temperature shift, degC.

    Returns
    -------
    ndarray or numpy.float64, shape of ``temperature``
        Dynamic viscosity, Pa s.
    """
    a = positive("a", a)
    b = positive("b", b)
    c = finite("c", c)
    t = _no_nan("temperature", temperature)
    if np.any(t + c <= 0.0):
        worst = float(np.min(t))
        raise ValueError(
            f"temperature must exceed -c = {-c!r} degC for the Vogel law, got {worst!r} degC"
        )
    return _scalar_out(a * np.exp(b / (t + c)))


def vogel_from_points(temperatures, viscosities) -> tuple[float, float, float]:
    """Vogel parameters (a, b, c) through three (T, eta) points.

    Solves ln eta_i = ln a + b / (T_i + c) exactly: with
    R = (ln eta_1 - ln eta_2) / (ln eta_2 - ln eta_3),
    c = [(T_2 - T_1) T_3 - R (T_3 - T_2) T_1] / [R (T_3 - T_2) - (T_2 - T_1)].

    Parameters
    ----------
    temperatures : sequence of 3 floats
        Distinct temperatures, degC.
    viscosities : sequence of 3 floats
        Dynamic viscosities at those temperatures, Pa s (positive; any
        viscosity unit works, ``a`` comes out in the same unit).

    Returns
    -------
    (a, b, c) : tuple of float
        a in Pa s, b and c in degC, for :func:`vogel`.

    Raises
    ------
    ValueError
        If the points are not three distinct finite temperatures with positive
        viscosities, or no Vogel curve with b > 0 and T_i + c > 0 passes through
        them (e.g. viscosity not decreasing with temperature, or the points lie
        on a curve flatter than exponential in 1/T).
    """
    t = np.asarray(temperatures, dtype=float)
    eta = np.asarray(viscosities, dtype=float)
    if t.shape != (3,) or eta.shape != (3,):
        raise ValueError(
            f"temperatures and viscosities must hold 3 values each, got {t.tolist()!r} "
            f"and {eta.tolist()!r}"
        )
    for i in range(3):
        finite(f"temperatures[{i}]", t[i])
        positive(f"viscosities[{i}]", eta[i])
    order = np.argsort(t)
    t, eta = t[order], eta[order]
    if np.any(np.diff(t) == 0.0):
        raise ValueError(f"temperatures must be distinct, got {t.tolist()!r}")
    if np.any(np.diff(eta) >= 0.0):
        raise ValueError(
            "viscosities must decrease with temperature for a Vogel fit, got "
            f"{eta.tolist()!r} Pa s at {t.tolist()!r} degC"
        )
    L = np.log(eta)
    R = (L[0] - L[1]) / (L[1] - L[2])
    denominator = R * (t[2] - t[1]) - (t[1] - t[0])
    if denominator == 0.0:
        raise ValueError(
            f"ln(eta) is linear in T through {t.tolist()!r} degC, {eta.tolist()!r} Pa s "
            "(c would be infinite); no Vogel fit"
        )
    c = ((t[1] - t[0]) * t[2] - R * (t[2] - t[1]) * t[0]) / denominator
    if np.any(t + c <= 0.0):
        raise ValueError(
            f"no Vogel curve with T + c > 0 passes through {t.tolist()!r} degC, "
            f"{eta.tolist()!r} Pa s (the fit gives c = {c!r} degC)"
        )
    b = (L[0] - L[1]) / (1.0 / (t[0] + c) - 1.0 / (t[1] + c))
    if not b > 0.0:
        raise ValueError(
            f"no Vogel curve with b > 0 passes through {t.tolist()!r} degC, {eta.tolist()!r} Pa s"
        )
    a = math.exp(L[0] - b / (t[0] + c))
    return float(a), float(b), float(c)


def _astm_z(nu_cst: np.ndarray) -> np.ndarray:
    """ASTM D341 Z from kinematic viscosity in cSt (with the low-viscosity term)."""
    return nu_cst + 0.7 + np.exp(-1.47 - 1.84 * nu_cst - 0.51 * nu_cst**2)


def _astm_nu(z: np.ndarray) -> np.ndarray:
    """Kinematic viscosity in cSt from Z: the exact inverse of :func:`_astm_z`.

    Starts from ASTM D341's explicit inverse (which differs from the exact one
    by up to about 2e-4 relative below 2 cSt) and polishes it with Newton steps
    (Z(nu) is increasing, dZ/dnu >= 0.57), so the law reproduces its input points.
    """
    y = z - 0.7
    nu = y - np.exp(-0.7487 - 3.295 * y + 0.6119 * y**2 - 0.3193 * y**3)
    for _ in range(4):  # quadratic convergence from a start within 2e-4: 4 steps reach rounding
        e = np.exp(-1.47 - 1.84 * nu - 0.51 * nu**2)
        nu = nu - (nu + 0.7 + e - z) / (1.0 - (1.84 + 1.02 * nu) * e)
    return nu


def walther(temperature, nu1: float, T1: float, nu2: float, T2: float) -> np.ndarray | np.float64:
    """Kinematic viscosity from two data points by ASTM D341 (Walther / MacCoull).

    log10 log10 Z = A - B log10(T + 273.15), Z = nu + 0.7 + exp(-1.47 - 1.84 nu
    - 0.51 nu^2), nu in mm^2/s (cSt), T in degC; A and B from the two points.
    Z is inverted exactly (Newton steps from ASTM D341's explicit inverse
    nu = (Z - 0.7) - exp(-0.7487 - 3.295 (Z - 0.7) + 0.6119 (Z - 0.7)^2
    - 0.3193 (Z - 0.7)^3), which differs by up to 2e-4 relative below 2 mm^2/s),
    so the two input points are reproduced to rounding. Above about 2 mm^2/s the
    exponential terms are negligible and this is Walther's law with
    Z = nu + 0.7; the standard gives the corrected form down to 0.21 mm^2/s.

    Parameters
    ----------
    temperature : array_like, any shape
        Temperature, degC (above -273.15).
    nu1, nu2 : float
        Kinematic viscosities at T1 and T2, **mm^2/s** (cSt), as on data sheets.
    T1, T2 : float
        Temperatures of the two points, degC, distinct.

    Returns
    -------
    ndarray or numpy.float64, shape of ``temperature``
        Kinematic viscosity, **m^2/s** (SI; multiply by the density for Pa s).
    """
    nu1 = positive("nu1", nu1)
    nu2 = positive("nu2", nu2)
    T1 = finite("T1", T1)
    T2 = finite("T2", T2)
    if T1 == T2:
        raise ValueError(f"T1 and T2 must differ, got T1={T1!r} and T2={T2!r} degC")
    for name, value in (("T1", T1), ("T2", T2)):
        if value <= -_KELVIN:
            raise ValueError(f"{name} must be above -273.15 degC, got {value!r}")
    t = _no_nan("temperature", temperature)
    if np.any(t <= -_KELVIN):
        raise ValueError(f"temperature must be above -273.15 degC, got {float(np.min(t))!r}")
    y1 = math.log10(math.log10(float(_astm_z(np.float64(nu1)))))
    y2 = math.log10(math.log10(float(_astm_z(np.float64(nu2)))))
    x1 = math.log10(T1 + _KELVIN)
    x2 = math.log10(T2 + _KELVIN)
    B = (y1 - y2) / (x2 - x1)
    A = y1 + B * x1
    z = 10.0 ** (10.0 ** (A - B * np.log10(t + _KELVIN)))
    return _scalar_out(_astm_nu(z) * 1e-6)


# ----------------------------------------------------------------------------- pressure


def barus(eta0, alpha: float, pressure) -> np.ndarray | np.float64:
    """Barus law eta = eta0 exp(alpha p).

    Parameters
    ----------
    eta0 : float or array_like
        Viscosity at p = 0, Pa s (positive).
    alpha : float
        Pressure-viscosity coefficient, 1/Pa (non-negative; about 1e-8 to 3e-8
        for mineral oils).
    pressure : array_like, any shape
        Gauge pressure, Pa.

    Returns
    -------
    ndarray or numpy.float64
        Viscosity, Pa s, broadcast over ``eta0`` and ``pressure``.
    """
    eta0 = _positive_array("eta0", eta0)
    alpha = positive("alpha", alpha, allow_zero=True)
    p = _no_nan("pressure", pressure)
    return _scalar_out(eta0 * np.exp(alpha * p))


def barus_derivative(eta0, alpha: float, pressure) -> np.ndarray | np.float64:
    """d eta / d p of the Barus law, alpha eta0 exp(alpha p), Pa s / Pa."""
    eta = np.asarray(barus(eta0, alpha, pressure))  # validates the arguments
    return _scalar_out(float(alpha) * eta)


def _positive_array(name: str, value) -> np.ndarray:
    """Return value as a float array after checking all entries are finite and positive."""
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        return np.asarray(positive(name, float(a)))
    if not np.all(np.isfinite(a) & (a > 0.0)):
        bad = np.flatnonzero(~(np.isfinite(a.ravel()) & (a.ravel() > 0.0)))[:5]
        raise ValueError(
            f"{name} must be positive and finite; bad entries {a.ravel()[bad].tolist()!r} "
            f"at flat indices {bad.tolist()}"
        )
    return a


def _roelands_check(eta0: np.ndarray, p: np.ndarray, p_r: float) -> None:
    if np.any(np.log(eta0) + _ROELANDS_LN <= 0.0):
        raise ValueError(
            f"eta0 must exceed 6.31e-5 Pa s for the Roelands law (ln eta0 + 9.67 > 0), got "
            f"{float(np.min(eta0))!r} Pa s"
        )
    if np.any(p <= -p_r):
        raise ValueError(
            f"pressure must exceed -p_r = {-p_r!r} Pa for the Roelands law, got "
            f"{float(np.min(p))!r} Pa"
        )


def roelands(eta0, pressure, z: float = 0.6, p_r: float = ROELANDS_P_R) -> np.ndarray | np.float64:
    """Roelands law eta = eta0 exp[(ln eta0 + 9.67)((1 + p/p_r)^Z - 1)].

    Parameters
    ----------
    eta0 : float or array_like
        Viscosity at p = 0, **Pa s** (the constant 9.67 = -ln 6.31e-5 assumes
        Pa s); must exceed 6.31e-5 Pa s.
    pressure : array_like, any shape
        Gauge pressure, Pa; must exceed -p_r.
    z : float
        Roelands pressure-viscosity index Z, dimensionless (positive; about
        0.5 to 0.7 for mineral oils; the default 0.6 is a typical value).
    p_r : float
        Reference pressure, Pa (1.96e8 in Roelands' correlation).

    Returns
    -------
    ndarray or numpy.float64
        Viscosity, Pa s, broadcast over ``eta0`` and ``pressure``.
    """
    eta0 = _positive_array("eta0", eta0)
    z = positive("z", z)
    p_r = positive("p_r", p_r)
    p = _no_nan("pressure", pressure)
    _roelands_check(eta0, p, p_r)
    exponent = (np.log(eta0) + _ROELANDS_LN) * ((1.0 + p / p_r) ** z - 1.0)
    return _scalar_out(eta0 * np.exp(exponent))


def roelands_derivative(
    eta0, pressure, z: float = 0.6, p_r: float = ROELANDS_P_R
) -> np.ndarray | np.float64:
    """d eta / d p of the Roelands law, Pa s / Pa.

    ``eta(p) (ln eta0 + 9.67) (Z / p_r) (1 + p/p_r)^(Z - 1)``; at p = 0 it is
    ``alpha* eta0`` with :func:`roelands_alpha_star`.
    """
    eta = np.asarray(roelands(eta0, pressure, z, p_r))
    eta0 = np.asarray(eta0, dtype=float)
    p = np.asarray(pressure, dtype=float)
    slope = (np.log(eta0) + _ROELANDS_LN) * (z / p_r) * (1.0 + p / p_r) ** (z - 1.0)
    return _scalar_out(eta * slope)


def roelands_alpha_star(eta0: float, z: float, p_r: float = ROELANDS_P_R) -> float:
    """Pressure-viscosity coefficient of the Roelands law at p = 0, 1/Pa.

    alpha* = (ln eta0 + 9.67) Z / p_r = d ln eta / d p at p = 0 (eta0 in Pa s).
    """
    eta0 = positive("eta0", eta0)
    return (math.log(eta0) + _ROELANDS_LN) * positive("z", z) / positive("p_r", p_r)


def roelands_z_from_alpha(eta0: float, alpha: float, p_r: float = ROELANDS_P_R) -> float:
    """Roelands Z whose slope at p = 0 equals the Barus alpha, Z = alpha p_r / (ln eta0 + 9.67)."""
    eta0 = positive("eta0", eta0)
    alpha = positive("alpha", alpha)
    p_r = positive("p_r", p_r)
    if math.log(eta0) + _ROELANDS_LN <= 0.0:
        raise ValueError(f"eta0 must exceed 6.31e-5 Pa s for the Roelands law, got {eta0!r}")
    return alpha * p_r / (math.log(eta0) + _ROELANDS_LN)


# ----------------------------------------------------------------------------- shear


def cross(eta0, eta_inf, K: float, m: float, shear_rate) -> np.ndarray | np.float64:
    """Cross law ``eta = eta_inf + (eta0 - eta_inf) / (1 + (K |gdot|)^m)``.

    Parameters
    ----------
    eta0 : float or array_like
        Low-shear (first Newtonian plateau) viscosity, Pa s (positive).
    eta_inf : float or array_like
        High-shear (second plateau) viscosity, Pa s, with 0 <= eta_inf <= eta0.
    K : float
        Time constant, s (positive): 1/K is the shear rate at which the
        viscosity is half-way between the plateaus.
    m : float
        Exponent, dimensionless (positive; typically 0.5 to 1).
    shear_rate : array_like, any shape
        Shear rate, 1/s; its magnitude is used. +inf gives eta_inf.

    Returns
    -------
    ndarray or numpy.float64
        Viscosity, Pa s, broadcast over the arguments.
    """
    eta0 = _positive_array("eta0", eta0)
    eta_inf = np.asarray(eta_inf, dtype=float)
    if not np.all(np.isfinite(eta_inf) & (eta_inf >= 0.0)):
        raise ValueError(f"eta_inf must be finite and non-negative, got {eta_inf.tolist()!r}")
    if np.any(eta_inf > eta0):
        raise ValueError(
            f"eta_inf must not exceed eta0 (shear thinning), got eta_inf={eta_inf.tolist()!r} "
            f"and eta0={eta0.tolist()!r} Pa s"
        )
    K = positive("K", K)
    m = positive("m", m)
    rate = np.abs(_no_nan("shear_rate", shear_rate))
    return _scalar_out(eta_inf + (eta0 - eta_inf) / (1.0 + (K * rate) ** m))


# ----------------------------------------------------------------------------- density


def dowson_higginson_density(rho0, pressure) -> np.ndarray | np.float64:
    """Dowson-Higginson density rho = rho0 (1 + 0.6e-9 p / (1 + 1.7e-9 p)).

    Parameters
    ----------
    rho0 : float or array_like
        Density at p = 0, kg/m^3 (positive).
    pressure : array_like, any shape
        Gauge pressure, Pa; must exceed -1/1.7e-9 = -5.9e8 Pa.

    Returns
    -------
    ndarray or numpy.float64
        Density, kg/m^3 (at most 1.353 rho0 as p -> infinity).
    """
    rho0 = _positive_array("rho0", rho0)
    p = _no_nan("pressure", pressure)
    if np.any(1.0 + 1.7e-9 * p <= 0.0):
        raise ValueError(
            f"pressure must exceed -5.88e8 Pa for Dowson-Higginson, got {float(np.min(p))!r} Pa"
        )
    return _scalar_out(rho0 * (1.0 + 0.6e-9 * p / (1.0 + 1.7e-9 * p)))


def dowson_higginson_density_derivative(rho0, pressure) -> np.ndarray | np.float64:
    """d rho / d p of Dowson-Higginson, rho0 0.6e-9 / (1 + 1.7e-9 p)^2, kg/m^3/Pa."""
    rho0 = _positive_array("rho0", rho0)
    p = _no_nan("pressure", pressure)
    if np.any(1.0 + 1.7e-9 * p <= 0.0):
        raise ValueError(
            f"pressure must exceed -5.88e8 Pa for Dowson-Higginson, got {float(np.min(p))!r} Pa"
        )
    return _scalar_out(rho0 * 0.6e-9 / (1.0 + 1.7e-9 * p) ** 2)


# ----------------------------------------------------------------------------- the lubricant


@dataclass(frozen=True)
class Lubricant:
    """A lubricant: viscosity as a function of temperature, pressure and shear rate.

    Build it with :meth:`newtonian`, :meth:`vogel` or :meth:`sae_0w20`. The
    viscosity is eta0(T) from the temperature law, times the pressure factor,
    then Cross thinning between r eta(T, p) and that value (see the module
    docstring).

    Parameters
    ----------
    eta0 : float
        Viscosity at the reference state (``temperature``, p = 0, zero shear
        rate), Pa s. Other modules read it as the reference viscosity.
    density : float
        Density at p = 0, kg/m^3.
    temperature : float or None
        Reference (effective) temperature, degC, at which ``eta0`` holds and
        which :meth:`viscosity` uses when called without a temperature.
        Required with the Vogel law; None for a constant-viscosity oil.
    vogel_a, vogel_b, vogel_c : float or None
        Vogel parameters (Pa s, degC, degC), all three or none. None: the
        viscosity does not depend on temperature.
    pressure_law : {"none", "barus", "roelands"}
        Pressure-viscosity law.
    alpha : float or None
        Barus pressure-viscosity coefficient, 1/Pa (with "barus" only).
    roelands_z : float or None
        Roelands index Z, dimensionless (with "roelands" only).
    roelands_p_r : float
        Roelands reference pressure, Pa.
    cross_eta_inf_ratio, cross_K, cross_m : float or None
        Cross shear thinning, all three or none: eta_inf / eta in [0, 1],
        time constant K in s, exponent m (dimensionless). None: Newtonian.
    density_law : {"constant", "dowson_higginson"}
        Density against pressure.

    Raises
    ------
    ValueError
        On a bad value, naming the parameter and its value.
    """

    eta0: float
    density: float = 850.0
    temperature: float | None = None
    vogel_a: float | None = None
    vogel_b: float | None = None
    vogel_c: float | None = None
    pressure_law: str = "none"
    alpha: float | None = None
    roelands_z: float | None = None
    roelands_p_r: float = ROELANDS_P_R
    cross_eta_inf_ratio: float | None = None
    cross_K: float | None = None
    cross_m: float | None = None
    density_law: str = "constant"

    def __post_init__(self) -> None:
        def set_(name: str, value) -> None:  # frozen: normalise the fields in place once
            object.__setattr__(self, name, value)

        set_("eta0", positive("eta0", self.eta0))
        set_("density", positive("density", self.density))
        if self.temperature is not None:
            set_("temperature", finite("temperature", self.temperature))

        vogel_params = (self.vogel_a, self.vogel_b, self.vogel_c)
        if any(v is not None for v in vogel_params):
            if any(v is None for v in vogel_params):
                raise ValueError(
                    "vogel_a, vogel_b and vogel_c must be given together, got "
                    f"{vogel_params!r}"
                )
            if self.temperature is None:
                raise ValueError("a Vogel lubricant needs its reference temperature, got None")
            a = positive("vogel_a", self.vogel_a)
            b = positive("vogel_b", self.vogel_b)
            c = finite("vogel_c", self.vogel_c)
            set_("vogel_a", a)
            set_("vogel_b", b)
            set_("vogel_c", c)
            expected = float(vogel(self.temperature, a, b, c))
            if not math.isclose(self.eta0, expected, rel_tol=1e-9):
                raise ValueError(
                    f"eta0={self.eta0!r} Pa s does not match the Vogel law at temperature="
                    f"{self.temperature!r} degC ({expected!r} Pa s); use Lubricant.vogel(...)"
                )

        choice("pressure_law", self.pressure_law, PRESSURE_LAWS)
        if self.pressure_law == "barus":
            if self.alpha is None:
                raise ValueError("pressure_law='barus' needs alpha (1/Pa), got None")
            set_("alpha", positive("alpha", self.alpha, allow_zero=True))
        elif self.alpha is not None:
            raise ValueError(
                f"alpha={self.alpha!r} is only used with pressure_law='barus', "
                f"got pressure_law={self.pressure_law!r}"
            )
        set_("roelands_p_r", positive("roelands_p_r", self.roelands_p_r))
        if self.pressure_law == "roelands":
            if self.roelands_z is None:
                raise ValueError("pressure_law='roelands' needs roelands_z, got None")
            set_("roelands_z", positive("roelands_z", self.roelands_z))
            if math.log(self.eta0) + _ROELANDS_LN <= 0.0:
                raise ValueError(
                    f"eta0 must exceed 6.31e-5 Pa s for the Roelands law, got {self.eta0!r}"
                )
        elif self.roelands_z is not None:
            raise ValueError(
                f"roelands_z={self.roelands_z!r} is only used with pressure_law='roelands', "
                f"got pressure_law={self.pressure_law!r}"
            )

        cross_params = (self.cross_eta_inf_ratio, self.cross_K, self.cross_m)
        if any(v is not None for v in cross_params):
            if any(v is None for v in cross_params):
                raise ValueError(
                    "cross_eta_inf_ratio, cross_K and cross_m must be given together, got "
                    f"{cross_params!r}"
                )
            ratio = finite("cross_eta_inf_ratio", self.cross_eta_inf_ratio)
            if not 0.0 <= ratio <= 1.0:
                raise ValueError(f"cross_eta_inf_ratio must lie in [0, 1], got {ratio!r}")
            set_("cross_eta_inf_ratio", ratio)
            set_("cross_K", positive("cross_K", self.cross_K))
            set_("cross_m", positive("cross_m", self.cross_m))
        choice("density_law", self.density_law, DENSITY_LAWS)

    # ------------------------------------------------------------------ constructors

    @classmethod
    def newtonian(
        cls,
        viscosity: float,
        density: float = 850.0,
        *,
        pressure_law: str = "none",
        alpha: float | None = None,
        roelands_z: float | None = None,
        density_law: str = "constant",
    ) -> Lubricant:
        """A constant-viscosity (isoviscous in temperature, Newtonian) lubricant.

        Parameters
        ----------
        viscosity : float
            Dynamic viscosity, Pa s.
        density : float
            Density, kg/m^3.
        pressure_law, alpha, roelands_z, density_law
            Optional pressure dependence, as in the class.
        """
        viscosity = float(viscosity)
        if not np.isfinite(viscosity) or viscosity <= 0.0:
            raise ValueError(
                f"viscosity must be a positive finite number in Pa s, got {viscosity!r}"
            )
        return cls(eta0=viscosity, density=density, pressure_law=pressure_law, alpha=alpha,
                   roelands_z=roelands_z, density_law=density_law)

    @classmethod
    def vogel(
        cls,
        a: float,
        b: float,
        c: float,
        temperature: float,
        *,
        density: float = 850.0,
        pressure_law: str = "none",
        alpha: float | None = None,
        roelands_z: float | None = None,
        roelands_p_r: float = ROELANDS_P_R,
        cross_eta_inf_ratio: float | None = None,
        cross_K: float | None = None,
        cross_m: float | None = None,
        density_law: str = "constant",
    ) -> Lubricant:
        """A lubricant whose low-shear viscosity follows the Vogel law.

        Parameters
        ----------
        a, b, c : float
            Vogel parameters: Pa s, degC, degC (see :func:`vogel`).
        temperature : float
            Reference (effective) temperature, degC; ``eta0`` is the Vogel
            viscosity there.
        cross_eta_inf_ratio, cross_K, cross_m, density, density_law
            As in the class.
        pressure_law, alpha, roelands_z, roelands_p_r
            As in the class. With ``pressure_law="roelands"`` and ``alpha``
            given instead of ``roelands_z``, Z is chosen so that the Roelands
            slope at p = 0 and the reference temperature equals alpha.
        """
        eta_ref = float(vogel(finite("temperature", temperature), a, b, c))
        if pressure_law == "roelands" and roelands_z is None and alpha is not None:
            roelands_z = roelands_z_from_alpha(eta_ref, alpha, roelands_p_r)
            alpha = None
        return cls(
            eta0=eta_ref, density=density, temperature=temperature, vogel_a=a, vogel_b=b,
            vogel_c=c, pressure_law=pressure_law, alpha=alpha, roelands_z=roelands_z,
            roelands_p_r=roelands_p_r, cross_eta_inf_ratio=cross_eta_inf_ratio,
            cross_K=cross_K, cross_m=cross_m, density_law=density_law,
        )

    @classmethod
    def sae_0w20(
        cls,
        temperature: float,
        *,
        pressure_law: str = "none",
        shear_thinning: bool = True,
        density_law: str = "constant",
    ) -> Lubricant:
        """A 0W-20-like multigrade engine oil (a documented preset, not a product).

        Data and their status:

        * kinematic viscosity 44.0 mm^2/s at 40 degC and 8.5 mm^2/s at 100
          degC: *assumed*, typical of 0W-20 data sheets; the 100 degC value is
          inside the SAE J300 (2015) band for grade 20, 6.9 to < 9.3 mm^2/s.
        * HTHS viscosity 2.6 mPa s at 150 degC and 1e6 1/s: the SAE J300
          minimum for grade 20 (sourced), taken as this oil's value.
        * density 845 kg/m^3 at 15 degC, falling by 0.065 % per K: *assumed*.
        * Barus alpha = 1.5e-8 1/Pa (at all temperatures): *assumed*.
        * Cross K = 1e-6 s (thinning centred at 1e6 1/s) and m = 1: *assumed*;
          the ratio eta_inf / eta is then fixed by the HTHS value.

        The low-shear viscosity at 150 degC comes from ASTM D341 (:func:`walther`)
        through the 40 and 100 degC points; the Vogel law is fitted through the
        three dynamic viscosities at 40, 100 and 150 degC (:func:`vogel_from_points`).
        Resulting low-shear viscosities: 36.6, 6.79 and 2.95 mPa s at 40,
        100 and 150 degC (the 150 degC kinematic viscosity is 3.82 mm^2/s), and
        eta_inf / eta = 0.765.

        Parameters
        ----------
        temperature : float
            Effective oil temperature, degC (the reference temperature).
        pressure_law : {"none", "barus", "roelands"}
            "barus" uses alpha = 1.5e-8 1/Pa; "roelands" uses the Z with that
            slope at p = 0 and ``temperature``.
        shear_thinning : bool
            Include the Cross thinning fitted to HTHS.
        density_law : {"constant", "dowson_higginson"}
            Density against pressure, as in the class (a lubricant property:
            the film's Reynolds equation does not use it).
        """
        nu40, nu100 = 44.0, 8.5  # mm^2/s (assumed, typical data-sheet values)
        hths = 2.6e-3  # Pa s at 150 degC, 1e6 1/s (SAE J300 grade 20 minimum)
        cross_K, cross_m = 1e-6, 1.0  # assumed

        def rho(t):
            return 845.0 * (1.0 - 6.5e-4 * (t - 15.0))  # assumed

        temps = (40.0, 100.0, 150.0)
        eta = [float(walther(t, nu40, 40.0, nu100, 100.0)) * rho(t) for t in temps]
        a, b, c = vogel_from_points(temps, eta)
        ratio = None
        if shear_thinning:
            # eta(1e6 1/s) = eta_150 [r + (1 - r) / (1 + (K 1e6)^m)] = HTHS
            g = 1.0 / (1.0 + (cross_K * 1e6) ** cross_m)
            ratio = (hths / eta[2] - g) / (1.0 - g)
        alpha = 1.5e-8 if pressure_law in ("barus", "roelands") else None
        return cls.vogel(
            a, b, c, temperature, density=rho(finite("temperature", temperature)),
            pressure_law=pressure_law, alpha=alpha,
            cross_eta_inf_ratio=ratio,
            cross_K=cross_K if shear_thinning else None,
            cross_m=cross_m if shear_thinning else None,
            density_law=density_law,
        )

    def at_temperature(self, temperature: float) -> Lubricant:
        """The same lubricant with a new reference temperature (degC) and its eta0."""
        if self.temperature_law == "constant":
            return dataclasses.replace(self, temperature=finite("temperature", temperature))
        eta_ref = float(vogel(finite("temperature", temperature), self.vogel_a, self.vogel_b,
                              self.vogel_c))
        return dataclasses.replace(self, temperature=temperature, eta0=eta_ref)

    # ------------------------------------------------------------------ evaluation

    @property
    def temperature_law(self) -> str:
        """The temperature law, "vogel" or "constant"."""
        return "constant" if self.vogel_a is None else "vogel"

    @property
    def shear_thinning(self) -> bool:
        """Whether Cross thinning is active."""
        return self.cross_K is not None and self.cross_eta_inf_ratio != 1.0

    def _eta_temperature(self, temperature) -> np.ndarray:
        if temperature is None or self.temperature_law == "constant":
            # A constant-viscosity oil does not depend on temperature (argument ignored).
            return np.asarray(self.eta0)
        return np.asarray(vogel(temperature, self.vogel_a, self.vogel_b, self.vogel_c))

    def _pressure_factor(self, eta_t: np.ndarray, p: np.ndarray):
        """(f, df/dp): the pressure factor eta(T, p) / eta(T, 0) and its derivative."""
        if self.pressure_law == "none":
            return np.ones_like(p), np.zeros_like(p)
        if self.pressure_law == "barus":
            f = np.exp(self.alpha * p)
            return f, self.alpha * f
        z, p_r = self.roelands_z, self.roelands_p_r
        _roelands_check(eta_t, p, p_r)
        s = np.log(eta_t) + _ROELANDS_LN
        f = np.exp(s * ((1.0 + p / p_r) ** z - 1.0))
        return f, f * s * (z / p_r) * (1.0 + p / p_r) ** (z - 1.0)

    def _cross_factor(self, shear_rate: np.ndarray) -> np.ndarray:
        if self.cross_K is None:
            return np.ones_like(shear_rate)
        r = self.cross_eta_inf_ratio
        return r + (1.0 - r) / (1.0 + (self.cross_K * np.abs(shear_rate)) ** self.cross_m)

    def _parts(self, temperature, pressure, shear_rate):
        eta_t = self._eta_temperature(temperature)
        p = _no_nan("pressure", pressure)
        rate = _no_nan("shear_rate", shear_rate)
        f, df = self._pressure_factor(eta_t, p)
        return eta_t, f, df, self._cross_factor(rate)

    def viscosity(self, temperature=None, pressure=0.0, shear_rate=0.0):
        """Dynamic viscosity, Pa s, broadcast over the shapes of the arguments.

        Parameters
        ----------
        temperature : None or array_like
            Temperature, degC. None: the reference temperature (``eta0``).
            Ignored by a lubricant without a temperature law.
        pressure : array_like
            Gauge pressure, Pa (only with a pressure law).
        shear_rate : array_like
            Shear rate, 1/s; its magnitude is used (only with Cross thinning).

        Returns
        -------
        ndarray or numpy.float64
            ``eta0(T) f(p, T) [r + (1 - r) / (1 + (K |gdot|)^m)]``, Pa s; a numpy
            scalar when all arguments are scalars.
        """
        eta_t, f, _, thin = self._parts(temperature, pressure, shear_rate)
        return _scalar_out(np.asarray(eta_t * f * thin, dtype=float))

    def viscosity_derivative_pressure(self, temperature=None, pressure=0.0, shear_rate=0.0):
        """d eta / d p at fixed temperature and shear rate, Pa s / Pa.

        Same arguments and broadcasting as :meth:`viscosity`; zero without a
        pressure law. (The Cross factor does not depend on p: eta_inf scales
        with eta(T, p).)
        """
        eta_t, _, df, thin = self._parts(temperature, pressure, shear_rate)
        return _scalar_out(np.asarray(eta_t * df * thin, dtype=float))

    def viscosity_derivative_shear_rate(self, temperature=None, pressure=0.0, shear_rate=0.0):
        """d eta / d(shear rate) at fixed temperature and pressure, Pa s^2.

        Same arguments and broadcasting as :meth:`viscosity`; zero without shear
        thinning. Of the Cross factor r + (1 - r) / (1 + (K rate)^m):
        -(1 - r) m K (K rate)^(m-1) / (1 + (K rate)^m)^2 (for rate > 0; the sign of a
        negative rate carries through).
        """
        eta_t, f, _, _ = self._parts(temperature, pressure, shear_rate)
        rate = _no_nan("shear_rate", shear_rate)
        if self.cross_K is None:
            return _scalar_out(np.zeros(np.broadcast(eta_t, f, rate).shape))
        r, K, m = self.cross_eta_inf_ratio, self.cross_K, self.cross_m
        x = (K * np.abs(rate)) ** m
        with np.errstate(divide="ignore", invalid="ignore"):
            dx = np.where(rate != 0.0, m * x / np.where(rate != 0.0, rate, 1.0), 0.0)
        return _scalar_out(np.asarray(eta_t * f * (-(1.0 - r) * dx / (1.0 + x) ** 2), dtype=float))

    def density_at(self, pressure=0.0):
        """Density, kg/m^3, at gauge pressure ``pressure`` (Pa), any shape."""
        p = _no_nan("pressure", pressure)
        if self.density_law == "constant":
            return _scalar_out(np.full(p.shape, self.density))
        return dowson_higginson_density(self.density, p)

    def density_derivative_pressure(self, pressure=0.0):
        """d rho / d p, kg/m^3/Pa, any shape (zero for a constant density)."""
        p = _no_nan("pressure", pressure)
        if self.density_law == "constant":
            return _scalar_out(np.zeros(p.shape))
        return dowson_higginson_density_derivative(self.density, p)
