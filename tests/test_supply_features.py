"""Supply features: full circumferential grooves, holes that rotate with the journal,
per-edge ambient pressure (docs/supply.md).

References: two independent land bearings (a full groove decouples the lands),
conservation of oil (steady and over a load cycle), the frame change of a hole
that does not turn against the shell, the closed-form axial Poiseuille slot.
"""

import copy
import math

import numpy as np
import pytest

import ehdfem as ef
from ehdfem import BearingGeometry, FilmOptions, SupplyGroove, SupplyHole, film_mesh, solve_film
from ehdfem.cases import CaseError, parse_case
from ehdfem.cases.build import film_options_from_case
from ehdfem.ehd.instant import static_equilibrium
from ehdfem.ehd.load_cycle import LoadCycle, run_load_cycle
from ehdfem.ehd.options import journal_rotation

OIL = ef.Lubricant.newtonian(viscosity=0.01)

# ---------------------------------------------------------------------------------------------
# full circumferential groove = two independent lands

D, C = 0.05, 30e-6
W_LAND, W_GROOVE = 0.012, 0.006
B_FULL = 2 * W_LAND + W_GROOVE
P_GROOVE = 2e5
OMEGA = 300.0
ECC = (0.0, -0.6 * C)


def _key(x, z):
    """Integer keys of dof coordinates (1e-9 m), to match nodes between two meshes."""
    return np.round(x * 1e9).astype(np.int64) * 10**8 + np.round((z + 1.0) * 1e9).astype(np.int64)


def _groove_and_lands(n_c, n_land):
    """The full-groove bearing and its two lands, each solved alone, on grids with the
    same spacing (the land's z grid is the full bearing's, shifted)."""
    n_a = round(B_FULL / (W_LAND / n_land))
    g = BearingGeometry(D, B_FULL, C, supply=[SupplyGroove.circumferential(0.0, W_GROOVE, P_GROOVE)])
    m = film_mesh(g, n_c, n_a)
    full = solve_film(m, g, OIL, ECC, OMEGA)
    gl = BearingGeometry(D, W_LAND, C)
    ml = film_mesh(gl, n_c, n_land)
    # lower land: ambient at its outer edge z0, the groove at its inner edge z1; upper: mirrored
    lower = solve_film(ml, gl, OIL, ECC, OMEGA, options=FilmOptions(ambient_pressure=(0.0, P_GROOVE)))
    upper = solve_film(ml, gl, OIL, ECC, OMEGA, options=FilmOptions(ambient_pressure=(P_GROOVE, 0.0)))
    index = dict(zip(_key(ml.x, ml.z), range(ml.n_dofs), strict=True))
    dp = []
    for land, sign in ((lower, -1.0), (upper, 1.0)):
        on = sign * m.z >= W_GROOVE / 2 - 1e-12
        shift = sign * (B_FULL / 2 - W_LAND / 2)
        idx = np.array([index[k] for k in _key(m.x[on], m.z[on] - shift)])
        dp.append(np.abs(full.pressure[on] - land.pressure[idx]).max() / full.p_max)
    return m, full, lower, upper, max(dp)


def test_full_groove_nodes_and_mesh_lines():
    """The groove's axial edges are grid lines and every node between them is held."""
    g = BearingGeometry(D, B_FULL, C, supply=[SupplyGroove.circumferential(0.004, W_GROOVE, P_GROOVE)])
    m = film_mesh(g, 24, 17)  # 17 intervals: the edges (1 and 7 mm) are not on the uniform grid
    z_lines = np.unique(np.round(m.z, 12))
    for e in (0.004 - W_GROOVE / 2, 0.004 + W_GROOVE / 2):
        assert np.abs(z_lines - e).min() < 1e-12
    (reg,) = m.supply
    inside = np.flatnonzero(np.abs(m.z - 0.004) <= W_GROOVE / 2 + 1e-12)
    assert np.array_equal(np.sort(reg.dofs), inside)
    assert reg.pressure == P_GROOVE and g.supply[0].full
    # every circumferential position: the groove is a closed ring
    assert np.unique(np.round(m.x[reg.dofs], 12)).size == 24


def test_full_groove_equals_two_independent_lands():
    """Load and pressure field of the full-groove bearing = its two lands solved alone
    (each with the groove pressure on its inner edge and ambient on its outer edge).

    The two films are the same continuous problem; they differ only in how the grid
    cells are split into triangles (the film mesh mirrors the split about each mesh's
    own mid-plane), an O(h^2) difference in the load: measured 2.5e-3 at 48 x 6 cells
    per land and 5.3e-4 at 96 x 12 (ratio 4.7). The nodal pressure differs by 2.8 % and
    1.4 % of p_max (largest at the rupture line, first order there).
    """
    out = [_groove_and_lands(n_c, n_land) for n_c, n_land in ((48, 6), (96, 12))]
    err = []
    for _m, full, lower, upper, dp in out:
        f_lands = lower.force + upper.force
        err.append(np.linalg.norm(full.force - f_lands) / np.linalg.norm(full.force))
        # the lands are mirror images: equal loads
        assert lower.force == pytest.approx(upper.force, rel=1e-9)
        assert dp < 0.04
    assert err[0] < 5e-3 and err[1] < 1.5e-3
    assert err[0] / err[1] > 3.0  # second order: the difference is the discretisation's
    assert out[1][4] < 0.6 * out[0][4]


def test_full_groove_flow_balance():
    """The oil leaving the groove leaves through the two outer edges (steady film: exactly,
    to the Newton tolerance), and it is what the two lands take in at their inner edge
    (to the discretisation difference above: measured 5.3e-3 and 1.8e-3)."""
    for n_c, n_land, tol in ((48, 6, 8e-3), (96, 12, 3e-3)):
        m, full, lower, upper, _ = _groove_and_lands(n_c, n_land)
        side = full.boundary_flow["z0"] + full.boundary_flow["z1"]
        assert full.supply_flow > 0
        assert full.supply_flow == pytest.approx(side, rel=1e-9)
        # symmetric bearing: half the groove's flow each way
        assert full.boundary_flow["z0"] == pytest.approx(full.boundary_flow["z1"], rel=1e-9)
        # boundary_flow is positive leaving: a land's inner edge takes oil in (negative)
        into_lands = -(lower.boundary_flow["z1"] + upper.boundary_flow["z0"])
        assert full.supply_flow == pytest.approx(into_lands, rel=tol)
        # and each land passes on what it takes in
        assert lower.boundary_flow["z0"] == pytest.approx(-lower.boundary_flow["z1"], rel=1e-9)


def test_off_centre_full_groove_static_equilibrium():
    """A groove off the mid-plane: the wider land carries more, the flow out of the groove
    still leaves through the edges, and the static balance holds."""
    g = BearingGeometry(D, B_FULL, C, supply=[SupplyGroove.circumferential(0.004, W_GROOVE, P_GROOVE)])
    m = film_mesh(g, 48, 15)  # edges at 1 and 7 mm: grid lines moved onto them
    eq = static_equilibrium(m, g, OIL, load=(0.0, -400.0), speed=OMEGA)
    sol = eq.solution
    assert sol.force + np.array([0.0, -400.0]) == pytest.approx([0.0, 0.0], abs=1e-6 * 400)
    assert sol.supply_flow == pytest.approx(sum(sol.boundary_flow.values()), rel=1e-8)
    # the narrower upper land (z > 7 mm, 8 mm wide) leaks more than the 14 mm lower one
    assert sol.boundary_flow["z1"] > sol.boundary_flow["z0"] > 0


# ---------------------------------------------------------------------------------------------
# per-edge ambient pressure: the axial Poiseuille slot


@pytest.mark.parametrize("eps", [0.0, 0.5])
def test_per_edge_ambient_is_the_axial_poiseuille_slot(eps):
    """No rotation, p_a at z0 and 0 at z1: p = p_a (B/2 - z) / B along every generator and
    the flow of a slot, q = h^3 p_a / (12 eta B) per unit circumference, so
    Q = int q R dphi = 2 pi R c^3 (1 + 3 eps^2 / 2) p_a / (12 eta B).

    P1 elements hold the linear profile exactly and the gap is evaluated at the
    quadrature points: measured 1e-15 (round-off), checked to 1e-10.
    """
    Dm, B, c, pa, eta = 0.05, 0.02, 30e-6, 2e5, 0.01
    R = Dm / 2
    g = BearingGeometry(Dm, B, c)
    m = film_mesh(g, 48, 10)
    sol = solve_film(m, g, OIL, (eps * c, 0.0), 0.0, options=FilmOptions(ambient_pressure=(pa, 0.0)))
    assert sol.pressure == pytest.approx(pa * (B / 2 - m.z) / B, abs=1e-10 * pa)
    Q = 2 * np.pi * R * c**3 * (1 + 1.5 * eps**2) * pa / (12 * eta * B)
    assert sol.boundary_flow["z1"] == pytest.approx(Q, rel=1e-10)
    assert sol.boundary_flow["z0"] == pytest.approx(-Q, rel=1e-10)
    assert sol.cavity_volume == 0.0


def test_ambient_pressure_pair_and_scalar():
    assert FilmOptions(ambient_pressure=(1e5, 1e5)).ambient_pressure == 1e5  # equal: one value
    assert FilmOptions(ambient_pressure=[1e5, 0]).edge_pressures == (1e5, 0.0)
    assert FilmOptions(ambient_pressure=3.0).edge_pressures == (3.0, 3.0)
    assert FilmOptions(ambient_pressure=(1.0, 2.0)).as_dict() == {"ambient_pressure": (1.0, 2.0)}
    # a pair of equal values solves exactly as the one value
    g = BearingGeometry(D, 0.02, C)
    m = film_mesh(g, 24, 6)
    a = solve_film(m, g, OIL, ECC, OMEGA, options=FilmOptions(ambient_pressure=5e4))
    b = solve_film(m, g, OIL, ECC, OMEGA, options=FilmOptions(ambient_pressure=(5e4, 5e4)))
    assert np.array_equal(a.pressure, b.pressure)


# ---------------------------------------------------------------------------------------------
# holes that rotate with the journal

N_C, N_A = 48, 8
D_R = 0.0478
H_X = 2 * np.pi * (D_R / 2) / N_C
B_R = N_A * H_X  # square cells: the hole's edges and its circle's axis points are nodes
OMEGA_R = 3000 * 2 * np.pi / 60
OIL_R = ef.Lubricant.newtonian(viscosity=0.008)


def _hole_geometry(rotates_with, diameter=2 * H_X, angle=np.pi / 2):
    return BearingGeometry(D_R, B_R, 24e-6, supply=[
        SupplyHole(angle=angle, diameter=diameter, pressure=3e5, rotates_with=rotates_with)])


def _nodes_in_circle(m, angle, diameter, z=0.0):
    R, L = m.radius, m.length
    dx = (m.x - R * angle + L / 2) % L - L / 2
    return np.flatnonzero(np.hypot(dx, m.z - z) <= diameter / 2 * (1 + 1e-9))


def test_rotating_hole_supply_nodes_follow_the_angle():
    g = _hole_geometry("journal", diameter=3e-3 * 2)
    m = film_mesh(g, N_C, N_A)
    assert m.rotating_supply and m.at_journal_angle(0.0) is m
    for a in (0.1, 1.0, 2.5, -4.0, 7.0):
        v = m.at_journal_angle(a)
        assert np.array_equal(v.supply[0].dofs, _nodes_in_circle(m, np.pi / 2 + a, 6e-3))
        assert v.mesh is m.mesh and v.ops is m.ops  # everything but the supply is shared
        assert m.at_journal_angle(a) is v  # cached
        assert m.at_journal_angle(a + 2 * np.pi) is v  # one turn later: the same place
    # a mesh without rotating holes is its own variant at every angle
    mf = film_mesh(_hole_geometry("shell"), N_C, N_A)
    assert mf.at_journal_angle(1.0) is mf


def test_journal_rotation():
    assert journal_rotation(lambda t: 300.0, lambda t: 100.0, 0.02) == pytest.approx(4.0, rel=1e-14)
    # a linear ramp: omega_J = 100 + 2000 t -> 100 t + 1000 t^2
    assert journal_rotation(lambda t: 100 + 2000 * t, lambda t: 0.0, 0.1) == pytest.approx(20.0,
                                                                                          rel=1e-12)
    cyc = LoadCycle.from_table([0.0, 0.01, 0.02], [(0, 1), (0, 2), (0, 1)], speed=lambda t: 100.0,
                               shell_speed=lambda t: 20.0)
    assert journal_rotation(cyc.speed, cyc.shell_speed, 0.015) == pytest.approx(1.2, rel=1e-12)
    with pytest.raises(ValueError, match="t must be >= 0"):
        journal_rotation(cyc.speed, cyc.shell_speed, -1.0)


def test_static_rotating_hole_at_an_angle_equals_the_fixed_hole_there():
    """A static solve takes the hole's angle: the rotating hole at journal angle a is the
    fixed hole at angle0 + a (both on nodes of the square grid: the same supply dofs)."""
    a = 2 * np.pi * 6 / N_C  # six cells on
    gr = _hole_geometry("journal")
    gf = _hole_geometry("shell", angle=np.pi / 2 + a)
    mr, mf = film_mesh(gr, N_C, N_A), film_mesh(gf, N_C, N_A)
    # the fixed hole's grid lines and circle land on nodes: moved by round-off only
    assert np.abs(mr.mesh.p - mf.mesh.p).max() < 1e-15
    e = (0.0, -0.5 * 24e-6)
    sr = solve_film(mr, gr, OIL_R, e, OMEGA_R, options=FilmOptions(journal_angle=a))
    sf = solve_film(mf, gf, OIL_R, e, OMEGA_R)
    assert np.array_equal(sr.mesh.supply[0].dofs, sf.mesh.supply[0].dofs)
    assert sr.pressure == pytest.approx(sf.pressure, rel=1e-9, abs=1e-9 * sf.p_max)
    assert sr.supply_flow == pytest.approx(sf.supply_flow, rel=1e-9)
    # at journal angle 0 the hole is elsewhere: a different film
    s0 = solve_film(mr, gr, OIL_R, e, OMEGA_R)
    assert abs(s0.supply_flow - sf.supply_flow) > 1e-3 * abs(sf.supply_flow)


def test_rotating_hole_without_relative_rotation_equals_the_fixed_hole():
    """omega_J = omega_B: the drilling does not turn against the shell, so the load cycle
    equals that of the same hole fixed in the shell (the same supply dofs on the square
    grid, where snapping moves no node): to round-off (measured 4e-16)."""
    gr, gf = _hole_geometry("journal"), _hole_geometry("shell")
    mr, mf = film_mesh(gr, N_C, N_A), film_mesh(gf, N_C, N_A)
    assert np.array_equal(mr.mesh.p, mf.mesh.p)
    assert np.array_equal(mr.supply[0].dofs, mf.supply[0].dofs)
    om = OMEGA_R
    cyc = LoadCycle(period=2 * np.pi / om, load=lambda t: np.array([0.0, -2e3 - 4e3 * (1 - np.cos(om * t))]),
                    speed=lambda t: om, shell_speed=lambda t: om)
    kw = dict(n_steps=16, max_cycles=1, require_periodic=False, snapshot_times=(cyc.period / 2,))
    a = run_load_cycle(mr, gr, OIL_R, cyc, **kw)
    b = run_load_cycle(mf, gf, OIL_R, cyc, **kw)
    assert np.abs(a.eccentricity - b.eccentricity).max() < 1e-9 * 24e-6
    assert a.supply_flow == pytest.approx(b.supply_flow, rel=1e-9, abs=1e-12 * np.abs(b.supply_flow).max())
    assert np.array_equal(a.snapshots[cyc.period / 2].mesh.supply[0].dofs, mf.supply[0].dofs)


def test_rotating_hole_load_cycle_conserves_mass():
    """A crankpin drilling turning once per cycle under a pulsating load: its supply dofs
    move step by step, and the oil still balances. The step balances that
    ``CycleResult.mass_balance`` sums close to the Newton tolerance (measured 6e-11); the
    recorded flows int (Q_supply - Q_side) dt close to the content change over the cycle
    (periodicity tolerance 1e-4 on the content, measured 1.5e-5)."""
    g = BearingGeometry(0.0478, 0.0172, 24e-6, supply=[
        SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5, rotates_with="journal")])
    m = film_mesh(g, 48, 8)
    om = OMEGA_R
    cyc = LoadCycle.pulsating(peak=15e3, minimum=2e3, frequency=om / (2 * np.pi), speed=om)
    T = cyc.period
    r = run_load_cycle(m, g, OIL_R, cyc, n_steps=24, max_cycles=12, periodic_tol=1e-4,
                       snapshot_times=(T / 4, T / 2))
    assert abs(r.mass_balance) < 1e-6
    dt = np.diff(r.time)
    net = np.sum((r.supply_flow - r.side_flow)[1:] * dt) / np.sum(r.supply_flow[1:] * dt)
    assert abs(net) < 1e-3
    assert np.mean(r.supply_flow) > 0 and r.cavity_volume.max() > 0  # fed, and it ruptures
    # the hole is where the journal has turned it, omega_J t on from its start
    for ts in (T / 4, T / 2):
        held = r.snapshots[ts].mesh.supply[0].dofs
        assert np.array_equal(held, _nodes_in_circle(m, -np.pi / 2 + om * ts, 5e-3))
    assert not np.array_equal(r.snapshots[T / 4].mesh.supply[0].dofs,
                              r.snapshots[T / 2].mesh.supply[0].dofs)


# ---------------------------------------------------------------------------------------------
# bad input


@pytest.mark.parametrize("make, match", [
    (lambda: SupplyGroove(angle=0.0, arc_width=7.0, axial_length=0.01), "arc_width must be at most 2 pi"),
    (lambda: SupplyGroove(angle=0.0, arc_width=2 * np.pi), "needs an axial_length"),
    (lambda: SupplyGroove(angle=0.0, arc_width=0.1, axial_position=0.01), "axial_position=0.01 needs"),
    (lambda: SupplyGroove.circumferential(float("nan"), 0.01), "axial_position"),
    (lambda: SupplyGroove.circumferential(0.0, -0.01), "axial_length"),
    (lambda: SupplyHole(angle=0.0, diameter=5e-3, rotates_with="crank"), "rotates_with"),
    (lambda: BearingGeometry(D, 0.03, C, supply=[SupplyGroove.circumferential(0.012, 0.008)]),
     "does not fit inside the width 0.03"),
    (lambda: BearingGeometry(D, 0.03, C, supply=[SupplyGroove.circumferential(0.0, 0.03)]),
     "no film is left"),
    (lambda: FilmOptions(ambient_pressure=(1.0, 2.0, 3.0)), "ambient_pressure"),
    (lambda: FilmOptions(ambient_pressure=(1.0, float("nan"))), "ambient_pressure"),
    (lambda: FilmOptions(journal_angle=float("inf")), "journal_angle"),
])
def test_bad_input_names_the_parameter(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_bad_types():
    with pytest.raises(TypeError, match="ambient_pressure must be a number or a pair"):
        FilmOptions(ambient_pressure="1 bar")
    with pytest.raises(TypeError, match="ambient_pressure"):
        FilmOptions(ambient_pressure=True)


def test_meshes_that_cannot_resolve_the_supply():
    # both edges of a 1 mm groove in one 3 mm cell: no grid line of its own for one of them
    g = BearingGeometry(D, B_FULL, C, supply=[SupplyGroove.circumferential(0.0005, 0.001, P_GROOVE)])
    with pytest.raises(ValueError, match=r"supply\[0\] \(groove0, full circumferential\).*not on a grid"):
        film_mesh(g, 24, 10)
    film_mesh(g, 24, 60)  # fine enough: resolved
    # a rotating hole smaller than a cell's diagonal would hold no node at some angles
    gr = _hole_geometry("journal", diameter=2e-3)
    with pytest.raises(ValueError, match=r"supply\[0\] \(hole0, rotating with the journal\)"):
        film_mesh(gr, N_C, N_A)


# ---------------------------------------------------------------------------------------------
# case files

CASE = {
    "case": {"kind": "static"},
    "geometry": {"diameter": D, "width": B_FULL, "radial_clearance": C, "supply": [
        {"type": "groove", "angle_deg": 0.0, "arc_width_deg": 360.0, "axial_length": W_GROOVE,
         "axial_position": 0.0, "pressure": P_GROOVE},
        {"type": "hole", "angle_deg": 90.0, "diameter": 4e-3, "z": 0.009, "rotates_with": "journal"},
    ]},
    "lubricant": {"viscosity": 0.01},
    "operating": {"speed_rpm": 3000, "load_N": [0, -400], "ambient_pressure": [1e4, 0]},
}


def _case(**edits):
    """CASE with ``section__key__index__key=value`` edits."""
    d = copy.deepcopy(CASE)
    for path, value in edits.items():
        sec, *rest = path.split("__")
        node = d[sec]
        for p in rest[:-1]:
            node = node[int(p)] if p.isdigit() else node[p]
        node[rest[-1]] = value
    return d


def test_case_file_keys_build_the_features():
    case = parse_case(CASE)
    geom = case.geometry.build()
    groove, hole = geom.supply
    assert groove.full and groove.axial_length == W_GROOVE and groove.pressure == P_GROOVE
    assert hole.rotating and hole.angle == pytest.approx(math.pi / 2, rel=1e-15)
    opts = film_options_from_case(case, None, None)
    assert opts.edge_pressures == (1e4, 0.0)
    assert parse_case(_case(operating__ambient_pressure=[2e4, 2e4])).operating.ambient_pressure == 2e4


@pytest.mark.parametrize("path, value, key, shown", [
    ("operating__ambient_pressure", [1.0, 2.0, 3.0], "operating.ambient_pressure", "[1.0, 2.0, 3.0]"),
    ("operating__ambient_pressure", [1.0, -2.0], "operating.ambient_pressure[1]", "-2.0"),
    ("operating__ambient_pressure", "high", "operating.ambient_pressure", "'high'"),
    ("geometry__supply__1__rotates_with", "crank", "geometry.supply[1].rotates_with", "'crank'"),
    ("geometry__supply__0__axial_position", 0.013, "geometry.supply[0].axial_position", "0.013"),
    ("geometry__supply__0__axial_length", B_FULL, "geometry.supply[0].axial_length", "leaves no film"),
    ("geometry__supply__0__arc_width_deg", 361.0, "geometry.supply[0].arc_width_deg", "361"),
])
def test_case_file_errors_name_the_key(path, value, key, shown):
    with pytest.raises(CaseError) as info:
        parse_case(_case(**{path: value}))
    assert info.value.key == key
    assert shown in str(info.value)


def test_case_file_full_groove_needs_its_width():
    d = _case()
    del d["geometry"]["supply"][0]["axial_length"]
    with pytest.raises(CaseError) as info:
        parse_case(d)
    assert info.value.key == "geometry.supply[0].axial_length"
    assert "is required for a full circumferential groove" in str(info.value)
