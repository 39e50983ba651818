"""Tests of the lubricant laws (ehdfem.lubricant).

Tiers: each law against a hand calculation written out in the test; the
fits reproduce their data; limits (Cross plateaus, Roelands slope at p = 0);
derivatives against finite differences; the combined Lubricant; the 0W-20
preset against the data it is built from; bad input.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from ehdfem import lubricant as lub
from ehdfem.lubricant import Lubricant

# ------------------------------------------------------------------- Vogel


def test_vogel_hand_value():
    # a = 7e-5 Pa s, b = 1000 degC, c = 120 degC at 80 degC: 7e-5 exp(1000 / 200) = 10.39 mPa s
    expected = 7e-5 * math.exp(1000.0 / (80.0 + 120.0))
    assert lub.vogel(80.0, 7e-5, 1000.0, 120.0) == pytest.approx(expected, rel=1e-15)
    t = np.array([[20.0, 40.0], [100.0, 150.0]])
    np.testing.assert_allclose(lub.vogel(t, 7e-5, 1000.0, 120.0),
                               7e-5 * np.exp(1000.0 / (t + 120.0)), rtol=1e-15)


def test_vogel_from_points_reproduces_its_points_and_parameters():
    temps = [40.0, 100.0, 150.0]
    true = (7e-5, 1000.0, 120.0)
    etas = [7e-5 * math.exp(1000.0 / (t + 120.0)) for t in temps]
    a, b, c = lub.vogel_from_points(temps, etas)
    # exact algebra; a few roundings through logs: rtol 1e-10
    np.testing.assert_allclose((a, b, c), true, rtol=1e-10)
    np.testing.assert_allclose(lub.vogel(np.array(temps), a, b, c), etas, rtol=1e-12)
    # arbitrary data (order of the points does not matter)
    temps2, etas2 = [100.0, 25.0, 60.0], [0.0075, 0.09, 0.025]
    a2, b2, c2 = lub.vogel_from_points(temps2, etas2)
    np.testing.assert_allclose(lub.vogel(np.array(temps2), a2, b2, c2), etas2, rtol=1e-12)


@pytest.mark.parametrize(
    ("temps", "etas", "match"),
    [
        ([40.0, 100.0], [0.04, 0.008], "3 values"),
        ([40.0, 40.0, 100.0], [0.04, 0.03, 0.008], "distinct"),
        ([40.0, 100.0, 150.0], [0.04, 0.05, 0.003], "decrease"),
        ([40.0, 100.0, 150.0], [0.04, -0.008, 0.003], r"viscosities\[1\]"),
        # ln(eta) linear in T: c would be infinite
        ([0.0, 50.0, 100.0], [math.exp(-1.0), math.exp(-2.0), math.exp(-3.0)], "linear"),
        # ln(eta) concave in T: no Vogel curve
        ([0.0, 50.0, 100.0], [math.exp(-1.0), math.exp(-1.5), math.exp(-3.0)], "no Vogel"),
    ],
)
def test_vogel_from_points_rejects_bad_data(temps, etas, match):
    with pytest.raises(ValueError, match=match):
        lub.vogel_from_points(temps, etas)


# ------------------------------------------------------------------- Walther


def test_walther_reproduces_its_two_points():
    # returns m^2/s from inputs in mm^2/s
    assert lub.walther(40.0, 44.0, 40.0, 8.5, 100.0) == pytest.approx(44.0e-6, rel=1e-12)
    assert lub.walther(100.0, 44.0, 40.0, 8.5, 100.0) == pytest.approx(8.5e-6, rel=1e-12)
    # also at low viscosity, where the ASTM correction terms matter
    assert lub.walther(100.0, 10.0, 40.0, 0.9, 100.0) == pytest.approx(0.9e-6, rel=1e-12)


def test_walther_hand_value_at_150C():
    # log10 log10(nu + 0.7) = A - B log10(T + 273.15); the ASTM low-viscosity term
    # exp(-1.47 - 1.84 nu - 0.51 nu^2) is below 1e-20 at 8.5 and 44 mm^2/s but 1.2e-7 mm^2/s
    # at 150 degC (3.8 mm^2/s), so it is kept there.
    y1 = math.log10(math.log10(44.0 + 0.7))
    y2 = math.log10(math.log10(8.5 + 0.7))
    x1, x2 = math.log10(313.15), math.log10(373.15)
    B = (y1 - y2) / (x2 - x1)
    A = y1 + B * x1
    Z = 10.0 ** (10.0 ** (A - B * math.log10(423.15)))
    # one fixed-point step of nu + 0.7 + exp(-1.47 - 1.84 nu - 0.51 nu^2) = Z
    nu = Z - 0.7 - math.exp(-1.47 - 1.84 * (Z - 0.7) - 0.51 * (Z - 0.7) ** 2)
    assert lub.walther(150.0, 44.0, 40.0, 8.5, 100.0) == pytest.approx(nu * 1e-6, rel=1e-12)
    assert 3.7e-6 < nu * 1e-6 < 3.9e-6


# -------------------------------------------------------------- Barus, Roelands


def test_barus_hand_value_and_derivative():
    assert lub.barus(0.01, 1.5e-8, 1e8) == pytest.approx(0.01 * math.exp(1.5), rel=1e-15)
    p = np.linspace(0.0, 2e8, 5)
    np.testing.assert_allclose(lub.barus_derivative(0.01, 1.5e-8, p),
                               1.5e-8 * 0.01 * np.exp(1.5e-8 * p), rtol=1e-15)


def test_roelands_hand_value():
    eta0, p, z, p_r = 0.01, 1e8, 0.6, 1.96e8
    expected = eta0 * math.exp((math.log(eta0) + 9.67) * ((1.0 + p / p_r) ** z - 1.0))
    assert lub.roelands(eta0, p, z=z, p_r=p_r) == pytest.approx(expected, rel=1e-14)
    assert lub.roelands(eta0, 0.0, z=z) == pytest.approx(eta0, rel=1e-15)


def test_roelands_slope_at_zero_pressure_is_alpha_star():
    eta0, z, p_r = 0.0068, 0.63, 1.96e8
    alpha_star = (math.log(eta0) + 9.67) * z / p_r  # about 1.54e-8 1/Pa
    assert lub.roelands_alpha_star(eta0, z, p_r) == pytest.approx(alpha_star, rel=1e-15)
    assert lub.roelands_derivative(eta0, 0.0, z, p_r) == pytest.approx(alpha_star * eta0, rel=1e-14)
    # d ln eta / dp by central differences, step 1e3 Pa: truncation ~(1e3/p_r)^2 ~ 3e-11
    h = 1e3
    slope = (math.log(lub.roelands(eta0, h, z, p_r)) - math.log(lub.roelands(eta0, -h, z, p_r))) / (
        2 * h)
    assert slope == pytest.approx(alpha_star, rel=1e-8)
    # and the Z that matches a Barus alpha has that slope
    z_match = lub.roelands_z_from_alpha(eta0, 1.5e-8, p_r)
    assert lub.roelands_alpha_star(eta0, z_match, p_r) == pytest.approx(1.5e-8, rel=1e-14)


def test_roelands_derivative_by_finite_differences():
    p = np.linspace(0.0, 3e8, 7)
    h = 1e2
    fd = (lub.roelands(0.01, p + h) - lub.roelands(0.01, p - h)) / (2 * h)
    # step 100 Pa: truncation ~(h/p_r)^2, rounding ~1e-16 eta / (h eta') ~ 1e-10
    np.testing.assert_allclose(lub.roelands_derivative(0.01, p), fd, rtol=1e-7)


# ------------------------------------------------------------------- Cross


def test_cross_hand_value_and_limits():
    eta0, eta_inf, K, m = 0.01, 0.004, 1e-6, 0.8
    expected = 0.004 + 0.006 / (1.0 + (1e-6 * 2e6) ** 0.8)  # 0.004 + 0.006 / (1 + 2^0.8)
    assert lub.cross(eta0, eta_inf, K, m, 2e6) == pytest.approx(expected, rel=1e-15)
    assert lub.cross(eta0, eta_inf, K, m, 0.0) == eta0
    assert lub.cross(eta0, eta_inf, K, m, np.inf) == eta_inf
    assert lub.cross(eta0, eta_inf, K, m, 1e30) == pytest.approx(eta_inf, rel=1e-12)
    # only the magnitude of the shear rate counts
    assert lub.cross(eta0, eta_inf, K, m, -2e6) == pytest.approx(expected, rel=1e-15)
    # half-way between the plateaus at gdot = 1/K
    assert lub.cross(eta0, eta_inf, K, m, 1.0 / K) == pytest.approx(0.007, rel=1e-14)


# ------------------------------------------------------------------- density


def test_dowson_higginson_hand_value_and_derivative():
    assert lub.dowson_higginson_density(850.0, 1e8) == pytest.approx(
        850.0 * (1.0 + 0.06 / 1.17), rel=1e-15)
    assert lub.dowson_higginson_density(850.0, 1e15) == pytest.approx(850.0 * (1 + 0.6 / 1.7),
                                                                      rel=1e-5)
    p = np.linspace(0.0, 5e8, 6)
    h = 1e2
    rho = lub.dowson_higginson_density
    fd = (rho(850.0, p + h) - rho(850.0, p - h)) / (2 * h)
    # rounding: 1e-16 * 850 / (h * 5e-7) ~ 2e-9
    np.testing.assert_allclose(lub.dowson_higginson_density_derivative(850.0, p), fd, rtol=1e-6)


# ------------------------------------------------------------------- Lubricant


def test_newtonian_keeps_the_stub_interface():
    oil = Lubricant.newtonian(0.02)
    assert oil.eta0 == 0.02
    assert oil.density == 850.0
    assert oil.pressure_law == "none"
    assert oil.viscosity() == 0.02
    assert np.ndim(oil.viscosity()) == 0
    eta = oil.viscosity(temperature=80.0, pressure=np.zeros((3, 4)), shear_rate=np.ones(4))
    assert eta.shape == (3, 4)
    np.testing.assert_array_equal(eta, 0.02)
    np.testing.assert_array_equal(oil.viscosity_derivative_pressure(pressure=np.ones(5)), 0.0)
    assert oil.density_at(np.ones(3)).shape == (3,)
    with pytest.raises(dataclasses.FrozenInstanceError):
        oil.eta0 = 1.0  # type: ignore[misc]


def test_combined_law_hand_value():
    # Vogel x Barus x Cross, written out
    a, b, c = 7e-5, 1000.0, 120.0
    alpha, r, K, m = 1.5e-8, 0.75, 1e-6, 1.0
    oil = Lubricant.vogel(a, b, c, temperature=100.0, pressure_law="barus", alpha=alpha,
                          cross_eta_inf_ratio=r, cross_K=K, cross_m=m)
    assert oil.eta0 == pytest.approx(a * math.exp(b / 220.0), rel=1e-15)
    T, p, gdot = 80.0, 5e7, 3e5
    eta_T = a * math.exp(b / (T + c))
    expected = eta_T * math.exp(alpha * p) * (r + (1 - r) / (1 + (K * gdot) ** m))
    assert oil.viscosity(temperature=T, pressure=p, shear_rate=gdot) == pytest.approx(expected,
                                                                                      rel=1e-14)
    # temperature None means the reference temperature
    assert oil.viscosity() == pytest.approx(oil.eta0, rel=1e-15)
    # and the derivative
    assert oil.viscosity_derivative_pressure(temperature=T, pressure=p, shear_rate=gdot) == (
        pytest.approx(alpha * expected, rel=1e-14))


@pytest.mark.parametrize("law", ["barus", "roelands"])
def test_viscosity_derivative_pressure_by_finite_differences(law):
    kwargs = {"alpha": 1.8e-8} if law == "barus" else {"roelands_z": 0.65}
    oil = Lubricant.vogel(7e-5, 1000.0, 120.0, temperature=90.0, pressure_law=law,
                          cross_eta_inf_ratio=0.7, cross_K=2e-6, cross_m=0.9, **kwargs)
    p = np.linspace(0.0, 2e8, 9).reshape(3, 3)
    gdot = np.array([0.0, 1e5, 1e7])
    h = 1e2
    for T in (None, 60.0):
        fd = (oil.viscosity(T, p + h, gdot) - oil.viscosity(T, p - h, gdot)) / (2 * h)
        d = oil.viscosity_derivative_pressure(T, p, gdot)
        assert d.shape == (3, 3)
        # step 100 Pa: rounding ~1e-16 / (h alpha) ~ 1e-10, truncation ~(h alpha)^2
        np.testing.assert_allclose(d, fd, rtol=1e-7)


def test_roelands_lubricant_from_alpha_matches_barus_slope():
    oil = Lubricant.vogel(7e-5, 1000.0, 120.0, temperature=100.0, pressure_law="roelands",
                          alpha=1.5e-8)
    assert oil.alpha is None and oil.roelands_z is not None
    assert oil.viscosity_derivative_pressure(pressure=0.0) == pytest.approx(1.5e-8 * oil.eta0,
                                                                            rel=1e-13)


def test_at_temperature_and_density_law():
    oil = Lubricant.vogel(7e-5, 1000.0, 120.0, temperature=100.0, density_law="dowson_higginson",
                          density=860.0)
    hot = oil.at_temperature(130.0)
    assert hot.eta0 == pytest.approx(7e-5 * math.exp(1000.0 / 250.0), rel=1e-15)
    assert hot.viscosity() == pytest.approx(oil.viscosity(temperature=130.0), rel=1e-15)
    assert oil.density_at(1e8) == pytest.approx(860.0 * (1.0 + 0.06 / 1.17), rel=1e-15)
    assert oil.density_at() == pytest.approx(860.0, rel=1e-15)


def test_inputs_are_not_mutated():
    oil = Lubricant.sae_0w20(temperature=100.0, pressure_law="barus")
    p = np.linspace(0.0, 1e8, 6)
    g = np.linspace(-1e6, 1e6, 6)
    p0, g0 = p.copy(), g.copy()
    oil.viscosity(temperature=None, pressure=p, shear_rate=g)
    oil.viscosity_derivative_pressure(pressure=p, shear_rate=g)
    np.testing.assert_array_equal(p, p0)
    np.testing.assert_array_equal(g, g0)


# ------------------------------------------------------------------- 0W-20 preset


def test_sae_0w20_reproduces_its_data():
    oil = Lubricant.sae_0w20(temperature=100.0)

    def rho(t):  # the preset's (assumed) density law
        return 845.0 * (1.0 - 6.5e-4 * (t - 15.0))

    # low-shear kinematic viscosities 44 and 8.5 mm^2/s at 40 and 100 degC (Vogel fit
    # through Walther points: exact at the fit points up to rounding)
    for T, nu in ((40.0, 44.0e-6), (100.0, 8.5e-6)):
        assert oil.viscosity(temperature=T) / rho(T) == pytest.approx(nu, rel=1e-10)
    # SAE J300 grade 20: 6.9 <= nu100 < 9.3 mm^2/s; HTHS >= 2.6 mPa s at 150 degC, 1e6 1/s
    assert 2.6e-3 == pytest.approx(oil.viscosity(temperature=150.0, shear_rate=1e6), rel=1e-10)
    assert oil.viscosity(temperature=150.0) > 2.6e-3  # low-shear is above HTHS
    assert oil.density == pytest.approx(rho(100.0), rel=1e-15)
    assert oil.pressure_law == "none"
    assert 0.0 < oil.cross_eta_inf_ratio < 1.0
    barus_oil = Lubricant.sae_0w20(temperature=100.0, pressure_law="barus")
    assert barus_oil.alpha == 1.5e-8
    newtonian = Lubricant.sae_0w20(temperature=100.0, shear_thinning=False)
    assert newtonian.viscosity(shear_rate=1e7) == newtonian.eta0


# ------------------------------------------------------------------- bad input


def test_unknown_pressure_law_is_named():
    with pytest.raises(ValueError, match=r"pressure_law.*'frobnicate'"):
        Lubricant.newtonian(0.01, pressure_law="frobnicate")
    with pytest.raises(ValueError, match=r"density_law.*'ideal_gas'"):
        Lubricant.newtonian(0.01, density_law="ideal_gas")


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: Lubricant.newtonian(-0.01), r"viscosity.*-0\.01"),
        (lambda: Lubricant.newtonian(float("nan")), r"viscosity.*nan"),
        (lambda: Lubricant(eta0=0.01, density=-850.0), r"density.*-850"),
        (lambda: Lubricant(eta0=float("nan")), r"eta0.*nan"),
        (lambda: Lubricant.vogel(-7e-5, 1000.0, 120.0, temperature=90.0), r"\ba\b.*-7e-05"),
        (lambda: Lubricant.vogel(7e-5, 1000.0, 120.0, temperature=-130.0), r"temperature.*-130"),
        (lambda: Lubricant.newtonian(0.01, pressure_law="barus"), "needs alpha"),
        (lambda: Lubricant.newtonian(0.01, alpha=1e-8), "only used with pressure_law='barus'"),
        (lambda: Lubricant.newtonian(0.01, pressure_law="barus", alpha=-1e-8), r"alpha.*-1e-08"),
        (lambda: Lubricant.newtonian(0.01, pressure_law="roelands"), "needs roelands_z"),
        (lambda: Lubricant.newtonian(1e-5, pressure_law="roelands", roelands_z=0.6), "6.31e-5"),
        (lambda: Lubricant(eta0=0.01, cross_K=1e-6), "given together"),
        (lambda: Lubricant(eta0=0.01, cross_eta_inf_ratio=1.5, cross_K=1e-6, cross_m=1.0),
         r"cross_eta_inf_ratio.*1\.5"),
        (lambda: Lubricant(eta0=0.01, cross_eta_inf_ratio=0.5, cross_K=1e-6, cross_m=0.0),
         r"cross_m.*0\.0"),
        (lambda: Lubricant(eta0=0.02, temperature=100.0, vogel_a=7e-5, vogel_b=1000.0,
                           vogel_c=120.0), "does not match the Vogel law"),
        (lambda: Lubricant(eta0=0.02, vogel_a=7e-5, vogel_b=1000.0, vogel_c=120.0),
         "reference temperature"),
    ],
)
def test_bad_lubricant_parameters_raise_with_names(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_bad_arguments_of_the_laws_raise_with_names():
    oil = Lubricant.vogel(7e-5, 1000.0, 120.0, temperature=90.0, pressure_law="roelands",
                          roelands_z=0.6)
    with pytest.raises(ValueError, match="pressure"):
        oil.viscosity(pressure=np.array([0.0, np.nan]))
    with pytest.raises(ValueError, match="shear_rate"):
        oil.viscosity(shear_rate=np.nan)
    with pytest.raises(ValueError, match=r"temperature.*-150"):
        oil.viscosity(temperature=-150.0)
    with pytest.raises(ValueError, match=r"pressure.*-300000000"):
        oil.viscosity(pressure=-3e8)  # below -p_r
    with pytest.raises(ValueError, match=r"nu1.*-44"):
        lub.walther(60.0, -44.0, 40.0, 8.5, 100.0)
    with pytest.raises(ValueError, match="T1 and T2 must differ"):
        lub.walther(60.0, 44.0, 40.0, 8.5, 40.0)
    with pytest.raises(ValueError, match=r"alpha.*-1"):
        lub.barus(0.01, -1.0, 0.0)
    with pytest.raises(ValueError, match=r"eta0"):
        lub.roelands(1e-6, 1e8)
    with pytest.raises(ValueError, match=r"eta_inf must not exceed eta0"):
        lub.cross(0.01, 0.02, 1e-6, 1.0, 1e5)
    with pytest.raises(ValueError, match=r"\bK\b.*0"):
        lub.cross(0.01, 0.005, 0.0, 1.0, 1e5)
    with pytest.raises(ValueError, match=r"rho0"):
        lub.dowson_higginson_density(-1.0, 0.0)
    with pytest.raises(ValueError, match=r"\bc\b.*nan"):
        lub.vogel(50.0, 7e-5, 1000.0, float("nan"))


def test_sae_0w20_roelands_and_density_law_of_the_rig_cases():
    """The rig's oil: Roelands with the slope of alpha = 1.5e-8 1/Pa at 100 degC, and
    Dowson-Higginson density (a property of the oil; the film does not use it)."""
    oil = Lubricant.sae_0w20(temperature=100.0, pressure_law="roelands",
                             density_law="dowson_higginson")
    assert oil.density_law == "dowson_higginson"
    # Z = alpha p_r / (ln eta0 + 9.67) with eta0 = 6.79 mPa s
    assert oil.roelands_z == pytest.approx(1.5e-8 * 1.96e8 / (math.log(oil.eta0) + 9.67),
                                           rel=1e-12)
    assert oil.roelands_z == pytest.approx(0.629, abs=5e-4)  # as the case files state
    # d ln eta / dp at p = 0 is alpha (analytic derivative: rounding only)
    d = float(oil.viscosity_derivative_pressure(pressure=0.0)) / float(oil.viscosity())
    assert d == pytest.approx(1.5e-8, rel=1e-12)
    # 12 % and 16 % denser at 300 and 500 MPa (docs/lubricant.md)
    rho = oil.density_at(np.array([0.0, 3e8, 5e8])) / oil.density
    np.testing.assert_allclose(rho, [1.0, 1.1192053, 1.1621622], rtol=1e-7)
    assert Lubricant.sae_0w20(temperature=100.0).density_law == "constant"


def test_shear_rate_derivative_matches_central_differences():
    """d eta / d(rate) of the Cross factor at fixed T and p (the gap Jacobian's
    shear-thinning term), against central differences."""
    oil = Lubricant.sae_0w20(100.0, pressure_law="roelands")
    rate = np.array([1e4, 1e5, 1e6, 1e7])
    h = 1e-5 * rate
    fd = (oil.viscosity(pressure=2e8, shear_rate=rate + h)
          - oil.viscosity(pressure=2e8, shear_rate=rate - h)) / (2 * h)
    # central differences at a relative step 1e-5: truncation ~ 1e-10 relative
    np.testing.assert_allclose(oil.viscosity_derivative_shear_rate(pressure=2e8, shear_rate=rate), fd,
                               rtol=1e-7)
    newtonian = Lubricant.newtonian(0.01)
    assert np.all(newtonian.viscosity_derivative_shear_rate(shear_rate=rate) == 0.0)
