"""The benchmark protocol and the timing harness behind ``run_all.py``.

Protocol
--------
A module ``studies/benchmarks/bench_NAME.py`` joins the suite by defining::

    def benchmarks(quick: bool) -> list[Benchmark]: ...

and, optionally, ``finalize(results: list[Result]) -> list[Result]`` that adds
derived metrics to the measured results (in place) and returns extra rows of
derived numbers (``Result.derived``). ``benchmarks`` must be cheap: expensive
preparation goes into ``Benchmark.setup``, which the harness calls (untimed) only
for the benchmarks that are selected. The module must not import optional peers
at module level (ROSS is imported inside ``bench_ross``'s functions).

A :class:`Benchmark` is timed as: ``state = setup()`` (untimed), one warm-up call
(``warmup(state)``, by default ``run(state)``; excluded), then ``repeats`` calls of
``run(state)``, each timed with ``time.perf_counter`` (wall) and ``time.process_time``
plus ``os.times`` of the child processes it waited for (CPU). ``run`` returns
a dict of metrics (answers, iteration counts) of that repetition; the harness
keeps the last one and records whether the metrics changed between repetitions
(they should not: a benchmark must be deterministic).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


@dataclass
class Benchmark:
    """One timed case.

    Parameters
    ----------
    name : str
        Benchmark group, e.g. ``"steady_jfo"`` (``--only`` matches it).
    case : str
        What is run, e.g. ``"testrig 120x30"``.
    run : callable
        ``run(state) -> dict`` of metrics; one timed repetition.
    setup : callable, optional
        ``setup() -> state``, untimed (mesh construction, warm starts).
    warmup : callable or False, optional
        ``warmup(state)``, untimed; default ``run``; ``False`` for none (a case that
        cannot be repeated cheaply, e.g. a whole study in a subprocess).
    repeats : int
        Default number of timed repetitions (``--repeats`` overrides it).
    show : tuple of str
        Metric keys printed in the table's notes column.
    note : str
        A remark carried into the CSV (what is and is not timed).
    """

    name: str
    case: str
    run: Callable[[Any], dict]
    setup: Callable[[], Any] | None = None
    warmup: Callable[[Any], Any] | bool | None = None
    repeats: int = 5
    show: tuple = ()
    note: str = ""


@dataclass
class Result:
    name: str
    case: str
    status: str = "ok"
    wall: list = field(default_factory=list)
    cpu: list = field(default_factory=list)
    metrics: dict = field(default_factory=dict)
    show: tuple = ()
    note: str = ""
    setup_wall: float | None = None
    metrics_stable: bool | None = None

    @classmethod
    def derived(cls, name: str, case: str, metrics: dict, show=(), note: str = "") -> Result:
        """A row of numbers computed from other rows (no times of its own)."""
        return cls(name, case, status="derived", metrics=dict(metrics), show=tuple(show or metrics),
                   note=note)

    @property
    def wall_median(self):
        return float(np.median(self.wall)) if self.wall else None

    @property
    def cpu_median(self):
        return float(np.median(self.cpu)) if self.cpu else None

    def summary(self) -> dict:
        def stats(v, prefix):
            if not v:
                return dict.fromkeys((f"{prefix}_median_s", f"{prefix}_min_s", f"{prefix}_max_s",
                                      f"{prefix}_iqr_s"))
            q1, q3 = np.percentile(v, [25, 75])
            return {f"{prefix}_median_s": float(np.median(v)), f"{prefix}_min_s": float(min(v)),
                    f"{prefix}_max_s": float(max(v)), f"{prefix}_iqr_s": float(q3 - q1)}

        return {"benchmark": self.name, "case": self.case, "status": self.status,
                "repeats": len(self.wall), **stats(self.wall, "wall"), **stats(self.cpu, "cpu"),
                "setup_wall_s": self.setup_wall, "metrics_stable": self.metrics_stable,
                "note": self.note}


def _cpu_now() -> float:
    # process_time has sub-microsecond resolution; os.times() (clock ticks, 10 ms) only
    # for the child processes a benchmark waits for
    t = os.times()
    return time.process_time() + t.children_user + t.children_system


def _same(a: dict, b: dict) -> bool:
    if a.keys() != b.keys():
        return False
    for k in a:
        if k.endswith("_s"):  # a time measured inside the run, not an answer
            continue
        x, y = a[k], b[k]
        if isinstance(x, float) and isinstance(y, float):
            if not (x == y or (math.isnan(x) and math.isnan(y)) or
                    abs(x - y) <= 1e-9 * max(abs(x), abs(y))):
                return False
        elif x != y:
            return False
    return True


def measure(b: Benchmark, repeats: int | None = None, log=print) -> Result:
    """Set up, warm up and time one benchmark; errors become a status, not an exception."""
    res = Result(b.name, b.case, show=tuple(b.show), note=b.note)
    n = b.repeats if repeats is None else repeats
    try:
        t0 = time.perf_counter()
        state = b.setup() if b.setup is not None else None
        res.setup_wall = time.perf_counter() - t0
        if b.warmup is not False:
            (b.warmup or b.run)(state)
        last = None
        for _ in range(max(n, 1)):
            c0, t0 = _cpu_now(), time.perf_counter()
            metrics = b.run(state)
            res.wall.append(time.perf_counter() - t0)
            res.cpu.append(_cpu_now() - c0)
            metrics = dict(metrics or {})
            if last is not None:
                res.metrics_stable = bool(res.metrics_stable is not False and _same(last, metrics))
            last = metrics
        res.metrics = last or {}
        if res.metrics_stable is None and n > 1:
            res.metrics_stable = True
    except Skip as s:
        res.status = f"skipped: {s}"
    except Exception as err:  # noqa: BLE001 - one failing benchmark must not stop the suite
        res.status = f"error: {type(err).__name__}: {err}"
        log(traceback.format_exc())
    return res


class Skip(Exception):
    """Raised by a benchmark's setup or run when it cannot run here (missing peer, say why)."""


# --------------------------------------------------------------------------------------
# output
# --------------------------------------------------------------------------------------


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, int | np.integer):
        return str(int(v))
    if isinstance(v, float | np.floating):
        v = float(v)
        if v == 0.0:
            return "0"
        a = abs(v)
        return f"{v:.3g}" if 1e-3 <= a < 1e5 else f"{v:.2e}"
    return str(v)


def table(results: list[Result]) -> str:
    """The printed table: one row per result, times in s, the shown metrics as notes."""
    heads = ("benchmark", "case", "n", "wall med", "wall min-max", "cpu med", "notes")
    rows = []
    for r in results:
        s = r.summary()
        notes = ", ".join(f"{k}={_fmt(r.metrics.get(k))}" for k in r.show if k in r.metrics)
        if r.status not in ("ok", "derived"):
            notes = r.status
        if r.metrics_stable is False:
            notes += " [metrics changed between repeats]"
        span = (f"{_fmt(s['wall_min_s'])}-{_fmt(s['wall_max_s'])}" if r.wall else "-")
        rows.append((r.name, r.case, str(s["repeats"]) if r.wall else "-", _fmt(s["wall_median_s"]),
                     span, _fmt(s["cpu_median_s"]), notes))
    widths = [max(len(h), *(len(row[i]) for row in rows)) if rows else len(h)
              for i, h in enumerate(heads)]
    out = ["  ".join(h.ljust(w) for h, w in zip(heads, widths, strict=True)),
           "  ".join("-" * w for w in widths)]
    out += ["  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip() for row in rows]
    return "\n".join(out)


def _plain(o):
    if isinstance(o, dict):
        return {str(k): _plain(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [_plain(v) for v in o]
    if isinstance(o, np.integer | np.bool_):
        return o.item()
    if isinstance(o, float | np.floating):
        return float(o) if np.isfinite(o) else None
    return o


def write_csv(path: Path, results: list[Result]) -> list[str]:
    """One row per result: fixed timing columns, then every metric key (union, first seen first)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    metric_keys: list[str] = []
    for r in results:
        for k in r.metrics:
            if k not in metric_keys:
                metric_keys.append(k)
    fixed = list(Result("", "").summary())
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(fixed + metric_keys)
        for r in results:
            s = r.summary()
            w.writerow([_csv_cell(s[k]) for k in fixed] +
                       [_csv_cell(r.metrics.get(k)) for k in metric_keys])
    return fixed + metric_keys


def _csv_cell(v):
    if v is None:
        return ""
    if isinstance(v, float | np.floating):
        return repr(float(v))
    if isinstance(v, list | tuple | dict):
        return json.dumps(_plain(v))
    return v


def write_json(path: Path, env: dict, settings: dict, results: list[Result]) -> None:
    """The sidecar: machine, settings and every repetition's times."""
    data = {"environment": env, "settings": settings,
            "results": [{**r.summary(), "wall_s": r.wall, "cpu_s": r.cpu, "metrics": r.metrics}
                        for r in results]}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(_plain(data), indent=1) + "\n")


def standalone_main(benchmarks: Callable, finalize: Callable | None = None, argv=None,
                    description: str = "") -> list[Result]:
    """The standalone command of a suite module (``python bench_NAME.py [--quick]``): its
    benchmarks measured in turn, the rows of its ``finalize``, and the table printed."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    results = [measure(b) for b in benchmarks(args.quick)]
    if finalize is not None:
        results += finalize(results)
    print(table(results))
    return results
