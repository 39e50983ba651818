"""Pictures and field files: valid PNGs, exact VTU/npz round trips, inputs never mutated."""

import xml.etree.ElementTree as ET

import numpy as np
import pytest

import ehdfem as ef
from ehdfem.io import (
    load_solution_arrays,
    read_vtu,
    read_vtu_series,
    save_solution,
    write_json,
    write_vtu,
    write_vtu_series,
)
from ehdfem.plot import plot_field, plot_film_maps

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
# binary VTU and npz store float64 exactly; 1e-12 (relative to the field scale) only
# guards against a format that would round
EXACT = 1e-12


@pytest.fixture(scope="module")
def sol():
    geom = ef.BearingGeometry(
        diameter=47.8e-3,
        width=17.2e-3,
        radial_clearance=24e-6,
        supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)],
    )
    oil = ef.Lubricant.newtonian(viscosity=8e-3)
    mesh = ef.film_mesh(geom, 48, 12)
    return ef.solve_film(mesh, geom, oil, eccentricity=(0.0, 0.6 * 24e-6), speed=314.0)


def _copies(sol):
    return {k: getattr(sol, k).copy() for k in ("pressure", "fill_fraction", "gap")}


def _assert_unchanged(sol, before):
    for k, v in before.items():
        np.testing.assert_array_equal(getattr(sol, k), v, err_msg=k)


def test_film_maps_are_pngs(sol, tmp_path):
    before = _copies(sol)
    paths = plot_film_maps(sol, tmp_path / "maps", prefix="t_")
    assert [p.name for p in paths] == ["t_pressure.png", "t_fill_fraction.png", "t_gap.png"]
    for p in paths:
        data = p.read_bytes()
        assert data[:8] == PNG_MAGIC and len(data) > 10_000
    _assert_unchanged(sol, before)


def test_plot_field_takes_dof_or_node_arrays(sol, tmp_path):
    mesh = sol.mesh
    a = plot_field(mesh, sol.gap, "gap (um)", tmp_path / "a.png", scale=1e6)
    b = plot_field(mesh, mesh.to_nodes(sol.gap), "gap (um)", tmp_path / "b.png", scale=1e6)
    assert a.read_bytes()[:8] == PNG_MAGIC and b.read_bytes()[:8] == PNG_MAGIC
    # a constant field (a full film) still draws
    c = plot_field(mesh, np.ones(mesh.n_dofs), "theta", tmp_path / "c.png")
    assert c.read_bytes()[:8] == PNG_MAGIC
    with pytest.raises(ValueError, match="must have shape"):
        plot_field(mesh, np.ones(5), "x", tmp_path / "d.png")
    # plain rectangles are drawn over x in mm
    strip = ef.rectangle_mesh(length=0.02, width=0.01, n_x=8, n_z=4)
    e = plot_field(strip, strip.x, "x (m)", tmp_path / "e.png")
    assert e.read_bytes()[:8] == PNG_MAGIC


@pytest.mark.parametrize("geometry", ["plane", "cylinder"])
def test_vtu_round_trip(sol, tmp_path, geometry):
    mesh = sol.mesh
    before = _copies(sol)
    extra = {"profile": np.linspace(0.0, 1e-6, mesh.n_dofs)}
    extra_before = extra["profile"].copy()
    path = write_vtu(tmp_path / "film.vtu", sol, fields=extra, geometry=geometry)
    back = read_vtu(path)
    assert back.points.shape == (mesh.mesh.p.shape[1], 3)
    np.testing.assert_array_equal(back.cells_dict["triangle"], mesh.mesh.t.T)
    if geometry == "plane":
        np.testing.assert_allclose(back.points[:, :2], mesh.mesh.p.T, rtol=0.0, atol=EXACT * 0.2)
        assert np.all(back.points[:, 2] == 0.0)
    else:
        np.testing.assert_allclose(
            np.hypot(back.points[:, 0], back.points[:, 1]), mesh.radius, rtol=EXACT
        )
    for name in ("pressure", "fill_fraction", "gap", "profile"):
        want = mesh.to_nodes(getattr(sol, name) if name != "profile" else extra["profile"])
        np.testing.assert_allclose(
            back.point_data[name], want, rtol=0.0, atol=EXACT * np.abs(want).max()
        )
    _assert_unchanged(sol, before)
    np.testing.assert_array_equal(extra["profile"], extra_before)


def test_vtu_of_a_mesh_needs_fields(sol, tmp_path):
    with pytest.raises(ValueError, match="no fields"):
        write_vtu(tmp_path / "m.vtu", sol.mesh)
    with pytest.raises(ValueError, match=r"\.vtu"):
        write_vtu(tmp_path / "m.vtk", sol)
    # a dof array (the seam's duplicate nodes take the values at x = 0) or a nodal one
    path = write_vtu(
        tmp_path / "m.vtu", sol.mesh, {"x_dof": sol.mesh.x, "x_node": sol.mesh.mesh.p[0]}
    )
    back = read_vtu(path).point_data
    np.testing.assert_array_equal(back["x_dof"], sol.mesh.to_nodes(sol.mesh.x))
    np.testing.assert_array_equal(back["x_node"], sol.mesh.mesh.p[0])


@pytest.mark.parametrize("file_format", ["pvd", "xdmf-xml"])
def test_series_round_trip(sol, tmp_path, file_format):
    mesh = sol.mesh
    before = _copies(sol)
    times = [0.0, 0.5e-3, 1.0e-3]
    steps = ((t, {"pressure": (1 + k) * sol.pressure, "gap": sol.gap}) for k, t in enumerate(times))
    index = write_vtu_series(tmp_path / "cycle", mesh, steps, file_format=file_format)
    assert index.suffix == (".pvd" if file_format == "pvd" else ".xdmf")
    back = read_vtu_series(index)
    assert [t for t, _ in back] == times
    for k, (_, fields) in enumerate(back):
        np.testing.assert_allclose(
            fields["pressure"],
            (1 + k) * mesh.to_nodes(sol.pressure),
            rtol=0.0,
            atol=EXACT * 3 * sol.p_max,
        )
        np.testing.assert_allclose(fields["gap"], mesh.to_nodes(sol.gap), rtol=EXACT)
    if file_format == "pvd":
        files = [d.get("file") for d in ET.parse(index).getroot().iter("DataSet")]
        assert files == ["cycle_0000.vtu", "cycle_0001.vtu", "cycle_0002.vtu"]
    _assert_unchanged(sol, before)


def test_npz_round_trip(sol, tmp_path):
    before = _copies(sol)
    path = save_solution(tmp_path / "film.npz", sol)
    a = load_solution_arrays(path)
    for name in ("pressure", "fill_fraction", "gap", "x", "z", "phi", "force"):
        np.testing.assert_array_equal(a[name], np.asarray(getattr(sol, name)), err_msg=name)
    assert a["p_max"] == sol.p_max and a["side_flow"] == sol.side_flow
    # nodal values from the stored dof map
    np.testing.assert_array_equal(a["pressure"][a["node_dof"]], sol.mesh.to_nodes(sol.pressure))
    np.testing.assert_array_equal(a["triangles"], sol.mesh.mesh.t)
    _assert_unchanged(sol, before)


def test_json_is_strict(tmp_path):
    import json

    path = write_json(
        tmp_path / "s.json",
        {
            "a": np.float64(1.5),
            "b": np.arange(3),
            "c": float("nan"),
            "d": (1, 2),
            "e": np.bool_(True),
        },
    )
    assert json.loads(path.read_text()) == {
        "a": 1.5,
        "b": [0, 1, 2],
        "c": None,
        "d": [1, 2],
        "e": True,
    }


def test_line_sampling_is_the_linear_interpolant(sol):
    """The wear profiles' line sampling (barycentric weights in the element the finder
    gives): exact for a field linear in x and z (P1 reproduces it; 1e-12 is round-off of
    values of order 1), and matplotlib's LinearTriInterpolator's values for a random
    nodal field, on lines along both directions, the film's ends and edges included."""
    from matplotlib.tri import LinearTriInterpolator, Triangulation

    from ehdfem.plot import _line_weights, _sample_line

    mesh = sol.mesh
    p = mesh.mesh.p
    rng = np.random.default_rng(3)
    lines = [
        (np.full(201, 0.37 * mesh.length), np.linspace(mesh.z_min, mesh.z_min + mesh.width, 201)),
        (np.linspace(0.0, mesh.length, 301), np.full(301, mesh.z_min)),
        (np.linspace(0.0, mesh.length, 301), np.full(301, mesh.z_min + mesh.width)),
        (rng.uniform(0.0, mesh.length, 500), rng.uniform(mesh.z_min, mesh.z_min + mesh.width, 500)),
    ]
    linear = 2.0 + 3.0 * p[0] / mesh.length + 5.0 * (p[1] - mesh.z_min) / mesh.width
    noise = rng.random(p.shape[1])
    tri = Triangulation(p[0], p[1], np.asarray(mesh.mesh.t).T)
    for x, z in lines:
        nodes, w = _line_weights(mesh, x, z)
        np.testing.assert_allclose(w.sum(axis=0), 1.0, atol=1e-12)
        assert w.min() >= -1e-12  # every point inside the triangle found for it
        zc = np.clip(z, mesh.z_min + 1e-9 * mesh.width, mesh.z_min + (1 - 1e-9) * mesh.width)
        exact = 2.0 + 3.0 * x / mesh.length + 5.0 * (zc - mesh.z_min) / mesh.width
        np.testing.assert_allclose(_sample_line(mesh, linear, (nodes, w)), exact, rtol=0, atol=1e-12)
        reference = np.ma.filled(LinearTriInterpolator(tri, noise)(x, zc), np.nan)
        np.testing.assert_allclose(_sample_line(mesh, noise, (nodes, w)), reference,
                                   rtol=0, atol=1e-12)
