"""Richardson extrapolation (ehdfem.validation.convergence) on sequences of known limit."""

import math

import pytest

from ehdfem.validation.convergence import richardson


@pytest.mark.parametrize("p", [1.0, 2.0, 3.0])
def test_three_levels_recover_order_and_limit(p):
    # f(h) = f* + C h^p exactly: the order and the limit come back to round-off
    f = [3.0 + 0.7 * h ** p for h in (0.4, 0.2, 0.1)]
    est = richardson(f)
    assert est.status == "asymptotic"
    assert est.observed_order == pytest.approx(p, rel=1e-10)
    assert est.extrapolated == pytest.approx(3.0, rel=1e-12)
    assert est.errors[0] == pytest.approx(0.7 * 0.4 ** p, rel=1e-9)
    # GCI = 1.25 |f2 - f1| / (2^p - 1) = 1.25 x the finest level's true error
    assert est.uncertainty == pytest.approx(1.25 * 0.7 * 0.1 ** p, rel=1e-9)


def test_higher_order_terms_give_the_order_approximately():
    # f = 1 + h^2 + h^3: the observed order from h = 0.1, 0.05, 0.025 is 2 + O(h)
    f = [1.0 + h ** 2 + h ** 3 for h in (0.1, 0.05, 0.025)]
    est = richardson(f)
    assert 2.0 < est.observed_order < 2.1
    assert abs(est.extrapolated - 1.0) < abs(f[-1] - 1.0) * 0.1  # ten times better than f2


def test_two_levels_use_the_formal_order():
    f = [2.0 + 0.5 * h ** 2 for h in (0.2, 0.1)]
    est = richardson(f, formal_order=2.0)
    assert est.status == "formal order" and est.order == 2.0 and est.observed_order is None
    assert est.extrapolated == pytest.approx(2.0, rel=1e-12)
    assert est.uncertainty == pytest.approx(3.0 * 0.5 * 0.1 ** 2, rel=1e-9)  # safety 3
    assert math.isnan(richardson(f).extrapolated) and richardson(f).status == "no estimate"


def test_oscillating_and_converged_sequences():
    est = richardson([1.0, 1.2, 1.1])
    assert est.status == "oscillatory" and est.order is None
    assert est.extrapolated == pytest.approx(1.1) and est.uncertainty == pytest.approx(0.1)
    same = richardson([1.0, 1.0 + 1e-15])
    assert same.status == "converged" and same.extrapolated == 1.0 + 1e-15
    # an observed order out of range falls back on the formal one
    est = richardson([1.0, 1.5, 1.501], formal_order=2.0)
    assert est.observed_order > 4 and est.status == "formal order" and est.order == 2.0
    assert est.relative_error(0) == pytest.approx((1.5013333 - 1.0) / 1.5013333, rel=1e-6)


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="at least two levels, got 1"):
        richardson([1.0])
    with pytest.raises(ValueError, match="values must be finite"):
        richardson([1.0, float("nan")])
    with pytest.raises(ValueError, match="ratio must be a finite number > 1, got 1.0"):
        richardson([1.0, 2.0], ratio=1.0)
    with pytest.raises(ValueError, match="formal_order must be a positive number, got -1"):
        richardson([1.0, 2.0], formal_order=-1)
