"""The benchmark harness itself (studies/benchmarks/run_all.py): it runs, repeats and writes its CSV.

No timing assertions: only that the harness measures what it says it measures.
"""

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "studies" / "benchmarks"


@pytest.fixture
def harness(monkeypatch):
    monkeypatch.syspath_prepend(str(BENCH))
    import harness

    return harness


def test_run_all_quick_one_case_writes_table_and_csv(tmp_path):
    out = tmp_path / "b.csv"
    proc = subprocess.run(
        [sys.executable, str(BENCH / "run_all.py"), "--quick", "--repeats", "3",
         "--only", "steady_*:testrig 60x16", "--csv", str(out)],
        capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    with out.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    by = {(r["benchmark"], r["case"]): r for r in rows}
    # the JFO (default and cold start) and linear solve on that mesh, plus the derived summary
    assert set(by) == {("steady_jfo", "testrig 60x16"), ("steady_jfo_cold", "testrig 60x16"),
                       ("steady_linear", "testrig 60x16"), ("steady_summary", "testrig")}
    for key in (("steady_jfo", "testrig 60x16"), ("steady_jfo_cold", "testrig 60x16"),
                ("steady_linear", "testrig 60x16")):
        r = by[key]
        assert r["status"] == "ok" and r["repeats"] == "3"
        lo, med, hi = (float(r[f"wall_{k}_s"]) for k in ("min", "median", "max"))
        assert 0 < lo <= med <= hi
        assert float(r["cpu_median_s"]) > 0
        assert r["metrics_stable"] == "True"  # the same answer in every repetition
        assert int(r["dofs"]) == 60 * 17
    jfo = by[("steady_jfo", "testrig 60x16")]
    assert int(jfo["newton_its"]) >= 1
    # 1020 dofs: below NESTED_AUTO_DOFS, so both rows take the linear start
    assert jfo["newton_its"] == by[("steady_jfo_cold", "testrig 60x16")]["newton_its"]
    assert int(jfo["coarse_its"]) == 0
    ratio = float(jfo["jfo_over_linear_wall"])
    assert ratio == pytest.approx(float(jfo["wall_median_s"]) /
                                  float(by[("steady_linear", "testrig 60x16")]["wall_median_s"]))
    side = json.loads(out.with_suffix(".json").read_text())
    assert side["environment"]["cpu_count"] >= 1 and "numpy" in side["environment"]
    assert all(len(r["wall_s"]) == r["repeats"] for r in side["results"] if r["status"] == "ok")
    assert "steady_jfo" in proc.stdout and "wall med" in proc.stdout


def test_measure_warms_up_repeats_and_reports_skips_and_errors(harness):
    calls = []

    def run(state):
        calls.append(state)
        return {"answer": 42.0, "inner_s": float(len(calls))}  # *_s: a time, may change

    r = harness.measure(harness.Benchmark("b", "c", run, setup=lambda: "S", repeats=4))
    assert r.status == "ok" and len(r.wall) == 4 and len(r.cpu) == 4
    assert calls == ["S"] * 5  # one warm-up, excluded, then 4 timed
    assert r.metrics_stable is True and r.metrics["answer"] == 42.0

    counter = iter(range(10))
    r = harness.measure(harness.Benchmark("b", "c", lambda s: {"x": next(counter)}, repeats=2))
    assert r.metrics_stable is False

    def skip():
        raise harness.Skip("peer not installed")

    r = harness.measure(harness.Benchmark("b", "c", run, setup=skip))
    assert r.status == "skipped: peer not installed" and not r.wall

    def boom(_state):
        raise ValueError("bad")

    r = harness.measure(harness.Benchmark("b", "c", boom), log=lambda _msg: None)
    assert r.status.startswith("error: ValueError: bad")


def test_cheapest_as_accurate(monkeypatch):
    """bench_ross's speed-at-an-equal-answer rule: the cheapest candidate whose load AND
    attitude errors are both within the target's (in magnitude), else None."""
    monkeypatch.syspath_prepend(str(BENCH))
    import bench_ross

    cands = [{"grid": "a", "cpu": 1.0, "load_err": -0.03, "att_err": 0.09},
             {"grid": "b", "cpu": 2.0, "load_err": -0.007, "att_err": 0.02},
             {"grid": "c", "cpu": 5.0, "load_err": -0.002, "att_err": 0.006}]
    pick = bench_ross.cheapest_as_accurate
    assert pick({"load_err": -0.066, "att_err": 3.4}, cands)["grid"] == "a"
    assert pick({"load_err": -0.006, "att_err": -0.03}, cands)["grid"] == "c"  # a, b miss the load
    assert pick({"load_err": 0.05, "att_err": 0.01}, cands)["grid"] == "c"  # a, b miss the angle
    assert pick({"load_err": -0.001, "att_err": 5.0}, cands) is None
    assert pick({"load_err": 0.5, "att_err": 5.0}, []) is None
