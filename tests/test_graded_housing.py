"""The axially graded rod meshes (meshes/make_meshes.py, ``axial_grading``).

gmsh is not a test dependency: the committed meshes are read with meshio and
checked against the layer heights the script states; a slow test shows the
family's global compliance converged and its bore-edge compliance resolved
monotonically by the graded layers.
"""

from __future__ import annotations

import sys
from pathlib import Path

import meshio
import numpy as np
import pytest
from numpy.testing import assert_allclose

import ehdfem as ef
from ehdfem.structure.compliance import compliance_matrix
from ehdfem.structure.housing import STEEL, ElasticMaterial, Support, load_housing

MESHES = Path(__file__).resolve().parents[1] / "meshes"
R_I, WIDTH = 23.9e-3, 17.2e-3
GEOM = ef.BearingGeometry(diameter=2 * R_I, width=WIDTH, radial_clearance=24e-6)
FAMILY = ("rod_graded_3", "rod_graded_6", "rod_graded_12")
GRADED = (*FAMILY, "rod_graded_6_fine")
MATERIALS = {"rod": STEEL, "back": STEEL, "lining": ElasticMaterial(E=70e9, nu=0.33, density=2800)}


@pytest.fixture(scope="module")
def make_meshes():
    sys.path.insert(0, str(MESHES))
    try:
        import make_meshes  # stdlib only at import: gmsh is imported when a mesh is made
    finally:
        sys.path.remove(str(MESHES))
    return make_meshes


@pytest.mark.parametrize("name", GRADED)
def test_graded_mesh_has_its_groups_and_stated_layers(name, make_meshes):
    family, params = make_meshes.MESHES[name]
    assert family == "rod" and params["axial_grading"] == 0.6
    m = meshio.read(MESHES / f"{name}.msh")
    assert set(m.field_data) == {"bore", "shank_end", "lining", "back", "rod"}
    # every vertex on one of the n + 1 layer planes the script states (extrusion: exact
    # to the 17-digit ASCII coordinates)
    z = np.unique(np.round(m.points[:, 2], 12))
    expected = -WIDTH / 2 + WIDTH * np.array([0.0, *make_meshes.axial_layers(params["n_axial"],
                                                                            0.6)])
    assert_allclose(z, expected, rtol=0, atol=1e-12)
    h = np.diff(z)
    n = params["n_axial"]
    # graded: symmetric, growing from each edge to the middle, the edge layer thinner than
    # the uniform B / n (the sine's slope vanishes at the edges: s' = 1 - g there)
    assert_allclose(h, h[::-1], rtol=1e-9)
    assert np.all(np.diff(h[: (n + 1) // 2]) > 0)
    assert h[0] < WIDTH / n


def test_axial_layers_without_grading_are_equal_and_bad_input_is_named(make_meshes):
    assert_allclose(make_meshes.axial_layers(4), [0.25, 0.5, 0.75, 1.0], rtol=1e-15)
    # nested: the boundaries of n layers are among those of 2 n at the same grading
    coarse, fine = make_meshes.axial_layers(3, 0.6), make_meshes.axial_layers(6, 0.6)
    assert_allclose(coarse, fine[1::2], rtol=1e-14)
    with pytest.raises(ValueError, match="axial_grading"):
        make_meshes.axial_layers(3, 1.0)
    with pytest.raises(ValueError, match="n_axial"):
        make_meshes.axial_layers(0, 0.5)


def _responses(name):
    """On the quick case's film (96 x 24, grading 0.6): the mid-plane deflection at phi = 90 deg
    under a smooth half-cosine pressure of 10 MPa peak there, and the edge deflection under a
    film-resolved edge patch (10 MPa, raised cosine over 30 deg, falling linearly to 0 over the
    outer 1 mm of the width at z = -B/2), m."""
    h = load_housing(MESHES / f"{name}.msh", MATERIALS, supports=(Support("shank_end"),), order=2)
    fm = ef.film_mesh(GEOM, 96, 24, axial_grading=0.6)
    C = compliance_matrix(h, fm, use_cache=False)
    r = _study().responses(C, fm)
    return r["smooth_mid"], r["patch_edge"], r["point_edge"]


def _study():
    """studies/housing_convergence/run.py, whose probe loads these responses are (loaded by
    path under its own name: other studies have a run.py too)."""
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "studies" / "housing_convergence" / "run.py"
    spec = importlib.util.spec_from_file_location("housing_convergence_study", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
def test_family_converges_globally_and_resolves_the_edge_compliance():
    # 8 min measured beside other work: three P2 compliances on the 96 x 24 film (the
    # largest 86 325 dofs)
    mid, edge, point = np.array([_responses(n) for n in FAMILY]).T
    # the global compliance is mesh-converged already on the coarsest: the mid-plane
    # deflection under a smooth load agrees to 1.5 % (measured spread 0.9 % over the family,
    # 2.867-2.893 um; rod_coarse and rod_fine lie inside it)
    assert np.ptp(mid) <= 0.015 * mid.mean()
    # the local compliance of the bore edge under a film-resolved edge load is resolved by
    # the graded layers: each doubling softens the edge, by less each time (measured 0.152,
    # 0.194, 0.218 um: observed order 0.8, not yet asymptotic)
    assert edge[0] < edge[1] < edge[2]
    assert edge[2] - edge[1] < edge[1] - edge[0]
    # a point force on a film node has no mesh limit (a concentrated force on a continuum):
    # its compliance grows with each doubling (measured x 1.73, x 1.55), which is why the
    # film's nodal forces, applied as point forces, make the finest housings' bore wavy
    assert point[1] > 1.3 * point[0] and point[2] > 1.3 * point[1]


EDGE_FAMILY = {"rod_edge_060": 0.6e-3, "rod_edge_030": 0.3e-3, "rod_edge_015": 0.15e-3}


@pytest.mark.parametrize("first", [0.6e-3, 0.3e-3, 0.15e-3, 1e-3, 5e-3])
def test_edge_layers_start_at_the_edge_layer_sum_to_the_width_and_grow(first, make_meshes):
    cum = np.array(make_meshes.edge_layers(first))
    h = np.diff([0.0, *cum]) * WIDTH
    assert cum[-1] == 1.0
    assert_allclose(h.sum(), WIDTH, rtol=1e-14)
    # the first layer at each edge is the one asked for (to rounding)
    assert_allclose([h[0], h[-1]], first, rtol=1e-12)
    assert_allclose(h, h[::-1], rtol=1e-9, atol=1e-15)
    half = h[: (len(h) + 1) // 2]
    assert np.all(np.diff(half) >= -1e-15)  # never thinner towards the middle
    # the graded layers grow by the ratio exactly; none beyond the largest layer asked for
    # except the middle (never thinner than the last graded layer: at most its ratio-fold)
    ratio = make_meshes.EDGE_RATIO
    graded = half[np.isclose(half, first * ratio ** np.arange(len(half)), rtol=1e-12)]
    assert len(graded) >= 1
    assert np.all(h <= max(make_meshes.EDGE_MAX_LAYER, ratio * graded[-1]) * (1 + 1e-12))


def test_edge_layers_name_bad_input(make_meshes):
    with pytest.raises(ValueError, match="first"):
        make_meshes.edge_layers(0.0)
    with pytest.raises(ValueError, match="first"):
        make_meshes.edge_layers(7e-3)  # beyond max_layer
    with pytest.raises(ValueError, match="ratio"):
        make_meshes.edge_layers(1e-3, ratio=0.5)
    with pytest.raises(ValueError, match="max_layer"):
        make_meshes.edge_layers(1e-3, max_layer=-1.0)


@pytest.mark.parametrize("name", EDGE_FAMILY)
def test_edge_layer_mesh_has_its_groups_and_stated_layers(name, make_meshes):
    family, params = make_meshes.MESHES[name]
    assert family == "rod" and params["edge_layer"] == EDGE_FAMILY[name]
    m = meshio.read(MESHES / f"{name}.msh")
    assert set(m.field_data) == {"bore", "shank_end", "lining", "back", "rod"}
    z = np.unique(np.round(m.points[:, 2], 12))
    expected = -WIDTH / 2 + WIDTH * np.array([0.0, *make_meshes.edge_layers(EDGE_FAMILY[name])])
    assert_allclose(z, expected, rtol=0, atol=1e-12)
    assert_allclose(z[1] - z[0], EDGE_FAMILY[name], rtol=1e-9)
    # rod_coarse's cross-section: the same vertices in every layer plane as rod_coarse's
    coarse = meshio.read(MESHES / "rod_coarse.msh").points
    per_plane = len(coarse) // 3
    assert len(m.points) == per_plane * len(z)


def test_study_film_option_is_parsed_and_named():
    study = _study()
    assert study.parse_film("96x48:0.6") == (96, 48, 0.6)
    assert study.run_name("rod_edge_030", "96x24:0.6") == "rod_edge_030"  # the quick case's film
    assert study.run_name("rod_edge_015", "96x48:0.6") == "rod_edge_015_film96x48g0.6"
    with pytest.raises(ValueError, match="96x12"):
        study.parse_film("96x12")
    with pytest.raises(ValueError, match="1.0"):
        study.parse_film("96x12:1.0")
    # the paired family halves the film's edge cell and the housing's edge layer together
    films = [study.parse_film(f)[1] for _, f in study.PAIRED]
    assert films == [12, 24, 48]


def test_study_modes_option_is_parsed_named_and_judged():
    study = _study()
    assert study.parse_modes("full, 600,80") == [None, 600, 80]
    with pytest.raises(ValueError, match="'six'"):
        study.parse_modes("full,six")
    with pytest.raises(ValueError, match="0"):
        study.parse_modes("0")
    assert study.truncated_name("rod_edge_060", "96x48:0.6", None, "none") == \
        "rod_edge_060_film96x48g0.6_full"
    assert study.truncated_name("rod_edge_060", "96x48:0.6", 300, "lumped") == \
        "rod_edge_060_film96x48g0.6_k300_lumped"
    # the match: 0.01 um on the gaps, 1 % on the peak pressures, against the full record
    full = {"gap_min_edge_z0": 0.128e-6, "gap_min_edge_z1": 0.147e-6, "gap_min_mid_plane": 2.0e-6,
            "peak_asperity_pressure": 5.9e6, "p_max": 282e6}
    near = full | {"gap_min_edge_z0": 0.137e-6, "p_max": 284e6}  # +0.009 um, +0.7 %
    off = full | {"peak_asperity_pressure": 5.8e6}  # -1.7 %
    dev = study.truncated_deviations({"full": full, "near": near, "off": off}, "full")
    assert dev["full"]["all_ok"] and dev["near"]["all_ok"]
    assert not dev["off"]["all_ok"] and not dev["off"]["peak_asperity_pressure"]["ok"]
    assert dev["near"]["gap_min_edge_z0"]["error"] == pytest.approx(0.009e-6)
