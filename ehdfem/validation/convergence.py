"""Discretisation error estimates from a refinement sequence: Richardson extrapolation.

A quantity computed at resolutions h, h / r, h / r^2 (r the refinement ratio: twice
the intervals, half the time step, half the wear increment) behaves, once the
resolution is in the asymptotic range, as f(h) = f* + C h^p. Three levels give the
observed order p, the extrapolated value f* and each level's error estimate; two
levels give them with an assumed (formal) order. Roache's grid convergence index
(GCI, safety factor 1.25 with three levels and an observed order, 3 otherwise) turns
the finest level's estimate into an uncertainty band. docs/running_in_convergence.md
uses it for the running-in outcome.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

__all__ = ["RichardsonEstimate", "richardson"]

#: observed orders outside this range are not trusted: the estimate then uses the formal order
ORDER_RANGE = (0.5, 4.0)


@dataclass(frozen=True)
class RichardsonEstimate:
    """The outcome of :func:`richardson`.

    Attributes
    ----------
    values : tuple of float
        The values, coarsest first.
    order : float or None
        The order used: the observed one (three levels, monotone, within
        :data:`ORDER_RANGE`) or the formal one; None when no estimate is possible.
    observed_order : float or None
        From the three finest levels; None with two levels or where the differences
        change sign or vanish.
    extrapolated : float
        f*, the estimate of the converged value (the finest value where ``status`` is
        ``"converged"``; NaN where no estimate is possible).
    errors : tuple of float
        Each level's estimated error, value - extrapolated.
    uncertainty : float
        The GCI of the finest level in units of the quantity (the absolute difference
        of the two finest x safety / (r^p - 1)).
    status : str
        ``"asymptotic"`` (observed order used), ``"formal order"`` (two levels, or an
        observed order out of range), ``"oscillatory"`` (the differences change sign:
        the band is the spread of the three finest values), ``"converged"`` (the finest
        two agree to round-off).
    """

    values: tuple
    order: float | None
    observed_order: float | None
    extrapolated: float
    errors: tuple
    uncertainty: float
    status: str

    def relative_error(self, level: int = 0) -> float:
        """abs(error / extrapolated) of a level (0: the coarsest); NaN if f* is 0 or unknown."""
        f = self.extrapolated
        if not math.isfinite(f) or f == 0.0:
            return math.nan
        return abs(self.errors[level] / f)


def richardson(values: Sequence[float], ratio: float = 2.0, formal_order: float | None = None,
               *, rtol: float = 1e-12) -> RichardsonEstimate:
    """Richardson extrapolation of a refinement sequence.

    Parameters
    ----------
    values : sequence of float
        The quantity at two or more resolutions, coarsest first, each refined by
        ``ratio`` from the previous; the three finest are used.
    ratio : float
        The refinement ratio r > 1 between consecutive levels.
    formal_order : float, optional
        The scheme's order, used with two levels or when the observed one is out of
        :data:`ORDER_RANGE`; without it such a sequence gets no estimate (NaN).
    rtol : float
        The finest two values agreeing to this (relative) make the status "converged".

    Returns
    -------
    RichardsonEstimate
    """
    f = tuple(float(v) for v in values)
    if len(f) < 2:
        raise ValueError(f"values needs at least two levels, got {len(f)}")
    if not all(math.isfinite(v) for v in f):
        raise ValueError(f"values must be finite, got {f!r}")
    if not (math.isfinite(ratio) and ratio > 1.0):
        raise ValueError(f"ratio must be a finite number > 1, got {ratio!r}")
    if formal_order is not None and not (math.isfinite(formal_order) and formal_order > 0):
        raise ValueError(f"formal_order must be a positive number, got {formal_order!r}")
    scale = max(abs(v) for v in f) or 1.0
    d_fine = f[-1] - f[-2]
    if abs(d_fine) <= rtol * scale:
        return RichardsonEstimate(f, formal_order, None, f[-1], tuple(v - f[-1] for v in f),
                                  0.0, "converged")
    observed = None
    if len(f) >= 3:
        d_coarse = f[-2] - f[-3]
        if d_coarse != 0.0 and d_fine / d_coarse > 0.0:
            observed = math.log(d_coarse / d_fine) / math.log(ratio)
        elif d_coarse != 0.0:  # the differences change sign: no asymptotic behaviour
            lo, hi = min(f[-3:]), max(f[-3:])
            mid = 0.5 * (lo + hi)
            return RichardsonEstimate(f, None, None, mid, tuple(v - mid for v in f),
                                      0.5 * (hi - lo), "oscillatory")
    if observed is not None and ORDER_RANGE[0] <= observed <= ORDER_RANGE[1]:
        p, status, safety = observed, "asymptotic", 1.25
    elif formal_order is not None:
        p, status, safety = formal_order, "formal order", 3.0
    else:
        return RichardsonEstimate(f, None, observed, math.nan, tuple(math.nan for _ in f),
                                  math.nan, "no estimate")
    f_star = f[-1] + d_fine / (ratio ** p - 1.0)
    return RichardsonEstimate(f, p, observed, f_star, tuple(v - f_star for v in f),
                              safety * abs(d_fine) / (ratio ** p - 1.0), status)
