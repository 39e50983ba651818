"""The convergence study of the running-in outcome (docs/running_in_convergence.md).

The quick case of the README's main job (``studies/testrig/running_in.toml``) is run with one
resolution refined at a time, the others at the case's values:

==================  ===============================  =======  ============
family              what is refined                  ratio    formal order
==================  ===============================  =======  ============
``circumferential`` ``mesh.n_circumferential`` x 2   2        2 (P1)
``axial``           ``mesh.n_axial`` x 2 (grading)   2        2 (P1)
``time``            ``running_in.n_steps`` x 2       2        2 (BDF2)
``wear``            ``wear.max_depth_increment`` / 2 2        1 (explicit)
``housing``         ``meshes/rod_coarse.msh`` ->     ~1.6     2
                    ``rod_fine.msh`` (one level)
==================  ===============================  =======  ============

The runs go through :func:`ehdfem.cases.sweep.sweep` (zip mode: one row per run,
each in its own folder, resumable, on a dask LocalCluster or serially). Each
headline number gets, per family, Richardson's estimate
(:func:`ehdfem.validation.convergence.richardson`: the observed order with three
levels, the formal one with two), and the base run's total estimated error is the
sum of the families' (their errors assumed independent and additive, as for a
smooth function of the resolutions).
"""

from __future__ import annotations

import json
import logging
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import tomllib

from ehdfem.cases.sweep import sweep_points
from ehdfem.running_in import worn_zone
from ehdfem.validation.convergence import richardson

logger = logging.getLogger("running_in_convergence")

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
CASE = ROOT / "studies" / "testrig" / "running_in.toml"


@dataclass(frozen=True)
class Family:
    """One resolution refined alone.

    Parameters
    ----------
    key : str
        The dotted case key.
    factor : float
        Multiplies the value per level (2: twice the intervals; 0.5: half the increment).
    ratio : float
        The refinement ratio of the resolution per level (for Richardson).
    formal_order : float
        The scheme's order in this resolution.
    values : tuple, optional
        Explicit values per level (a housing mesh) instead of ``factor``.
    """

    key: str
    factor: float = 2.0
    ratio: float = 2.0
    formal_order: float = 2.0
    values: tuple | None = None

    def levels(self, base, n_levels: int) -> list:
        if self.values is not None:
            return list(self.values[:n_levels])
        out = [base * self.factor ** k for k in range(n_levels)]
        return [int(round(v)) if isinstance(base, int) else float(v) for v in out]


#: the families, the most expensive first (the runs are submitted in this order, so the
#: longest start first on a cluster of few workers)
FAMILIES = {
    # the rod meshes' bore element sizes 4.0 and 2.5 mm: ratio 1.6
    "housing": Family("housing.mesh", ratio=1.6,
                      values=("../../meshes/rod_coarse.msh", "../../meshes/rod_fine.msh")),
    "circumferential": Family("mesh.n_circumferential"),
    "axial": Family("mesh.n_axial"),
    "time": Family("running_in.n_steps"),
    "wear": Family("wear.max_depth_increment", factor=0.5, formal_order=1.0),
}



def family(name: str, ratios: dict | None = None) -> Family:
    """The family ``name`` of :data:`FAMILIES`, with its refinement ratio from ``ratios``
    (family -> r > 1) where given: the value is multiplied by r per level (divided, for a
    family that refines by decreasing its value, the wear increment)."""
    fam = FAMILIES[name]
    r = None if ratios is None else ratios.get(name)
    if r is None:
        return fam
    if fam.values is not None:
        raise ValueError(f"ratios[{name!r}]: the family has fixed levels {fam.values}, got {r!r}")
    if not (math.isfinite(r) and r > 1.0):
        raise ValueError(f"ratios[{name!r}] must be a finite number > 1, got {r!r}")
    return replace(fam, factor=r if fam.factor > 1.0 else 1.0 / r, ratio=float(r))


#: the running-in's safety limit, scaled with the wear family's refinement (a run stopped by
#: it has not run in, and its headline numbers are not the run-in state's)
MAX_STEPS = "running_in.max_steps"


#: the headline numbers: name -> (how to read it from a summary.json, unit, what it is)
HEADLINES = {
    "max_wear_depth": (lambda s: s["max_wear_depth"], "um", "deepest wear depth"),
    "max_wear_depth_filtered": (lambda s: s["max_wear_depth_filtered"], "um",
                                "deepest wear depth, filtered around (ehdfem.running_in.filtered_max)"),
    "max_wear_depth_mid_plane": (lambda s: s["max_wear_depth_mid_plane"], "um",
                                 "deepest wear on the mid-plane"),
    "worn_zone_z0": (lambda s: s["worn_zone_axial_extent_per_edge"][0], "mm",
                     "worn zone from the z = -B/2 edge"),
    "worn_zone_z1": (lambda s: s["worn_zone_axial_extent_per_edge"][1], "mm",
                     "worn zone from the z = +B/2 edge"),
    "worn_zone_circumferential": (lambda s: s["worn_zone_circumferential_extent"], "deg",
                                  "worn zone around"),
    "peak_asperity_pressure_first": (lambda s: s["peak_asperity_pressure_first"], "MPa",
                                     "peak asperity pressure, new shell (cycle max)"),
    "asperity_load_share_final": (lambda s: s["asperity_load_share_cycle_mean_final"], "-",
                                  "asperity share of the load, run in (cycle mean)"),
    "friction_power": (lambda s: s["friction_power"], "W", "friction power, run in (cycle mean)"),
    "operating_time": (lambda s: s["operating_time"], "h", "operating time to run in"),
    "gap_min_edge_first": (lambda s: min(s["gap_min_edge_z0_cycle_min_first"],
                                         s["gap_min_edge_z1_cycle_min_first"]), "um",
                           "smallest edge gap, new shell (cycle min)"),
}

#: SI -> the unit the report shows
SCALE = {"um": 1e6, "mm": 1e3, "deg": 180.0 / math.pi, "MPa": 1e-6, "W": 1.0, "h": 1.0 / 3600,
         "-": 1.0}

#: the numbers the issue's 5 % criterion applies to
CRITERION_5PCT = ("max_wear_depth", "friction_power")


def base_case(case_path: Path = CASE) -> dict:
    with case_path.open("rb") as f:
        return tomllib.load(f)


def _get(data: dict, dotted: str):
    d = data
    for part in dotted.split("."):
        d = d[part]
    return d


def _n_levels(n_levels, family: str) -> int:
    return int(n_levels.get(family, 3) if isinstance(n_levels, dict) else n_levels)


def runs(families, n_levels, case_path: Path = CASE, ratios: dict | None = None) -> list[dict]:
    """The distinct runs: [{"family": name or "base", "level": k, key: value, ...}], the base
    first; every run holds every family's key (zip sweep: the same run has the same folder
    whichever families a study selects, so a later study reuses it). ``n_levels``: an int
    for every family, or family -> int (3 where absent); ``ratios``: see :func:`family`."""
    data = base_case(case_path)
    base = {fam.key: _get(data, fam.key) for fam in FAMILIES.values()
            if fam.key.split(".")[0] in data}
    base[MAX_STEPS] = _get(data, MAX_STEPS)
    out = [{"family": "base", "level": 0, **base}]
    for f in families:
        fam = family(f, ratios)
        if fam.key not in base:
            continue  # the case has no such section (a rigid housing)
        for k, v in enumerate(fam.levels(base[fam.key], _n_levels(n_levels, f))):
            if k == 0:
                continue
            run = {"family": f, "level": k, **base, fam.key: v}
            if f == "wear":  # n times finer steps need about n times as many to run in
                run[MAX_STEPS] = int(math.ceil(base[MAX_STEPS] * base[fam.key] / v))
            out.append(run)
    return out


def _params(rs: list[dict]) -> dict:
    """The zip sweep's parameters of the runs ``rs``: key -> [value of each run]."""
    keys = [k for k in rs[0] if k not in ("family", "level")]
    return {k: [r[k] for r in rs] for k in keys}


def run_sweep(families, n_levels, out: Path, *, scheduler=None, n_workers=None,
              progress: bool = True, case_path: Path = CASE, ratios: dict | None = None):
    """Run (or resume) every run of the study; returns (runs, SweepResult)."""
    from ehdfem.cases.sweep import sweep

    rs = runs(families, n_levels, case_path, ratios)
    res = sweep(str(case_path), _params(rs), out_dir=out, scheduler=scheduler, n_workers=n_workers,
                progress=progress, mode="zip")
    return rs, res


def check_run_in(rows: list[dict], summaries: list[dict]) -> None:
    """Raise RuntimeError naming every run (``rows[i]["folder"]``) whose summary says it
    stopped at ``running_in.max_steps`` before running in."""
    unfinished = [f"{r['folder']} ({s.get('steps')} steps)" for r, s in
                  zip(rows, summaries, strict=True) if s.get("stopped_by") == "max_steps"]
    if unfinished:
        raise RuntimeError(
            f"{len(unfinished)} run(s) of the convergence study stopped at running_in.max_steps "
            f"before running in: {'; '.join(unfinished)}; raise max_steps in the base case (the "
            "runs resume from their checkpoints)")


def refresh_worn_zone(summary: dict, folder: Path, case) -> dict:
    """``summary`` with its worn-zone keys computed afresh from the run's worn profile
    (``worn_profile.npz``) by :func:`ehdfem.running_in.worn_zone`: a run reused from an
    earlier study gets the current definition of the extents. ``case``: the run's case (its
    film mesh is rebuilt). Unchanged where the run has no worn profile or started from a
    worn shell (its profile is not its own wear)."""
    path = folder / "worn_profile.npz"
    if not path.exists() or case.geometry.profile_file is not None:
        return summary
    mesh = case.mesh.build(case.geometry.build())
    with np.load(path) as f:
        x, z, profile = f["x"], f["z"], f["profile"]
    if x.shape != mesh.x.shape or not (np.allclose(x, mesh.x) and np.allclose(z, mesh.z)):
        raise RuntimeError(f"{path}: its nodes are not those of the run's film mesh")
    return {**summary, **worn_zone(mesh, profile)}


def headlines(summary: dict) -> dict:
    """The headline numbers of one run, in SI (None where the run has none)."""
    out = {}
    for name, (get, _, _) in HEADLINES.items():
        try:
            v = get(summary)
        except (KeyError, TypeError, IndexError):
            v = None
        out[name] = None if v is None else float(v)
    return out


def analyse(rs: list[dict], summaries: list[dict], families, ratios: dict | None = None) -> dict:
    """Per headline and family: the values per level and Richardson's estimate; the base's
    total estimated error and the extrapolated value of every headline."""
    values = [headlines(s) for s in summaries]
    base = values[0]
    table = {}
    for name in HEADLINES:
        per_family, total_err, total_unc = {}, 0.0, 0.0
        for f in families:
            idx = [0] + [i for i, r in enumerate(rs) if r["family"] == f]
            seq = [values[i][name] for i in idx]
            if any(v is None for v in seq) or len(seq) < 2:
                continue
            fam = family(f, ratios)
            est = richardson(seq, ratio=fam.ratio, formal_order=fam.formal_order)
            per_family[f] = {
                "values": seq,
                "levels": [rs[i][fam.key] for i in idx],
                "ratio": fam.ratio,
                "observed_order": est.observed_order,
                "order": est.order,
                "status": est.status,
                "extrapolated": est.extrapolated,
                "base_error": est.errors[0],
                "uncertainty": est.uncertainty,
            }
            if math.isfinite(est.errors[0]):
                total_err += est.errors[0]
                total_unc += abs(est.uncertainty) if math.isfinite(est.uncertainty) else 0.0
        b = base[name]
        extrap = None if b is None else b - total_err
        table[name] = {
            "base": b,
            "families": per_family,
            "base_error": total_err,
            "extrapolated": extrap,
            "relative_error": (abs(total_err / extrap) if extrap not in (None, 0.0) else None),
            "uncertainty": total_unc,
        }
    return table


def edge_cell(summary_case: dict) -> float:
    """The axial size of the film's edge cell of the base run, m (the worn zone's resolution)."""
    from ehdfem.film.mesh import _graded

    mesh = summary_case["mesh"]
    B = summary_case["geometry"]["width"]
    z = _graded(int(mesh["n_axial"]), -B / 2, B / 2, float(mesh.get("axial_grading", 0.0)))
    return float(z[1] - z[0])


def verdict(table: dict, edge: float) -> dict:
    """The issue's acceptance: |error| <= 5 % for the deepest wear and the friction power,
    the worn zone within one edge cell or 0.3 mm."""
    out = {}
    for name in CRITERION_5PCT:
        r = table[name]["relative_error"]
        out[name] = {"relative_error": r, "ok": r is not None and r <= 0.05}
    tol = max(edge, 0.3e-3)
    for name in ("worn_zone_z0", "worn_zone_z1"):
        e = abs(table[name]["base_error"])
        out[name] = {"error": e, "tolerance": tol, "ok": e <= tol}
    return out


def plot(rs: list[dict], table: dict, families, path: Path) -> Path:
    """Each headline against the level of every family (base = level 0)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(HEADLINES)
    ncol = 3
    nrow = int(math.ceil(len(names) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.1 * nrow), squeeze=False)
    for ax, name in zip(axes.ravel(), names, strict=False):
        unit = HEADLINES[name][1]
        sc = SCALE[unit]
        for f in families:
            e = table[name]["families"].get(f)
            if e is None:
                continue
            lv = np.arange(len(e["values"]))
            ax.plot(lv, np.array(e["values"]) * sc, "o-", label=f)
        x = table[name]["extrapolated"]
        if x is not None and math.isfinite(x):
            ax.axhline(x * sc, color="k", ls="--", lw=0.8, label="extrapolated")
        ax.set_title(HEADLINES[name][2], fontsize=9)
        ax.set_xlabel("refinement level (base 0)")
        ax.set_ylabel(unit)
    axes.ravel()[0].legend(fontsize=7)
    for ax in axes.ravel()[len(names):]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _fmt(v, unit: str) -> str:
    if v is None or not math.isfinite(v):
        return "-"
    return f"{v * SCALE[unit]:.4g}"


def report(rs, table, verdict_, edge, wall_times, families, case_path: Path = CASE) -> str:
    """report.md: the runs, each headline's values, orders and extrapolation, the verdict."""
    case_path = Path(case_path).resolve()
    try:
        shown = case_path.relative_to(HERE.parents[1]).as_posix()
    except ValueError:
        shown = case_path.as_posix()
    main = " (the quick case of the README's main job)" if case_path == Path(CASE).resolve() else ""
    lines = ["# Convergence of the running-in outcome", "",
             "Every number from the runs of `python studies/running_in_convergence/run.py`; the",
             f"base is `{shown}`{main}. One resolution",
             "is refined at a time.", "", "## Runs", "",
             "| run | refined | value | wall time (s) |", "|---|---|---|---|"]
    for r, w in zip(rs, wall_times, strict=True):
        f = r["family"]
        key = "-" if f == "base" else FAMILIES[f].key
        val = "-" if f == "base" else r[FAMILIES[f].key]
        lines.append(f"| {f} {r['level']} | `{key}` | {val} | {w:.0f} |")
    lines += ["", "## Headline numbers", "",
              "Per family: the values from the base (level 0) up, the observed order (or the",
              "formal one, marked f), and the base's estimated error; then the extrapolated",
              "value (the base minus the sum of the families' errors) and the base's relative",
              "error.", ""]
    for name, (_, unit, what) in HEADLINES.items():
        t = table[name]
        lines += [f"### {what} ({unit})", "", "| family | values | order | base error |",
                  "|---|---|---|---|"]
        for f, e in t["families"].items():
            vals = ", ".join(_fmt(v, unit) for v in e["values"])
            order = "-" if e["order"] is None else (
                f"{e['order']:.2f}" + ("" if e["status"] == "asymptotic" else " f"))
            if e["status"] in ("oscillatory", "converged", "no estimate"):
                order = e["status"]
            lines.append(f"| {f} | {vals} | {order} | {_fmt(e['base_error'], unit)} |")
        rel = t["relative_error"]
        lines += ["", f"Base {_fmt(t['base'], unit)}, extrapolated {_fmt(t['extrapolated'], unit)}"
                  f" +- {_fmt(t['uncertainty'], unit)}, base error "
                  + ("-" if rel is None else f"{100 * rel:.1f} %") + ".", ""]
    lines += ["## Verdict", "",
              f"Criteria: deepest wear and friction power within 5 % of the extrapolated values;"
              f" the worn zone within one edge cell ({edge * 1e3:.2f} mm) or 0.3 mm.", "",
              "| number | base error | tolerance | met |", "|---|---|---|---|"]
    for name, v in verdict_.items():
        if "relative_error" in v:
            r = v["relative_error"]
            lines.append(f"| {name} | {'-' if r is None else f'{100 * r:.1f} %'} | 5 % | "
                         f"{'yes' if v['ok'] else 'no'} |")
        else:
            lines.append(f"| {name} | {v['error'] * 1e3:.2f} mm | {v['tolerance'] * 1e3:.2f} mm | "
                         f"{'yes' if v['ok'] else 'no'} |")
    return "\n".join(lines) + "\n"


def variant_estimate(doc: dict, summary: dict) -> dict:
    """A variant's headline estimates against a finished study ``doc``: per headline its value,
    its difference from the study's base, its estimated error (the base's estimate plus that
    difference, the additive error model the study checks) and the relative error against the
    study's extrapolated value; and the variant's verdict on the study's criteria."""
    values = headlines(summary)
    table = {}
    for name, entry in doc["headlines"].items():
        v, b, err, extrap = values.get(name), entry.get("base"), entry.get("base_error"), \
            entry.get("extrapolated")
        if v is None or b is None or err is None:
            table[name] = {"base": v, "difference": None, "base_error": None,
                           "relative_error": None, "extrapolated": extrap,
                           "uncertainty": entry.get("uncertainty")}
            continue
        e = err + (v - b)
        table[name] = {"base": v, "difference": v - b, "base_error": e,
                       "relative_error": abs(e / extrap) if extrap else None,
                       "extrapolated": extrap, "uncertainty": entry.get("uncertainty")}
    return {"headlines": table, "verdict": verdict(table, doc["edge_cell"])}


def _variant_report(variants: dict) -> list[str]:
    """report.md's section on the variants: per variant the headlines against the base."""
    if not variants:
        return []
    lines = ["## Variants", "",
             "The base with one setting changed, one run each: the difference from the base is",
             "the variant's own error, added to the base's estimated error (the additive model).",
             ""]
    for label, var in variants.items():
        lines += [f"### `{label}`", "", f"Wall time {var['wall_time']:.0f} s.", "",
                  "| headline | value | difference from the base | estimated error |",
                  "|---|---|---|---|"]
        for name, (_, unit, what) in HEADLINES.items():
            h = var["headlines"].get(name)
            if h is None:
                continue
            rel = h["relative_error"]
            err = _fmt(h["base_error"], unit) + ("" if rel is None else f" ({100 * rel:.1f} %)")
            lines.append(f"| {what} ({unit}) | {_fmt(h['base'], unit)} | "
                         f"{_fmt(h['difference'], unit)} | {err} |")
        met = all(v["ok"] for v in var["verdict"].values())
        lines += ["", f"Criteria of the verdict met: {'yes' if met else 'no'}.", ""]
    return lines


def variant(key: str, value, out: Path | None = None, work: Path | None = None, *,
            scheduler=None, n_workers=None, progress: bool = True,
            case_path: Path = CASE) -> dict:
    """The base of a finished study (``out/convergence.json``) run once with ``key`` set to
    ``value`` (e.g. ``housing.n_modes`` = 600: a truncated housing compliance), its estimates
    (:func:`variant_estimate`) added to the study's ``variants`` and its report. A run whose
    resolution is the variant's then gets those estimates
    (``ehdfem.cases.runners.run_case``, ``[running_in] error_estimate``)."""
    from ehdfem.cases.sweep import sweep

    out = HERE / "results" if out is None else Path(out)
    work = HERE / "output" if work is None else Path(work)
    path = out / "convergence.json"
    if not path.exists():
        raise FileNotFoundError(f"{path}: run the study first (a variant is measured against "
                                "its base)")
    doc = json.loads(path.read_text())
    base_run = next(r for r in doc["runs"] if r["family"] == "base")
    params = {k: [v] for k, v in base_run.items() if k not in ("family", "level")}
    if key in params:
        raise ValueError(f"variant key {key!r} is one of the study's families' keys: refine it "
                         "as a family instead")
    params[key] = [value]
    res = sweep(str(case_path), params, out_dir=work, scheduler=scheduler, n_workers=n_workers,
                progress=progress, mode="zip")
    if res.failed:
        raise RuntimeError(f"the variant {key} = {value!r} failed: {res.failed[0].get('error')}")
    (row,) = res.rows
    summary = json.loads((work / row["folder"] / "summary.json").read_text())
    check_run_in([row], [summary])
    (pt,) = sweep_points(str(case_path), params, mode="zip")
    summary = refresh_worn_zone(summary, work / row["folder"], pt.case)
    mine = summary.get("resolution") or {}
    if all(mine.get(k) == v for k, v in (doc.get("resolution") or {}).items()):
        raise ValueError(f"the variant {key} = {value!r} has the study's base resolution: "
                         "nothing to measure")
    label = f"{key} = {value}"
    doc.setdefault("variants", {})[label] = {
        "key": key, "value": value, "resolution": mine,
        "wall_time": float(row.get("wall_time") or 0.0), **variant_estimate(doc, summary)}
    path.write_text(json.dumps(doc, indent=1, default=float) + "\n")
    text = report(doc["runs"], doc["headlines"], doc["verdict"], doc["edge_cell"],
                  doc["wall_times"], doc["families"], case_path)
    (out / "report.md").write_text(text + "\n".join(["", *_variant_report(doc["variants"])]))
    return doc


def run(families=tuple(FAMILIES), n_levels=3, out: Path | None = None,
        work: Path | None = None, *, scheduler=None, n_workers=None, progress: bool = True,
        case_path: Path = CASE, ratios: dict | None = None) -> dict:
    """The whole study: run (or resume), analyse, write results/ (report.md, convergence.json,
    convergence.png). ``ratios``: family -> refinement ratio per level (2 where absent; see
    :func:`family`). Returns the convergence.json document."""
    for f in ratios or {}:
        family(f, ratios)  # checks the name and the value before any run starts
    out = HERE / "results" if out is None else Path(out)
    work = HERE / "output" if work is None else Path(work)
    out.mkdir(parents=True, exist_ok=True)
    rs, res = run_sweep(families, n_levels, work, scheduler=scheduler, n_workers=n_workers,
                        progress=progress, case_path=case_path, ratios=ratios)
    if res.failed:
        msgs = "; ".join(f"{r.get('folder')}: {r.get('error')}" for r in res.failed)
        raise RuntimeError(f"{len(res.failed)} run(s) of the convergence study failed: {msgs}")
    summaries = [json.loads((work / r["folder"] / "summary.json").read_text()) for r in res.rows]
    check_run_in(res.rows, summaries)
    cases = {pt.folder: pt.case for pt in sweep_points(str(case_path), _params(rs), mode="zip")}
    summaries = [refresh_worn_zone(s, work / r["folder"], cases[r["folder"]])
                 for s, r in zip(summaries, res.rows, strict=True)]
    table = analyse(rs, summaries, families, ratios)
    edge = edge_cell(base_case(case_path))
    v = verdict(table, edge)
    walls = [float(r.get("wall_time") or 0.0) for r in res.rows]
    doc = {"resolution": summaries[0].get("resolution"), "runs": rs, "wall_times": walls,
           "headlines": table, "verdict": v,
           "edge_cell": edge, "families": list(families), "n_levels": n_levels,
           "ratios": {f: family(f, ratios).ratio for f in families}}
    (out / "convergence.json").write_text(json.dumps(doc, indent=1, default=float) + "\n")
    (out / "report.md").write_text(report(rs, table, v, edge, walls, families, case_path))
    plot(rs, table, families, out / "convergence.png")
    return doc
