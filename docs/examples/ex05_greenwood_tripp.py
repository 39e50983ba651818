"""Greenwood-Tripp contact: the integrals F_5/2 and F_2, and the asperity pressure curve.

The Greenwood-Tripp (1970) model of two rough surfaces with Gaussian summit
heights gives the nominal asperity pressure and the real contact area as

    p_c(h) = K E* F_5/2(h / sigma),   K = (16 sqrt(2) pi / 15) (eta beta sigma)^2 sqrt(sigma / beta),
    A_c / A = pi^2 (eta beta sigma)^2 F_2(h / sigma),
    F_n(lam) = 1/sqrt(2 pi) int_lam^inf (s - lam)^n exp(-s^2 / 2) ds.

References, all exact:

- ``F_n`` against the defining integral, by adaptive quadrature
  (``scipy.integrate.quad``, relative tolerance 1e-13) at lam = 0, 0.5, ..., 4;
- ``F_n(0) = 2^((n - 1)/2) Gamma((n + 1)/2) / sqrt(2 pi)``: 1/2 for n = 2 and
  0.616634... for n = 5/2;
- ``F_2(lam) = (1 + lam^2) Q(lam) - lam phi(lam)`` with the standard normal
  tail Q and density phi;
- the pressure at h = sigma for the test rig's surfaces (sigma = 0.13 um and
  0.28 um, eta beta sigma = 0.05, sigma/beta = 1e-3, steel on steel,
  E* = 115.4 GPa) by hand: K E* F_5/2(1) = 3.48 MPa.

It also shows how far off the popular power fit F_5/2 ~ 4.4086e-5 (4 - lam)^6.804
is: 11 % low at contact (lam = 0), 74 % low at lam = 3.

Tolerances: 1e-9 relative for F_n (ehdfem's F_n is good to about 1e-12; the
quadrature to about 1e-13); 1e-12 for the closed forms and the hand
calculation (only round-off).
"""

import math

import numpy as np
from scipy import integrate, special

from ehdfem import contact


def F_quadrature(n, lam):
    """F_n(lam) by adaptive quadrature of its defining integral."""
    value, _ = integrate.quad(lambda s: (s - lam) ** n * math.exp(-0.5 * s * s), lam, np.inf,
                              epsabs=0.0, epsrel=1e-13, limit=200)
    return value / math.sqrt(2.0 * math.pi)


lam = np.arange(0.0, 4.01, 0.5)
F52 = contact.greenwood_tripp_F(2.5, lam)
F2 = contact.greenwood_tripp_F(2, lam)
F52_quad = np.array([F_quadrature(2.5, x) for x in lam])
F2_quad = np.array([F_quadrature(2, x) for x in lam])
F52_error = float(np.max(np.abs(F52 / F52_quad - 1.0)))
F2_error = float(np.max(np.abs(F2 / F2_quad - 1.0)))

# closed forms
F52_at_zero = 2**0.75 * special.gamma(1.75) / math.sqrt(2.0 * math.pi)  # 0.61663...
Q = 0.5 * special.erfc(lam / math.sqrt(2.0))
pdf = np.exp(-0.5 * lam**2) / math.sqrt(2.0 * math.pi)
F2_closed = (1.0 + lam**2) * Q - lam * pdf

# the popular power fit, and how far below the exact values it lies
fit_shortfall_0 = 1.0 - 4.4086e-5 * 4.0**6.804 / float(contact.greenwood_tripp_F(2.5, 0.0))
fit_shortfall_3 = 1.0 - 4.4086e-5 * 1.0**6.804 / float(contact.greenwood_tripp_F(2.5, 3.0))

# asperity pressure against the gap for the test rig's surfaces
roughness = contact.Roughness.from_surfaces(0.13e-6, 0.28e-6, eta_beta_sigma=0.05,
                                            sigma_over_beta=1e-3)
E_star = contact.composite_modulus(210e9, 0.3, 210e9, 0.3)  # 1/E* = sum (1 - nu^2)/E, Pa
gap = roughness.sigma * lam  # m
p_c = contact.asperity_pressure(gap, roughness, E_star)  # Pa
area_ratio = contact.contact_area_ratio(gap, roughness)  # -
K_hand = 16.0 * math.sqrt(2.0) * math.pi / 15.0 * 0.05**2 * math.sqrt(1e-3)
p_c_at_sigma_hand = K_hand * (210e9 / (2 * 0.91)) * F_quadrature(2.5, 1.0)  # about 3.48 MPa

# exact integrals (quadrature good to ~1e-13, ehdfem's F_n to ~1e-12)
assert F52_error < 1e-9 and F2_error < 1e-9, (F52_error, F2_error)
# closed forms: round-off only
assert abs(F2[0] - 0.5) < 1e-12
assert abs(F52[0] / F52_at_zero - 1.0) < 1e-12
assert np.allclose(F2, F2_closed, rtol=1e-12, atol=0.0)
# the power fit: 10.7 % and 74 % low (three digits of the fit's constants)
assert 0.10 < fit_shortfall_0 < 0.12 and 0.73 < fit_shortfall_3 < 0.75
# hand calculation at gap = sigma (round-off only)
assert abs(p_c[2] / p_c_at_sigma_hand - 1.0) < 1e-12 and 3.4e6 < p_c[2] < 3.6e6
# the pressure falls strictly with the gap
assert np.all(np.diff(p_c) < 0.0)


def visualize():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.semilogy(lam, p_c / 1e6, "o-", label="Greenwood-Tripp")
    ax.semilogy(lam, contact.greenwood_tripp_K(roughness) * E_star * 4.4086e-5 * (4 - lam) ** 6.804 / 1e6,
                "--", label="power fit")
    ax.set_xlabel("gap / sigma")
    ax.set_ylabel("asperity pressure, MPa")
    ax.legend()
    fig.savefig("ex05_greenwood_tripp.png", dpi=120)


if __name__ == "__main__":
    print(" lam     F_5/2          F_2            p_c (MPa)   A_c/A")
    for row in zip(lam, F52, F2, p_c / 1e6, area_ratio, strict=True):
        print(" {:3.1f}  {:.6e}  {:.6e}  {:10.4g}  {:.3e}".format(*row))
    print(f"max relative error against quadrature: F_5/2 {F52_error:.1e}, F_2 {F2_error:.1e}")
    print(f"power fit of F_5/2: {100 * fit_shortfall_0:.1f} % low at lam = 0, "
          f"{100 * fit_shortfall_3:.1f} % low at lam = 3")
    visualize()
