"""Load-cycle case files and ``ehdfem run`` for kind "load_cycle"; the [contact] section.

Small cases (a 24 x 6 film, 24 steps per cycle): the whole module runs in well under 30 s.
"""

import contextlib
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
from _cases import RIG_BEARING, mesh_table

from ehdfem.cases import CaseError, load_case, parse_case
from ehdfem.cases.summary import RESULT_UNITS
from ehdfem.cli import main
from ehdfem.io import read_vtu_series

ROOT = Path(__file__).resolve().parents[1]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
N_STEPS = 24

BEARING = RIG_BEARING + mesh_table()

CYCLE = (
    """
[case]
kind = "load_cycle"
description = "small load cycle"
"""
    + BEARING
    + f"""
[operating]
speed_rpm = 3000.0

[load_cycle]
type = "pulsating"
peak_N = 20e3
minimum_N = 2e3
frequency_Hz = 80.0
n_steps = {N_STEPS}

[assumptions]
load = "2-20 kN at 80 Hz, assumed"
"""
)

CONTACT = """
[contact]
sigma_journal = 0.13e-6
sigma_shell = 0.28e-6
eta_beta_sigma = 0.05
sigma_over_beta = 1e-3
E_journal = 210e9
nu_journal = 0.3
E_shell = 210e9
nu_shell = 0.3
"""

STATIC_CONTACT = (
    """
[case]
kind = "static"
"""
    + BEARING
    + """
[operating]
speed_rpm = 100.0
load_N = [0.0, 8000.0]
"""
    + CONTACT
)


def _write(tmp_path, text, name="case.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _run(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(argv)
    return status, out.getvalue(), err.getvalue()


# ---------------------------------------------------------------------------------------------
# the case file


def test_load_cycle_defaults_and_round_trip(tmp_path):
    case = load_case(_write(tmp_path, CYCLE))
    lc = case.load_cycle
    assert case.kind == "load_cycle"
    assert (lc.n_steps, lc.max_cycles, lc.periodic_tol, lc.scheme) == (N_STEPS, 10, 1e-4, "bdf2")
    assert lc.snapshot_fractions == (0.0, 0.25, 0.5, 0.75)
    assert lc.direction_deg == 90.0 and lc.journal_mass is None
    assert case.contact is None  # no [contact]: smooth surfaces
    cycle = lc.build(case.operating)
    assert cycle.period == pytest.approx(1 / 80.0)
    np.testing.assert_allclose(cycle.load(0.0), [0.0, 2e3], atol=1e-9)
    np.testing.assert_allclose(cycle.load(cycle.period / 2), [0.0, 20e3], atol=1e-9)
    assert cycle.speed(0.0) == pytest.approx(100 * math.pi)
    resolved = case.to_dict()
    assert resolved["contact"] is None and resolved["load_cycle"]["type"] == "pulsating"
    assert parse_case(resolved) == case


def test_table_and_rotating_loads(tmp_path):
    table = CYCLE.replace(
        'type = "pulsating"\npeak_N = 20e3\nminimum_N = 2e3\nfrequency_Hz = 80.0',
        'type = "table"\ntime_s = [0.0, 0.004, 0.008]\n'
        "load_N = [[0.0, 2e3], [1e3, 12e3], [0.0, 4e3]]\nperiod_s = 0.01",
    )
    case = load_case(_write(tmp_path, table))
    cycle = case.load_cycle.build(case.operating)
    assert cycle.period == pytest.approx(0.01)
    np.testing.assert_allclose(cycle.load(0.002), [500.0, 7e3])
    np.testing.assert_allclose(cycle.load(0.009), [0.0, 3e3])  # back towards the first row
    assert parse_case(case.to_dict()) == case  # nested arrays survive the round trip
    rotating = CYCLE.replace(
        'type = "pulsating"\npeak_N = 20e3\nminimum_N = 2e3\nfrequency_Hz = 80.0',
        'type = "rotating"\nmagnitude_N = 5e3\nload_speed_rpm = 1500.0\nphase_deg = 90.0',
    )
    case = load_case(_write(tmp_path, rotating))
    cycle = case.load_cycle.build(case.operating)
    assert cycle.period == pytest.approx(0.04)
    np.testing.assert_allclose(cycle.load(0.0), [0.0, 5e3], atol=1e-9)
    np.testing.assert_allclose(cycle.load(0.01), [-5e3, 0.0], atol=1e-9)


_PULSE = 'type = "pulsating"\npeak_N = 20e3\nminimum_N = 2e3\nfrequency_Hz = 80.0'
_TABLE = (
    'type = "table"\ntime_s = [0.0, 0.005, 0.01]\nload_N = [[0.0, 2e3], [0.0, 9e3], [0.0, 2e3]]'
)


@pytest.mark.parametrize(
    "old, new, key, shown",
    [
        ("peak_N = 20e3", "peak_n = 20e3", "load_cycle.peak_n", "did you mean 'peak_N'"),
        ('type = "pulsating"', 'type = "sine"', "load_cycle.type", "'sine'"),
        (f"n_steps = {N_STEPS}", "n_steps = 24.5", "load_cycle.n_steps", "24.5"),
        (f"n_steps = {N_STEPS}", "n_steps = 3", "load_cycle.n_steps", ">= 4"),
        ("frequency_Hz = 80.0", 'frequency_Hz = "80"', "load_cycle.frequency_Hz", "'80'"),
        ("minimum_N = 2e3", "minimum_N = 30e3", "load_cycle.minimum_N", "30000.0"),
        ("minimum_N = 2e3", "minimum_N = 0.0", "load_cycle.minimum_N", "0.0"),
        (
            f"n_steps = {N_STEPS}",
            f'n_steps = {N_STEPS}\nscheme = "rk4"',
            "load_cycle.scheme",
            "'rk4'",
        ),
        (
            f"n_steps = {N_STEPS}",
            f"n_steps = {N_STEPS}\nsnapshot_fractions = [0.5, 0.25]",
            "load_cycle.snapshot_fractions[1]",
            "0.25",
        ),
        (
            f"n_steps = {N_STEPS}",
            f"n_steps = {N_STEPS}\nsnapshot_fractions = [0.0, 1.0]",
            "load_cycle.snapshot_fractions[1]",
            "< 1",
        ),
        (
            f"n_steps = {N_STEPS}",
            f"n_steps = {N_STEPS}\nsnapshot_fractions = [0.25, 0.26]",
            "load_cycle.snapshot_fractions[1]",
            "same time step",
        ),
        (
            f"n_steps = {N_STEPS}",
            f"n_steps = {N_STEPS}\njournal_mass = 0.8",
            "load_cycle.scheme",
            "'bdf2'",
        ),
        (
            "speed_rpm = 3000.0",
            "speed_rpm = 3000.0\nload_N = [0.0, 8e3]",
            "operating.load_N",
            "[load_cycle]",
        ),
        (_PULSE, _TABLE.replace("0.005, 0.01", "0.005, 0.005"), "load_cycle.time_s[2]", "0.005"),
        (_PULSE, _TABLE.replace("[0.0, 9e3], ", ""), "load_cycle.load_N", "one row per"),
        (
            _PULSE,
            _TABLE.replace("[0.0, 9e3], [0.0, 2e3]", "[0.0, 9e3], [0.0, 3e3]"),
            "load_cycle.load_N[2]",
            "period_s",
        ),
        (_PULSE, _TABLE + "\nperiod_s = 0.01", "load_cycle.period_s", "0.01"),
        (
            _PULSE,
            _TABLE.replace("[[0.0, 2e3]", "[[0.0, 2e3, 1.0]"),
            "load_cycle.load_N[0]",
            "array of 2 numbers",
        ),
        (
            _PULSE,
            _TABLE.replace("[[0.0, 2e3]", "[[0.0, 0.0]").replace("[0.0, 2e3]]", "[0.0, 0.0]]"),
            "load_cycle.load_N",
            "t = 0",
        ),
        (
            _PULSE,
            'type = "rotating"\nmagnitude_N = 5e3\nload_speed_rpm = 0.0',
            "load_cycle.load_speed_rpm",
            "non-zero",
        ),
    ],
)
def test_invalid_load_cycle_entries_name_the_key(tmp_path, old, new, key, shown):
    assert old in CYCLE
    with pytest.raises(CaseError) as info:
        load_case(_write(tmp_path, CYCLE.replace(old, new)))
    msg = str(info.value)
    assert msg.startswith(key + ":"), msg
    assert shown in msg, msg


def test_load_cycle_section_is_required(tmp_path):
    text = CYCLE[: CYCLE.index("[load_cycle]")] + CYCLE[CYCLE.index("[assumptions]") :]
    with pytest.raises(CaseError, match=r"^load_cycle: section \[load_cycle\] is required"):
        load_case(_write(tmp_path, text))


@pytest.mark.parametrize(
    "old, new, key, shown",
    [
        ("nu_shell = 0.3", "nu_shell = 0.6", "contact.nu_shell", "0.6"),
        ("sigma_shell = 0.28e-6", 'sigma_shell = "rough"', "contact.sigma_shell", "'rough'"),
        ("sigma_shell = 0.28e-6", "sigma_shel = 0.28e-6", "contact.sigma_shel", "sigma_shell"),
        ("E_shell = 210e9\n", "", "contact.E_shell", "is required"),
        (
            "nu_shell = 0.3",
            'nu_shell = 0.3\nfilm_gap_model = "floor"',
            "contact.film_gap_model",
            "'floor'",
        ),
        (
            "nu_shell = 0.3",
            "nu_shell = 0.3\nboundary_friction = -0.1",
            "contact.boundary_friction",
            "-0.1",
        ),
    ],
)
def test_invalid_contact_entries_name_the_key(tmp_path, old, new, key, shown):
    for text in (STATIC_CONTACT, CYCLE + CONTACT):  # valid for both kinds
        assert old in text
        with pytest.raises(CaseError) as info:
            load_case(_write(tmp_path, text.replace(old, new)))
        msg = str(info.value)
        assert msg.startswith(key + ":"), msg
        assert shown in msg, msg


def test_contact_section_builds_the_model(tmp_path):
    case = load_case(_write(tmp_path, CYCLE + CONTACT))
    model = case.contact.build()
    assert model.roughness.sigma == pytest.approx(math.hypot(0.13e-6, 0.28e-6))
    assert model.modulus == pytest.approx(1 / (2 * (1 - 0.09) / 210e9))
    assert model.boundary_friction == 0.02 and model.film_gap_model == "mean"
    assert parse_case(case.to_dict()) == case


def test_reference_load_cycle_file():
    case = load_case(ROOT / "studies" / "testrig" / "load_cycle.toml")
    assert case.kind == "load_cycle" and case.contact is None
    assert (case.mesh.n_circumferential, case.mesh.n_axial) == (96, 24)
    assert case.load_cycle.n_steps == 120
    assert case.load_cycle.TAG == ("type", "pulsating")
    assert case.load_cycle.frequency_Hz == 80.0 and case.load_cycle.direction_deg == 90.0
    assert case.geometry.diameter == 47.8e-3 and case.geometry.radial_clearance == 24e-6
    assert case.operating.speed_rpm == 3000.0
    assert {"radial_clearance", "load_cycle", "rigidity"} <= set(case.assumptions)


# ---------------------------------------------------------------------------------------------
# ehdfem run


@pytest.fixture(scope="module")
def cycle_run(tmp_path_factory):
    """Run the small load cycle once: (status, out dir, summary, stdout, stderr)."""
    tmp = tmp_path_factory.mktemp("cycle")
    case = _write(tmp, CYCLE, "small_cycle.toml")
    out = tmp / "result"
    status, stdout, stderr = _run(["run", str(case), "--out", str(out)])
    summary = json.loads((out / "summary.json").read_text())
    return status, out, summary, stdout, stderr


def test_cycle_summary_has_scalars_and_histories(cycle_run):
    status, out, summary, stdout, stderr = cycle_run
    assert status == 0
    assert summary["kind"] == "load_cycle" and summary["name"] == "small_cycle"
    res = summary["results"]
    for key in (
        "gap_min",
        "p_max",
        "eccentricity_ratio",
        "friction_torque",
        "friction_power",
        "supply_flow",
        "side_flow",
        "mass_balance_residual",
        "newton_iterations_per_step",
        "period",
        "periodicity_residual",
    ):
        assert isinstance(res[key], float), key
        assert summary[key] == res[key], key
        assert key in summary["units"], key
    assert isinstance(res["cycles"], int) and 1 <= res["cycles"] <= 10
    assert res["periodicity_residual"] < 1e-4
    assert res["periodicity_residuals"][-1] == res["periodicity_residual"]
    assert res["period"] == pytest.approx(1 / 80.0)
    assert 0.0 < res["gap_min"] < 24e-6 and 0.0 < res["eccentricity_ratio"] < 1.0
    assert abs(res["mass_balance_residual"]) < 1e-6
    # periodic film: over the cycle the supply feeds the side leakage
    assert res["side_flow"] == pytest.approx(res["supply_flow"], rel=1e-3)
    hist = summary["history"]
    assert hist == res["history"]
    for key in (
        "time",
        "eccentricity_ratio",
        "gap_min",
        "p_max",
        "friction_torque",
        "friction_power",
        "supply_flow",
        "side_flow",
        "eccentricity",
        "load",
    ):
        assert len(hist[key]) == N_STEPS + 1, key
    assert np.shape(hist["eccentricity"]) == (N_STEPS + 1, 2)
    assert np.shape(hist["load"]) == (N_STEPS + 1, 2)
    np.testing.assert_allclose(hist["time"][-1], res["period"])
    assert min(hist["gap_min"]) == res["gap_min"] and max(hist["p_max"]) == res["p_max"]
    assert summary["units"]["history"]["time"] == "s"
    assert summary["units"]["history"]["gap_min"] == "m"
    assert set(summary["units"]) <= set(RESULT_UNITS)
    assert summary["case"]["assumptions"] == {"load": "2-20 kN at 80 Hz, assumed"}
    assert "cycles to periodicity" in stdout and "Newton iterations per step" in stdout
    assert "summary.json" in stdout
    assert "load cycle" in stderr  # the tqdm bar


def test_cycle_snapshots(cycle_run):
    _, out, summary, _, _ = cycle_run
    snaps = summary["results"]["snapshots"]
    T = summary["results"]["period"]
    assert [s["fraction"] for s in snaps] == [0.0, 0.25, 0.5, 0.75]
    assert [s["step"] for s in snaps] == [0, 6, 12, 18]
    np.testing.assert_allclose([s["time"] for s in snaps], [0.0, T / 4, T / 2, 3 * T / 4])
    hist = summary["history"]
    for s in snaps:  # the maps are the films of the history's steps
        assert s["p_max"] == pytest.approx(hist["p_max"][s["step"]], rel=1e-3)
        np.testing.assert_allclose(
            s["eccentricity"], hist["eccentricity"][s["step"]], rtol=1e-3, atol=1e-3 * 24e-6
        )


def test_graded_cycle_snapshots_are_its_levels(tmp_path):
    """``step_refinement = 3``: the run's time levels are the graded grid
    (``cycle_time_grid``), each snapshot fraction goes to the nearest graded level (0.25 T
    to step 4 of 24, not 6: the steps are longer at the low load of the cycle's first
    quarter), its reported time is that level's, and the peak T/2 stays step 12; a
    refinement whose neighbouring steps differ by more than a factor of 2 is refused
    with the key named."""
    from ehdfem.ehd.load_cycle import cycle_time_grid

    graded = CYCLE.replace(f"n_steps = {N_STEPS}", f"n_steps = {N_STEPS}\nstep_refinement = 3.0")
    case = _write(tmp_path, graded, "graded.toml")
    out = tmp_path / "result"
    status, _, _ = _run(["run", str(case), "--out", str(out)])
    assert status == 0
    summary = json.loads((out / "summary.json").read_text())
    T = summary["results"]["period"]
    c = load_case(case)
    levels = cycle_time_grid(c.load_cycle.build(c.operating), N_STEPS, 3.0)
    np.testing.assert_allclose(summary["history"]["time"], levels, rtol=1e-12, atol=1e-15)
    snaps = summary["results"]["snapshots"]
    steps = [s["step"] for s in snaps]
    assert steps == [int(np.argmin(abs(levels[:-1] - f * T))) for f in (0.0, 0.25, 0.5, 0.75)]
    assert steps[1] == 4 and steps[2] == 12
    np.testing.assert_allclose([s["time"] for s in snaps], levels[steps], rtol=1e-12)
    bad = _write(tmp_path, CYCLE.replace(f"n_steps = {N_STEPS}", "n_steps = 4\nstep_refinement = 20.0"),
                 "bad.toml")
    status, _, stderr = _run(["run", str(bad), "--out", str(tmp_path / "bad")])
    assert status != 0 and "step_refinement" in stderr


def test_cycle_writes_pictures_and_series(cycle_run):
    _, out, summary, _, _ = cycle_run
    files = summary["files"]
    for label in ("summary", "orbit", "history_plot", "series", "final_npz"):
        assert (out / files[label]).is_file(), label
    pngs = [name for name in files.values() if name.endswith(".png")]
    assert len(pngs) == 4 + 3 * 4  # orbit, history, load diagram, extremes + the maps
    for name in pngs:
        assert (out / name).read_bytes()[:8] == PNG_MAGIC, name
    for step in ("t0000", "t0006", "t0012", "t0018"):
        for field in ("pressure", "fill_fraction", "gap"):
            assert files[f"{step}_{field}_map"] == f"snapshots/{step}_{field}.png"
    for name in files.values():
        assert (out / name).is_file(), name
    series = read_vtu_series(out / files["series"])
    T = summary["results"]["period"]
    np.testing.assert_allclose([t for t, _ in series], [0.0, T / 4, T / 2, 3 * T / 4])
    for _, data in series:
        assert {"pressure", "fill_fraction", "gap"} <= set(data)
    p_half = series[2][1]["pressure"]
    assert p_half.max() == pytest.approx(summary["results"]["snapshots"][2]["p_max"], rel=1e-9)


def test_cycle_quiet_has_no_progress_bar(tmp_path):
    text = CYCLE.replace(f"n_steps = {N_STEPS}", "n_steps = 8\nsnapshot_fractions = []")
    status, stdout, stderr = _run(
        ["run", str(_write(tmp_path, text)), "--out", str(tmp_path / "o"), "--quiet"]
    )
    assert status == 0 and stdout == "" and stderr == ""
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["snapshots"] == [] and "series" not in summary["files"]
    assert len(summary["history"]["time"]) == 9


def test_cycle_that_does_not_repeat_exits_1(tmp_path):
    text = CYCLE.replace(f"n_steps = {N_STEPS}", "n_steps = 8\nmax_cycles = 1")
    status, _, stderr = _run(
        ["run", str(_write(tmp_path, text)), "--out", str(tmp_path / "o"), "--quiet"]
    )
    assert status == 1
    assert stderr.startswith("ehdfem: error: ") and "not periodic" in stderr
    assert stderr.count("\n") == 1


def test_cycle_case_error_exits_2(tmp_path):
    text = CYCLE.replace("peak_N = 20e3", "peak_N = -20e3")
    status, _, stderr = _run(["run", str(_write(tmp_path, text)), "--out", str(tmp_path / "o")])
    assert status == 2
    assert "load_cycle.peak_N" in stderr and "-20000.0" in stderr
    assert not (tmp_path / "o").exists()


def test_check_prints_a_resolved_load_cycle(tmp_path):
    status, stdout, _ = _run(["check", str(_write(tmp_path, CYCLE))])
    assert status == 0
    resolved = json.loads(stdout)
    assert resolved["load_cycle"]["snapshot_fractions"] == [0.0, 0.25, 0.5, 0.75]
    assert resolved["contact"] is None
    assert "load_N" not in resolved["operating"]


def test_static_case_with_contact(tmp_path):
    case = _write(tmp_path, STATIC_CONTACT, "mixed.toml")
    status, stdout, _ = _run(["run", str(case), "--out", str(tmp_path / "o")])
    assert status == 0
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    res = summary["results"]
    # 100 rpm, 8 kN: mixed lubrication, the asperities carry part of the load
    assert res["peak_asperity_pressure"] > 1e6
    assert 0.05 < res["asperity_load_share"] < 0.95
    assert summary["peak_asperity_pressure"] == res["peak_asperity_pressure"]
    assert summary["units"]["peak_asperity_pressure"] == "Pa"
    assert summary["units"]["asperity_load_share"] == "-"
    assert res["equilibrium_residual"] < 1e-6
    # the balance includes the asperity force: film + asperities + load = 0
    np.testing.assert_allclose(np.add(res["force"], res["applied_load"]), 0.0, atol=1e-5 * 8000)
    assert summary["case"]["contact"]["boundary_friction"] == 0.02
    assert "peak asperity pressure" in stdout and "asperity share of the load" in stdout
    assert (tmp_path / "o" / "film.vtu").is_file()
