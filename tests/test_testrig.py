"""The reference case: running-in of the edge-loaded test-rig bearing (studies/testrig)."""

import json
from pathlib import Path

import numpy as np
import pytest

from ehdfem.cli import main

TESTRIG = Path(__file__).resolve().parents[1] / "studies" / "testrig"
B = 17.2e-3


def run_case(name, out):
    assert main(["run", str(TESTRIG / name), "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    with np.load(out / "worn_profile.npz") as a:
        return summary, a["x"], a["z"], a["profile"]


def edge_and_middle(x, z, wear):
    """Deepest wear on each edge and on the mid-plane of the loaded upper shell."""
    phi = np.degrees(x / (47.8e-3 / 2))
    upper = np.abs(phi - 90.0) < 60.0
    at = lambda zz: wear[upper & np.isclose(z, zz, atol=1e-9)].max()  # noqa: E731
    return at(-B / 2), at(B / 2), wear[upper & (np.abs(z) < 0.1 * B)].max()


def test_coarse_testrig_running_in_rigid(tmp_path):
    """The rigid variant of the README's main job (shaft bending, rigid housing, isoviscous
    oil, 48 x 12 film, ~1 min)."""
    s, x, z, wear = run_case("running_in_rigid.toml", tmp_path / "ri")
    lo, hi, mid = edge_and_middle(x, z, wear)
    # wear at both axial edges of the loaded shell, alike (symmetric rig)
    assert abs(s["max_wear_location"][1]) == pytest.approx(B / 2, abs=1e-9)
    assert min(lo, hi) > 0.9 * s["max_wear_depth"]
    # the middle of the width wears far less: the first contact is at the edges only;
    # with the rigid housing of the coarse case the journal later touches the middle
    # too (measured 0.66 um against 2.19 um at the edges)
    assert mid < 0.4 * s["max_wear_depth"]
    first_step_wear = s["history"]["max_wear_depth"][0]
    assert first_step_wear == pytest.approx(0.5e-6, rel=1e-9)  # the depth cap of one step
    # running-in: the peak asperity pressure falls to a small fraction of its start
    pc = np.array(s["history"]["peak_asperity_pressure"])
    assert pc[-1] < 0.05 * pc[0]  # measured 160 -> 4.1 MPa
    assert np.all(np.diff(pc) < 0)
    assert s["run_in"] is True


@pytest.mark.slow
def test_testrig_running_in_main_job(tmp_path):
    """The quick case of the README's main job: the elastic shaft and connecting rod,
    Roelands, the density, flow factors (minutes): wear only at the edges, nothing in the
    middle, as the paper reports."""
    s, x, z, wear = run_case("running_in.toml", tmp_path / "rih")
    lo, hi, mid = edge_and_middle(x, z, wear)
    # measured: 0.348 um at both edges (zones 0.85 and 0.77 mm from the edges), 0 on the mid-plane,
    # after 3.28 h
    assert abs(s["max_wear_location"][1]) == pytest.approx(B / 2, abs=1e-9)
    assert max(lo, hi) == pytest.approx(s["max_wear_depth"], rel=1e-9)
    assert min(lo, hi) > 0.3 * s["max_wear_depth"]
    assert mid < 0.02 * s["max_wear_depth"]
    assert 0.2e-6 < s["max_wear_depth"] < 0.5e-6
    pc = np.array(s["history"]["peak_asperity_pressure"])
    # measured 2.38 -> 1.77 -> 0.94 MPa: the steps land on the 1 MPa criterion
    assert pc[-1] < 1e6 < pc[0] and pc[-1] > 0.85e6
    assert np.all(np.diff(pc) < 0)
    assert s["run_in"] is True
    assert s["resolution"]["n_circumferential"] == 96 and s["resolution"]["n_axial"] == 24
    # the piezoviscous film carries the load: under 0.1 % on the asperities throughout
    assert max(s["history"]["asperity_load_share"]) < 1e-3


README = TESTRIG.parents[1] / "README.md"


def readme_main_job() -> list[str]:
    """The arguments of ``ehdfem run`` in the README's first command (the main job)."""
    text = README.read_text(encoding="utf-8")
    start = text.index("```sh", text.index("Install and run the main job")) + len("```sh")
    block = text[start:text.index("```", start)]
    command = block.strip().split("&&")[-1].split()
    assert command[:2] == ["ehdfem", "run"], command
    return command[2:]


def test_readme_main_job_is_the_converged_case_with_the_rod():
    """The README's main job runs a case whose error estimate, at its own resolution, puts
    its deepest wear and friction power within 5 % of their extrapolated values and its worn
    zone within 0.3 mm (the issue's criteria), with the elastic connecting rod on: the
    edge-only wear of the paper comes from the rod's local compliance. The estimate is the
    one the run itself prints (``running_in.error_estimate`` at the run's resolution)."""
    from ehdfem.cases import load_case
    from ehdfem.cases.runners import _error_estimate, running_in_resolution

    args = readme_main_job()
    case = load_case(TESTRIG.parents[1] / args[0])
    assert args[args.index("--out") + 1] == "out/running_in"
    assert case.kind == "running_in"
    housing = case.sections["housing"]
    assert housing is not None and case.sections["shaft"] is not None
    assert housing.load_transfer == "distributed"
    # the modes the run keeps: housing.n_modes (600 of the rod's 1140)
    resolution = running_in_resolution(case, housing.n_modes)
    est = _error_estimate(case, {"resolution": resolution})
    assert est["status"].startswith("from the convergence study"), est["status"]
    assert abs(est["max_wear_depth"]["relative_error"]) <= 0.05  # measured +4.5 %
    assert abs(est["friction_power"]["relative_error"]) <= 0.05  # measured +1.9 %
    for edge in ("worn_zone_z0", "worn_zone_z1"):  # measured 0.02 mm
        assert abs(est[edge]["base_error"]) <= 0.3e-3


@pytest.mark.slow
def test_readme_main_job_runs_in_at_the_edges(tmp_path):
    """The README's main job itself (about 1.5 min): edge-only wear, within
    its study's uncertainty of the extrapolated deepest wear."""
    args = readme_main_job()
    out = tmp_path / "main"
    options = args[args.index("--out") + 2:]
    assert main(["run", str(TESTRIG.parents[1] / args[0]), "--out", str(out), "--quiet",
                 *options]) == 0
    s = json.loads((out / "summary.json").read_text())
    with np.load(out / "worn_profile.npz") as a:
        x, z, wear = a["x"], a["z"], a["profile"]
    lo, hi, mid = edge_and_middle(x, z, wear)
    # measured: 1.441 um at both edges, nothing on the mid-plane, run in after 8 steps
    assert abs(s["max_wear_location"][1]) == pytest.approx(B / 2, abs=1e-9)
    assert min(lo, hi) > 0.99 * s["max_wear_depth"]  # both edges alike (symmetric rig)
    assert mid < 0.01 * s["max_wear_depth"]
    est = s["discretisation_error"]["max_wear_depth"]
    assert abs(s["max_wear_depth"] - est["extrapolated"]) <= est["uncertainty"]
    assert s["run_in"] is True
