"""Benchmark of running-in: one step of ``ehdfem.running_in.loop``, and the default study.

* ``running_in_step``: the first step of :func:`ehdfem.running_in.loop.running_in` on the
  quick test-rig case ``studies/testrig/running_in_rigid.toml`` (48 x 12 film, elastic
  shaft, rigid housing, isoviscous oil, Greenwood-Tripp contact, Archard wear, 24 steps
  per load cycle): the load cycle from the static start to its periodic state on the new
  shell, then the wear increment. The case is built from the file exactly as
  ``ehdfem run`` builds it (the CLI's own helpers), in the setup.
* ``running_in_study`` (full suite only): the README's main job as its command runs it,
  ``ehdfem run studies/testrig/running_in_edge_zone_600.toml --out <fresh temporary
  folder> --threads 2``, in a subprocess (its CPU time is the child's), once and
  without warm-up: a repeat on the same folder would resume from the checkpoint (the
  elastic rod with its edge layers on 600 modes, Roelands, flow factors, 128 x 48 film;
  the rod's compliance from the cache once built). The same for its quick case
  ``running_in.toml`` (96 x 24), the rigid variant ``running_in_rigid.toml`` and the
  quick case refined by two, ``running_in_fine_housing.toml`` (192 x 48, 48 steps per
  cycle).
* ``paper_study`` (full suite only): the paper's study,
  ``python studies/testrig_running_in/run.py`` into fresh folders, once.

Part of ``run_all.py`` (protocol in ``harness.py``); on its own::

    python studies/benchmarks/bench_running_in.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
CASE = REPO / "studies" / "testrig" / "running_in_rigid.toml"
#: the whole studies of the full suite: (case label, case file, extra ``ehdfem run`` options);
#: the README's main job first, with its command's options
STUDIES = [("running_in_edge_zone_600.toml",
            REPO / "studies" / "testrig" / "running_in_edge_zone_600.toml", ("--threads", "2")),
           ("running_in.toml", REPO / "studies" / "testrig" / "running_in.toml", ()),
           ("running_in_rigid.toml", CASE, ()),
           ("running_in_fine_housing.toml",
            REPO / "studies" / "testrig" / "running_in_fine_housing.toml", ())]
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))


def _step_setup():
    from ehdfem import FilmOptions
    from ehdfem.cases import build, load_case
    from ehdfem.ehd import CycleSettings

    case = load_case(CASE)
    geom, oil, mesh = build.bearing_from_case(case)
    op, ri = case.operating, case.running_in
    elastic, _info = build.elastic_from_case(case, mesh)
    return {
        "mesh": mesh, "geom": geom, "oil": oil,
        "points": case.programme.build(op.temperature_C), "wear": case.wear.build(),
        "contact": build.contact_from_case(case), "elastic": elastic, "n_steps": ri.n_steps,
        "criteria": case.criteria.build(),
        "cycle": CycleSettings(max_cycles=ri.max_cycles, periodic_tol=ri.periodic_tol,
                               periodic_norm=ri.periodic_norm, scheme=ri.scheme,
                               step_refinement=ri.step_refinement,
                               cavitation=op.cavitation),
        "film": FilmOptions(temperature=op.temperature_C, ambient_pressure=op.ambient_pressure),
    }


def _step_run(s):
    from ehdfem.running_in.loop import running_in

    gen = running_in(s["mesh"], s["geom"], s["oil"], s["points"], s["wear"], contact=s["contact"],
                     elastic=s["elastic"], n_steps=s["n_steps"], criteria=s["criteria"],
                     checkpoint=None, max_steps=1, cycle=s["cycle"], options=s["film"])
    rec = next(gen)
    gen.close()
    return {"dofs": int(s["mesh"].n_dofs), "cycles": int(rec.cycles),
            "peak_asperity_pressure_Pa": float(rec.peak_asperity_pressure),
            "max_wear_depth_m": float(rec.max_wear_depth), "p_max_Pa": float(rec.p_max)}


def _study_run(study):
    case_file, options = study
    with tempfile.TemporaryDirectory(prefix="ehdfem_bench_ri_") as tmp:
        proc = subprocess.run([sys.executable, "-m", "ehdfem", "run", str(case_file), "--out", tmp,
                               *options], cwd=REPO, capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"ehdfem run failed ({proc.returncode}): {proc.stderr[-2000:]}")
        summary = json.loads((Path(tmp) / "summary.json").read_text())
    res = summary.get("results", summary)
    hist = res.get("history") or {}
    n_steps = len(next(iter(hist.values()))) if isinstance(hist, dict) and hist else None
    return {"steps": n_steps, "max_wear_depth_m": res.get("max_wear_depth"),
            "peak_asperity_pressure_Pa": res.get("peak_asperity_pressure")}


def _paper_study_run(_):
    """The paper's study (studies/testrig_running_in/run.py) into a fresh folder."""
    script = REPO / "studies" / "testrig_running_in" / "run.py"
    with tempfile.TemporaryDirectory(prefix="ehdfem_bench_study_") as tmp:
        proc = subprocess.run([sys.executable, str(script), "--out", str(Path(tmp) / "results"),
                               "--work", str(Path(tmp) / "work")], cwd=REPO, capture_output=True,
                              text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"the study failed ({proc.returncode}): {proc.stderr[-2000:]}")
        res = json.loads((Path(tmp) / "results" / "results.json").read_text())
    stage1 = res.get("stage1", {})
    return {"steps": stage1.get("steps"), "max_wear_depth_m": stage1.get("max_wear_depth")}


def benchmarks(quick: bool):
    """One running-in step; in the full suite also the default study (harness.py)."""
    from harness import Benchmark

    out = [Benchmark("running_in_step", "testrig running_in_rigid.toml 48x12, step 1", _step_run,
                     setup=_step_setup, repeats=2 if quick else 3,
                     show=("cycles", "peak_asperity_pressure_Pa", "max_wear_depth_m"),
                     note="first step of ehdfem.running_in.loop.running_in (cold: static start, "
                          "cycles to periodic, wear); case built in setup")]
    if not quick:
        for label, case_file, options in STUDIES:
            command = " ".join((f"ehdfem run studies/testrig/{label}", *options))
            out.append(Benchmark("running_in_study", command, _study_run,
                                 setup=lambda f=case_file, o=options: (f, o), warmup=False, repeats=1,
                                 show=("steps", "max_wear_depth_m"),
                                 note="whole study in a subprocess (CPU = child), fresh output "
                                      "folder, no warm-up (a repeat would resume the checkpoint)"))
        out.append(Benchmark("paper_study", "python studies/testrig_running_in/run.py",
                             _paper_study_run, setup=lambda: None, warmup=False, repeats=1,
                             show=("steps", "max_wear_depth_m"),
                             note="the paper's study (stage 1 and the stage-2 load cycles), "
                                  "fresh folders, in a subprocess (CPU = child)"))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="the running-in step only")
    args = ap.parse_args(argv)
    import run_all

    return run_all.main([*(["--quick"] if args.quick else []), "--only", "running_in",
                         "--csv", str(HERE / "output" / "bench_running_in.csv")])


if __name__ == "__main__":
    main()
