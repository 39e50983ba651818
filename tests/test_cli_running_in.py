"""Case kinds "ehd" and "running_in" on the command line: validation, runs, resume, profiles.

Small cases (a 24 x 6 film, 8 steps per load cycle, at most two running-in steps, the
shaft but no housing): the whole module runs in well under a minute.
"""

import contextlib
import io
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from _cases import RIG_BEARING, SHAFT, mesh_table

import ehdfem as ef
from ehdfem.cases import CaseError, load_case, parse_case
from ehdfem.cases.summary import RESULT_UNITS
from ehdfem.cli import main
from ehdfem.io import read_vtu, read_vtu_series
from ehdfem.running_in.checkpoint import CHECKPOINT_NAME
from ehdfem.running_in.loop import load_profile
from ehdfem.running_in.summary import worn_zone

ROOT = Path(__file__).resolve().parents[1]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
B = 17.2e-3  # m, bearing width

BEARING = RIG_BEARING + mesh_table(axial_grading=0.6)

CONTACT = """
[contact]
sigma_journal = 0.13e-6
sigma_shell = 0.28e-6
eta_beta_sigma = 0.05
sigma_over_beta = 1e-3
E_journal = 210e9
nu_journal = 0.3
E_shell = 70e9
nu_shell = 0.33
"""


# a shaft that stops short of the bearing's edge at z = -B/2
SHORT_SHAFT = """
[shaft]
supports = [0.0, 40e-3]

[[shaft.sections]]
z_start = -5e-3
z_end = 50e-3
diameter = 47.8e-3
E = 210e9
nu = 0.3
"""

EHD = (
    '[case]\nkind = "ehd"\n'
    + BEARING
    + CONTACT
    + SHAFT
    + """
[operating]
speed_rpm = 3000.0
load_N = [0.0, 40e3]

[assumptions]
load = "40 kN, small test"
"""
)

RUNNING_IN = (
    '[case]\nkind = "running_in"\n'
    + BEARING
    + CONTACT
    + SHAFT
    + """
[operating]
temperature_C = 100.0

[programme]
type = "single"
speed_rpm = 3000.0
peak_N = 40e3
minimum_N = 4e3
frequency_Hz = 80.0

[wear]
coefficient = 1e-17
max_depth_increment = 0.5e-6

[criteria]
peak_asperity_pressure = 1e5

[running_in]
n_steps = 8
max_steps = {max_steps}
"""
)


def _write(folder, text, name="case.toml"):
    path = Path(folder) / name
    path.write_text(text)
    return path


def _run(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(argv)
    return status, out.getvalue(), err.getvalue()


def _edit(text, old, new):
    assert old in text, old
    return text.replace(old, new, 1)


def _png_ok(path):
    with open(path, "rb") as f:
        return f.read(8) == PNG_MAGIC and Path(path).stat().st_size > 5000


# ---------------------------------------------------------------------------------------------
# the case files


def test_ehd_and_running_in_defaults_and_round_trip(tmp_path):
    case = load_case(_write(tmp_path, EHD))
    assert case.kind == "ehd" and case.housing is None and case.contact is not None
    sh = case.shaft
    assert sh.supports == (-23.1e-3, 23.1e-3) and sh.support_stiffness is None
    assert sh.shear_deformation and len(sh.sections) == 3
    assert sh.sections[0].inner_diameter == 0.0
    assert sh.span == pytest.approx((-35.6e-3, 35.6e-3))
    assert parse_case(case.to_dict()) == case

    case = load_case(_write(tmp_path, RUNNING_IN.format(max_steps=2)))
    assert case.kind == "running_in"
    ri, cr = case.running_in, case.criteria
    assert (ri.n_steps, ri.max_steps, ri.max_cycles, ri.checkpoint) == (8, 2, 10, True)
    assert (cr.peak_asperity_pressure, cr.asperity_load_share, cr.min_increment) == (1e5, 1e-3, 1e-9)
    assert case.programme.duration_s is None and case.programme.direction_deg == 90.0
    (point,) = case.programme.build(100.0)
    assert point.duration is None and point.temperature == 100.0 and point.name == "3000 rpm"
    assert point.cycle.period == pytest.approx(1 / 80.0)
    np.testing.assert_allclose(point.cycle.load(1 / 160.0), [0.0, 40e3], atol=1e-6)
    assert parse_case(case.to_dict()) == case


def test_rig_programme_defaults(tmp_path):
    text = _edit(
        RUNNING_IN.format(max_steps=2),
        'type = "single"\nspeed_rpm = 3000.0\npeak_N = 40e3\nminimum_N = 4e3\nfrequency_Hz = 80.0',
        'type = "rig"\npeak_N = 80e3\nminimum_N = 4e3',
    )
    case = load_case(_write(tmp_path, text))
    pg = case.programme
    assert pg.frequency_Hz == 80.0 and pg.step_duration_s == 1200.0
    assert pg.speeds_rpm[:7] == (1000.0, 2000.0, 3000.0, 4000.0, 5000.0, 6000.0, 7000.0)
    points = pg.build(100.0)
    assert len(points) == 13 and points[6].name == "7000 rpm"
    assert all(p.duration == 1200.0 for p in points)
    assert points[6].cycle.speed(0.0) == pytest.approx(7000 * math.pi / 30)


@pytest.mark.parametrize(
    ("text", "key", "fragment"),
    [
        (_edit(EHD, SHAFT, ""), "shaft", "needs a [shaft] section"),
        (_edit(EHD, "z_end = -10.6e-3", "z_end = -40e-3"), "shaft.sections[0].z_end", "exceed"),
        (_edit(EHD, "diameter = 54e-3", "diamter = 54e-3"), "shaft.sections[0].diamter",
         "did you mean 'diameter'"),
        (_edit(EHD, "nu = 0.3", "nu = 0.5"), "shaft.sections[0].nu", "< 0.5"),
        (_edit(EHD, "z_start = -10.6e-3", "z_start = -10.0e-3"), "shaft.sections",
         "gap between"),
        (_edit(EHD, "supports = [-23.1e-3, 23.1e-3]", "supports = [-23.1e-3, 23.1e-3]\n"
               "support_stiffness = [1e9]"), "shaft.support_stiffness", "one entry per support"),
        (_edit(EHD, "supports = [-23.1e-3, 23.1e-3]", "supports = [-23.1e-3]"),
         "shaft.supports", "rigid-body mode"),
        (_edit(EHD, "supports = [-23.1e-3, 23.1e-3]", "supports = [-23.1e-3, 50e-3]"),
         "shaft.supports", "must lie on the shaft"),
        (_edit(EHD, SHAFT, SHORT_SHAFT), "shaft.sections", "must cover the bearing width"),
        (EHD + '\n[housing]\nmesh = "nowhere.msh"\nlining_E = 70e9\nlining_nu = 0.33\n',
         "housing.mesh", "file not found"),
        (EHD + '\n[housing]\nmesh = "x.msh"\nlining_E = 70e9\nlining_nu = 0.33\norder = 3\n',
         "housing.order", "1 or 2"),
        (EHD + '\n[housing]\nmesh = "x.msh"\nlining_E = 70e9\n', "housing.lining_nu", "required"),
        (_edit(EHD, "radial_clearance = 24e-6", 'radial_clearance = 24e-6\nprofile_file = "w.txt"'),
         "geometry.profile_file", ".npz"),
        (_edit(EHD, "radial_clearance = 24e-6", 'radial_clearance = 24e-6\nprofile_file = "w.npz"'),
         "geometry.profile_file", "file not found"),
        (_edit(RUNNING_IN.format(max_steps=2), CONTACT, ""), "contact", "required"),
        (_edit(RUNNING_IN.format(max_steps=2), 'type = "single"', 'type = "steps"'),
         "programme.type", "'single', 'rig'"),
        (_edit(RUNNING_IN.format(max_steps=2), "minimum_N = 4e3", "minimum_N = 50e3"),
         "programme.minimum_N", "exceeds peak_N"),
        (_edit(RUNNING_IN.format(max_steps=2), "temperature_C = 100.0",
               "temperature_C = 100.0\nspeed_rpm = 3000.0"), "operating.speed_rpm", "[programme]"),
        (_edit(RUNNING_IN.format(max_steps=2), "coefficient = 1e-17\n", ""), "wear.coefficient",
         "required"),
        (_edit(RUNNING_IN.format(max_steps=2), "peak_asperity_pressure = 1e5",
               "asperity_load_share = 2.0"), "criteria.asperity_load_share", "<= 1"),
        (_edit(RUNNING_IN.format(max_steps=2), "n_steps = 8", "n_steps = 3"), "running_in.n_steps",
         ">= 4"),
        (_edit(RUNNING_IN.format(max_steps=2), "n_steps = 8", "n_steps = 8\ncheckpoint = 1"),
         "running_in.checkpoint", "true or false"),
        (_edit(RUNNING_IN.format(max_steps=2), "n_steps = 8", "n_steps = 8\nnewton_tol = 0.0"),
         "running_in.newton_tol", "> 0"),
        (RUNNING_IN.format(max_steps=2) + "\n[load_cycle]\ntype = \"pulsating\"\n", "load_cycle",
         "unknown section"),
    ],
)
def test_invalid_sections_name_the_key(tmp_path, text, key, fragment):
    with pytest.raises(CaseError) as err:
        load_case(_write(tmp_path, text))
    assert err.value.key == key, str(err.value)
    assert fragment in str(err.value)
    status, out, msg = _run(["check", str(tmp_path / "case.toml")])
    assert status == 2 and out == ""
    assert msg.startswith("ehdfem: error: ") and key in msg and "\n" not in msg.strip()


def test_newton_tol_reaches_the_load_cycles(tmp_path, monkeypatch):
    """``[running_in] newton_tol`` (default 1e-6) is the tolerance of every step of the
    load cycles (``CycleSettings.tol``, the keyword ``tol`` of ``run_load_cycle``)."""
    from ehdfem.cases import runners
    from ehdfem.running_in import loop

    seen = []

    class Stop(Exception):
        pass

    def spy(*args, **kw):
        seen.append(kw["tol"])
        raise Stop

    monkeypatch.setattr(loop, "run_load_cycle", spy)
    for text, tol in ((RUNNING_IN.format(max_steps=2), 1e-6),
                      (_edit(RUNNING_IN.format(max_steps=2), "n_steps = 8",
                             "n_steps = 8\nnewton_tol = 1e-9"), 1e-9)):
        with pytest.raises(Stop):
            runners.run_case(load_case(_write(tmp_path, text)), tmp_path / f"o{tol:g}")
    assert seen == [1e-6, 1e-9]


def test_relative_files_are_taken_from_the_case_folder(tmp_path):
    sub = tmp_path / "cases"
    sub.mkdir()
    (tmp_path / "w.npz").write_bytes(b"")
    text = _edit(EHD, "radial_clearance = 24e-6", 'radial_clearance = 24e-6\nprofile_file = "../w.npz"')
    case = load_case(_write(sub, text))
    assert case.geometry.profile_file == "../w.npz"


def test_every_result_key_has_a_unit():
    for k in ("max_wear_depth", "max_wear_location", "worn_zone_axial_extent",
              "worn_zone_circumferential_extent", "shaft_deflection_center", "operating_time",
              "peak_asperity_pressure_first", "asperity_load_share_first", "gap_min_z"):
        assert k in RESULT_UNITS


def test_worn_zone_extents_on_a_known_field():
    geom = ef.BearingGeometry(diameter=47.8e-3, width=B, radial_clearance=24e-6)
    mesh = ef.film_mesh(geom, 36, 8)  # uniform: stations every B/8, angles every 10 deg
    phi = np.mod(mesh.phi, 2 * np.pi)
    # worn where z >= B/4 and 60 deg <= phi <= 120 deg, deepest at (90 deg, +B/2)
    inside = (mesh.z >= B / 4 - 1e-12) & (np.abs(phi - np.pi / 2) <= np.pi / 6 + 1e-9)
    wear = np.where(inside, 1e-6 * (1 + (mesh.z - B / 4) / B - np.abs(phi - np.pi / 2)), 0.0)
    zone = worn_zone(mesh, wear)
    assert zone["max_wear_depth"] == pytest.approx(wear.max())
    np.testing.assert_allclose(zone["max_wear_location"], [np.pi / 2, B / 2], atol=1e-12)
    # axial profile (deepest around): 0 at B/8, 1, 1.125, 1.25 um at B/4, 3B/8, B/2; the 5 %
    # contour (0.0625 um) lies on the linear interpolant between B/8 and B/4
    thr = 0.05 * 1.25e-6
    z_contour = B / 8 + (thr / 1e-6) * (B / 8)
    assert zone["worn_zone_axial_extent"] == pytest.approx(B / 2 - z_contour, rel=1e-12)
    np.testing.assert_allclose(zone["worn_zone_axial_extent_per_edge"], [0.0, B / 2 - z_contour],
                               rtol=1e-12, atol=1e-15)
    # circumferential profile (deepest across, at z = B/2): above the threshold from 60 to 120
    # deg, 0 at 50 and 130 deg, the contour on the interpolant in each of those two cells
    f60 = 1e-6 * (1.25 - np.pi / 6)
    expect = np.radians(60.0) + 2 * np.radians(10.0) * (1 - thr / f60)
    assert zone["worn_zone_circumferential_extent"] == pytest.approx(expect, rel=1e-12)
    assert zone["worn_zone_threshold"] == 0.05
    assert zone["max_wear_depth_mid_plane"] == 0.0
    none = worn_zone(mesh, np.zeros(mesh.n_dofs))
    assert none["max_wear_depth"] == 0.0 and none["worn_zone_axial_extent"] == 0.0


# ---------------------------------------------------------------------------------------------
# kind "ehd"


def test_ehd_case_end_to_end(tmp_path):
    path = _write(tmp_path, EHD)
    out = tmp_path / "out"
    status, text, err = _run(["run", str(path), "--out", str(out), "--quiet"])
    assert status == 0, err
    assert text == ""
    s = json.loads((out / "summary.json").read_text())
    assert s["kind"] == "ehd" and s["results"]["p_max"] == s["p_max"]
    for k in ("eccentricity_ratio", "attitude_angle", "p_max", "gap_min", "gap_min_z",
              "friction_torque", "friction_power", "side_flow", "supply_flow",
              "peak_asperity_pressure", "asperity_load_share", "shaft_deflection_center",
              "shaft_deflection_edge_to_center"):
        assert k in s, k
        assert k in s["units"], k
    # the bending shaft loads the edges: the smallest gap is at an axial edge
    assert abs(s["gap_min_z"]) == pytest.approx(B / 2, rel=1e-9)
    assert s["peak_asperity_pressure"] > 0 and 0 < s["asperity_load_share"] < 1
    assert s["equilibrium_residual"] < 1e-6
    sd = s["shaft_deflection"]
    assert len(sd["z_stations"]) == len(sd["deflection_y"]) >= 7
    assert s["units"]["shaft_deflection"]["deflection_y"] == "m"
    # the journal bends down under the load, most at the centre (wY < 0, relative to the edges)
    assert s["shaft_deflection_center"][1] < 0 and s["shaft_deflection_edge_to_center"][1] < 0
    assert s["case"]["housing"] is None
    for name in ("pressure", "fill_fraction", "gap", "asperity_pressure", "shaft_deflection"):
        assert _png_ok(out / f"{name}.png"), name
    vtu = read_vtu(out / "film.vtu")
    assert {"pressure", "gap", "asperity_pressure"} <= set(vtu.point_data)


def test_ehd_case_with_a_housing(tmp_path, monkeypatch):
    # a P1 rod with a truncated compliance keeps this fast; the mesh path is relative to the
    # case file's folder (here far from the repository), and the cache goes to tmp_path
    monkeypatch.setenv("EHDFEM_CACHE", str(tmp_path / "cache"))
    mesh = os.path.relpath(ROOT / "meshes" / "rod_coarse.msh", tmp_path)
    text = EHD + (
        f'\n[housing]\nmesh = "{Path(mesh).as_posix()}"\nlining_E = 70e9\nlining_nu = 0.33\n'
        "order = 1\nn_modes = 20\n"
    )
    path = _write(tmp_path, text)
    status, _, err = _run(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"])
    assert status == 0, err
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["housing_modes"] == 20 and 0 < s["housing_compliance_error"] < 1
    # the bore opens under the film pressure (positive outwards) somewhere
    assert s["housing_displacement_max"] > 0
    assert s["units"]["housing_displacement_max"] == "m"
    assert abs(s["gap_min_z"]) == pytest.approx(B / 2, rel=1e-9)
    assert "housing_displacement" in read_vtu(tmp_path / "out" / "film.vtu").point_data
    assert any((tmp_path / "cache").iterdir())


# ---------------------------------------------------------------------------------------------
# kind "running_in": one step, then resumed for a second


@pytest.fixture(scope="module")
def running_in_runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("running_in")
    out = folder / "out"
    path = _write(folder, RUNNING_IN.format(max_steps=1))
    first = _run(["run", str(path), "--out", str(out), "--quiet"])
    assert first[0] == 0, first[2]
    s1 = json.loads((out / "summary.json").read_text())
    path.write_text(RUNNING_IN.format(max_steps=2))
    second = _run(["run", str(path), "--out", str(out)])
    assert second[0] == 0, second[2]
    s2 = json.loads((out / "summary.json").read_text())
    return folder, out, s1, s2, second[1]


def test_running_in_summary(running_in_runs):
    _, out, s1, s2, _ = running_in_runs
    assert s1["steps"] == 1 and s1["steps_resumed"] == 0 and s1["stopped_by"] == "max_steps"
    s = s2
    assert s["kind"] == "running_in" and s["steps"] == 2
    for k in ("max_wear_depth", "max_wear_location", "worn_zone_axial_extent",
              "worn_zone_circumferential_extent", "peak_asperity_pressure",
              "peak_asperity_pressure_first", "asperity_load_share", "asperity_load_share_first",
              "gap_min", "p_max", "friction_power"):
        assert k in s and k in s["units"], k
    h = s["history"]
    for k, v in h.items():
        assert len(v) == s["steps"], k
    assert s["units"]["history"]["operating_time"] == "s"
    assert h["step"] == [0, 1]
    assert np.all(np.diff(h["operating_time"]) > 0)
    assert s["max_wear_depth"] == pytest.approx(h["max_wear_depth"][-1])
    assert s["max_wear_depth"] <= 2 * 0.5e-6 * (1 + 1e-12)  # capped per step
    assert s["peak_asperity_pressure_first"] == h["peak_asperity_pressure"][0]
    assert s["peak_asperity_pressure"] == h["peak_asperity_pressure"][-1]
    # wear makes room: the contact falls from the first step to the second
    assert s["peak_asperity_pressure"] < s["peak_asperity_pressure_first"]
    # edge loading: the deepest wear is at an axial edge of the loaded upper shell
    phi, z = s["max_wear_location"]
    assert abs(z) == pytest.approx(B / 2, rel=1e-9)
    assert abs(phi - np.pi / 2) < np.radians(45)
    assert 0 < s["worn_zone_axial_extent"] <= B
    assert 0 < s["worn_zone_circumferential_extent"] < np.pi
    assert s["final_peak_load"]["peak_asperity_pressure"] >= 0


def test_running_in_files(running_in_runs):
    folder, out, _, s, text = running_in_runs
    for name in ("wear", "wear_axial_profile", "wear_circumferential_profile", "history",
                 "final_pressure", "final_gap", "final_asperity_pressure"):
        assert _png_ok(out / f"{name}.png"), name
        assert f"{name}.png" in s["files"].values()
    vtu = read_vtu(out / "final.vtu")
    assert {"pressure", "gap", "asperity_pressure", "wear"} <= set(vtu.point_data)
    series = read_vtu_series(out / s["files"]["wear_series"])
    assert len(series) == 2 and "wear" in series[-1][1]
    # the worn profile loads back onto the mesh (and onto another one, interpolated)
    geom = load_case(folder / "case.toml").geometry.build()
    mesh = ef.film_mesh(geom, 24, 6, axial_grading=0.6)
    prof = load_profile(out / "worn_profile.npz", mesh)
    assert prof.max() == pytest.approx(s["max_wear_depth"], rel=1e-12)
    other = load_profile(out / "worn_profile.npz", ef.film_mesh(geom, 30, 8, axial_grading=0.5))
    assert 0 < other.max() <= prof.max() * (1 + 1e-9)
    # the stdout table ends with one line per step
    assert "per step" in text and text.count("3000 rpm") == 2


def test_running_in_resumes_from_the_checkpoint(running_in_runs):
    _, out, s1, s2, _ = running_in_runs
    assert (out / CHECKPOINT_NAME).is_file()
    assert s2["steps_resumed"] == 1
    # the first step is the checkpoint's, not a new computation: identical to the last digit
    for k, v in s1["history"].items():
        assert s2["history"][k][0] == v[0], k


def test_the_final_state_starts_from_the_last_cycle(running_in_runs):
    """The quasi-static film at peak load on the worn shell (the final maps): Newton from
    the last load cycle's state nearest the peak load (the orbit the checkpoint keeps) is
    the cold start's state (load continuation) to the Newton tolerance: 1e-7 relative on
    every scalar (the two Newton runs stop at different residuals below 1e-10)."""
    from ehdfem.cases import runners
    from ehdfem.running_in.loop import WarmState

    folder, out, _, s2, _ = running_in_runs
    case = load_case(folder / "case.toml")
    setup = runners._set_up_running_in(case, out)
    with np.load(out / CHECKPOINT_NAME) as a:
        orbit = WarmState.from_arrays(a).orbit
    assert orbit is not None and len(orbit) == case.running_in.n_steps + 1
    profile = np.load(out / "worn_profile.npz")["profile"]
    args = (setup.mesh, setup.geom, setup.oil, setup.points[0], case.operating, profile,
            setup.contact, setup.elastic)
    warm, cold = runners._final_state(*args, orbit), runners._final_state(*args)
    for key in ("p_max", "gap_min", "peak_asperity_pressure", "friction_power"):
        assert getattr(warm[0], key) == pytest.approx(getattr(cold[0], key), rel=1e-7), key
        assert s2["final_peak_load"][key] == pytest.approx(getattr(cold[0], key), rel=1e-7), key
    np.testing.assert_allclose(warm[1], cold[1], rtol=0, atol=1e-7 * case.geometry.radial_clearance)


def test_a_changed_case_refuses_the_checkpoint(running_in_runs):
    folder, out, *_ = running_in_runs
    text = _edit(RUNNING_IN.format(max_steps=2), "coefficient = 1e-17", "coefficient = 3e-17")
    path = _write(folder, text, "changed.toml")
    status, _, err = _run(["run", str(path), "--out", str(out), "--quiet"])
    assert status == 1
    assert "different case (changed: wear)" in err


def test_a_worn_profile_feeds_a_later_case(running_in_runs, tmp_path):
    _, out, _, s, _ = running_in_runs
    static = (
        '[case]\nkind = "static"\n'
        + _edit(BEARING, "radial_clearance = 24e-6",
                f'radial_clearance = 24e-6\nprofile_file = "{(out / "worn_profile.npz").as_posix()}"')
        + '\n[operating]\nspeed_rpm = 3000.0\nload_N = [0.0, 8000.0]\n'
    )
    status, _, err = _run(["run", str(_write(tmp_path, static)), "--out", str(tmp_path / "w"), "-q"])
    assert status == 0, err
    worn = json.loads((tmp_path / "w" / "summary.json").read_text())
    plain = _edit(static, "profile_file", "# profile_file")
    status, _, err = _run(["run", str(_write(tmp_path, plain, "plain.toml")), "--out",
                           str(tmp_path / "p"), "-q"])
    assert status == 0, err
    smooth = json.loads((tmp_path / "p" / "summary.json").read_text())
    # material removed where the journal runs: a thicker film there at the same load
    assert worn["case"]["geometry"]["profile_file"].endswith("worn_profile.npz")
    assert worn["gap_min"] != pytest.approx(smooth["gap_min"], rel=1e-6)


def test_resolution_and_error_estimate_in_the_summary(tmp_path):
    # the study's convergence.json lends its estimates to a run at its base resolution only
    study = {"resolution": {"n_circumferential": 24, "n_axial": 6, "axial_grading": 0.6,
                            "circumferential_zone_deg": None, "circumferential_refinement": 1.0,
                            "n_steps": 8, "max_depth_increment": 0.5e-6, "housing_mesh": None},
             "headlines": {"max_wear_depth": {"base": 1e-6, "base_error": 4e-8,
                                              "relative_error": 0.0417, "extrapolated": 0.96e-6,
                                              "uncertainty": 1e-8,
                                              "families": {
                                                  # base error 3e-8 of the 4e-8 from the steps
                                                  "time": {"levels": [8, 12],
                                                           "values": [1e-6, 0.985e-6],
                                                           "extrapolated": 0.97e-6,
                                                           "base_error": 3e-8}}}}}
    (tmp_path / "conv.json").write_text(json.dumps(study))
    text = RUNNING_IN.format(max_steps=1).replace(
        "max_steps = 1\n", 'max_steps = 1\nerror_estimate = "conv.json"\n')
    status, out, _ = _run(["run", str(_write(tmp_path, text)), "--out", str(tmp_path / "a")])
    assert status == 0
    s = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert s["resolution"]["n_circumferential"] == 24 and s["resolution"]["n_steps"] == 8
    assert s["resolution"]["max_depth_increment"] == 0.5e-6
    e = s["discretisation_error"]
    assert e["status"] == "from the convergence study at this resolution"
    assert e["max_wear_depth"]["relative_error"] == 0.0417
    assert "resolution: 24 x 6 film, 8 steps per cycle, 0.5 um per step" in out
    assert "deepest wear: estimated discretisation error +0.04 um (4.2 %)" in out
    assert "error estimates from the convergence study at this resolution" in out
    # the study's refined level of one family: the other families' base errors (1e-8) plus
    # this family's own at that level (0.985 - 0.97 um), against the same extrapolation
    level = text.replace("n_steps = 8", "n_steps = 12")
    status, out, _ = _run(["run", str(_write(tmp_path, level, "b.toml")), "--out",
                           str(tmp_path / "b")])
    e = json.loads((tmp_path / "b" / "summary.json").read_text())["discretisation_error"]
    assert status == 0
    assert e["status"] == "from the convergence study: its time family's level 1 (n_steps = 12)"
    assert e["max_wear_depth"]["base_error"] == pytest.approx(1e-8 + 1.5e-8, rel=1e-9)
    assert e["max_wear_depth"]["extrapolated"] == 0.96e-6
    assert e["max_wear_depth"]["relative_error"] == pytest.approx(2.5e-8 / 0.96e-6, rel=1e-9)
    assert "deepest wear: estimated discretisation error +0.025 um (2.6 %)" in out
    # another resolution: no estimate, and the summary says why
    other = text.replace("n_steps = 8", "n_steps = 10")
    status, out, _ = _run(["run", str(_write(tmp_path, other, "c.toml")), "--out",
                           str(tmp_path / "c")])
    e = json.loads((tmp_path / "c" / "summary.json").read_text())["discretisation_error"]
    assert status == 0 and e["status"] == "the study's base resolution differs (n_steps)"
    assert "discretisation error: the study's base resolution differs (n_steps)" in out


def test_a_truncated_housing_gets_the_estimate_of_its_studys_variant(tmp_path):
    # the housing's modes are part of the resolution: a run on fewer modes than the study's
    # base gets no estimate from the base, but the estimate of the study's variant at its
    # resolution (the base with housing.n_modes changed, one run: its difference from the
    # base added to the base's estimated error)
    from ehdfem.cases.runners import _error_estimate

    base = {"n_circumferential": 24, "n_axial": 6, "axial_grading": 0.6,
            "circumferential_zone_deg": None, "circumferential_refinement": 1.0, "n_steps": 8,
            "max_depth_increment": 0.5e-6, "housing_mesh": "rod.msh", "housing_modes": 300}
    entry = {"base": 1e-6, "base_error": 4e-8, "relative_error": 0.0417,
             "extrapolated": 0.96e-6, "uncertainty": 1e-8}
    study = {"resolution": base, "headlines": {"max_wear_depth": entry}}
    (tmp_path / "conv.json").write_text(json.dumps(study))
    text = RUNNING_IN.format(max_steps=1).replace(
        "max_steps = 1\n", 'max_steps = 1\nerror_estimate = "conv.json"\n')
    case = load_case(_write(tmp_path, text))
    full = _error_estimate(case, {"resolution": base})
    assert full["status"] == "from the convergence study at this resolution"
    fewer = {**base, "housing_modes": 150}
    e = _error_estimate(case, {"resolution": fewer})
    assert e["status"] == "the study's base resolution differs (housing_modes)"
    # -1e-9 m from the base: its error 4e-8 - 1e-9
    var = {"resolution": fewer, "headlines": {"max_wear_depth": {
        **entry, "base": 0.999e-6, "base_error": 3.9e-8, "relative_error": 3.9e-8 / 0.96e-6}}}
    study["variants"] = {"housing.n_modes = 150": var}
    (tmp_path / "conv.json").write_text(json.dumps(study))
    e = _error_estimate(case, {"resolution": fewer})
    assert e["status"] == ("from the convergence study: its variant housing.n_modes = 150 (one "
                           "run against the base)")
    assert e["max_wear_depth"]["base"] == 0.999e-6
    assert e["max_wear_depth"]["base_error"] == 3.9e-8
    assert e["max_wear_depth"]["extrapolated"] == 0.96e-6
    # the base's own run still gets the base's estimates
    assert _error_estimate(case, {"resolution": base})["max_wear_depth"]["base"] == 1e-6


def test_worn_zone_contour_converges_at_second_order():
    """The interpolated contour of a smooth edge-worn field: the 5 % contour of
    w = exp(-((B/2 - z) / l)^2) lies at l sqrt(ln 20) from the edge; linear interpolation
    between the axial nodes makes its error O(h^2) on uniform meshes (a cell-quantised
    extent would be O(h))."""
    geom = ef.BearingGeometry(diameter=47.8e-3, width=B, radial_clearance=24e-6)
    ell = 0.15 * B
    exact = ell * np.sqrt(np.log(20.0))
    levels = np.array([16, 32, 64, 128, 256])
    errors = []
    for n_axial in levels:
        mesh = ef.film_mesh(geom, 12, int(n_axial))
        wear = 1e-6 * np.exp(-(((B / 2 - mesh.z) / ell) ** 2))
        zone = worn_zone(mesh, wear)
        assert zone["worn_zone_axial_extent_per_edge"][0] == 0.0
        assert zone["worn_zone_axial_extent"] == pytest.approx(
            zone["worn_zone_axial_extent_per_edge"][1], rel=1e-12)
        errors.append(abs(zone["worn_zone_axial_extent_per_edge"][1] - exact))
    errors = np.array(errors) / exact
    # O(h^2): the interpolation error's constant depends on where the contour falls within
    # its cell, so the pairwise orders scatter (1.5 to 2.4 measured); the least-squares slope
    # over the five levels is 1.9 and error x n^2 stays within 5.8 to 9.2 while n^2 grows 256
    # times (a cell-quantised extent would grow like n there)
    slope = -np.polyfit(np.log(levels), np.log(errors), 1)[0]
    assert 1.6 < slope < 2.4, slope
    scaled = errors * levels.astype(float) ** 2
    assert scaled.max() < 2.0 * scaled.min(), scaled
    assert errors[-1] < 1e-3  # 256 axial cells: within 0.1 % of the exact contour
