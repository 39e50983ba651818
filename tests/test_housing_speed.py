"""The coupled film-structure Newton with a housing compliance: vectorised Jacobians and
the modes it solves for (issue 8: running-in with the elastic connecting rod).

The reference Jacobian here is the column-by-column one the coupling used before
(one :func:`ehdfem.film.reynolds.gap_derivative_vector` per unknown, one asperity load per
unknown and structural row); the vectorised one must reproduce it to round-off.
"""

import dataclasses

import numpy as np
import pytest
import scipy.sparse as sp

import ehdfem as ef
from ehdfem.contact import ContactModel
from ehdfem.ehd.instant import BearingFilm, FilmCoupling, ehd_equilibrium
from ehdfem.ehd.load_cycle import LoadCycle, run_load_cycle
from ehdfem.film.reynolds import gap_derivative_vector
from ehdfem.linalg.sparse import FactoredColumns, RowStack, dense
from ehdfem.structure.coupling import ElasticModel, StructureBlock, axial_stations

C = 24e-6


@pytest.fixture(scope="module")
def bearing():
    geom = ef.BearingGeometry(diameter=0.0478, width=0.0172, radial_clearance=C,
                              supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)])
    oil = ef.Lubricant.newtonian(viscosity=0.007)
    mesh = ef.film_mesh(geom, 24, 6, axial_grading=0.6)
    return geom, oil, mesh


def smooth_compliance(mesh, rank, scale=6e-13):
    """A symmetric positive semi-definite compliance of the given rank on the film dofs,
    m/N: smooth circumferential and axial shapes, its full eigen-decomposition (the rest
    of the eigenvalues are round-off, as for a housing seen through few bore nodes)."""
    phi, z = mesh.phi, mesh.z / mesh.width
    shapes = []
    for k in range(rank):
        f = np.cos((k // 2) * phi) if k % 2 == 0 else np.sin((k // 2 + 1) * phi)
        shapes.append(f * (1.0 + (k % 3) * z**2))
    B = np.array(shapes).T
    A = B @ np.diag(1.0 / (1.0 + np.arange(rank))) @ B.T
    lam, V = np.linalg.eigh(A * scale / np.abs(A).max() * mesh.n_dofs)
    return V, lam


def reference_jacobians(cpl, prob, p, s):
    """The coupling's Jacobian blocks column by column (the former implementation)."""
    film, st, blk = cpl.film, cpl.state_of(prob), cpl.struct
    ops, c = film.mesh.ops, cpl.c
    cols_n = list(cpl.dgap_n) + list(blk.shaft_fields_n) + [c * v for v in blk.V.T]
    cols_q = list(cpl.dgap_q) + list(blk.shaft_fields_q) + [c * ops.interpolate(v) for v in blk.V.T]
    m = len(cols_n)
    dR = np.empty((p.size, m))
    for k, (dn, dq) in enumerate(zip(cols_n, cols_q, strict=True)):
        dfq = dq if st.dfilm_q is None else dq * st.dfilm_q
        dfn = dn if st.dfilm_n is None else dn * st.dfilm_n
        avg = st.averaged
        dk = None if avg is None else (avg.dconductance_q[0] * dq, avg.dconductance_q[1] * dq)
        dsh = None if avg is None else (film.u_slide, avg.dshear_q * dq, avg.dshear_n * dn)
        dR[:, k] = gap_derivative_vector(film.mesh, prob, p, s, film.u_sum, st.eta_q, st.gap_q, dfq, dfn,
                                         dconductance=dk, dshear=dsh)
    dQdq = np.zeros((m, m))
    dQdq[2:, 2:] = np.eye(m - 2)
    dx = ops.dx
    for k in range(m):
        d = st.dpc_q * cols_q[k]
        dQdq[:2, k] -= np.array([np.sum(d * n * dx) for n in film.n_q]) / cpl.scale
        fx, fy, fr = ops.load(d * blk.cq), ops.load(d * blk.sq), ops.load(d)
        dQdq[2:, k] += np.concatenate([blk.Cs @ (blk.S @ fx) / c, blk.Cs @ (blk.S @ fy) / c,
                                       -blk.lam * (blk.V.T @ fr) / c])
    dQdp = np.vstack([cpl.f / cpl.scale, dense(blk.Ap)])
    return dR, dQdp, dQdq


class _Previous:
    def __init__(self, content):
        self.film_content_nodal = content


def factored_modes(mesh, V, n_bore=40, seed=5):
    """Modes through a sparse film-from-bore transfer P (n x n_bore, three entries a row):
    (P X, X) with X the least-squares bore coefficients of V, so that P X is exact."""
    rng = np.random.default_rng(seed)
    n = mesh.n_dofs
    rows = np.repeat(np.arange(n), 3)
    P = sp.csr_matrix((rng.random(3 * n), (rows, rng.integers(0, n_bore, 3 * n))), shape=(n, n_bore))
    X = np.linalg.lstsq(P.toarray(), V, rcond=None)[0]
    return P @ X, X, P


@pytest.mark.parametrize("flow_factors,factored", [(False, False), (True, False), (True, True)])
def test_vectorised_jacobians_match_the_column_by_column_ones(bearing, flow_factors, factored):
    """The coupling's Jacobian blocks, built from the generators' products (dense modes, or
    modes kept as the factors P X of a compliance through the bore nodes), against the
    column-by-column reference."""
    geom, oil, mesh = bearing
    n = mesh.n_dofs
    zs, _ = axial_stations(mesh)
    Cs = 1e-10 * np.exp(-np.abs(zs[:, None] - zs[None, :]) / 0.01)  # m/N, a smooth SPD kernel
    V, lam = smooth_compliance(mesh, 10)
    V, lam = V[:, -10:], lam[-10:]
    factors = None
    if factored:
        V, X, P = factored_modes(mesh, V)
        factors = (P, X)
    el = ElasticModel(shaft_compliance=Cs, housing_modes=V, housing_values=lam, housing_factors=factors)
    contact = ContactModel.from_surfaces(0.13e-6, 0.28e-6, 0.05, 1e-3, 210e9, 0.3, 70e9, 0.33,
                                         flow_factors=flow_factors)
    rng = np.random.default_rng(3)
    # a transient film deep in contact at the bottom (eccentricity ratio 1.02), with the
    # structure displaced, a pressure field and a partly cavitated void fraction
    film = BearingFilm(mesh, geom, oil, speed=300.0,
                       previous=_Previous(np.full(n, 1e-13)), dt=1e-4,
                       options=ef.FilmOptions(contact=contact))
    cpl = FilmCoupling(film, (0.0, -1.02 * C), load=(0.0, 2e4), elastic=el)
    q = cpl.q0 + np.concatenate([[0.0, 0.0], 1e-2 * rng.standard_normal(cpl.ms)])
    p = 1e7 * rng.random(n)
    s = np.where(rng.random(n) < 0.3, 0.5 * rng.random(n), 0.0)
    prob = cpl.problem(q, p)
    assert np.abs(cpl.state_of(prob).dpc_q).max() > 1e10  # contact (Pa/m): the asperity blocks count
    dR, dQdp, dQds, dQdq = cpl.jacobians(prob, p, s, q)
    rR, rQdp, rQdq = reference_jacobians(cpl, prob, p, s)
    if factored:  # the products go through the factors (RowStack, FactoredColumns)
        assert isinstance(cpl.struct.Ap, RowStack)
        assert isinstance(cpl.struct.Vc, FactoredColumns)
    # round-off: the sums run in another order (tolerance relative to each block's size)
    np.testing.assert_allclose(dR, rR, rtol=0, atol=1e-11 * np.abs(rR).max())
    np.testing.assert_allclose(dQdp, rQdp, rtol=0, atol=1e-13 * np.abs(rQdp).max())
    np.testing.assert_allclose(dQdq, rQdq, rtol=0, atol=1e-11 * np.abs(rQdq).max())
    assert dQds is None  # the global rows do not depend on the fill fraction
    # the border as products (what the Newton steps on kept Schur factors use): the same
    # matrix, and its products with vectors those of the dense matrix, to round-off
    lazy = cpl.jacobians(prob, p, s, q, lazy=True)[0]
    np.testing.assert_allclose(lazy.toarray(), dR, rtol=0, atol=1e-13 * np.abs(dR).max())
    V = rng.standard_normal((dR.shape[1], 3))
    np.testing.assert_allclose(lazy @ V, dR @ V, rtol=0, atol=1e-12 * np.abs(dR @ V).max())
    np.testing.assert_allclose(lazy @ V[:, 0], dR @ V[:, 0], rtol=0,
                               atol=1e-12 * np.abs(dR @ V[:, 0]).max())
    # dQ/dq with the contact rows as products on the dofs in contact: the same matrix
    lazy_q = cpl.jacobians(prob, p, s, q, lazy=True)[3]
    assert lazy_q.terms  # the contact rows are kept as products here
    np.testing.assert_allclose(lazy_q.toarray(), dQdq, rtol=0, atol=1e-13 * np.abs(dQdq).max())
    np.testing.assert_allclose(lazy_q @ V, dQdq @ V, rtol=0, atol=1e-12 * np.abs(dQdq @ V).max())
    np.testing.assert_allclose(lazy_q @ V[:, 0], dQdq @ V[:, 0], rtol=0,
                               atol=1e-12 * np.abs(dQdq @ V[:, 0]).max())
    # dQ/dp as it is kept (factored rows where the structure has them): the same matrix,
    # its products, and its columns on a subset of the dofs (the Newton's free dofs)
    lazy_p = cpl.jacobians(prob, p, s, q, lazy=True)[1]
    W = rng.standard_normal((n, 2))
    cols = np.arange(0, n, 3)
    np.testing.assert_allclose(dense(lazy_p), dQdp, rtol=0, atol=1e-14 * np.abs(dQdp).max())
    np.testing.assert_allclose(lazy_p @ W, dQdp @ W, rtol=0, atol=1e-13 * np.abs(dQdp @ W).max())
    np.testing.assert_allclose(dense(lazy_p[:, cols]), dQdp[:, cols], rtol=0, atol=1e-14 * np.abs(dQdp).max())


def test_round_off_modes_are_dropped_and_the_answer_is_unchanged(bearing):
    """A compliance of rank 12 on 168 dofs: Newton solves for 12 modes instead of 168, with
    the same answer as with every mode (to the Newton tolerance)."""
    geom, oil, mesh = bearing
    V, lam = smooth_compliance(mesh, 12)
    el = ElasticModel(housing_modes=V, housing_values=lam)
    blk = StructureBlock(mesh, el, C)
    assert blk.n_modes == 12 and blk.n_modes_model == mesh.n_dofs
    contact = ContactModel.from_surfaces(0.13e-6, 0.28e-6, 0.05, 1e-3, 210e9, 0.3, 70e9, 0.33)
    om, W = 3000 * np.pi / 30, (0.0, 40e3)
    fast = ehd_equilibrium(mesh, geom, oil, W, om, el, options=ef.FilmOptions(contact=contact))
    every = dataclasses.replace(el, mode_rtol=-1.0)  # keep every mode
    assert StructureBlock(mesh, every, C).n_modes == mesh.n_dofs
    full = ehd_equilibrium(mesh, geom, oil, W, om, every, options=ef.FilmOptions(contact=contact))
    assert fast.structural_unknowns.shape == full.structural_unknowns.shape == (mesh.n_dofs,)
    dropped = np.setdiff1d(np.arange(mesh.n_dofs), blk.mode_index)
    assert not np.any(fast.structural_unknowns[dropped])
    # the housing deforms by micrometres here (the test is not about a negligible structure)
    assert np.abs(full.displacement).max() > 1e-6
    # Newton tolerance 1e-9 on the scaled residuals: agreement far inside 1e-7
    np.testing.assert_allclose(fast.solution.pressure, full.solution.pressure, rtol=0,
                               atol=1e-7 * full.solution.p_max)
    np.testing.assert_allclose(fast.displacement, full.displacement, rtol=0,
                               atol=1e-7 * np.abs(full.displacement).max())
    np.testing.assert_allclose(fast.eccentricity, full.eccentricity, rtol=0, atol=1e-9 * C)
    np.testing.assert_allclose(fast.structural_unknowns, full.structural_unknowns, rtol=0,
                               atol=1e-7 * np.abs(full.structural_unknowns).max())


def test_structure_block_cache_and_unknown_shapes(bearing):
    geom, oil, mesh = bearing
    V, lam = smooth_compliance(mesh, 6)
    el = ElasticModel(housing_modes=V, housing_values=lam)
    blk = StructureBlock.cached(mesh, el, C)
    assert StructureBlock.cached(mesh, el, C) is blk
    other = ef.film_mesh(geom, 24, 6, axial_grading=0.6)
    assert StructureBlock.cached(other, el, C) is not blk
    y = np.arange(1.0, blk.m + 1)
    full = blk.expand(y)
    assert full.shape == (mesh.n_dofs,) and np.array_equal(blk.reduce(full), y)
    assert np.array_equal(blk.reduce(y), y)
    with pytest.raises(ValueError, match=r"shape \(5,\)"):
        blk.reduce(np.zeros(5))


def test_load_cycle_with_a_housing_compliance_warm_starts_every_step(bearing):
    """Four time steps with the housing: every step's Newton starts from the last and
    converges in a few iterations, and the cycle's structure stays in the full shape."""
    geom, oil, mesh = bearing
    V, lam = smooth_compliance(mesh, 12)
    el = ElasticModel(housing_modes=V, housing_values=lam)
    contact = ContactModel.from_surfaces(0.13e-6, 0.28e-6, 0.05, 1e-3, 210e9, 0.3, 70e9, 0.33)
    cyc = LoadCycle.pulsating(40e3, 4e3, 80.0, 3000 * np.pi / 30)
    res = run_load_cycle(mesh, geom, oil, cyc, n_steps=4, max_cycles=1, require_periodic=False,
                         elastic=el, options=ef.FilmOptions(contact=contact))
    assert np.all(res.newton_iterations[1:] <= 12)  # measured 3 to 6
    assert res.final.extras["structural"].shape == (mesh.n_dofs,)

