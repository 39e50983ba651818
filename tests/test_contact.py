"""Tests of the Greenwood-Tripp contact model (ehdfem.contact).

Tiers: exact values and identities of F_n; F_n against independent
high-precision quadrature; the pressure and area laws against a hand
calculation and against a direct integration of Hertzian summit pairs;
input validation.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy import integrate

from ehdfem import contact

ORDERS = [0, 0.5, 1, 1.5, 2, 2.5, 3]


def F_quad(n: float, lam: float) -> float:
    """F_n(lam) by adaptive quadrature in t = s - lam (independent of the library).

    The integrand t^n exp(-(t + lam)^2 / 2) is split at t = 1 so that the
    peak (near t = n / lam for large lam, near t = -lam for lam < 0) is
    resolved; beyond t = 40 + |lam| it is below 1e-340.
    """
    def f(t):
        return t**n * math.exp(-0.5 * (t + lam) ** 2)

    upper = 40.0 + abs(lam)
    breaks = sorted({0.0, 1.0, max(-lam, 0.0), upper})
    breaks = [b for b in breaks if b <= upper]
    total = 0.0
    for a, b in zip(breaks[:-1], breaks[1:], strict=True):
        value, _ = integrate.quad(f, a, b, epsabs=0.0, epsrel=1e-12, limit=200)
        total += value
    return total / math.sqrt(2.0 * math.pi)


# ------------------------------------------------------------------- F_n: exact values


def test_F2_at_zero_is_one_half():
    assert contact.greenwood_tripp_F(2, 0.0) == pytest.approx(0.5, rel=1e-12, abs=0.0)


def test_F52_at_zero_closed_form():
    exact = 2.0**0.75 * math.gamma(1.75) / math.sqrt(2.0 * math.pi)
    assert contact.greenwood_tripp_F(2.5, 0.0) == pytest.approx(exact, rel=1e-12, abs=0.0)
    # the Bessel branch is continuous onto the value used at lam = 0
    near = contact.greenwood_tripp_F(2.5, np.array([-1e-12, 1e-12]))
    np.testing.assert_allclose(near, exact, rtol=1e-11, atol=0.0)


@pytest.mark.parametrize("lam", [-4.0, -1.0, 0.0, 0.7, 2.0, 5.0])
def test_integer_orders_match_their_closed_forms(lam):
    # F_0 = Q, F_1 = phi - lam Q, F_2 = (1 + lam^2) Q - lam phi with Q = erfc(lam/sqrt2)/2;
    # rtol 1e-12: the closed forms themselves cancel (by about lam^4 eps for F_2 at lam = 5).
    q = 0.5 * math.erfc(lam / math.sqrt(2.0))
    phi = math.exp(-0.5 * lam * lam) / math.sqrt(2.0 * math.pi)
    expected = {0: q, 1: phi - lam * q, 2: (1.0 + lam * lam) * q - lam * phi}
    for n, value in expected.items():
        assert contact.greenwood_tripp_F(n, lam) == pytest.approx(value, rel=1e-12, abs=0.0)


def test_recurrence_identity():
    # F_{n+1} = n F_{n-1} - lam F_n (integration by parts); checked where it does not
    # cancel badly (lam <= 1), rtol 1e-13 for a few roundings
    lam = np.linspace(-3.0, 1.0, 41)
    for n in (1.5, 2.0, 2.5):
        lhs = contact.greenwood_tripp_F(n + 1.0, lam)
        rhs = n * contact.greenwood_tripp_F(n - 1.0, lam) - lam * contact.greenwood_tripp_F(n, lam)
        np.testing.assert_allclose(lhs, rhs, rtol=1e-13, atol=0.0)


# ------------------------------------------------------------------ F_n: vs quadrature


@pytest.mark.parametrize("n", ORDERS)
def test_F_matches_high_precision_quadrature(n):
    # The grid straddles the switch from upward recurrence to continued fraction at lam = 2.
    # Against 40-digit mpmath values our F_n is within 4e-13 on [-10, 37] (worst just below
    # lam = 2, where the upward recurrence amplifies the rounding of the Bessel start
    # values); quad is asked for 1e-12 and agrees to 4e-13. rtol = 1e-11 leaves room for both.
    lams = np.concatenate([np.linspace(0.0, 6.0, 25), [1.999999, 2.000001], [-3.0, -1.0, -0.25]])
    got = contact.greenwood_tripp_F(n, lams)
    expected = np.array([F_quad(n, lam) for lam in lams])
    np.testing.assert_allclose(got, expected, rtol=1e-11, atol=0.0)


@pytest.mark.parametrize("n", [1.5, 2.5])
def test_F_far_tail_against_quadrature(n):
    # beyond lam = 6 the values are tiny but still exact (continued fraction, log-space scaling)
    lams = np.array([8.0, 12.0, 20.0, 30.0])
    got = contact.greenwood_tripp_F(n, lams)
    expected = np.array([F_quad(n, lam) for lam in lams])
    np.testing.assert_allclose(got, expected, rtol=1e-11, atol=0.0)


@pytest.mark.parametrize("twice_n", [-1, 0, 2, 3, 4, 5, 10])
def test_tail_interpolant_meets_the_continued_fraction(twice_n):
    # On [2, 40) F_{n-1} and F_n come from a piecewise polynomial in log(lam) through the
    # continued fraction's values. Against the continued fraction on 2e4 random points and
    # on every piece's ends: rtol 3e-13 for lam <= 36. Both apply exp(-lam^2/2) last, whose
    # argument carries the rounding eps lam^2/2 (1.4e-13 at lam = 36); the interpolant's
    # own error was 7e-14 (n = 5/2) at the design.
    rng = np.random.default_rng(7)
    ends = np.exp(np.linspace(math.log(2.0), math.log(40.0), contact._TAIL_PIECES + 1))
    lam = np.concatenate([rng.uniform(2.0, 36.0, 20000), ends[ends <= 36.0],
                          np.nextafter(ends[1:-1], 0.0)])
    lam = lam[lam <= 36.0]
    got = contact._tail(twice_n, lam)
    ref = contact._continued_fraction(twice_n, lam)
    for which in (0, 1) if twice_n != -1 else (1,):
        np.testing.assert_allclose(got[which], ref[which], rtol=3e-13, atol=0.0)
    if twice_n == -1:
        assert np.all(np.isnan(got[0]))
    # the public function takes the interpolant on this range
    n = 0.5 * twice_n
    np.testing.assert_allclose(contact.greenwood_tripp_F(n, lam), ref[1], rtol=3e-13, atol=0.0)


def test_F_limits_and_special_inputs():
    lam = np.array([np.inf, 45.0, np.nan, -np.inf, -2e4])
    got = contact.greenwood_tripp_F(2.5, lam)
    assert got[0] == 0.0 and got[1] == 0.0  # underflow: below 1e-300 beyond lam ~ 38.6
    assert np.isnan(got[2])
    assert got[3] == np.inf
    # deep interpenetration: F_n(-mu) = mu^n (1 + n(n-1)/(2 mu^2) + ...)
    mu = 2e4
    assert got[4] == pytest.approx(mu**2.5 * (1.0 + 2.5 * 1.5 / (2.0 * mu * mu)), rel=1e-14)


def test_open_film_shortcut_is_the_recurrence_bit_for_bit():
    # F_0 and F_1 of lam <= -10 (the film's mean gap wherever it is open by 10 sigma or
    # more) are taken as 1 and -lam: exactly what the upward recurrence rounds to there,
    # so no tolerance. A mixed array (both sides of the threshold, NaN, -inf, the deep
    # expansion's range) gives each element's own scalar evaluation, which takes the
    # full path.
    rng = np.random.default_rng(11)
    lam = np.concatenate([rng.uniform(-1e4, -10.0, 20000), rng.uniform(-10.0, -9.0, 20000),
                          [-10.0, np.nextafter(-10.0, 0.0), -1e4]])
    lam = lam[lam <= contact._LAM_OPEN]
    ref = contact._forward(2, lam)
    got = contact._evaluate_pair(2, lam)
    np.testing.assert_array_equal(got[0], ref[0])
    np.testing.assert_array_equal(got[1], ref[1])
    mixed = np.array([-3e4, -1e4, -25.0, -10.0, np.nextafter(-10.0, 0.0), -9.5, -3.0, 0.0,
                      4.0, 39.0, 45.0, *np.linspace(-9.0, -8.0, 41), np.nan, -np.inf, np.inf])
    f0, f1 = contact._evaluate_pair(2, mixed)
    for k, v in enumerate(mixed):
        s0, s1 = contact._evaluate_pair(2, v)
        np.testing.assert_array_equal([f0[k], f1[k]], [s0, s1], err_msg=f"lam = {v!r}")
    assert f0[-2] == 1.0 and f1[-2] == np.inf and f0[-1] == 0.0 and f1[-1] == 0.0


@pytest.mark.parametrize("twice_n", [-1, 0, 1, 3, 5, 10])
def test_array_evaluation_is_each_elements_own(twice_n):
    # An array's F_{n-1}, F_n are its elements' scalar values bit for bit, whichever branches
    # it mixes: all in the continued fraction's tail, all below it (the recurrence), both,
    # the deep expansion, underflow, NaN and the infinities (the vectorised pass has a
    # shortcut for an array in one branch and fills its underflow with the zeros it starts
    # from). No tolerance: every branch is elementwise.
    rng = np.random.default_rng(5)
    tail = rng.uniform(2.0, 40.0, 300)
    low = rng.uniform(-30.0, 2.0, 300)
    special_values = np.array([-np.inf, -2e4, -1e4, 0.0, 1e-31, 2.0, np.nextafter(2.0, 0.0),
                               39.999, 40.0, 45.0, np.inf, np.nan])
    for lam in (tail, low, np.concatenate([tail, low, special_values]), special_values):
        got = contact._evaluate_pair(twice_n, lam)
        for k, v in enumerate(lam):
            one = contact._evaluate_pair(twice_n, v)
            np.testing.assert_array_equal([got[0][k], got[1][k]], [one[0], one[1]],
                                          err_msg=f"2n = {twice_n}, lam = {v!r}")


def test_F_shape_scalar_and_no_mutation():
    gap_like = np.linspace(-1.0, 5.0, 12).reshape(3, 4)
    before = gap_like.copy()
    out = contact.greenwood_tripp_F(2.5, gap_like)
    assert out.shape == (3, 4)
    np.testing.assert_array_equal(gap_like, before)
    scalar = contact.greenwood_tripp_F(1.5, 1.0)
    assert np.ndim(scalar) == 0
    assert float(scalar) == pytest.approx(float(contact.greenwood_tripp_F(1.5, [1.0])[0]), rel=0)


def test_F_is_positive_and_decreasing():
    lam = np.linspace(-5.0, 10.0, 301)
    for n in ORDERS:
        f = contact.greenwood_tripp_F(n, lam)
        assert np.all(f > 0.0)
        assert np.all(np.diff(f) < 0.0)


@pytest.mark.parametrize("n", [0.3, -1, 10.5, float("nan"), "two"])
def test_F_rejects_unsupported_orders(n):
    with pytest.raises(ValueError, match="n must"):
        contact.greenwood_tripp_F(n, 1.0)


# ------------------------------------------------------------------- derivative


@pytest.mark.parametrize("n", [0, 1, 1.5, 2, 2.5])
def test_derivative_identity_by_finite_differences(n):
    # dF_n/dlam = -n F_{n-1}; central differences with step 1e-5 have truncation error
    # about 1e-10 F''' and rounding about 1e-11 F / |F'|: rtol 1e-7 covers both
    lam = np.linspace(-2.0, 5.0, 29)
    step = 1e-5
    fd = (contact.greenwood_tripp_F(n, lam + step) - contact.greenwood_tripp_F(n, lam - step)) / (
        2.0 * step
    )
    exact = contact.greenwood_tripp_F_derivative(n, lam)
    np.testing.assert_allclose(exact, fd, rtol=1e-7, atol=0.0)


def test_derivative_needs_non_negative_order():
    with pytest.raises(ValueError, match="n >= 0"):
        contact.greenwood_tripp_F_derivative(-0.5, 1.0)


# ------------------------------------------------------------- the popular power fit


def test_power_fit_of_F52_is_about_11_percent_low_at_zero_gap():
    # F_5/2 ~ 4.4086e-5 (4 - lam)^6.804 (a common fit) is 10.7 % low at lam = 0 and
    # 74 % low at lam = 3 (docs/contact.md); we pin both.
    def fit(lam):
        return 4.4086e-5 * (4.0 - lam) ** 6.804

    shortfall_0 = 1.0 - fit(0.0) / contact.greenwood_tripp_F(2.5, 0.0)
    assert 0.10 < shortfall_0 < 0.12
    shortfall_3 = 1.0 - fit(3.0) / contact.greenwood_tripp_F(2.5, 3.0)
    assert 0.73 < shortfall_3 < 0.75


# ------------------------------------------------------------------ roughness, modulus


def test_from_surfaces_combines_rms():
    r = contact.Roughness.from_surfaces(0.13e-6, 0.28e-6, eta_beta_sigma=0.05, sigma_over_beta=1e-3)
    assert r.sigma == pytest.approx(math.sqrt(0.13e-6**2 + 0.28e-6**2), rel=1e-15)
    assert r.summit_radius == pytest.approx(r.sigma / 1e-3, rel=1e-15)
    assert r.summit_density * r.summit_radius * r.sigma == pytest.approx(0.05, rel=1e-14)
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.sigma = 1.0  # type: ignore[misc]


def test_composite_modulus_convention():
    # 1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2; steel on steel: 210e9 / (2 * 0.91) = 115.38 GPa
    e_star = contact.Roughness.composite_modulus(210e9, 0.3, 210e9, 0.3)
    assert e_star == pytest.approx(210e9 / (2.0 * (1.0 - 0.09)), rel=1e-14)
    assert contact.composite_modulus(210e9, 0.3, 70e9, 0.33) == pytest.approx(
        1.0 / ((1 - 0.09) / 210e9 + (1 - 0.33**2) / 70e9), rel=1e-14
    )


def test_hand_calculation_steel_on_steel_at_gap_equal_sigma():
    sigma1, sigma2 = 0.13e-6, 0.28e-6
    roughness = contact.Roughness.from_surfaces(sigma1, sigma2, eta_beta_sigma=0.05,
                                                sigma_over_beta=1e-3)
    e_star = contact.composite_modulus(210e9, 0.3, 210e9, 0.3)

    # by hand
    sigma = math.sqrt(0.13e-6**2 + 0.28e-6**2)  # 0.30871e-6 m
    E_star = 1.0 / (0.91 / 210e9 + 0.91 / 210e9)  # 115.3846e9 Pa
    K = 16.0 * math.sqrt(2.0) * math.pi / 15.0 * 0.05**2 * math.sqrt(1e-3)  # 3.7464e-4
    F52_at_1 = 0.0805623355708114694  # F_5/2(1), 30-digit mpmath value (pcfu)
    p_hand = K * E_star * F52_at_1  # about 3.48 MPa

    assert contact.greenwood_tripp_K(roughness) == pytest.approx(K, rel=1e-14)
    assert contact.greenwood_tripp_F(2.5, 1.0) == pytest.approx(F52_at_1, rel=1e-14)
    p = contact.asperity_pressure(np.array([sigma]), roughness, e_star)
    np.testing.assert_allclose(p, p_hand, rtol=1e-13)
    assert 3.4e6 < p_hand < 3.6e6
    # with E' = 2 E* (the other convention) the same prefactor doubles the pressure
    p_wrong = contact.asperity_pressure(sigma, roughness, 2.0 * e_star)
    assert p_wrong == pytest.approx(2.0 * p_hand, rel=1e-13)


def test_prefactor_from_hertzian_summit_pairs():
    # First principles: summits of radius beta on both surfaces, density eta each, summed
    # heights Gaussian with the combined sigma; a pair with overlap w at lateral offset r
    # has approach delta = w - r^2 / (4 beta) and Hertz force (4/3) E* sqrt(beta/2) delta^1.5
    # and contact area pi (beta/2) delta. Integrating over r and the heights must give
    # K E* F_5/2 and pi^2 (eta beta sigma)^2 F_2.
    sigma, ebs, sob = 1.0, 0.05, 1e-3  # sigma = 1 (units of sigma)
    roughness = contact.Roughness(sigma=sigma, eta_beta_sigma=ebs, sigma_over_beta=sob)
    beta = sigma / sob
    eta = ebs / (beta * sigma)
    lam = 0.8

    def per_overlap(w):  # integral over the pair offsets, closed in r by quad
        def force(r):
            return 2 * math.pi * r * 4 / 3 * math.sqrt(beta / 2) * (w - r * r / (4 * beta)) ** 1.5

        def area(r):
            return 2 * math.pi * r * math.pi * beta / 2 * (w - r * r / (4 * beta))

        r_max = math.sqrt(4 * beta * w)
        f, _ = integrate.quad(force, 0.0, r_max, epsabs=0.0, epsrel=1e-12)
        a, _ = integrate.quad(area, 0.0, r_max, epsabs=0.0, epsrel=1e-12)
        return np.array([f, a])

    def weight(s):
        return math.exp(-0.5 * s * s) / math.sqrt(2.0 * math.pi)

    total = np.zeros(2)
    for a, b in [(lam, lam + 1.0), (lam + 1.0, 40.0)]:
        for i in range(2):
            value, _ = integrate.quad(lambda s, i=i: per_overlap(s - lam)[i] * weight(s), a, b,
                                      epsabs=0.0, epsrel=1e-10)
            total[i] += value
    pressure_over_E = eta**2 * total[0]
    area_ratio = eta**2 * total[1]
    assert contact.asperity_pressure(lam * sigma, roughness, 1.0) == pytest.approx(
        pressure_over_E, rel=1e-8)
    assert contact.contact_area_ratio(lam * sigma, roughness) == pytest.approx(area_ratio, rel=1e-8)


def test_contact_area_ratio_formula():
    r = contact.Roughness(sigma=0.3e-6, eta_beta_sigma=0.05, sigma_over_beta=1e-3)
    gap = np.array([[0.0, 0.3e-6], [0.6e-6, 1.2e-6]])
    expected = math.pi**2 * 0.05**2 * contact.greenwood_tripp_F(2, gap / 0.3e-6)
    np.testing.assert_allclose(contact.contact_area_ratio(gap, r), expected, rtol=1e-15)
    assert contact.contact_area_ratio(0.0, r) == pytest.approx(math.pi**2 * 0.05**2 / 2, rel=1e-14)


def test_asperity_pressure_derivative_by_finite_differences():
    r = contact.Roughness(sigma=0.3e-6, eta_beta_sigma=0.05, sigma_over_beta=1e-3)
    e_star = 115e9
    gap = np.linspace(-0.3e-6, 1.5e-6, 19).reshape(19, 1) * np.ones((1, 3))
    step = 1e-4 * r.sigma
    fd = (contact.asperity_pressure(gap + step, r, e_star)
          - contact.asperity_pressure(gap - step, r, e_star)) / (2 * step)
    dp = contact.asperity_pressure_derivative(gap, r, e_star)
    assert dp.shape == gap.shape
    assert np.all(dp < 0.0)
    # step 1e-4 sigma: truncation ~1e-9 relative; F's own error (< 4e-13) divided by the
    # step gives < 1e-8
    np.testing.assert_allclose(dp, fd, rtol=1e-7, atol=0.0)


def test_pressure_and_derivative_is_one_pass_of_the_two():
    # ContactModel.pressure_and_derivative (F_{3/2} and F_{5/2} from one recurrence or
    # continued fraction) against asperity_pressure and its derivative evaluated apart, on
    # every branch: deep interpenetration, the recurrence (lam < 2), both continued-
    # fraction bands (edge at 4.5), the underflow (lam >= 40) and NaN. rtol 1e-14: F_{3/2}
    # now comes from the chain aimed at F_{5/2} instead of its own, a few roundings apart;
    # the derivative is compared down to 1e-280, below which F_{3/2} is subnormal (at
    # lam > 35) and loses its last digits in either chain.
    model = contact.ContactModel.from_surfaces(0.13e-6, 0.28e-6, 0.05, 1e-3, 210e9, 0.3, 70e9, 0.33)
    sig = model.roughness.sigma
    lam = np.concatenate([[-2e4, -5.0, -0.3, 0.0, 1e-31, 1.0, 1.999999, 2.0, 3.0, 4.499999, 4.5,
                           4.500001, 10.0, 39.9, 40.0, 60.0, np.nan],
                          np.linspace(-1.0, 45.0, 301)]).reshape(2, -1)
    pc, dpc = model.pressure_and_derivative(lam * sig)
    assert pc.shape == lam.shape and dpc.shape == lam.shape
    np.testing.assert_allclose(pc, model.pressure(lam * sig), rtol=1e-14, atol=0.0)
    np.testing.assert_allclose(dpc, model.pressure_derivative(lam * sig), rtol=1e-14, atol=1e-280)
    assert np.isnan(pc[0, 16]) and np.isnan(dpc[0, 16])
    # the module function behind the method: the same arrays
    fpc, fdpc = contact.asperity_pressure_and_derivative(lam * sig, model.roughness, model.modulus)
    np.testing.assert_array_equal(fpc, pc)
    np.testing.assert_array_equal(fdpc, dpc)
    # the film gap's F_1 and F_0 from one pass: the same numbers as the two calls
    h, dh = model.film_gap(lam * sig)
    np.testing.assert_allclose(h, sig * (contact.greenwood_tripp_F(1, -lam) + 1e-6), rtol=1e-15)
    np.testing.assert_allclose(dh, contact.greenwood_tripp_F(0, -lam), rtol=1e-15)


@pytest.mark.parametrize("n", [1.5, 2.5, 3])
def test_F_across_the_continued_fraction_band_edge(n):
    # the continued fraction runs in two bands with their own depths (edge lam = 4.5):
    # both sides against quadrature (rtol 1e-11 as above), and the two sides of the edge
    # continuous to the function's own slope (F changes by |F'| 1e-6 across the gap)
    lams = np.array([4.4, 4.499999, 4.5, 4.500001, 4.6])
    got = contact.greenwood_tripp_F(n, lams)
    np.testing.assert_allclose(got, [F_quad(n, x) for x in lams], rtol=1e-11, atol=0.0)
    slope = n * contact.greenwood_tripp_F(n - 1, 4.5)
    assert abs(got[1] - got[3]) == pytest.approx(2e-6 * slope, rel=1e-4)


# -------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"sigma": -1e-6, "eta_beta_sigma": 0.05, "sigma_over_beta": 1e-3}, "sigma"),
        ({"sigma": 0.0, "eta_beta_sigma": 0.05, "sigma_over_beta": 1e-3}, "sigma"),
        ({"sigma": 1e-6, "eta_beta_sigma": math.nan, "sigma_over_beta": 1e-3}, "eta_beta_sigma"),
        ({"sigma": 1e-6, "eta_beta_sigma": 0.05, "sigma_over_beta": -2.0}, "sigma_over_beta"),
    ],
)
def test_roughness_rejects_bad_values_naming_them(kwargs, name):
    with pytest.raises(ValueError, match=name) as info:
        contact.Roughness(**kwargs)
    assert repr(kwargs[name]) in str(info.value)


def test_from_surfaces_and_modulus_reject_bad_values():
    with pytest.raises(ValueError, match=r"sigma2.*-0\.28"):
        contact.Roughness.from_surfaces(0.13e-6, -0.28, 0.05, 1e-3)
    with pytest.raises(ValueError, match=r"E1.*0"):
        contact.composite_modulus(0.0, 0.3, 210e9, 0.3)
    with pytest.raises(ValueError, match=r"nu2.*0\.7"):
        contact.composite_modulus(210e9, 0.3, 210e9, 0.7)
    with pytest.raises(ValueError, match=r"nu1.*nan"):
        contact.composite_modulus(210e9, float("nan"), 210e9, 0.3)
    r = contact.Roughness(sigma=0.3e-6, eta_beta_sigma=0.05, sigma_over_beta=1e-3)
    with pytest.raises(ValueError, match=r"modulus.*nan"):
        contact.asperity_pressure(0.0, r, float("nan"))
    with pytest.raises(ValueError, match=r"modulus.*-1"):
        contact.asperity_pressure_derivative(0.0, r, -1.0)
