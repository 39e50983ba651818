"""The per-call caches and cheaper linear algebra of the film solve (docs/dev/performance_history.md,
"Performance problems found", items 3-5) change no result, and are invalidated when
what they depend on changes."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import ehdfem as ef
from ehdfem.ehd.instant import BearingFilm, force_functionals
from ehdfem.film import mesh as mesh_mod
from ehdfem.film import newton
from ehdfem.film.gap import JournalPosition, bearing_gap, quadrature_trig, rigid_gap
from ehdfem.film.reynolds import assemble, solve_reynolds, upwind_convection_matrix
from ehdfem.linalg import solvers

R_OMEGA = 23.9e-3 * 3000 * 2 * np.pi / 60  # journal surface speed at 3000 rpm, m/s
ETA = 8e-3


def rig(n=(48, 12)):
    geom = ef.BearingGeometry(diameter=47.8e-3, width=17.2e-3, radial_clearance=24e-6,
                              supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)])
    return geom, ef.film_mesh(geom, *n)


class _Gap:
    def __init__(self, g):
        self.nodal, self.quad = g


def _solves():
    geom, fm = rig()
    c = geom.radial_clearance
    g1 = _Gap(bearing_gap(fm, geom, JournalPosition(eccentricity=(0.2 * c, 0.6 * c))))
    g2 = _Gap(bearing_gap(fm, geom, JournalPosition(eccentricity=(0.2 * c, 0.65 * c))))
    bc = {"z0": 0.0, "z1": 0.0}
    out = {cav: solve_reynolds(fm, g1, R_OMEGA, ETA, bc, cavitation=cav)
           for cav in ("jfo", "reynolds", "none")}
    out["transient"] = solve_reynolds(fm, g2, R_OMEGA, ETA, bc, cavitation="jfo", previous=out["jfo"],
                                      dt=1e-4, initial=out["jfo"])
    return out


# (p_max, sum p, |p|_2, sum s) of the solves above, recorded from the code before the
# caches and the symmetric-mode LU (commit c7d1a98), Pa and 1
RECORDED = {
    "jfo": [2480776.097010007, 184671488.7831269, 15831349.451743355, 136.70308451373276],
    "reynolds": [2480792.8488595714, 188546643.7313736, 15851613.312111352, 0.0],
    "none": [2451042.795521146, 8880147.930293012, 21537144.488459818, 0.0],
    "transient": [58355343.88307126, 2922526774.932153, 312500053.0387786, 132.6554224371596],
}


def test_solves_unchanged_against_recorded_values():
    """Same iterates up to round-off: the recorded run agreed to 2e-15; 1e-12 leaves room
    for a different BLAS or SuperLU build, far below the Newton tolerance (1e-10)."""
    for key, sol in _solves().items():
        p, s = sol.pressure, 1.0 - sol.fill_fraction
        pmax, psum, pnorm, ssum = RECORDED[key]
        assert abs(p.max() - pmax) <= 1e-12 * pmax, key
        assert abs(p.sum() - psum) <= 1e-12 * np.abs(p).sum(), key
        assert abs(np.sqrt((p**2).sum()) - pnorm) <= 1e-12 * pnorm, key
        assert abs(s.sum() - ssum) <= 1e-12 * s.size, key


def test_symmetric_mode_lu_matches_colamd_on_k():
    """The linear start (symmetric-mode LU of K_ff) against SuperLU's default COLAMD LU."""
    geom, fm = rig((60, 16))
    film = BearingFilm(fm, geom, ef.Lubricant.newtonian(viscosity=ETA), speed=R_OMEGA / geom.radius)
    prob = film.state(np.array([0.0, 0.8 * geom.radial_clearance])).prob
    free = newton.free_dofs(prob)
    p = newton.linear_pressure(prob, free)
    p_ref = np.zeros_like(p)
    p_ref[prob.dirichlet] = prob.p_dirichlet
    Kff = prob.K[free][:, free]
    p_ref[free] = spla.splu(Kff.tocsc()).solve(-prob.residual(p_ref, np.zeros_like(p))[free])
    assert np.abs(p - p_ref).max() <= 1e-12 * np.abs(p_ref).max()
    nnz = prob.K.nnz
    solvers.factorize(prob.K[free][:, free], symmetric=True)
    assert prob.K.nnz == nnz  # the zeros are dropped on a copy only


def test_symmetric_mode_falls_back_to_colamd(monkeypatch):
    """If the symmetric-mode LU fails (raises, or gives a non-finite x), COLAMD solves."""
    A = sp.csr_matrix(np.array([[4.0, 1.0, 0.0], [1.0, 3.0, 1.0], [0.0, 1.0, 2.0]]))
    b = np.array([1.0, 2.0, 3.0])
    x_ref = np.linalg.solve(A.toarray(), b)
    real = spla.splu
    used = []

    class NaNLU:
        def solve(self, b):
            return np.full_like(b, np.nan)

    for failure in ("raise", "nan"):
        def fake(M, *args, failure=failure, **kwargs):
            symmetric = kwargs.get("options", {}).get("SymmetricMode", False)
            used.append(symmetric)
            if symmetric and failure == "raise":
                raise RuntimeError("Factor is exactly singular")
            if symmetric:
                return NaNLU()
            return real(M, *args, **kwargs)

        monkeypatch.setattr(solvers.spla, "splu", fake)
        used.clear()
        x = solvers.linear_solve(A, b, symmetric=True)
        assert used == [True, False], failure
        assert np.allclose(x, x_ref, rtol=1e-14, atol=0), failure


def test_upwind_matrix_cached_per_speed():
    _, fm = rig()
    a = upwind_convection_matrix(fm, 10.0)
    assert upwind_convection_matrix(fm, 10.0) is a
    b = upwind_convection_matrix(fm, 20.0)
    assert b is not a
    # linear in the speed: a stale matrix would fail this by a factor of 2
    assert abs(b - 2.0 * a).max() <= 1e-14 * abs(b).max()
    # a new BearingFilm at another speed on the same mesh assembles the right one
    geom, _ = rig()
    oil = ef.Lubricant.newtonian(viscosity=ETA)
    e = np.array([0.0, 0.5 * geom.radial_clearance])
    for omega in (100.0, 250.0):
        prob = BearingFilm(fm, geom, oil, speed=omega).state(e).prob
        _, fresh = rig()
        ref = upwind_convection_matrix(fresh, geom.radius * omega)
        assert abs(prob.C_up - ref).max() <= 1e-14 * abs(ref).max()


def _upwind_reference(fm, speed):
    """C - D with D_ij = max(0, C_ij, C_ji) (i != j) and zero row sums, by sparse
    algebra on the matrix and its transpose (the code before the data-array build)."""
    C = fm.ops.convection_x(float(speed))
    C.eliminate_zeros()
    Dm = C.maximum(C.T.tocsr()).maximum(0.0).tocsr()
    Dm.setdiag(0.0)
    Dm.eliminate_zeros()
    Dm = Dm - sp.diags(np.asarray(Dm.sum(axis=1)).ravel())
    return (C - Dm).tocsr()


@pytest.mark.parametrize("case", ["periodic", "graded", "rectangle"])
def test_upwind_matrix_is_the_sparse_algebra_one(case):
    """The upwinded convection built on the P1 pattern's data (the transpose as a
    permutation of it) is the sparse-algebra one: the same pattern, entries equal up
    to the round-off of a row sum (1e-15 of the largest entry), the row sums of C
    (the artificial diffusion D has zero row sums: it conserves), and no positive
    off-diagonal (D_ij >= C_ij: the discrete upwinding's monotonicity)."""
    if case == "periodic":
        fm = rig((30, 7))[1]
    elif case == "graded":
        geom = ef.BearingGeometry(diameter=0.05, width=0.02, radial_clearance=3e-5)
        fm = ef.film_mesh(geom, 24, 8, axial_grading=0.6)
    else:
        fm = ef.rectangle_mesh(0.03, 0.01, 9, 4)
    for speed in (3.0, -2.0):
        fm._cache.upwind_convection.pop(float(speed), None)
        new = upwind_convection_matrix(fm, speed)
        ref = _upwind_reference(fm, speed)
        np.testing.assert_array_equal(new.indptr, ref.indptr)
        np.testing.assert_array_equal(new.indices, ref.indices)
        scale = abs(ref).max()
        assert abs(new - ref).max() <= 1e-15 * scale
        rows_c = np.asarray(fm.ops.convection_x(speed).sum(axis=1)).ravel()
        assert np.abs(np.asarray(new.sum(axis=1)).ravel() - rows_c).max() <= 1e-15 * scale
        off = new - sp.diags(new.diagonal())
        assert off.max() <= 1e-15 * scale


def test_gap_recomputed_for_every_position():
    """The cached cos/sin serve every position, deflection and profile: rigid_gap directly."""
    geom, fm = rig()
    c = geom.radial_clearance
    prof = ef.BearingGeometry(diameter=geom.diameter, width=geom.width, radial_clearance=c,
                              supply=geom.supply,
                              profile=lambda phi, z: 1e-6 * np.cos(2 * phi) * (1 + z / 0.02))

    def defl(z):
        return 1e-6 * (z / 0.01) ** 2, -2e-6 * (z / 0.01) ** 2

    xq, zq = fm.quadrature_points()
    for g in (geom, prof):
        for e, t, w in (((0.1 * c, 0.5 * c), (0.0, 0.0), None), ((-0.3 * c, 0.2 * c), (1e-4, -2e-4), defl),
                        ((0.0, 0.7 * c), (0.0, 0.0), defl)):
            pos = JournalPosition(eccentricity=e, tilt=t)
            gn, gq = bearing_gap(fm, g, pos, deflection=w)
            rn = rigid_gap(g, fm.phi, fm.z, pos, w)
            rq = rigid_gap(g, xq / fm.radius, zq, pos, w)
            assert np.abs(gn - rn).max() <= 1e-15 * c
            assert np.abs(gq - rq).max() <= 1e-15 * c


def test_cached_arrays_are_read_only_and_right():
    geom, fm = rig()
    f2 = force_functionals(fm)
    f4 = force_functionals(fm, moments=True)
    assert f2.shape == (2, fm.n_dofs) and f4.shape == (4, fm.n_dofs)
    assert np.array_equal(f4[:2], f2)
    with pytest.raises(ValueError):
        f2[0, 0] = 1.0
    phi, cq, sq = quadrature_trig(fm)
    xq, _ = fm.quadrature_points()
    assert np.array_equal(phi, xq / fm.radius) and np.array_equal(cq, np.cos(phi))
    with pytest.raises(ValueError):
        cq[0, 0] = 0.0
    # the post-processed force and moment against the force functionals (another path)
    sol = _solves()["jfo"]
    fm_sol = sol.mesh
    F = force_functionals(fm_sol, moments=True) @ sol.pressure
    assert np.allclose(sol.hydrodynamic_force, F[:2], rtol=0, atol=1e-12 * np.abs(F[:2]).max())
    assert np.allclose(sol.moment, F[2:], rtol=0, atol=1e-12 * np.abs(F[:2]).max() * geom.width)


@pytest.mark.parametrize("kind", ["groove", "graded_zone", "hole"])
def test_quadrature_trig_is_the_direct_evaluation(kind, monkeypatch):
    """cos and sin at the quadrature points equal numpy's on every point, to the bit: from
    two cell rows copied on a tensor film mesh (a groove; graded, zone-refined), from all
    points where a hole's nodes moved. A perturbed angle makes the copy's check fail and
    the points are evaluated directly."""
    from ehdfem.film import gap

    if kind == "hole":
        geom, fm = rig((48, 12))
    else:
        geom = ef.BearingGeometry(diameter=0.1, width=0.08, radial_clearance=1e-4,
                                  supply=[ef.SupplyGroove(angle=np.pi, arc_width=np.deg2rad(10),
                                                          axial_length=0.06, pressure=0.0)])
        kw = dict(axial_grading=0.5, circumferential_zone=(0.3, 2.0), circumferential_refinement=2.0) \
            if kind == "graded_zone" else {}
        fm = ef.film_mesh(geom, 60, 11, **kw)
    evaluated = []
    real_cos = np.cos

    def counted(a, *args, **kwargs):
        evaluated.append(np.size(a))
        return real_cos(a, *args, **kwargs)

    monkeypatch.setattr(gap.np, "cos", counted)
    phi, cq, sq = quadrature_trig(fm)
    monkeypatch.undo()
    assert np.array_equal(cq, np.cos(phi)) and np.array_equal(sq, np.sin(phi))
    copied = evaluated[0] < phi.size
    assert copied == (kind != "hole")
    if copied:
        assert evaluated[0] == 4 * phi.shape[1] * fm._cache.grid_lines[0].size  # two rows of both halves
        bent = phi.copy()
        bent[7, 1] += 1e-9
        c2, s2 = gap._cos_sin(fm, bent)
        assert np.array_equal(c2, np.cos(bent)) and np.array_equal(s2, np.sin(bent))


def test_film_mesh_with_hole_builds_one_basis(monkeypatch):
    geom, _ = rig()
    calls = []
    real = mesh_mod.p1_basis

    def counting(*args, **kwargs):
        calls.append(args[0])
        return real(*args, **kwargs)

    monkeypatch.setattr(mesh_mod, "p1_basis", counting)
    fm = ef.film_mesh(geom, 48, 12)
    assert len(calls) == 1
    assert fm.basis.mesh is fm.mesh  # the basis of the mesh with the nodes on the hole
    r = geom.supply[0].diameter / 2
    hole = fm.supply[0].dofs
    dx = (fm.x[hole] - fm.radius * geom.supply[0].angle + fm.length / 2) % fm.length - fm.length / 2
    assert np.any(np.isclose(np.hypot(dx, fm.z[hole] - geom.supply[0].z), r, rtol=1e-12))
    # and the quadrature weights integrate the area of the film
    assert np.isclose(np.asarray(fm.basis.dx).sum(), fm.length * fm.width, rtol=1e-12)


@pytest.mark.parametrize("n", [(8, 1), (9, 4), (12, 5)])
def test_tensor_triangles_come_sorted(n):
    """The tensor mesh's triangles list their vertices in ascending order, as scikit-fem's
    own sort (skipped for them) would: the same mesh, integer for integer, with an odd
    and even number of axial cells (the mirrored diagonals) and a single one."""
    from skfem import MeshTri1

    x = np.linspace(0.0, 0.1, n[0] + 1)
    z = np.linspace(-0.02, 0.02, n[1] + 1) ** 3  # uneven axial spacing
    fast = mesh_mod._tensor_triangles(x, z)
    resorted = MeshTri1(fast.p, fast.t[::-1])  # scikit-fem's sort of reversed vertex lists
    np.testing.assert_array_equal(fast.t, resorted.t)
    assert fast.t.dtype == resorted.t.dtype
    # every cell holds its two triangles, each with positive area (no vertex repeated)
    p, t = fast.p, fast.t
    det = (p[0, t[1]] - p[0, t[0]]) * (p[1, t[2]] - p[1, t[0]]) - \
        (p[0, t[2]] - p[0, t[0]]) * (p[1, t[1]] - p[1, t[0]])
    assert t.shape[1] == 2 * n[0] * n[1] and np.all(np.abs(det) > 0)
    np.testing.assert_allclose(0.5 * np.abs(det).sum(), 0.1 * (z[-1] - z[0]), rtol=1e-13)


def test_lazy_basis_is_the_eager_basis():
    """The film mesh's basis evaluates its shape functions and its dof locations on first
    use only; then it is scikit-fem's basis to the bit (same quadrature, same arrays,
    same assembly)."""
    from skfem import Basis, BilinearForm, ElementTriP1, asm
    from skfem.helpers import dot, grad

    geom, fm = rig()
    lazy = fm.basis
    assert isinstance(lazy, Basis)
    assert "_basis_values" not in lazy.__dict__  # a film solve never needs them
    u = np.cos(fm.mesh.p[0] / fm.radius) * (1.0 + fm.mesh.p[1])
    assert fm.ops.dx.shape == np.shape(lazy.dx)  # the P1 assembly reads only X, W and dx
    ef.solve_film(fm, geom, ef.Lubricant.newtonian(viscosity=ETA), eccentricity=(0.0, 12e-6), speed=300.0)
    assert "_basis_values" not in lazy.__dict__
    assert "_doflocs" not in lazy.__dict__  # nor the global dof locations
    eager = Basis(fm.mesh, ElementTriP1(), intorder=4)
    assert np.array_equal(lazy.X, eager.X) and np.array_equal(lazy.W, eager.W)
    assert np.array_equal(np.asarray(lazy.dx), np.asarray(eager.dx))
    assert np.array_equal(np.asarray(lazy.global_coordinates()), np.asarray(eager.global_coordinates()))
    assert np.array_equal(lazy.doflocs, eager.doflocs)
    for a, b in zip(lazy.basis, eager.basis, strict=True):
        assert np.array_equal(np.asarray(a[0]), np.asarray(b[0]))
        assert np.array_equal(np.asarray(a[0].grad), np.asarray(b[0].grad))
    ui, ue = lazy.interpolate(u), eager.interpolate(u)
    assert np.array_equal(np.asarray(ui), np.asarray(ue))
    assert np.array_equal(np.asarray(ui.grad), np.asarray(ue.grad))

    @BilinearForm
    def laplace(a, b, _):
        return dot(grad(a), grad(b))

    assert (asm(laplace, lazy) != asm(laplace, eager)).nnz == 0


def test_assembly_reuses_nothing_stale_across_gaps():
    """Two gaps on one mesh: K and the void Jacobian follow the gap."""
    geom, fm = rig()
    c = geom.radial_clearance
    for ey in (0.3, 0.6):
        g = _Gap(bearing_gap(fm, geom, JournalPosition(eccentricity=(0.0, ey * c))))
        prob, _, _ = assemble(fm, g, R_OMEGA, ETA, {"z0": 0.0, "z1": 0.0})
        Js = prob.jacobian_s()
        ref = -(prob.C_up @ sp.diags(prob.gap))
        assert abs(Js - ref).max() <= 1e-15 * abs(ref).max()
        _, fresh = rig()
        K = assemble(fresh, g, R_OMEGA, ETA, {"z0": 0.0, "z1": 0.0})[0].K
        assert abs(prob.K - K).max() <= 1e-15 * abs(K).max()


def _p1_pattern_reference(dofs, n):
    """The summed pattern of all 9 entries per triangle and every entry's slot, by a
    COO sum and a search in the sorted keys (the code before the edge-based build)."""
    ne = dofs.shape[1]
    rows = np.broadcast_to(dofs[:, None, :], (3, 3, ne)).ravel()
    cols = np.broadcast_to(dofs[None, :, :], (3, 3, ne)).ravel()
    pattern = sp.csr_matrix((np.ones(rows.size), (rows, cols)), shape=(n, n))
    pattern.sum_duplicates()
    pc = pattern.tocoo()
    return pattern, np.searchsorted(pc.row.astype(np.int64) * n + pc.col,
                                    rows.astype(np.int64) * n + cols)


@pytest.mark.parametrize("case", ["periodic", "rectangle", "repeated_dof"])
def test_p1_pattern_is_the_summed_coo_pattern(case):
    """The edge-based pattern and slots are exactly those of the COO sum (integers: no
    tolerance), on a periodic film, a plain rectangle, and triangles with a repeated
    dof (the general path)."""
    if case == "periodic":
        fm = rig((30, 7))[1]
        dofs, n = fm.ops.dofs, fm.n_dofs
    elif case == "rectangle":
        fm = ef.rectangle_mesh(0.03, 0.01, 9, 4)
        dofs, n = fm.ops.dofs, fm.n_dofs
    else:
        dofs, n = np.array([[0, 1, 2, 3], [1, 1, 3, 4], [2, 0, 4, 4]]), 5
    pattern, slot, transpose = mesh_mod._p1_pattern(dofs, n)
    ref, ref_slot = _p1_pattern_reference(dofs, n)
    assert pattern.has_sorted_indices
    np.testing.assert_array_equal(pattern.indptr, ref.indptr)
    np.testing.assert_array_equal(pattern.indices, ref.indices)
    np.testing.assert_array_equal(pattern.data, 1.0)
    np.testing.assert_array_equal(slot, ref_slot)
    # the transpose map: entry k is (i, j), entry transpose[k] is (j, i)
    rows = np.repeat(np.arange(n), np.diff(pattern.indptr))
    np.testing.assert_array_equal(rows[transpose], pattern.indices)
    np.testing.assert_array_equal(pattern.indices[transpose], rows)
    # summing element matrices through the slots is the COO sum of the entries
    vals = np.random.default_rng(1).normal(size=(3, 3, dofs.shape[1]))
    rows = np.broadcast_to(dofs[:, None, :], vals.shape).ravel()
    cols = np.broadcast_to(dofs[None, :, :], vals.shape).ravel()
    coo = sp.csr_matrix((vals.ravel(), (rows, cols)), shape=(n, n)).toarray()
    summed = np.bincount(slot, weights=vals.ravel(), minlength=pattern.nnz)
    np.testing.assert_allclose(sp.csr_matrix((summed, pattern.indices, pattern.indptr),
                                             shape=(n, n)).toarray(), coo, rtol=0, atol=1e-12)
