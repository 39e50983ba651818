"""The residual compliance of truncated housing modes (docs/structures.md, "Truncated
modes and the residual compliance"): what it restores on a real housing, that the
coupled Newton carries it exactly next to the modes, and its case-file key.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import ehdfem as ef
from ehdfem.cases.schema import CaseError
from ehdfem.ehd.instant import ehd_equilibrium
from ehdfem.structure.compliance import compliance_matrix, residual_compliance
from ehdfem.structure.coupling import ElasticModel, StructureBlock
from ehdfem.structure.housing import STEEL, ElasticMaterial, Support, load_housing

ROOT = Path(__file__).resolve().parents[1]
C = 24e-6
GEOM = ef.BearingGeometry(diameter=47.8e-3, width=17.2e-3, radial_clearance=C)


@pytest.fixture(scope="module")
def rod():
    """The connecting rod (P1, rod_coarse) seen by a graded 48 x 8 film: 441 film dofs, the
    compliance's rank below that (the bore's trace)."""
    mats = {"rod": STEEL, "back": STEEL, "lining": ElasticMaterial(E=70e9, nu=0.33, density=2800)}
    h = load_housing(ROOT / "meshes" / "rod_coarse.msh", mats, supports=(Support("shank_end"),),
                     order=1)
    fm = ef.film_mesh(GEOM, 48, 8, axial_grading=0.6)
    return fm, compliance_matrix(h, fm, use_cache=False)


def _smooth_load(fm):
    """Nodal forces of a smooth film-like pressure, N: a half-cosine around the loaded angle
    (10 MPa peak) times a parabola across the width that vanishes at the edges (as the
    film's does)."""
    zeta = 2 * (fm.z - (fm.z_min + 0.5 * fm.width)) / fm.width
    p = 10e6 * np.maximum(np.cos(fm.phi - np.pi / 2), 0.0) * (1 - zeta**2)
    return p * fm.lumped_mass(), p


def test_lumped_residual_restores_what_the_truncated_modes_miss(rod):
    fm, Cr = rod
    f, p = _smooth_load(fm)
    u = Cr.apply(f)
    A = fm.lumped_mass()
    Mc = StructureBlock(fm, ElasticModel(), C).Mc  # the consistent forces the coupling applies
    fc = Mc @ p
    u_ref = Cr.apply(fc)
    # the lumped and the consistent nodal forces of a smooth load differ at the mesh's
    # second order: 0.34 % of the response measured, 2 % allowed
    assert np.abs(u - u_ref).max() < 0.02 * np.abs(u_ref).max()
    scale = np.abs(u_ref).max()
    errors = {}
    for k in (10, 20, 40, 80):
        low = Cr.low_rank(k)
        modes = low.apply(fc)
        lumped = residual_compliance(Cr, low, "lumped", areas=A)
        diag = residual_compliance(Cr, low, "diagonal")
        errors[k] = tuple(np.abs(v - u_ref).max() / scale
                          for v in (modes, modes + lumped * fc, modes + diag * fc))
    # measured (max error / max displacement; modes, + lumped, + diagonal; the rank is 114):
    # k=10 3.74 %, 2.02 %, 3.25 %; k=20 3.03 %, 1.99 %, 2.60 %; k=40 0.37 %, 0.37 %, 0.59 %;
    # k=80 0.038 %, 0.038 %, 0.14 %.
    for k in (10, 20):
        e_modes, e_lumped, e_diag = errors[k]
        # few modes miss part of the smooth load's response, which the lumped residual
        # (the rows of C - C_k against a uniform pressure) restores in part: at most 3/4 of
        # the modes' error (measured 0.54 and 0.66), and the diagonal less well (0.87, 0.86)
        assert e_modes > 0.02, k  # the truncation matters here (not a vacuous comparison)
        assert e_lumped < 0.75 * e_modes, k
        assert e_lumped < e_diag < e_modes, k
    for k in (40, 80):
        e_modes, e_lumped, e_diag = errors[k]
        # with more modes the uniform load is in their span, the residual's row sums are
        # about zero (clipped at 0): the lumped residual changes the error by under 1 %
        # (measured: 4 digits the same), the diagonal makes it worse (a point compliance
        # against the smooth load counts the local response several times over)
        assert e_lumped < 1.01 * e_modes, k
        assert e_diag > e_modes, k


def test_residual_of_every_mode_is_round_off(rod):
    fm, Cr = rod
    low = Cr.low_rank(Cr.n)
    for kind in ("diagonal", "lumped"):
        r = residual_compliance(Cr, low, kind, areas=fm.lumped_mass())
        # C - V L V^T with every mode: eigen-decomposition round-off, ~n eps of C's scale
        assert np.abs(r).max() < 1e-9 * np.abs(Cr.matrix).max(), kind
    assert residual_compliance(Cr, low, "none") is None
    with pytest.raises(ValueError, match="kind"):
        residual_compliance(Cr, low, "foo")
    with pytest.raises(ValueError, match="areas"):
        residual_compliance(Cr, low, "lumped", areas=-fm.lumped_mass())


def test_newton_carries_the_residual_exactly_next_to_the_modes():
    """Without contact a compliance V L V^T + diag(d) Mc-loaded is the dense compliance
    C_full = V L V^T + diag(d) acting on the consistent forces: the coupled solve with k
    modes + the residual d must give the one with every eigen-mode of C_full (the residual
    enters the sparse Jacobian; a wrong Jacobian would fail to converge or differ)."""
    geom = ef.BearingGeometry(diameter=0.0478, width=0.0172, radial_clearance=C)
    oil = ef.Lubricant.newtonian(viscosity=0.007)
    mesh = ef.film_mesh(geom, 24, 6, axial_grading=0.6)
    n = mesh.n_dofs
    phi, z = mesh.phi, mesh.z / mesh.width
    B = np.array([np.cos(j * phi) * (1 + 0.3 * z**2) for j in range(4)]).T
    lam0 = 4e-13 * np.array([1.0, 0.5, 0.3, 0.2]) * n / np.abs(B).max() ** 2
    V, _ = np.linalg.qr(B)
    d = np.full(n, 2e-9) * (1 + 0.5 * np.cos(phi))  # m/N: a local part of a few um under the film
    el = ElasticModel(housing_modes=V, housing_values=lam0, housing_residual=d)
    w, U = np.linalg.eigh((V * lam0) @ V.T + np.diag(d))
    full = ElasticModel(housing_modes=U, housing_values=np.maximum(w, 0.0), mode_rtol=-1.0)
    om, W = 3000 * np.pi / 30, (0.0, 8e3)
    a = ehd_equilibrium(mesh, geom, oil, W, om, el)
    b = ehd_equilibrium(mesh, geom, oil, W, om, full)
    res = a.displacement - StructureBlock.cached(mesh, el, C).c * (V @ a.structural_unknowns)
    assert np.abs(res).max() > 0.5e-6  # the residual moves the bore by more than 0.5 um
    # Newton tolerance 1e-9 on the scaled residuals: agreement far inside 1e-7
    np.testing.assert_allclose(a.solution.pressure, b.solution.pressure, rtol=0,
                               atol=1e-7 * b.solution.p_max)
    np.testing.assert_allclose(a.displacement, b.displacement, rtol=0,
                               atol=1e-7 * np.abs(b.displacement).max())
    np.testing.assert_allclose(a.eccentricity, b.eccentricity, rtol=0, atol=1e-9 * C)


def test_elastic_model_checks_the_residual():
    V = np.eye(4)[:, :2]
    with pytest.raises(ValueError, match="housing_residual"):
        ElasticModel(housing_modes=V, housing_values=np.ones(2) * 1e-12,
                     housing_residual=-np.ones(4))
    with pytest.raises(ValueError, match="housing_residual"):
        ElasticModel(housing_modes=V, housing_values=np.ones(2) * 1e-12,
                     housing_residual=np.ones(3))


def _housing_case(tmp_path, extra):
    from ehdfem.cases.kinds import load_case

    text = (ROOT / "studies" / "testrig" / "running_in_edge_resolved.toml").read_text()
    text = text.replace('mesh = "../../meshes/rod_edge_060.msh"',
                        f'mesh = "{(ROOT / "meshes" / "rod_edge_060.msh").as_posix()}"')
    text = text.replace("order = 2                   # n_modes omitted: the full compliance",
                        "order = 2\n" + extra)
    path = tmp_path / "case.toml"
    path.write_text(text)
    return load_case(path)


def test_case_key_residual(tmp_path):
    case = _housing_case(tmp_path, 'n_modes = 300\nresidual = "lumped"')
    assert case.sections["housing"].residual == "lumped"
    assert _housing_case(tmp_path, "n_modes = 300").sections["housing"].residual == "none"
    with pytest.raises(CaseError, match="housing.residual") as err:
        _housing_case(tmp_path, 'n_modes = 300\nresidual = "foo"')
    assert "foo" in str(err.value)
    with pytest.raises(CaseError, match="housing.residual"):
        _housing_case(tmp_path, 'residual = "lumped"')  # the full compliance has none


def test_fixed_point_refuses_the_residual():
    geom = ef.BearingGeometry(diameter=0.0478, width=0.0172, radial_clearance=C)
    oil = ef.Lubricant.newtonian(viscosity=0.007)
    mesh = ef.film_mesh(geom, 24, 6)
    V = np.linalg.qr(np.ones((mesh.n_dofs, 1)))[0]
    el = ElasticModel(housing_modes=V, housing_values=np.array([1e-12]),
                      housing_residual=np.full(mesh.n_dofs, 1e-10))
    with pytest.raises(ValueError, match="residual"):
        ehd_equilibrium(mesh, geom, oil, (0.0, 4e3), 300.0, el, method="fixed_point")
