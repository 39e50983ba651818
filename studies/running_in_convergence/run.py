"""The convergence study of the running-in outcome: ``python studies/running_in_convergence/run.py``.

Runs the quick case of the README's main job (``studies/testrig/running_in.toml``) with each resolution
refined alone (film circumferentially and axially, time steps per load cycle, wear
increment per running-in step, the housing mesh), estimates each headline number's
discretisation error by Richardson extrapolation and writes ``report.md``,
``convergence.json`` and ``convergence.png`` into ``--out`` (default
``studies/running_in_convergence/results/``). The runs' folders go to ``--work``
(default ``studies/running_in_convergence/output/``, not committed); a killed study
started again reuses every finished run. ``--variant KEY=VALUE`` runs the base of the
study in ``--out`` once with one case key changed (a truncated housing, say) and adds its
estimates to that study. Page: docs/running_in_convergence.md.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
from pathlib import Path

import tomllib

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import convergence_study as study  # noqa: E402 - the study module beside this script


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--families", default=",".join(study.FAMILIES),
                    help=f"comma-separated subset of {', '.join(study.FAMILIES)}")
    ap.add_argument("--levels", default="3",
                    help="refinement levels per family, the base included: N for every family, "
                         "or FAMILY=N,... (3 for the others); default 3")
    ap.add_argument("--ratio", default="",
                    help="refinement ratio per level, FAMILY=R,... (R > 1; 2 where absent): "
                         "e.g. circumferential=1.5 for x1, x1.5, x2.25 intervals")
    ap.add_argument("--case", type=Path, default=study.CASE, help="the base case file")
    ap.add_argument("--out", type=Path, default=None, help="results folder")
    ap.add_argument("--work", type=Path, default=None, help="folder of the runs")
    ap.add_argument("--scheduler", default=None,
                    help="'serial', a dask scheduler address; default: a LocalCluster")
    ap.add_argument("--workers", type=int, default=None, help="LocalCluster workers")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    ap.add_argument("--variant", default=None, metavar="KEY=VALUE",
                    help="instead of the study: the base of the study in --out run once with one "
                         "case key changed (e.g. housing.n_modes=600), its estimates added to "
                         "--out's convergence.json and report.md")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    families = tuple(f.strip() for f in args.families.split(",") if f.strip())
    unknown = [f for f in families if f not in study.FAMILIES]
    if unknown:
        ap.error(f"--families: unknown {unknown} (known: {', '.join(study.FAMILIES)})")
    try:
        if "=" in args.levels:
            levels = {k.strip(): int(v) for k, v in (p.split("=") for p in args.levels.split(","))}
        else:
            levels = int(args.levels)
    except ValueError:
        ap.error(f"--levels: N or FAMILY=N,..., got {args.levels!r}")
    counts = levels.values() if isinstance(levels, dict) else [levels]
    if any(n < 2 for n in counts) or (isinstance(levels, dict) and set(levels) - set(study.FAMILIES)):
        ap.error(f"--levels: every count >= 2 and known families, got {args.levels!r}")
    try:
        ratios = {k.strip(): float(v) for k, v in
                  (p.split("=") for p in args.ratio.split(",") if p.strip())}
        for f in ratios:
            if f not in study.FAMILIES:
                raise KeyError(f)
            study.family(f, ratios)
    except (ValueError, KeyError) as err:
        ap.error(f"--ratio: FAMILY=R,... with known families and R > 1, got {args.ratio!r} ({err})")
    if args.variant is not None:
        key, sep, text = args.variant.partition("=")
        if not sep or not key.strip() or not text.strip():
            ap.error(f"--variant: KEY=VALUE, got {args.variant!r}")
        try:
            value = tomllib.loads(f"v = {text.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = text.strip()
        study.variant(key.strip(), value, args.out, args.work, scheduler=args.scheduler,
                      n_workers=args.workers, progress=not args.no_progress, case_path=args.case)
        return 0
    study.run(families, levels, args.out, args.work, scheduler=args.scheduler,
              n_workers=args.workers, progress=not args.no_progress, case_path=args.case,
              ratios=ratios or None)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
