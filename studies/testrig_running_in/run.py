"""Regenerate the test-rig running-in study: ``python studies/testrig_running_in/run.py``.

Stage 1 runs the test-rig bearing in until its asperity contact is insignificant;
stage 2 runs one load cycle on the new and on the worn shell for a range of shaft
speeds, oil temperatures and roughnesses. Writes ``report.md``, ``results.json``
and the PNGs into ``--out`` (default ``studies/testrig_running_in/results/``, with
``--fine`` ``results_fine/``, with ``--rigid`` ``results_rigid/``);
the bulky files (stage 1's checkpoint and outputs, one JSON per stage-2 cycle)
go to ``--work`` (default ``studies/testrig_running_in/output/``, not committed).
A killed run started again resumes: the running-in from its checkpoint, the
finished stage-2 cycles from their JSON files.

The default runs the elastic connecting rod in both stages on a 48 x 12 film with
24 steps per load cycle. Options: ``--fine`` (96 x 24 film, 48 steps per cycle),
``--rigid`` (a rigid housing instead of the rod), ``--progress`` (progress bars
on stderr); ``--housing`` (the rod) is accepted for older scripts: it is the default.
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
    ap.add_argument("--fine", action="store_true", help="96 x 24 film, 48 steps per cycle")
    ap.add_argument("--rigid", action="store_true", help="rigid housing instead of the elastic rod")
    ap.add_argument("--housing", action="store_true", help="the elastic rod (the default)")
    ap.add_argument("--out", type=Path, default=None, help="results folder")
    ap.add_argument("--work", type=Path, default=None, help="folder of the bulky files")
    ap.add_argument("--progress", action="store_true", help="progress bars on stderr")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    if args.rigid and args.housing:
        ap.error("--rigid and --housing exclude each other")
    settings = study.FINE if args.fine else study.DEFAULT
    if args.rigid:
        settings = study.RIGID if not args.fine else dataclasses.replace(
            settings, housing=False, label="fine_rigid")
    out = args.out
    if out is None and (args.fine or args.rigid):  # the default results stay the default run's
        out = study.HERE / ("results_" + "_".join(
            k for k, on in (("fine", args.fine), ("rigid", args.rigid)) if on))
    study.run(settings, out, args.work, progress=args.progress)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
