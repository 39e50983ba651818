"""The ``ehdfem`` command end to end on a small case (48 x 12 film)."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _cases import RIG_BEARING, STATIC_OPERATING, mesh_table

from ehdfem.cases.summary import RESULT_UNITS
from ehdfem.cli import main

ROOT = Path(__file__).resolve().parents[1]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

SMALL = """
[case]
kind = "static"
description = "small test case"
""" + RIG_BEARING + mesh_table(48, 12) + STATIC_OPERATING + """
[assumptions]
supply_pressure = "3 bar, assumed"
"""

STABLE_KEYS = (
    "eccentricity_ratio",
    "attitude_angle",
    "p_max",
    "gap_min",
    "gap_min_z",
    "friction_torque",
    "friction_power",
    "side_flow",
    "supply_flow",
    "equilibrium_residual",
)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """Run the small case once: (exit status, output folder, summary, stdout)."""
    tmp = tmp_path_factory.mktemp("cli")
    case = tmp / "small.toml"
    case.write_text(SMALL)
    out = tmp / "result"
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        status = main(["run", str(case), "--out", str(out)])
    summary = json.loads((out / "summary.json").read_text())
    return status, out, summary, buf.getvalue()


def test_run_writes_summary_with_stable_keys(run):
    status, out, summary, stdout = run
    assert status == 0
    res = summary["results"]
    for key in STABLE_KEYS:
        assert isinstance(res[key], float), key
        assert summary[key] == res[key], key  # mirrored at the top level
        assert key in summary["units"], key
    assert 0.0 < res["eccentricity_ratio"] < 1.0
    # the equilibrium balances: solver tolerance 1e-8 on |F + W| / |W|
    assert res["equilibrium_residual"] < 1e-6
    np.testing.assert_allclose(np.add(res["force"], res["applied_load"]), 0.0, atol=1e-6 * 8000.0)
    # the supply feeds the side leakage (steady film: mass balance to solver tolerance)
    assert res["supply_flow"] > 0.0
    np.testing.assert_allclose(res["side_flow"], res["supply_flow"], rtol=1e-8)
    assert 0.0 < res["gap_min"] < 24e-6
    assert set(summary["units"]) <= set(RESULT_UNITS)
    assert summary["kind"] == "static" and summary["name"] == "small"


def test_summary_carries_the_resolved_case(run):
    _, _, summary, _ = run
    case = summary["case"]
    assert case["case"] == {"kind": "static", "name": "small", "description": "small test case"}
    assert case["mesh"] == {"n_circumferential": 48, "n_axial": 12, "axial_grading": 0.0,
                            "circumferential_zone_deg": None, "circumferential_refinement": 1.0,
                            "memory_check": True, "memory_fraction": 0.8}
    assert case["operating"]["cavitation"] == "jfo"  # a default, filled in
    assert case["operating"]["load_N"] == [0.0, 8000.0]
    assert case["geometry"]["supply"][0]["z"] == 0.0
    assert case["assumptions"] == {"supply_pressure": "3 bar, assumed"}


def test_run_writes_pictures_and_fields(run):
    _, out, summary, stdout = run
    files = summary["files"]
    for label in (
        "summary",
        "pressure_map",
        "fill_fraction_map",
        "gap_map",
        "fields_vtu",
        "fields_npz",
    ):
        assert (out / files[label]).is_file(), label
    for name in ("pressure.png", "fill_fraction.png", "gap.png"):
        assert (out / name).read_bytes()[:8] == PNG_MAGIC
    assert "eccentricity ratio" in stdout and "summary.json" in stdout


def test_quiet_and_default_out(tmp_path, monkeypatch, capsys):
    (tmp_path / "tiny.toml").write_text(
        SMALL.replace("n_circumferential = 48", "n_circumferential = 24").replace(
            "n_axial = 12", "n_axial = 6"
        )
    )
    monkeypatch.chdir(tmp_path)
    assert main(["run", "tiny.toml", "--quiet"]) == 0
    assert capsys.readouterr().out == ""
    assert (tmp_path / "out" / "tiny" / "summary.json").is_file()


def test_case_errors_exit_2_with_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(SMALL.replace("radial_clearance = 24e-6", "radial_clearance = -24e-6"))
    assert main(["run", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "geometry.radial_clearance" in err and "-2.4e-05" in err
    assert not (tmp_path / "o").exists()
    assert main(["run", str(tmp_path / "missing.toml")]) == 2
    assert "cannot read case file" in capsys.readouterr().err


def test_solver_failure_exits_1(tmp_path, capsys):
    """A pressure-viscosity law is accepted by the file but not yet by the film solver."""
    case = tmp_path / "barus.toml"
    case.write_text(
        SMALL.replace(
            "viscosity = 8e-3", 'viscosity = 8e-3\npressure_law = "barus"\nalpha = 1.5e-8'
        )
        .replace("n_circumferential = 48", "n_circumferential = 12")
        .replace("n_axial = 12", "n_axial = 4")
    )
    assert main(["run", str(case), "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("ehdfem: error: ") and err.count("\n") == 1


def test_check_prints_the_resolved_case(tmp_path, capsys):
    case = tmp_path / "c.toml"
    case.write_text(SMALL)
    assert main(["check", str(case)]) == 0
    resolved = json.loads(capsys.readouterr().out)
    assert resolved["operating"]["ambient_pressure"] == 0.0


def test_usage_errors_return_2(capsys):
    assert main([]) == 2
    assert main(["run"]) == 2
    assert "usage" in capsys.readouterr().err


def test_run_without_matplotlib_writes_data_but_no_figures(tmp_path, run):
    """matplotlib is the optional 'plot' extra: without it (blocked in a subprocess) the
    run writes the same summary and fields, no PNG, and warns once on stderr."""
    case = tmp_path / "small.toml"
    case.write_text(SMALL)
    out = tmp_path / "result"
    code = ("import sys; sys.modules['matplotlib'] = None; from ehdfem.cli import main; "
            f"sys.exit(main(['run', {str(case)!r}, '--out', {str(out)!r}, '--quiet']))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                          check=False)
    assert proc.returncode == 0, proc.stderr
    assert "no PNG figures" in proc.stderr
    assert not list(out.glob("*.png"))
    summary = json.loads((out / "summary.json").read_text())
    with_figures = run[2]
    assert set(summary["files"]) == {k for k in with_figures["files"] if not k.endswith("_map")}
    # the same solve: identical numbers, figures or not
    assert summary["p_max"] == with_figures["p_max"]
    assert summary["eccentricity_ratio"] == with_figures["eccentricity_ratio"]


def test_python_dash_m(tmp_path):
    """``python -m ehdfem`` is the same command (a subprocess: the real entry point)."""
    proc = subprocess.run(
        [sys.executable, "-m", "ehdfem", "--version"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=False,
    )
    assert proc.returncode == 0
    assert proc.stdout.startswith("ehdfem ")


def test_reference_case_attitude_is_physical(run):
    """The load pushes the journal towards +Y; the journal moves there, turned with the rotation."""
    _, _, summary, _ = run
    ex, ey = summary["results"]["eccentricity"]
    assert ey > 0.0
    assert 0.0 < summary["results"]["attitude_angle"] < math.pi / 2


def test_builders_from_a_case_match_the_case(tmp_path):
    """The public builders give the objects the case file describes (SI units)."""
    from ehdfem import FilmOptions
    from ehdfem.cases import load_case
    from ehdfem.cases.build import (
        bearing_from_case,
        contact_from_case,
        elastic_from_case,
        film_options_from_case,
    )

    case = load_case(ROOT / "studies" / "testrig" / "running_in_rigid.toml")
    geom, _oil, mesh = bearing_from_case(case)
    assert geom.radial_clearance == 24e-6 and geom.width == 17.2e-3
    assert mesh.n_dofs == case.mesh.build(geom).n_dofs
    contact = contact_from_case(case)
    assert contact.roughness.sigma == pytest.approx(np.hypot(0.13e-6, 0.28e-6), rel=1e-12)
    elastic, info = elastic_from_case(case, mesh)
    assert elastic is not None and info == {}  # shaft only: no housing facts
    static = load_case(ROOT / "studies" / "testrig" / "static.toml")
    g2, _, m2 = bearing_from_case(static)
    opts = film_options_from_case(static, m2, contact_from_case(static))
    assert isinstance(opts, FilmOptions)
    assert opts.temperature == static.operating.temperature_C
    assert elastic_from_case(static, m2) == (None, {})


@pytest.mark.parametrize("flag, expected", [([], (1, 1)), (["--blas-threads", "2"], (2, 2)),
                                           (["--threads", "2"], (1, 2)),
                                           (["--threads", "3", "--blas-threads", "2"], (2, 3))])
def test_run_sizes_the_blas_pools(tmp_path, monkeypatch, flag, expected):
    """``--blas-threads`` (default 1) and ``--threads`` (default: the BLAS pool's size) hold
    while the runner computes: (BLAS pool, thread budget of the multi-column solves)."""
    from threadpoolctl import threadpool_info

    from ehdfem.cases import runners
    from ehdfem.linalg.threads import solve_threads

    if not any(d["user_api"] == "blas" for d in threadpool_info()):
        pytest.skip("no BLAS thread pool visible to threadpoolctl")
    seen = []
    real = runners.RUNNERS["static"]

    def spy(case, out_dir):
        seen.append((max(d["num_threads"] for d in threadpool_info() if d["user_api"] == "blas"),
                     solve_threads()))
        return real(case, out_dir)

    monkeypatch.setitem(runners.RUNNERS, "static", spy)
    (tmp_path / "tiny.toml").write_text(
        SMALL.replace("n_circumferential = 48", "n_circumferential = 24")
        .replace("n_axial = 12", "n_axial = 6"))
    assert main(["run", str(tmp_path / "tiny.toml"), "--out", str(tmp_path / "o"), "--quiet", *flag]) == 0
    assert seen == [expected]
