"""Parameter studies (ehdfem.cases.sweep): the parameter grammar, the generated cases, a sweep on a
two-worker LocalCluster against one-by-one runs, failures, resume and ``ehdfem sweep``."""

import contextlib
import csv
import io
import json
import math
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
from _cases import RIG_BEARING, STATIC_OPERATING, mesh_table

from ehdfem.cases import CaseError, load_case
from ehdfem.cases import sweep as sw
from ehdfem.cases.runners import run_case
from ehdfem.cli import main

ROOT = Path(__file__).resolve().parents[1]

# the small static case of test_cli.py on a 24 x 6 film: about a second a run
TINY = """
[case]
kind = "static"
name = "tiny"
""" + RIG_BEARING + mesh_table() + STATIC_OPERATING

CONTACT = """
[contact]
sigma_journal = 0.3e-6
sigma_shell = 0.4e-6
eta_beta_sigma = 0.04
sigma_over_beta = 1e-3
E_journal = 2.1e11
nu_journal = 0.3
E_shell = 7e10
nu_shell = 0.33
"""

# speeds (rev/min) of the LocalCluster sweep; zipped with n_axial, whose last value (one
# interval across the width) passes validation but cannot resolve the supply hole when the
# mesh is built: that case fails inside its worker
SPEEDS = (2000.0, 3000.0, 4000.0, 5000.0)
N_AXIAL = (6, 6, 6, 1)
PARAMS = [f"speed={','.join(map(str, SPEEDS))}", f"mesh.n_axial={','.join(map(str, N_AXIAL))}"]


def write_case(folder: Path, text: str = TINY, name: str = "tiny.toml") -> Path:
    path = folder / name
    path.write_text(text)
    return path


# ---------------------------------------------------------------------------------------------
# the grammar


def test_range_is_inclusive_and_exact_at_both_ends():
    p = sw.parse_parameter("speed=1000:7000:7")
    assert p.name == "speed"
    assert p.values == (1000.0, 2000.0, 3000.0, 4000.0, 5000.0, 6000.0, 7000.0)
    q = sw.parse_parameter("operating.temperature_C=60:100:3")
    assert q.values == (60.0, 80.0, 100.0)
    r = sw.parse_parameter("contact.sigma_shell=0.1e-6:0.7e-6:4")
    assert r.values[0] == 0.1e-6 and r.values[-1] == 0.7e-6
    np.testing.assert_allclose(np.diff(r.values), 0.2e-6, rtol=1e-12)


def test_lists_and_single_values_keep_their_types():
    assert sw.parse_parameter("temperature=60,100").values == (60, 100)
    assert sw.parse_parameter("load=8e3, 1.2e4").values == (8000.0, 12000.0)
    assert sw.parse_parameter("operating.cavitation=jfo,'reynolds'").values == ("jfo", "reynolds")
    assert sw.parse_parameter("operating.load_N=[0,8000],[0, 9e3]").values == ([0, 8000], [0, 9000.0])
    assert sw.parse_parameter("running_in.checkpoint=false").values == (False,)
    assert sw.parse_parameter("speed = 3000").values == (3000,)


@pytest.mark.parametrize(
    "text, named",
    [
        ("speed", "speed"),
        ("speed=", "speed"),
        ("speed=1000:7000", "speed"),
        ("speed=a:b:3", "speed"),
        ("speed=1000:7000:x", "speed"),
        ("speed=1000:7000:1", "speed"),
        ("speed=1000,,2000", "speed"),
        ("9speed=1", "9speed"),
        ("operating.load_N=[0,", "operating.load_N"),
    ],
)
def test_bad_syntax_names_the_parameter(text, named):
    with pytest.raises(CaseError) as err:
        sw.parse_parameter(text)
    assert named in str(err.value)


def test_parameters_from_a_mapping_and_duplicates():
    ps = sw.parse_parameters({"speed": [1000, 2000], "temperature": "60:100:3", "load": 5000.0})
    assert [(p.name, p.values) for p in ps] == [
        ("speed", (1000, 2000)),
        ("temperature", (60.0, 80.0, 100.0)),
        ("load", (5000.0,)),
    ]
    (p,) = sw.parse_parameters({"speed": np.linspace(1000.0, 2000.0, 3)})
    assert p.values == (1000.0, 1500.0, 2000.0) and all(type(v) is float for v in p.values)
    with pytest.raises(CaseError, match="speed: is given twice"):
        sw.parse_parameters(["speed=1000", "speed=2000"])
    with pytest.raises(CaseError, match="at least one parameter"):
        sw.parse_parameters([])


# ---------------------------------------------------------------------------------------------
# the generated cases


def test_product_order_integer_keys_and_aliases(tmp_path):
    case = write_case(tmp_path)
    pts = sw.sweep_points(case, ["speed=1000,2000", "mesh.n_circumferential=24:48:3"])
    assert [tuple(p.values.values()) for p in pts] == [
        (1000, 24), (1000, 36), (1000, 48), (2000, 24), (2000, 36), (2000, 48)
    ]
    for p in pts:
        n = p.case.mesh.n_circumferential
        assert type(n) is int and n == p.values["mesh.n_circumferential"]
        assert p.case.operating.speed_rpm == p.values["speed"]
    assert len({p.fingerprint for p in pts}) == len({p.folder for p in pts}) == 6
    zipped = sw.sweep_points(case, ["speed=1000,2000", "temperature=60,100"], mode="zip")
    assert [(p.case.operating.speed_rpm, p.case.operating.temperature_C) for p in zipped] == [
        (1000.0, 60.0), (2000.0, 100.0)
    ]


def test_load_alias_keeps_the_direction(tmp_path):
    case = write_case(tmp_path, TINY.replace("load_N = [0.0, 8000.0]", "load_N = [3000.0, 4000.0]"))
    (pt,) = sw.sweep_points(case, ["load=10000"])
    # (3, 4)/5 scaled to 10 kN: (6, 8) kN to rounding
    np.testing.assert_allclose(pt.case.operating.load_N, (6000.0, 8000.0), rtol=1e-15)
    (pt,) = sw.sweep_points(write_case(tmp_path, name="axis.toml"), ["load=5000", "clearance=30e-6"])
    assert pt.case.operating.load_N == (0.0, 5000.0)  # exact on an axis
    assert pt.case.geometry.radial_clearance == 30e-6


def test_roughness_scales_both_sigmas(tmp_path):
    case = write_case(tmp_path, TINY + CONTACT)
    pts = sw.sweep_points(case, ["roughness=1e-6,2e-6"])
    for p, s in zip(pts, (1e-6, 2e-6), strict=True):
        c = p.case.contact
        # combined rms roughness and the journal/shell ratio 3:4 of the file, to rounding
        np.testing.assert_allclose(math.hypot(c.sigma_journal, c.sigma_shell), s, rtol=1e-14)
        np.testing.assert_allclose(c.sigma_journal / c.sigma_shell, 0.75, rtol=1e-14)
    (p,) = sw.sweep_points(case, ["sigma_shell=0.8e-6"])
    assert p.case.contact.sigma_shell == 0.8e-6 and p.case.contact.sigma_journal == 0.3e-6


def test_aliases_of_the_other_kinds():
    (p,) = sw.sweep_points(ROOT / "studies/testrig/load_cycle.toml", ["load=40000", "speed=5000"])
    lc = p.case.load_cycle
    base = load_case(ROOT / "studies/testrig/load_cycle.toml").load_cycle
    assert lc.peak_N == 40000.0 and p.case.operating.speed_rpm == 5000.0
    np.testing.assert_allclose(lc.minimum_N / lc.peak_N, base.minimum_N / base.peak_N, rtol=1e-14)
    (p,) = sw.sweep_points(ROOT / "studies/testrig/running_in.toml", ["load=60000", "speed=2000"])
    assert p.case.programme.peak_N == 60000.0 and p.case.programme.speed_rpm == 2000.0


def test_files_stay_relative_to_the_case_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the housing mesh is named relative to studies/testrig/
    src = ROOT / "studies/testrig/ehd_peak_load.toml"
    pts = sw.sweep_points(src, ["speed=2000,4000"])
    assert pts[0].case.source == str(src.resolve())
    assert (Path(pts[0].case.source).parent / pts[0].case.housing.mesh).is_file()


@pytest.mark.parametrize(
    "param, key, value",
    [
        ("speed=0", "operating.speed_rpm", "0"),
        ("operating.speed_rmp=1000", "operating.speed_rmp", "did you mean 'speed_rpm'"),
        ("opreating.speed_rpm=1000", "opreating", "did you mean 'operating'"),
        ("mesh.n_axial=6.5", "mesh.n_axial", "6.5"),
        ("sped=1000", "sped", "aliases: speed"),
        ("roughness=1e-6", "roughness", "[contact]"),
        ("contact.sigma_shell=1e-6", "contact.sigma_shell", "[contact]"),
        ("load=-5", "load", "-5"),
        ("geometry.supply[2].pressure=1e5", "geometry.supply[2].pressure", "out of range"),
        ("case.name=x", "case.name", "cannot be swept"),
    ],
)
def test_invalid_cases_are_refused_naming_key_and_value(tmp_path, param, key, value):
    case = write_case(tmp_path)
    with pytest.raises(CaseError) as err:
        sw.sweep_points(case, [param, "temperature=60"])
    assert err.value.key == key
    assert str(err.value).startswith(key) and value in str(err.value)


def test_zip_needs_equal_counts(tmp_path):
    with pytest.raises(CaseError, match=r"load: with zip .*speed: 2, load: 3"):
        sw.sweep_points(write_case(tmp_path), ["speed=1,2", "load=1,2,3"], mode="zip")


def test_a_bad_value_stops_the_sweep_before_anything_runs(tmp_path, monkeypatch):
    def not_called(*args):
        raise AssertionError("a case ran")

    monkeypatch.setattr(sw, "_run_point", not_called)
    with pytest.raises(CaseError, match="operating.speed_rpm"):
        sw.sweep(write_case(tmp_path), ["speed=1000,0"], out_dir=tmp_path / "o", scheduler="serial")
    assert not (tmp_path / "o").exists()


# ---------------------------------------------------------------------------------------------
# sweeps


def scalars(results: dict) -> dict:
    return {k: v for k, v in results.items() if isinstance(v, int | float) and not isinstance(v, bool)}


def test_table_columns_from_nested_results():
    results = {
        "p_max": 4.6e7, "run_in": True, "stopped_by": "criteria", "final_peak_load": None,
        "force": [1.5, -8000.0], "max_wear_location": [1.57, -0.0086],
        "side_flow_per_edge": {"z0": 1e-6, "z1": 2e-6},
        "shaft_deflection": {"z_stations": [0.0, 1.0, 2.0], "center": 3.0},
        "periodicity_residuals": [0.1, 1e-5],  # one per cycle: a length that varies
        "history": {"gap_min": [1e-6, 2e-6]}, "snapshots": [{"fraction": 0.0}],
    }
    assert sw._flatten(results) == {
        "p_max": 4.6e7, "run_in": True, "stopped_by": "criteria", "final_peak_load": None,
        "force[0]": 1.5, "force[1]": -8000.0,
        "max_wear_location[0]": 1.57, "max_wear_location[1]": -0.0086,
        "side_flow_per_edge.z0": 1e-6, "side_flow_per_edge.z1": 2e-6,
        "shaft_deflection.center": 3.0,
    }


@pytest.fixture(scope="module")
def dask_sweep(tmp_path_factory):
    """The zipped four-case sweep on a LocalCluster of two workers: (case file, result, wall s)."""
    tmp = tmp_path_factory.mktemp("dask")
    case = write_case(tmp)
    t0 = time.perf_counter()
    result = sw.sweep(case, PARAMS, mode="zip", out_dir=tmp / "out", n_workers=2, progress=False)
    return case, result, time.perf_counter() - t0


def test_cluster_sweep_equals_one_by_one_runs(dask_sweep, tmp_path):
    case, result, _ = dask_sweep
    assert result.parameters == ("speed", "mesh.n_axial")
    assert result.columns[:3] == ("speed", "mesh.n_axial", "status")
    assert result.columns[-3:] == ("error", "wall_time", "folder")
    ok = [r for r in result.rows if r["status"] == "ok"]
    assert [r["speed"] for r in ok] == list(SPEEDS[:3])
    for row in ok:
        text = TINY.replace("speed_rpm = 3000.0", f"speed_rpm = {row['speed']!r}")
        alone = run_case(load_case(write_case(tmp_path, text, "alone.toml")), tmp_path / "alone")
        expected = scalars(alone["results"])
        assert expected.keys() >= {"eccentricity_ratio", "p_max", "gap_min", "friction_torque"}
        for k, v in expected.items():
            col = "result.speed" if k == "speed" else k  # the result speed is rad/s
            # the same deterministic code on the same input: equal to rounding
            np.testing.assert_allclose(row[col], v, rtol=1e-12, atol=0.0, err_msg=k)
        np.testing.assert_allclose(row["result.speed"], row["speed"] * math.pi / 30, rtol=1e-15)
        assert (result.out_dir / row["folder"] / "summary.json").is_file()


def test_a_failed_case_is_recorded_and_the_others_finish(dask_sweep):
    _, result, _ = dask_sweep
    assert not result.ok
    (bad,) = result.failed
    assert bad["mesh.n_axial"] == 1 and bad["status"] == "failed"
    assert bad["error"].startswith("CaseError: mesh: ") and "not resolved by the mesh" in bad["error"]
    assert bad.get("eccentricity_ratio") is None
    folder = result.out_dir / bad["folder"]
    assert "Traceback" in (folder / "error.txt").read_text()
    assert not (folder / "summary.json").exists()
    assert sum(r["status"] == "ok" for r in result.rows) == 3
    assert "3 ok, 1 failed" in result.summary_line()


def test_the_table_on_disk(dask_sweep):
    _, result, _ = dask_sweep
    with result.table.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == result.columns
    assert [r["status"] for r in rows] == ["ok", "ok", "ok", "failed"]
    for r, mem in zip(rows, result.rows, strict=True):
        assert float(r["speed"]) == mem["speed"] and int(r["mesh.n_axial"]) == mem["mesh.n_axial"]
        if mem["status"] == "ok":  # full precision in the CSV
            assert float(r["p_max"]) == mem["p_max"] and r["error"] == ""
    assert rows[3]["p_max"] == "" and rows[3]["error"].startswith("CaseError")
    doc = json.loads((result.out_dir / "sweep.json").read_text())
    assert doc["units"]["speed"] == "rev/min" and doc["units"]["p_max"] == "Pa"
    assert doc["units"]["side_flow_per_edge.z0"] == "m^3/s"
    assert doc["rows"][0]["eccentricity_ratio"] == result.rows[0]["eccentricity_ratio"]


def test_resume_skips_finished_cases(dask_sweep, tmp_path, monkeypatch):
    case, result, _ = dask_sweep
    out = tmp_path / "again"
    shutil.copytree(result.out_dir, out)
    calls = []
    real = sw._run_point

    def counting(*args):
        calls.append(Path(args[2]).name)
        return real(*args)

    monkeypatch.setattr(sw, "_run_point", counting)
    again = sw.sweep(case, PARAMS, mode="zip", out_dir=out, scheduler="serial", progress=False)
    assert again.resumed == 3
    assert calls == [result.rows[3]["folder"]]  # only the failed case runs again (and fails)
    for a, b in zip(again.rows[:3], result.rows[:3], strict=True):
        assert a == b  # read back from summary.json: the same numbers
    assert again.rows[3]["status"] == "failed"
    # another case content (here the oil) is another fingerprint: nothing is taken over
    write_case(case.parent, TINY.replace("viscosity = 8e-3", "viscosity = 9e-3"), "other.toml")
    calls.clear()
    monkeypatch.setattr(
        sw, "_run_point", lambda *a: calls.append(a) or {"status": "failed", "error": "X: y"}
    )
    other = sw.sweep(case.parent / "other.toml", PARAMS, mode="zip", out_dir=out,
                     scheduler="serial", progress=False)
    assert other.resumed == 0 and len(calls) == 4


def test_sweep_on_an_existing_scheduler_and_client(tmp_path):
    from distributed import Client, LocalCluster

    case = write_case(tmp_path)
    # threads in this process: starts in a moment; the sweep only sees its address or a Client
    # the scheduler's HTTP routes on a free port: 8787 may be taken by another test run
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None,
                      scheduler_kwargs={"dashboard_address": ":0"}) as cl:
        first = sw.sweep(case, ["speed=3000"], out_dir=tmp_path / "o", scheduler=cl.scheduler_address,
                         progress=False)
        with Client(cl) as client:
            again = sw.sweep(case, ["speed=3000,4000"], out_dir=tmp_path / "o", scheduler=client,
                             progress=False)
            assert client.status == "running"  # a Client passed in is left open
    assert first.ok and again.ok and again.resumed == 1
    assert again.rows[0]["p_max"] == first.rows[0]["p_max"]
    assert again.rows[1]["p_max"] != first.rows[0]["p_max"]


def test_an_interrupted_sweep_keeps_its_finished_cases(tmp_path, monkeypatch):
    case = write_case(tmp_path)
    real = sw._run_point
    calls = []

    def interrupted(*args):
        calls.append(args)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*args)

    monkeypatch.setattr(sw, "_run_point", interrupted)
    with pytest.raises(KeyboardInterrupt):
        sw.sweep(case, ["speed=2000,3000"], out_dir=tmp_path / "o", scheduler="serial", progress=False)
    with (tmp_path / "o" / sw.TABLE_NAME).open(newline="") as fh:
        assert [r["status"] for r in csv.DictReader(fh)] == ["ok", "not run"]
    monkeypatch.setattr(sw, "_run_point", real)
    done = sw.sweep(case, ["speed=2000,3000"], out_dir=tmp_path / "o", scheduler="serial", progress=False)
    assert done.ok and done.resumed == 1


def test_serial_failure_from_the_runner_is_recorded_and_logged(tmp_path, monkeypatch, caplog):
    from ehdfem.cases import runners

    real = runners.RUNNERS["static"]

    def flaky(case, out_dir, *, progress=False):
        if case.operating.speed_rpm == 3000.0:
            raise RuntimeError("no film at 3000 rpm")
        return real(case, out_dir, progress=progress)

    monkeypatch.setitem(runners.RUNNERS, "static", flaky)
    with caplog.at_level("WARNING", logger="ehdfem.cases.sweep"):
        result = sw.sweep(write_case(tmp_path), ["speed=2000,3000"], out_dir=tmp_path / "o",
                          scheduler="serial", progress=False)
    assert [r["status"] for r in result.rows] == ["ok", "failed"]
    assert result.rows[1]["error"] == "RuntimeError: no film at 3000 rpm"
    assert "1 of 2 sweep cases failed" in caplog.text and "no film at 3000 rpm" in caplog.text


def test_profile_file_relative_to_the_case_at_run_time(tmp_path, monkeypatch):
    from ehdfem.running_in.loop import save_profile

    folder = tmp_path / "cases"
    folder.mkdir()
    c = load_case(write_case(folder))
    mesh = c.mesh.build(c.geometry.build())
    save_profile(folder / "shell.npz", mesh, np.zeros(mesh.x.shape))
    case = write_case(folder, TINY.replace("radial_clearance = 24e-6",
                                           'radial_clearance = 24e-6\nprofile_file = "shell.npz"'))
    monkeypatch.chdir(tmp_path)  # not the case folder
    result = sw.sweep(case, ["speed=3000"], out_dir="o", scheduler="serial", progress=False)
    assert result.ok
    first = result.rows[0]["folder"]
    # another shell profile in the same file: another fingerprint, another folder
    save_profile(folder / "shell.npz", mesh, np.full(mesh.x.shape, 1e-6))
    (pt,) = sw.sweep_points(case, ["speed=3000"])
    assert pt.folder != first


# ---------------------------------------------------------------------------------------------
# the command


def run_main(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(argv)
    return status, out.getvalue(), err.getvalue()


def test_cli_sweep_end_to_end(tmp_path):
    case = write_case(tmp_path)
    out = tmp_path / "o"
    status, stdout, stderr = run_main(
        ["sweep", str(case), "--param", "speed=2000:3000:2", "-p", "temperature=60",
         "--scheduler", "serial", "--out", str(out), "--no-progress"]
    )
    assert status == 0, stderr
    assert "sweep of 2 cases: 2 ok, 0 failed" in stdout and stderr == ""
    with (out / "sweep.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["speed"], r["temperature"], r["status"]) for r in rows] == [
        ("2000.0", "60", "ok"), ("3000.0", "60", "ok")
    ]
    # again: both from the first run
    status, stdout, _ = run_main(
        ["sweep", str(case), "--param", "speed=2000:3000:2", "-p", "temperature=60",
         "--scheduler", "serial", "--out", str(out), "--no-progress"]
    )
    assert status == 0 and "2 ok (2 from an earlier run)" in stdout


def test_cli_sweep_errors(tmp_path):
    case = write_case(tmp_path)
    base = ["sweep", str(case), "--scheduler", "serial", "--no-progress", "--out", str(tmp_path / "o")]
    for param, named in (("speed", "'speed'"), ("speed=1:2", "speed: a range"), ("sped=3", "sped"),
                         ("speed=0", "operating.speed_rpm")):
        status, stdout, stderr = run_main([*base, "--param", param])
        assert status == 2, param
        assert stderr.count("\n") == 1 and stderr.startswith(f"ehdfem: error: {case}: ")
        assert named in stderr, stderr
    assert not (tmp_path / "o").exists()
    status, stdout, stderr = run_main([*base, "--param", "mesh.n_axial=1"])
    assert status == 1
    assert "0 ok, 1 failed" in stdout and "1 of 1 sweep cases failed" in stderr
    status, _, stderr = run_main([*base, "--param", "speed=1", "--workers", "0"])
    assert status == 2 and "--workers" in stderr


def test_local_cluster_sweep_beside_a_taken_port_8787(tmp_path):
    """With port 8787 taken (another cluster's dashboard), the default LocalCluster starts
    without the "Port 8787 is already in use" warning, which pytest turns into an error
    here (the failure of two test runs side by side): its HTTP routes take a free port."""
    import socket

    taken = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    try:
        try:
            taken.bind(("0.0.0.0", 8787))
            taken.listen(1)
        except OSError:  # already taken by something else: the same situation
            pass
        res = sw.sweep(write_case(tmp_path), ["speed=3000"], out_dir=tmp_path / "o", n_workers=1,
                       progress=False)
    finally:
        taken.close()
    assert [r["status"] for r in res.rows] == ["ok"]


def test_the_error_estimate_source_is_not_part_of_a_runs_identity():
    # it names where the estimates are read from: a case with it is the same run as without
    # it (a study's finished runs stay reused), while a key that changes the run counts
    from ehdfem.cases.kinds import parse_case

    base = load_case(ROOT / "studies" / "testrig" / "running_in_edge_zone.toml")
    data = base.to_dict()
    without = parse_case({**data, "running_in": {**data["running_in"], "error_estimate": None}},
                         source=base.source)
    other = parse_case({**data, "running_in": {**data["running_in"], "error_estimate": "x.json"}},
                       source=base.source)
    steps = parse_case({**data, "running_in": {**data["running_in"], "n_steps": 48}},
                       source=base.source)
    assert base.running_in.error_estimate is not None
    assert sw.fingerprint(base) == sw.fingerprint(without) == sw.fingerprint(other)
    assert sw.fingerprint(steps) != sw.fingerprint(base)
