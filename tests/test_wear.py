"""Archard wear and the running-in loop."""

import numpy as np
import pytest

import ehdfem as ef
from ehdfem.contact import ContactModel
from ehdfem.ehd.load_cycle import LoadCycle
from ehdfem.running_in.loop import (
    Criteria,
    OperatingPoint,
    RunningInRecord,
    load_profile,
    run_running_in,
    running_in,
    save_profile,
)
from ehdfem.wear import (
    WearModel,
    archard_rate,
    cycle_wear_rate,
    project_to_nodes,
    step_duration,
    worn_volume,
)


def test_archard_constant_pressure_and_speed():
    # depth = k_w p_c U t exactly
    k, pc, U, t = 2e-17, 30e6, 5.0, 3600.0
    assert archard_rate(pc, U, k) * t == pytest.approx(k * pc * U * t, rel=1e-15)
    assert archard_rate(pc, -U, k) == archard_rate(pc, U, k)  # the magnitude of the sliding speed
    with pytest.raises(ValueError, match="k_w"):
        archard_rate(pc, U, -1.0)
    with pytest.raises(ValueError, match="contact_pressure"):
        archard_rate(-1.0, U, k)
    with pytest.raises(ValueError, match="max_depth_increment"):
        WearModel(coefficient=1e-16, max_depth_increment=0.0)
    assert WearModel.from_hardness(1e-6, 1e9).coefficient == pytest.approx(1e-15)


def test_projection_conserves_worn_volume_and_sign():
    geom = ef.BearingGeometry(diameter=0.04, width=0.016, radial_clearance=20e-6)
    mesh = ef.film_mesh(geom, 40, 12, axial_grading=0.5)
    xq, zq = mesh.quadrature_points()
    rng = np.random.default_rng(1)
    depth = np.maximum(0.0, np.sin(3 * xq / mesh.radius)) * (zq / 0.008) ** 4 * 1e-6
    depth = depth * (1 + 0.1 * rng.random(depth.shape))
    nodal = project_to_nodes(mesh, depth)
    assert worn_volume(mesh, nodal) == pytest.approx(np.sum(depth * mesh.basis.dx), rel=1e-13)
    assert nodal.min() >= 0.0
    # uniform depth projects exactly
    np.testing.assert_allclose(project_to_nodes(mesh, np.full(depth.shape, 2e-7)), 2e-7, rtol=1e-13)
    # the step length caps the deepest increment
    rate = cycle_wear_rate(mesh, depth * 1e20, 0.0125, WearModel(1e-16, max_depth_increment=1e-7))
    dt = step_duration(rate, WearModel(1e-16, max_depth_increment=1e-7), remaining=1e9)
    assert (rate * dt).max() == pytest.approx(1e-7, rel=1e-12)
    assert step_duration(np.zeros(3), WearModel(1e-16), remaining=5.0) == 5.0


@pytest.fixture(scope="module")
def small_misaligned():
    """A small bearing whose journal is tilted: contact at one edge and nowhere else."""
    geom = ef.BearingGeometry(diameter=0.04, width=0.016, radial_clearance=20e-6,
                              supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=4e-3, pressure=2e5)])
    oil = ef.Lubricant.newtonian(viscosity=0.01)
    mesh = ef.film_mesh(geom, 32, 8, axial_grading=0.5)
    contact = ContactModel.from_surfaces(0.13e-6, 0.28e-6, 0.05, 1e-3, 210e9, 0.3, 210e9, 0.3)
    cyc = LoadCycle.pulsating(peak=6e3, minimum=1e3, frequency=80, speed=1000 * np.pi / 30)
    op = OperatingPoint(cycle=cyc, duration=None, name="1000 rpm")
    kw = dict(contact=contact, n_steps=16, options=ef.FilmOptions(tilt=(0.0, 3e-4)), max_steps=12,
              criteria=Criteria(peak_asperity_pressure=1e6))
    return geom, oil, mesh, op, WearModel(coefficient=1e-16, max_depth_increment=0.3e-6), kw


def test_running_in_of_a_misaligned_bearing(small_misaligned):
    geom, oil, mesh, op, wm, kw = small_misaligned
    res = run_running_in(mesh, geom, oil, op, wm, **kw)
    peak = np.array([r.peak_asperity_pressure for r in res.records])
    share = np.array([r.asperity_load_share for r in res.records])
    # measured 59.9, 21.9, 6.8, 6.0, 3.5, 1.11, 1.06, 0.94 MPa: the steps after 3.5 MPa are
    # shortened (0.1 and 0.15 of a full step) to land on the 1 MPa threshold
    assert np.all(np.diff(peak) < 0)
    assert peak[-1] < 1e6 < peak[0]  # ends below the threshold
    # ... close to it: a full step past it (the log-linear trend of the last two steps) would
    # end near 1.1 MPa x (1.1 / 3.5) = 0.35 MPa; the landing's error is that of the trend's
    # extrapolation over 0.15 step
    assert peak[-1] > 0.85e6
    # the last record is the run-in state: its cycle ran on the final profile, unworn further
    assert res.records[-1].max_increment == 0.0 and res.records[-1].duration == 0.0
    assert res.records[-2].max_increment < 0.5 * wm.max_depth_increment
    assert share[-1] < 0.1 * share[0]
    wear = res.profile
    # tilt +Y towards +z: contact (and wear) only near the upper shell's +z edge
    upper_edge = (np.abs(mesh.phi - np.pi / 2) < 1.2) & (mesh.z > 0.004)
    assert wear[~upper_edge].max() < 0.05 * wear.max()
    assert np.all(wear >= 0.0)
    t = np.array([r.operating_time for r in res.records])
    assert np.all(np.diff(t[:-1]) > 0) and t[-1] == t[-2]
    # the increments respect the cap
    assert max(r.max_increment for r in res.records) <= wm.max_depth_increment * (1 + 1e-12)


def test_checkpoint_resume_gives_the_same_profile(small_misaligned, tmp_path):
    geom, oil, mesh, op, wm, kw = small_misaligned
    kw = dict(kw, max_steps=4)
    seen = []
    full = run_running_in(mesh, geom, oil, op, wm, on_step=lambda r, o: seen.append((r, o)), **kw)
    # on_step sees each record with the orbit of the cycle it ran on (n_steps + 1 states)
    assert [r.step for r, _ in seen] == [0, 1, 2, 3]
    assert all(o is not None and len(o) == kw["n_steps"] + 1 for _, o in seen)
    ck = tmp_path / "ck.npz"
    gen = running_in(mesh, geom, oil, op, wm, checkpoint=ck, **kw)
    next(gen)
    next(gen)
    gen.close()  # "killed" after two finished steps
    assert ck.exists()
    again = []
    resumed = run_running_in(mesh, geom, oil, op, wm, checkpoint=ck,
                             on_step=lambda r, o: again.append((r, o)), **kw)
    assert len(resumed.records) == 4
    # resumed: the earlier finished step has no orbit, the last finished one the checkpoint's,
    # the new steps their own. The same run to the Newton tolerance (1e-9, the scaled
    # residual): the warm start is restored exactly from the checkpoint, but the solver
    # workspace kept with the mesh between solves (its caches, the border's kept Schur
    # factors and how many GMRES iterations they have served) depends on what ran before in
    # this process; other kept factors change the linear solves within their forcing term
    # (min(1e-2, 1e-2 r)), which moves the converged steps within the Newton tolerance.
    # Measured: bit for bit alone; after this module's earlier tests 1.6e-11 and 4.2e-11 of
    # the peak pressure in the orbits, 8.5e-12 of the deepest wear, 1.7e-10 of the peak
    # asperity pressures; 3.7e-10 of the peak pressure in an orbit with other test files
    # run before in the same worker. The bounds below keep a factor 5 or more over those.
    assert again[0][1] is None and all(o is not None for _, o in again[1:])
    for k in (1, 3):
        np.testing.assert_allclose(again[k][1].pressure, seen[k][1].pressure, rtol=0,
                                   atol=2e-9 * seen[k][1].pressure.max())
    np.testing.assert_allclose(resumed.profile, full.profile, rtol=0, atol=1e-9 * full.profile.max())
    assert [r.peak_asperity_pressure for r in resumed.records] == \
        pytest.approx([r.peak_asperity_pressure for r in full.records], rel=1e-8)
    with pytest.raises(TypeError, match="on_step must be a callable or None, got int"):
        next(running_in(mesh, geom, oil, op, wm, on_step=3, **kw))
    # a checkpoint of another case is refused
    with pytest.raises(ValueError, match="different case"):
        list(running_in(mesh, geom, oil, op, WearModel(2e-16, 0.3e-6), checkpoint=ck, **kw))


def test_profile_export_import_round_trip(tmp_path):
    geom = ef.BearingGeometry(diameter=0.04, width=0.016, radial_clearance=20e-6)
    mesh = ef.film_mesh(geom, 32, 8)
    prof = 1e-6 * np.maximum(0, np.cos(mesh.phi - np.pi / 2)) * (mesh.z / 0.008) ** 2
    save_profile(tmp_path / "worn.npz", mesh, prof)
    np.testing.assert_array_equal(load_profile(tmp_path / "worn.npz", mesh), prof)
    # onto another mesh: interpolated (P1 of a smooth field: error O(h^2))
    fine = ef.film_mesh(geom, 64, 16)
    exact = 1e-6 * np.maximum(0, np.cos(fine.phi - np.pi / 2)) * (fine.z / 0.008) ** 2
    assert np.abs(load_profile(tmp_path / "worn.npz", fine) - exact).max() < 0.05e-6


def test_steps_land_on_a_near_threshold(small_misaligned):
    # the new shell's 59.9 MPa against a 40 MPa criterion: a full 0.3 um step would end far
    # below it (21.9 MPa); the first step lands by the contact model's own slope, short of
    # the threshold (the film follows the wear), the second by the trend of the first
    geom, oil, mesh, op, wm, kw = small_misaligned
    kw = dict(kw, criteria=Criteria(peak_asperity_pressure=40e6))
    res = run_running_in(mesh, geom, oil, op, wm, **kw)
    peak = [r.peak_asperity_pressure for r in res.records]
    inc = [r.max_increment for r in res.records]
    # measured: 59.9, 46.2, 39.5 MPa after 0.084 and 0.046 um
    assert len(res.records) == 3 and inc[-1] == 0.0
    assert 0.1 * wm.max_depth_increment <= inc[0] < 0.5 * wm.max_depth_increment
    assert peak[1] > 40e6 > peak[2] > 0.95 * 40e6  # 1.2 % below the threshold


def _record(peak, increment, share=0.5, point=0):
    return RunningInRecord(step=0, point=point, point_name="", operating_time=0.0, duration=1.0,
                           peak_asperity_pressure=peak, asperity_load_share=share, gap_min=0.0,
                           p_max=0.0, friction_power=0.0, friction_torque=0.0,
                           max_wear_depth=increment, max_increment=increment, worn_volume=0.0,
                           cycles=1)


def test_steps_to_run_in_follow_the_trend():
    """The progress bar's estimate: a peak asperity pressure halving per 0.25 um of wear,
    8 -> 4 MPa over the last step, reaches 1 MPa after 0.5 um more from the last cycle, of
    which the last step's 0.25 um is worn already: one more full step, then the step whose
    cycle is run in."""
    crit = Criteria(peak_asperity_pressure=1e6, asperity_load_share=0.0)
    inc = 0.25e-6
    recs = [_record(8e6, inc), _record(4e6, inc)]
    assert crit.steps_to_run_in(recs, inc) == 2
    assert crit.steps_to_run_in(recs, inc / 2) == 3  # half the increment: twice the steps
    # from 16 MPa: 1 MPa is 4 halvings away, 3 after this step's wear
    assert crit.steps_to_run_in([_record(32e6, inc), _record(16e6, inc)], inc) == 4
    assert crit.steps_to_run_in([_record(4e6, inc), _record(0.5e6, 0.0)], inc) == 0  # run in
    # not falling, or no active contact criterion: no estimate
    assert crit.steps_to_run_in([_record(4e6, inc), _record(5e6, inc)], inc) is None
    assert Criteria(peak_asperity_pressure=0.0, asperity_load_share=0.0).steps_to_run_in(
        recs, inc) is None
    assert crit.steps_to_run_in([_record(4e6, inc)], inc) is None  # one step, no contact law
    with pytest.raises(ValueError, match="max_depth_increment"):
        crit.steps_to_run_in(recs, -1.0)


def test_running_in_bar_total_is_the_estimate():
    from types import SimpleNamespace

    from ehdfem.cases.runners import _bar_total
    from ehdfem.wear import WearModel

    inc = 0.25e-6
    cycle = LoadCycle.pulsating(80e3, 4e3, 80.0, 300.0, np.pi / 2)
    crit = Criteria(peak_asperity_pressure=1e6, asperity_load_share=0.0)
    wear = WearModel(coefficient=1e-17, max_depth_increment=inc)
    one = SimpleNamespace(points=(OperatingPoint(cycle),), criteria=crit, contact=None)
    recs = [_record(8e6, inc), _record(4e6, inc)]
    assert _bar_total(recs, one, wear, 20) == 4  # two done, two to come
    assert _bar_total(recs, one, wear, 3) == 3  # never beyond max_steps
    assert _bar_total(recs[:1], one, wear, 20) == 20  # no trend yet (and no contact law)
    # a point with a duration ends by time: the step limit stays the total
    timed = SimpleNamespace(points=(OperatingPoint(cycle, duration=60.0),), criteria=crit,
                            contact=None)
    assert _bar_total(recs, timed, wear, 20) == 20
