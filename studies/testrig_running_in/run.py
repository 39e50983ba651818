"""Regenerate the test-rig running-in study: ``python studies/testrig_running_in/run.py``.

Stage 1 runs the test-rig bearing in until its asperity contact is insignificant;
stage 2 runs one load cycle on the new and on the worn shell for a range of shaft
speeds, oil temperatures and roughnesses. Writes ``report.md``, ``results.json``
and the PNGs into ``--out`` (default ``studies/testrig_running_in/results/``, with
``--fine`` ``results_fine/``, with ``--rigid`` ``results_rigid/``, with ``--converged``
``results_converged/``);
the bulky files (stage 1's checkpoint and outputs, one JSON per stage-2 cycle)
go to ``--work`` (default ``studies/testrig_running_in/output/``, not committed).
A killed run started again resumes: the running-in from its checkpoint, the
finished stage-2 cycles from their JSON files.

Stage 1 runs in this process (each running-in step starts from the wear of the one
before); the independent stage-2 cycles run on dask.distributed: a LocalCluster of
``--workers N`` processes (default: the machine's cores, one thread and one BLAS
thread each), ``--scheduler tcp://HOST:8786`` for the workers of a running dask
scheduler, ``--scheduler serial`` for one after the other in this process.

The default runs the elastic connecting rod in both stages on the quick case's 96 x 24
film with 24 steps per load cycle. Options: ``--fine`` (192 x 48 film, 48 steps per cycle),
``--converged`` (the zone-resolved case ``studies/testrig/running_in_edge_zone.toml``: 128 x 48
film, ``rod_edge_060`` with the distributed load transfer; within 5 % of its convergence
study's extrapolation),
``--rigid`` (a rigid housing instead of the rod), ``--static-starts`` (every stage-2
cycle from its static equilibrium instead of from stage 1's last load cycle),
``--progress`` (progress bars on stderr); ``--housing`` (the rod) is accepted for older
scripts: it is the default.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import os
import sys
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import running_in_study as study  # noqa: E402 - the study module beside this script


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fine", action="store_true", help="192 x 48 film, 48 steps per cycle")
    ap.add_argument("--rigid", action="store_true", help="rigid housing instead of the elastic rod")
    ap.add_argument("--converged", action="store_true",
                    help="the zone-resolved case (studies/testrig/running_in_edge_zone.toml: 128 x 48 "
                         "film, rod_edge_060), within 5 %% of its convergence study's extrapolation")
    ap.add_argument("--housing", action="store_true", help="the elastic rod (the default)")
    ap.add_argument("--out", type=Path, default=None, help="results folder")
    ap.add_argument("--work", type=Path, default=None, help="folder of the bulky files")
    ap.add_argument("--progress", action="store_true", help="progress bars on stderr")
    ap.add_argument("--static-starts", action="store_true",
                    help="every stage-2 cycle from its static equilibrium, not from stage 1's last cycle")
    ap.add_argument("--scheduler", default=None, metavar="ADDRESS|serial",
                    help="stage 2 on the dask scheduler at ADDRESS (tcp://host:8786), or "
                         "'serial' in this process (default: a LocalCluster on this machine)")
    ap.add_argument("--workers", type=int, default=None, metavar="N",
                    help="worker processes of the LocalCluster (default: the cores)")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    if args.rigid and args.housing:
        ap.error("--rigid and --housing exclude each other")
    if args.workers is not None and args.workers < 1:
        ap.error(f"--workers must be >= 1, got {args.workers}")
    if args.converged and (args.fine or args.rigid):
        ap.error("--converged excludes --fine and --rigid")
    settings = study.CONVERGED if args.converged else (study.FINE if args.fine else study.DEFAULT)
    if args.rigid:
        settings = study.RIGID if not args.fine else dataclasses.replace(
            settings, housing=False, label="fine_rigid", flag="--fine --rigid")
    if args.static_starts:
        settings = dataclasses.replace(settings, warm_start=False,
                                       flag=f"{settings.flag} --static-starts".strip())
    out = args.out
    if out is None and (args.fine or args.rigid or args.converged):  # the default run's stay
        out = study.HERE / ("results_" + "_".join(
            k for k, on in (("fine", args.fine), ("rigid", args.rigid),
                            ("converged", args.converged)) if on))
    study.run(settings, out, args.work, progress=args.progress, scheduler=args.scheduler,
              n_workers=args.workers)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
