"""The ``ehdfem`` command: run a TOML case file and write its results.

    ehdfem run CASE.toml [--out DIR] [--quiet] [--verbose]
    ehdfem check CASE.toml          # validate; print the resolved case as JSON
    ehdfem sweep CASE.toml --param speed=1000:7000:7 [--param ...]   # docs/sweep.md

``run`` writes ``DIR/summary.json`` (the resolved case and the scalar results,
docs/output.md), PNG maps and a VTU file of the film fields (for a load cycle:
the orbit, the histories, maps at the snapshot instants and a VTU time series;
for an elastic bearing, kind "ehd", also the shaft deflection; for running-in the
wear map and profiles, the histories over the steps, the worn profile and a
checkpoint to resume from, docs/running_in.md); ``DIR`` defaults to
``out/<case file stem>``. Exit status: 0 on success, 2 for an invalid case file
or command line (one line on stderr naming the key), 1 when the solve fails or
would not fit in the available memory (refused before the set-up).

This module only parses the command line and dispatches: the runners of the case
kinds are :data:`ehdfem.cases.runners.RUNNERS` (:func:`ehdfem.cases.runners.run_case`),
the summary table it prints is :func:`ehdfem.cases.summary.format_table`, sweeps are
:func:`ehdfem.cases.sweep.sweep`. The command line prints; the library only logs.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from tqdm.contrib.logging import logging_redirect_tqdm

from . import __version__
from .cases.build import SolveError
from .cases.kinds import load_case
from .cases.parallel import SERIAL
from .cases.runners import run_case
from .cases.schema import CaseError
from .cases.summary import format_table
from .cases.sweep import sweep
from .io import to_json_compatible
from .linalg.memory import InsufficientMemoryError, tune_allocator

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="ehdfem",
        description="Finite-element journal-bearing films: run TOML case files (docs/cli.md).",
    )
    p.add_argument("--version", action="version", version=f"ehdfem {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    run = sub.add_parser(
        "run",
        help="run a case file and write summary.json, figures and fields",
        description="Run a case file; write DIR/summary.json, PNG maps and VTU fields.",
    )
    run.add_argument("case", type=Path, metavar="CASE.toml")
    run.add_argument(
        "--out",
        type=Path,
        default=None,
        metavar="DIR",
        help="output folder (default: out/<case file stem>)",
    )
    run.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    run.add_argument("-v", "--verbose", action="store_true", help="log solver progress to stderr")
    run.add_argument(
        "--blas-threads",
        type=_positive_int,
        default=1,
        metavar="N",
        help="threads of the BLAS behind the dense and multi-column solves (default 1)",
    )
    run.add_argument(
        "--threads",
        type=_positive_int,
        default=None,
        metavar="N",
        help="threads sharing the multi-column solves and the compliance's decompositions, "
             "the BLAS left at --blas-threads (default: as many as --blas-threads)",
    )
    run.add_argument(
        "--allocator",
        choices=("tuned", "system"),
        default="tuned",
        help="tuned (default): keep the load cycles' large temporaries in glibc's heap "
             "(ehdfem.linalg.memory.tune_allocator); system: the C library's defaults",
    )
    check = sub.add_parser("check", help="validate a case file and print the resolved case as JSON")
    check.add_argument("case", type=Path, metavar="CASE.toml")
    sw = sub.add_parser(
        "sweep",
        help="run a parameter study of a case file (docs/sweep.md)",
        description="Run a case file at many parameter values on dask.distributed; write one "
        "folder per case and the table DIR/sweep.csv (docs/sweep.md).",
    )
    sw.add_argument("case", type=Path, metavar="CASE.toml")
    sw.add_argument(
        "-p",
        "--param",
        action="append",
        required=True,
        metavar="NAME=VALUES",
        help="NAME=START:STOP:COUNT, NAME=V1,V2,... or NAME=VALUE; NAME a dotted key of the "
        "case file or an alias (speed, temperature, load, roughness, ...); repeat for more",
    )
    sw.add_argument("--zip", action="store_true", help="pair the i-th values (default: all combinations)")
    sw.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS|serial",
        help="a dask scheduler address, or 'serial' (in this process); default: a LocalCluster",
    )
    sw.add_argument(
        "--workers",
        type=_positive_int,
        default=None,
        metavar="N",
        help="LocalCluster worker processes (default: min(cores, cases))",
    )
    sw.add_argument(
        "--out", type=Path, default=None, metavar="DIR", help="output folder (default: out/<stem>_sweep)"
    )
    sw.add_argument("--no-progress", action="store_true", help="no progress bar")
    sw.add_argument("-v", "--verbose", action="store_true", help="log every finished case to stderr")
    return p


def _positive_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}")
    return n


def _one_line(text, limit: int = 600) -> str:
    line = " ".join(str(text).split())
    return line if len(line) <= limit else line[: limit - 5] + " ..."


def main(argv=None) -> int:
    """Entry point of the ``ehdfem`` command (and ``python -m ehdfem``); returns the exit status."""
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:  # --help, --version and usage errors: argparse has printed
        return int(stop.code or 0)
    # the package's log on stderr (INFO with --verbose, else warnings), written through
    # tqdm while a progress bar runs so that log lines do not break the bars
    log = logging.getLogger("ehdfem")
    if not log.handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
        log.addHandler(handler)
    if getattr(args, "verbose", False):
        log.setLevel(logging.INFO)
    with logging_redirect_tqdm(loggers=[log]):
        return _run(args)


def _run(args) -> int:
    """The command's work once the log is set up; returns the exit status."""
    try:
        case = load_case(args.case)
        if args.command == "check":
            print(json.dumps(to_json_compatible(case.to_dict()), indent=2, ensure_ascii=False))
            return 0
        if args.command == "sweep":
            out_dir = args.out if args.out is not None else Path("out") / f"{args.case.stem}_sweep"
            if args.scheduler == SERIAL:  # the cases run in this process: its allocator as `run`'s
                tune_allocator()
            result = sweep(case, args.param, out_dir=out_dir, scheduler=args.scheduler,
                           n_workers=args.workers, progress=not args.no_progress,
                           mode="zip" if args.zip else "product")
            print(result.summary_line())
            if result.failed:
                print(f"ehdfem: error: {args.case}: {len(result.failed)} of {len(result.rows)} "
                      f"sweep cases failed (status and error in {result.table})", file=sys.stderr)
                return 1
            return 0
        out_dir = args.out if args.out is not None else Path("out") / args.case.stem
        if args.allocator == "tuned":
            tune_allocator()
        summary = run_case(case, out_dir, progress=not args.quiet, blas_threads=args.blas_threads,
                           threads=args.threads)
    except CaseError as err:
        where = f"{args.case}: " if err.key is not None else ""  # file-level messages name it
        print(f"ehdfem: error: {where}{_one_line(err)}", file=sys.stderr)
        return 2
    except (SolveError, OSError, InsufficientMemoryError) as err:
        print(f"ehdfem: error: {args.case}: {_one_line(err)}", file=sys.stderr)
        return 1
    if not args.quiet:
        print(format_table(summary, out_dir))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
