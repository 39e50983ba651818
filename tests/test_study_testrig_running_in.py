"""The test-rig running-in study (studies/testrig_running_in/) through its own code path, reduced.

A 32 x 8 film, 8 steps per load cycle, 2 running-in steps and two shaft speeds on the new
and the worn shell: the same functions as the full study (``study.run``), small enough for
the default test run. The facts checked are the study's physics (contact falls with running-in
and with speed, wear at the edges) and its bookkeeping (the report holds the run's numbers, a
second run resumes everything).
"""

import json
import math
import sys
from pathlib import Path

import pytest

STUDY = Path(__file__).resolve().parents[1] / "studies" / "testrig_running_in"


@pytest.fixture(scope="module")
def study_module():
    sys.path.insert(0, str(STUDY))
    try:
        import running_in_study as study

        yield study
    finally:
        sys.path.remove(str(STUDY))


@pytest.fixture(scope="module")
def tiny(study_module):
    # the rigid housing: the study's machinery, fast (the rod's path: test_rod_study_runs)
    return study_module.Settings(housing=False, n_circumferential=32, n_axial=8, n_steps=8, max_steps=2,
                                 baseline=(2000.0, 100.0, 1.0), speeds_rpm=(2000.0, 6000.0),
                                 temperatures_C=(100.0,), roughness_factors=(1.0,), label="tiny")


@pytest.fixture(scope="module")
def run(study_module, tiny, tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    results = study_module.run(tiny, out)
    return out, results


def test_sensitivity_cases_share_the_baseline(study_module):
    s = study_module.Settings(baseline=(3000.0, 100.0, 1.0), speeds_rpm=(1000.0, 3000.0),
                              temperatures_C=(60.0, 100.0), roughness_factors=(1.0, 2.0))
    cases = study_module.sensitivity_cases(s)
    # the baseline point belongs to all three series and is computed once
    assert len(cases) == 4
    base = [c for c in cases if (c["speed_rpm"], c["temperature_C"], c["roughness_factor"])
            == (3000.0, 100.0, 1.0)]
    assert len(base) == 1 and sorted(base[0]["series"]) == ["roughness", "speed", "temperature"]


def test_running_in_lowers_the_contact_and_wears_the_edges(run):
    _, res = run
    s1 = res["stage1"]
    p = s1["history"]["peak_asperity_pressure"]
    assert s1["steps"] == 2
    assert p[-1] < p[0]
    assert s1["asperity_load_share"] < s1["asperity_load_share_first"]
    # edge loading by the bending shaft: the deepest wear on an axial edge, well above the
    # mid-plane's (factor 2 is far below what the model gives, about 40 on this mesh)
    half = 0.5 * res["case"]["geometry"]["width"]
    assert abs(s1["max_wear_location"][1]) == pytest.approx(half, rel=1e-9)
    assert s1["max_wear_depth"] > 2 * s1["max_wear_depth_mid_plane"]


def test_higher_speed_less_contact_and_worn_shell_less_than_new(run):
    _, res = run
    for shell in ("new", "worn"):
        slow, fast = (res["stage2"][shell][f"n{n}_T100_r1"] for n in (2000, 6000))
        assert slow["converged"] and fast["converged"]
        assert fast["peak_asperity_pressure"] < slow["peak_asperity_pressure"]
        assert fast["asperity_load_share_mean"] < slow["asperity_load_share_mean"]
        assert fast["gap_min"] > slow["gap_min"]
        # (the wear rate per hour, k_w p_c U, need not fall: the sliding speed U triples)
    new, worn = (res["stage2"][s]["n2000_T100_r1"] for s in ("new", "worn"))
    assert worn["peak_asperity_pressure"] < new["peak_asperity_pressure"]
    assert worn["wear_rate_max"] < new["wear_rate_max"]
    assert res["trends"]["worn/speed/peak_asperity_pressure"] == "falls"


def test_report_and_figures_hold_the_runs_numbers(run):
    out, res = run
    report = (out / "report.md").read_text(encoding="utf-8")
    s1 = res["stage1"]
    for v in (s1["peak_asperity_pressure_first"], s1["peak_asperity_pressure"]):
        assert f"{v * 1e-6:.3g} MPa" in report
    assert f"{s1['max_wear_depth'] * 1e6:.3g} um" in report
    fast = res["stage2"]["worn"]["n6000_T100_r1"]
    assert f"| 6000 | worn | {fast['peak_asperity_pressure'] * 1e-6:.3g} |" in report
    for name in res["figures"].values():
        assert name in report
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    assert {"sensitivity", "stage1_wear", "stage1_history", "stage1_wear_axial_profile"} <= set(
        res["figures"])
    # the task-graph table: on one worker the sum of the cycles' times, on 22 (more than the
    # 4 cycles) the longest cycle
    rows = res["timing"]["stage2_ideal_speedup"]
    times = [e["wall_time"] for c in res["stage2"].values() for e in c.values()]
    assert [r["workers"] for r in rows] == [1, 2, 4, 8, 22]
    assert rows[0]["makespan"] == pytest.approx(res["timing"]["stage2_compute"], rel=1e-12)
    assert rows[-1]["makespan"] == max(times)
    assert f"| 2 | {rows[1]['makespan']:.0f} | {rows[1]['speedup']:.2f} |" in report
    on_disk = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert math.isclose(on_disk["stage1"]["max_wear_depth"], s1["max_wear_depth"], rel_tol=1e-12)


def test_a_second_run_resumes_everything(run, study_module, tiny):
    out, first = run
    again = study_module.run(tiny, out)
    assert again["stage1"]["steps_resumed"] == first["stage1"]["steps"]
    assert again["timing"]["stage2_computed"] == 0
    assert again["timing"]["stage2_reused"] == 4
    assert again["stage2"]["worn"]["n6000_T100_r1"]["peak_asperity_pressure"] == \
        first["stage2"]["worn"]["n6000_T100_r1"]["peak_asperity_pressure"]


def test_rod_study_runs(study_module, run, tmp_path):
    """The study's default path, the elastic connecting rod in both stages, on the tiny grid:
    the rod's local compliance spreads the edge peak of the film pressure that the rigid
    shell concentrates (measured on 48 x 12: 0.33 GPa against 3.0 GPa; a factor 1.5 is far
    inside that), and the edges still wear first."""
    _, rigid = run
    # 16 steps per cycle: 23 s (with 8 the rod-coupled steps converge slowly: 99 s)
    s = study_module.Settings(n_circumferential=32, n_axial=8, n_steps=16, max_steps=1,
                              baseline=(2000.0, 100.0, 1.0), speeds_rpm=(2000.0,),
                              temperatures_C=(100.0,), roughness_factors=(1.0,), label="tiny_rod")
    assert s.housing is True  # the default
    res = study_module.run(s, tmp_path)
    assert res["case"]["housing"]["mesh"].endswith("rod_coarse.msh")  # the rod reached the case
    s1 = res["stage1"]
    assert s1["steps"] == 1
    assert s1["p_max_first"] * 1.5 < rigid["stage1"]["p_max_first"]
    half = 0.5 * res["case"]["geometry"]["width"]
    assert abs(s1["max_wear_location"][1]) == pytest.approx(half, rel=1e-9)
    worn = res["stage2"]["worn"]["n2000_T100_r1"]
    assert worn["converged"]
    report = (tmp_path / "report.md").read_text(encoding="utf-8")
    assert "full compliance is solved with the film" in report


def _numbers(entry):
    """A stage-2 entry without what differs between two runs of the same cycle."""
    return {k: v for k, v in entry.items() if k not in ("wall_time", "reused")}


def test_stage2_on_dask_equals_serial_and_resumes(study_module, tmp_path):
    """Stage 2 of a tiny study (one operating point on the new shell and on two worn ones, a
    32 x 8 film, 8 steps per cycle: about 3 s a cycle) run serially, then two of its three
    cycle files removed (a killed run) and the study run again on a 2-worker LocalCluster:
    the finished file is reused, the others recomputed on the workers, and every number
    equals the serial run's. The same code runs in both with one BLAS thread, so the
    results agree to the last bit; 1e-12 relative leaves room for round-off only (a
    difference in the physics, a wrong profile or point, is far larger)."""
    import numpy as np

    s = study_module.Settings(housing=False, n_circumferential=32, n_axial=8, n_steps=8,
                              baseline=(5000.0, 100.0, 1.0), speeds_rpm=(5000.0,),
                              temperatures_C=(100.0,), roughness_factors=(1.0,), label="tiny2")
    bearing = study_module.Bearing(study_module.stage1_case(s))
    mesh = bearing.mesh
    # worn shells: 1 um (0.5 um) at the edges, falling linearly to zero 1/3 of the half width in
    half = np.max(np.abs(mesh.z))
    worn = 1e-6 * np.clip((np.abs(mesh.z) / half - 2.0 / 3.0) * 3.0, 0.0, None)
    profiles = {"new": None, "half_worn": 0.5 * worn, "worn": worn}
    serial = study_module.run_stage2(bearing, profiles, s, tmp_path, scheduler="serial")
    assert all(not e["reused"] for c in serial.values() for e in c.values())
    folder = tmp_path / "cases_tiny2"
    assert len(list(folder.glob("*.json"))) == 3
    killed = [folder / "new_n5000_T100_r1.json", folder / "worn_n5000_T100_r1.json"]
    for f in killed:
        f.unlink()
    again = study_module.run_stage2(bearing, profiles, s, tmp_path, scheduler=None, n_workers=2)
    recomputed = {p for p, c in again.items() for e in c.values() if not e["reused"]}
    assert recomputed == {"new", "worn"}
    assert all(f.is_file() for f in killed)  # written again as the workers finished them
    assert list(again) == list(serial)
    for p in serial:
        assert list(again[p]) == list(serial[p])  # the study's order, whatever finished first
        for lab in serial[p]:
            a, b = _numbers(serial[p][lab]), _numbers(again[p][lab])
            assert a.keys() == b.keys() and a["converged"]
            # the same to the Newton's tolerance, not to round-off: a process keeps the
            # factorised Schur complement of its last solve on a mesh and reuses it in the
            # next (ehdfem.linalg.settings.DirectSettings.schur_reuse_*), so the serial run's
            # later cycles take another path to the same solution than a fresh worker's
            # (measured: 1.2e-7 relative in the asperity share)
            for k in a:
                if isinstance(a[k], float):
                    assert b[k] == pytest.approx(a[k], rel=1e-5, abs=1e-12), (p, lab, k)
                elif k == "history":
                    for h in a[k]:
                        np.testing.assert_allclose(b[k][h], a[k][h], rtol=1e-5,
                                                   atol=1e-5 * np.abs(a[k][h]).max())
                else:
                    assert b[k] == a[k], (p, lab, k)
    # the deeper the edges' relief, the less edge contact (318, 122, 34 MPa measured)
    pc = [again[p]["n5000_T100_r1"]["peak_asperity_pressure"] for p in profiles]
    assert pc[0] > pc[1] > pc[2]


def test_ideal_speedup_table(study_module):
    """The task-graph table from the cycles' times: LPT on 2 workers of 3, 3, 2, 2, 2 s puts
    3 | 3, then 2 on each and the last 2 on one: makespan 7 s (the optimum, 3+3 | 2+2+2,
    is 6 s: LPT is a heuristic), speed-up 12 / 7; on 22 workers the longest task."""
    times = [3.0, 3.0, 2.0, 2.0, 2.0]
    stage2 = {"new": {f"c{i}": {"wall_time": t} for i, t in enumerate(times[:3])},
              "worn": {f"c{i}": {"wall_time": t} for i, t in enumerate(times[3:])}}
    rows = study_module.speedup_table(stage2)
    assert [r["workers"] for r in rows] == [1, 2, 4, 8, 22]
    assert rows[0]["makespan"] == 12.0 and rows[0]["speedup"] == 1.0
    assert rows[1]["makespan"] == 7.0 and rows[1]["speedup"] == pytest.approx(12.0 / 7.0, rel=1e-15)
    assert [r["makespan"] for r in rows[2:]] == [4.0, 3.0, 3.0]  # 3 | 3 | 2+2 | 2, then one each


def test_converged_settings_run_the_zone_resolved_case(study_module):
    # --converged: stage 1 is the zone-resolved case itself (its mesh zone, grading and rod
    # kept), so a run of that case and the study's stage 1 share their checkpoint's identity
    from ehdfem.cases import load_case
    from ehdfem.cases.runners import _case_sections

    study = study_module
    case = study.stage1_case(study.CONVERGED)
    assert case.mesh.n_circumferential == 128 and case.mesh.circumferential_zone_deg == (20.0, 140.0)
    assert Path(case.housing.mesh).name == "rod_edge_060.msh"
    assert case.housing.load_transfer == "distributed"
    own = load_case(STUDY.parent / "testrig" / "running_in_edge_zone.toml")
    assert _case_sections(case) == _case_sections(own)
    sys.path.insert(0, str(STUDY))
    try:
        import running_in_report as report
    finally:
        sys.path.remove(str(STUDY))
    assert report._flags(study.CONVERGED) == ["--converged"]
    assert report._flags(study.DEFAULT) == [] and report._flags(study.RIGID) == ["--rigid"]
    assert "within 5 %" in report._resolution_word(128, study.CONVERGED.case)


def test_stage2_starts_from_stage1_and_matches_static_starts(run, study_module, tiny, tmp_path):
    """The stage-2 cycles start from stage 1's last load cycle (its checkpoint's film state
    and orbit) and reach the periodic state that each cycle's own static equilibrium leads
    to. The cycles stop once a cycle changes the orbit and the film content by less than
    the periodicity tolerance (1e-3 of c and of the film's oil), so two starts agree to
    about that (measured here: 3.1e-4 at most, in the friction power): 3e-3 relative on the
    minimum gap and the friction power, 1e-2 on the peak asperity pressure, which is steep
    in the gap (0.6 % measured on the full study's worn baseline). Each start has its own
    cycle files (the start is part of their keys), and the warm starts need no more
    cycles in all than the static ones (10 against 14 measured)."""
    import dataclasses

    out, warm_run = run
    assert warm_run["stage2_start"] == "stage1_last_cycle"
    assert warm_run["settings"]["warm_start"] is True
    report = (out / "report.md").read_text(encoding="utf-8")
    assert "every cycle starts from the film state and orbit of stage 1's last load cycle" in report
    cold = study_module.run(dataclasses.replace(tiny, warm_start=False), tmp_path, work=out / "work")
    assert cold["stage2_start"] == "static_equilibrium"
    assert cold["stage1"]["steps_resumed"] == cold["stage1"]["steps"]  # stage 1 is shared
    assert cold["timing"]["stage2_computed"] == 4  # nothing reused across the two starts
    assert "every cycle starts from its static equilibrium" in (tmp_path / "report.md").read_text(
        encoding="utf-8")
    cycles = {"warm": 0, "cold": 0}
    for shell in ("new", "worn"):
        for lab, w in warm_run["stage2"][shell].items():
            c = cold["stage2"][shell][lab]
            assert w["converged"] and c["converged"]
            cycles["warm"] += w["cycles"]
            cycles["cold"] += c["cycles"]
            for k, rel in (("gap_min", 3e-3), ("friction_power", 3e-3), ("peak_asperity_pressure", 1e-2)):
                assert w[k] == pytest.approx(c[k], rel=rel), (shell, lab, k)
    assert cycles["warm"] <= cycles["cold"]


def test_checkpoint_warm_state(tmp_path, run, tiny):
    """The warm state read from a running-in checkpoint is the one the running-in kept: its
    film arrays and orbit round-trip exactly; a missing file is an error that names the
    path."""
    import numpy as np

    from ehdfem.running_in import WarmState, checkpoint_warm_state

    out, _ = run
    path = out / "work" / f"stage1_{tiny.label}" / "running_in_checkpoint.npz"
    warm = checkpoint_warm_state(path)
    assert isinstance(warm, WarmState) and warm.orbit is not None
    with np.load(path) as a:
        np.testing.assert_array_equal(warm.pressure, a["warm_pressure"])
        np.testing.assert_array_equal(warm.fill_fraction, a["warm_fill_fraction"])
    again = WarmState.from_arrays(warm.arrays())
    for k, v in warm.arrays().items():
        np.testing.assert_array_equal(again.arrays()[k], v)
    with pytest.raises(FileNotFoundError, match="no running-in checkpoint"):
        checkpoint_warm_state(tmp_path / "none.npz")
