"""Run the benchmark suite: one table on screen, one CSV (and a JSON sidecar) on disk.

    python studies/benchmarks/run_all.py [--quick] [--repeats N] [--only NAME ...] [--csv PATH]

Every module ``bench_*.py`` here that defines ``benchmarks(quick)`` takes part
(protocol: ``harness.py``). Each case is set up (untimed), warmed up once
(excluded), then timed ``repeats`` times; the table gives the median and the
range of the wall time and the median CPU time. The ROSS comparison
(``bench_ross.py``) needs ROSS: run the suite with the interpreter of the
benchmark venv (``studies/benchmarks/.venv-ross/bin/python``, see README.md) to
include it; with any other interpreter its ROSS rows are reported as skipped.

Writes ``studies/benchmarks/output/benchmarks.csv`` (or ``--csv``) and, next to
it, ``benchmarks.json`` with the machine (CPU, cores, load, library versions,
BLAS threads, git commit) and the time of every repetition.
"""

from __future__ import annotations

import argparse
import fnmatch
import importlib
import os
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

from harness import Result, measure, table, write_csv, write_json  # noqa: E402

#: the suite in its order; other bench_*.py files with benchmarks() follow
SUITE = ("bench_reynolds", "bench_ehd", "bench_load_cycle", "bench_running_in", "bench_compliance",
         "bench_scaling", "bench_ordering", "bench_ross")
DEFAULT_CSV = HERE / "output" / "benchmarks.csv"


def suite_modules() -> list[str]:
    found = sorted(p.stem for p in HERE.glob("bench_*.py"))
    return [m for m in SUITE if m in found] + [m for m in found if m not in SUITE]


def _selected(b, only) -> bool:
    if not only:
        return True
    return any(fnmatch.fnmatch(b.name, pat) or fnmatch.fnmatch(f"{b.name}:{b.case}", pat)
               or b.name.startswith(pat) for pat in only)


def main(argv=None) -> list[Result]:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="small cases, for a smoke run (~3 min)")
    ap.add_argument("--repeats", type=int, default=None,
                    help="timed repetitions of every case (default: each case's own, 3 to 5)")
    ap.add_argument("--only", nargs="+", default=None, metavar="NAME",
                    help="benchmark names, prefixes or glob patterns (NAME or NAME:CASE)")
    ap.add_argument("--csv", type=Path, default=DEFAULT_CSV, help=f"CSV file (default {DEFAULT_CSV})")
    ap.add_argument("--blas-threads", type=int, default=1,
                    help="limit the BLAS thread pools (threadpoolctl; default 1, 0 leaves them)")
    ap.add_argument("--list", action="store_true", help="list the cases and exit")
    args = ap.parse_args(argv)
    if args.repeats is not None and args.repeats < 1:
        ap.error(f"--repeats must be at least 1, got {args.repeats}")

    from bench_reynolds import blas_threads, environment

    t_start = time.perf_counter()
    env = environment()
    env["interpreter"] = sys.executable
    env["cpu_time"] = "time.process_time() of this process + os.times() of waited-for children"
    benches, finalizers, notes = [], [], []
    for name in suite_modules():
        mod = importlib.import_module(name)
        if not hasattr(mod, "benchmarks"):
            notes.append(f"{name}.py defines no benchmarks(quick): not part of the suite")
            continue
        mine = [b for b in mod.benchmarks(args.quick) if _selected(b, args.only)]
        benches += mine
        if mine and hasattr(mod, "finalize"):
            finalizers.append(mod.finalize)
    for n in notes:
        print(n)
    if args.list or not benches:
        for b in benches:
            print(f"{b.name:24s} {b.case:36s} repeats {b.repeats}")
        if not benches:
            print(f"no benchmark matches --only {' '.join(args.only or [])}")
        return []

    results: list[Result] = []
    with blas_threads(args.blas_threads or None):
        env["blas_after_limit"] = environment()["blas"]
        for k, b in enumerate(benches, 1):
            print(f"[{k}/{len(benches)}] {b.name}: {b.case} ...", flush=True)
            r = measure(b, args.repeats)
            results.append(r)
            if r.status != "ok":
                print(f"    {r.status}", flush=True)
            else:
                print(f"    median {r.wall_median:.4g} s wall, {r.cpu_median:.4g} s CPU "
                      f"({len(r.wall)} repeats)", flush=True)
    for fin in finalizers:
        results += fin(results) or []

    env["load_average_end"] = list(os.getloadavg()) if hasattr(os, "getloadavg") else None
    settings = {"quick": args.quick, "repeats": args.repeats, "only": args.only,
                "blas_threads": args.blas_threads, "wall_time_s": time.perf_counter() - t_start,
                "notes": notes}
    print()
    print(table(results))
    write_csv(args.csv, results)
    write_json(args.csv.with_suffix(".json"), env, settings, results)
    print(f"\nwrote {args.csv} and {args.csv.with_suffix('.json').name} "
          f"({settings['wall_time_s']:.0f} s; load average at the end "
          f"{env['load_average_end'][0] if env['load_average_end'] else '-'})")
    return results


if __name__ == "__main__":
    main()
