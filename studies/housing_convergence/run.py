"""Convergence of the connecting-rod mesh: ``python studies/housing_convergence/run.py``.

For each rod mesh of ``meshes/`` (the shipped ``rod_coarse`` and ``rod_fine`` and the
axially graded family ``rod_graded_*``), on the quick case of the README's main job
(``studies/testrig/running_in.toml``: 96 x 24 film, axial grading 0.6, elastic shaft,
full housing compliance, Roelands oil, flow factors, Greenwood-Tripp contact) with only
``housing.mesh`` changed:

* the compliance's numerical rank (the modes the coupled Newton carries,
  ``ehdfem.cases.build.FULL_RANK_RTOL``) and its build time (a fresh disk cache);
* one coupled steady EHD solve at the rig's peak load (80 kN towards the upper shell,
  3000 rpm): the smallest gap at each edge and on the mid-plane, the peak asperity
  pressure, the peak film pressure, the asperity load share, the bore's largest radial
  deflection at the edges and on the mid-plane;
* the wall time of one 24-step load cycle from that start (meshes up to
  ``--cycle-max-modes`` modes).

``--load-transfer distributed`` runs the same with ``[housing] load_transfer =
"distributed"`` (the film pressure as a traction on the bore, docs/structures.md, "The
load transfer"); its defaults for ``--work`` and ``--out`` are ``output_distributed/``
and ``results_distributed/``.

``--film NCxNA:G`` changes the film mesh too (``[mesh] n_circumferential``, ``n_axial``,
``axial_grading``; default the case's, ``96x24:0.6``). ``--paired`` runs the paired family
:data:`PAIRED` instead, with the distributed load transfer: the film's axial intervals
doubled (its edge cell about halved) together with the housing's edge layer halved
(``meshes/rod_edge_*``), Richardson on the three pairs; defaults ``output_paired/`` and
``results_paired/``.

Each mesh's numbers are kept in ``--work`` (default ``studies/housing_convergence/output/``,
not committed; a killed study started again reuses them). The analysis (Richardson
extrapolation on the graded family, ``ehdfem.validation.convergence.richardson``) writes
``report.md``, ``housing_convergence.json`` and ``housing_convergence.png`` into ``--out``
(default ``studies/housing_convergence/results/``). Page: docs/running_in_convergence.md
("The housing mesh").
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
CASE = ROOT / "studies" / "testrig" / "running_in.toml"
MESH_DIR = ROOT / "meshes"

#: the meshes studied, in order of cost; the graded family refines the axial layers by 2
#: at a fixed cross-section (bore elements 4 mm), the last one the cross-section too
MESHES = ("rod_coarse", "rod_graded_3", "rod_graded_6", "rod_graded_12", "rod_fine",
          "rod_graded_6_fine")
#: the refinement sequence for Richardson: axial layers 3, 6, 12 (ratio 2), formal order 2
SEQUENCE = ("rod_graded_3", "rod_graded_6", "rod_graded_12")
RATIO, FORMAL_ORDER = 2.0, 2.0
#: the quick case's film, ``NCxNA:G``
MAIN_FILM = "96x24:0.6"
#: the paired family: (rod mesh, film); the housing's edge layer 0.6, 0.3, 0.15 mm
#: (meshes/make_meshes.py, ``edge_layers``) with the film's 12, 24, 48 axial intervals at
#: grading 0.6 (edge cells 0.75, 0.33, 0.15 mm): both halved together, ratio 2
PAIRED = (("rod_edge_060", "96x12:0.6"), ("rod_edge_030", "96x24:0.6"),
          ("rod_edge_015", "96x48:0.6"))
#: ``--paired --decompose``: the runs that, with PAIRED's, refine one side alone (the film
#: to 96 x 96 on rod_edge_030: a fourth film level)
DECOMPOSE = (("rod_edge_060", MAIN_FILM), ("rod_edge_030", "96x12:0.6"),
             ("rod_edge_030", "96x48:0.6"), ("rod_edge_015", MAIN_FILM),
             ("rod_edge_030", "96x96:0.6"))
#: the families of the paired study, (mesh, film) coarse to fine, ratio 2
FAMILIES = {
    "paired": PAIRED,
    "housing edge alone (film 96x24:0.6)": tuple((m, MAIN_FILM) for m, _ in PAIRED),
    "film alone (rod_edge_030)": tuple(("rod_edge_030", f) for _, f in PAIRED),
    "film alone, one level finer (rod_edge_030)": tuple(
        ("rod_edge_030", f) for f in ("96x24:0.6", "96x48:0.6", "96x96:0.6")),
}
#: the quantities the family table reports
FAMILY_QUANTITIES = ("gap_min_edge_z0", "gap_min_edge_z1", "peak_asperity_pressure",
                     "asperity_load_share", "p_max", "deflection_edge_minus_mid")

#: the quantities of a mesh's record: name -> (unit, what it is)
QUANTITIES = {
    "gap_min_edge_z0": ("um", "smallest gap, edge z = -B/2"),
    "gap_min_edge_z1": ("um", "smallest gap, edge z = +B/2"),
    "gap_min_mid_plane": ("um", "smallest gap, mid-plane"),
    "peak_asperity_pressure": ("MPa", "peak asperity pressure"),
    "p_max": ("MPa", "peak film pressure"),
    "asperity_load_share": ("-", "asperity share of the load"),
    "deflection_edge": ("um", "bore radial deflection, edges (max)"),
    "deflection_mid_plane": ("um", "bore radial deflection, mid-plane (max)"),
    "deflection_edge_minus_mid": ("um", "edge deflection less mid-plane's, loaded angle"),
}
SCALE = {"um": 1e6, "MPa": 1e-6, "-": 1.0}
#: the acceptance: 5 % of the extrapolated value, or 0.05 um on gaps and deflections
REL_TOL, GAP_TOL = 0.05, 0.05e-6


def parse_film(text: str) -> tuple[int, int, float]:
    """``"NCxNA:G"`` (e.g. ``"96x48:0.6"``) -> (n_circumferential, n_axial, axial_grading)."""
    try:
        cells, grading = text.split(":")
        nc, na = (int(v) for v in cells.lower().split("x"))
        g = float(grading)
    except ValueError:
        raise ValueError(f"film must read NCxNA:G, e.g. 96x48:0.6, got {text!r}") from None
    if nc < 3 or na < 1 or not 0.0 <= g < 1.0:
        raise ValueError(f"film needs NC >= 3, NA >= 1 and G in [0, 1), got {text!r}")
    return nc, na, g


def run_name(mesh_name: str, film: str | None = None) -> str:
    """The record's key (and its file name in ``--work``): the mesh, and the film if not the
    quick case's."""
    if film is None or parse_film(film) == parse_film(MAIN_FILM):
        return mesh_name
    nc, na, g = parse_film(film)
    return f"{mesh_name}_film{nc}x{na}g{g:g}"


def _case(mesh_name: str, load_transfer: str = "nodal", film: str | None = None,
          modes: int | None = None, residual: str = "none"):
    from ehdfem.cases.kinds import load_case

    case = load_case(CASE)
    housing = replace(case.sections["housing"], mesh=str(MESH_DIR / f"{mesh_name}.msh"),
                      load_transfer=load_transfer, n_modes=modes, residual=residual)
    sections = {**case.sections, "housing": housing}
    if film is not None:
        nc, na, g = parse_film(film)
        sections["mesh"] = replace(case.sections["mesh"], n_circumferential=nc, n_axial=na,
                                   axial_grading=g)
    return replace(case, sections=sections)


def _edge_sizes(mesh_name: str, fm) -> dict:
    """The film's axial edge cell and the housing mesh's edge layer (both at z = -B/2), m."""
    import meshio

    zh = np.unique(np.round(meshio.read(MESH_DIR / f"{mesh_name}.msh").points[:, 2], 12))
    zf = np.unique(np.round(fm.z, 12))
    return {"film_edge_cell": float(zf[1] - zf[0]), "housing_edge_layer": float(zh[1] - zh[0])}


def _axial_profile(mesh, u, mid) -> dict:
    """The bore's radial deflection along the width at the angle of its mid-plane maximum,
    and the edges' (mean of both) less the mid-plane's there (negative: the edges yield
    less than the middle, the bore is barrelled and the edges close in)."""
    k = np.flatnonzero(mid)[np.argmax(u[mid])]
    on = np.isclose(np.mod(mesh.phi - mesh.phi[k] + np.pi, 2 * np.pi) - np.pi, 0.0, atol=1e-9)
    order = np.argsort(mesh.z[on])
    z, w = mesh.z[on][order], u[on][order]
    return {"deflection_edge_minus_mid": float(0.5 * (w[0] + w[-1]) - u[k]),
            "profile_phi": float(np.mod(mesh.phi[k], 2 * np.pi)),
            "profile_z": z.tolist(), "profile_deflection": w.tolist()}


def measure(mesh_name: str, *, cycle_max_modes: int, load_transfer: str = "nodal",
            film: str | None = None, modes: int | None = None, residual: str = "none") -> dict:
    """Every number of one housing mesh (SI), see the module docstring. ``modes`` and
    ``residual``: ``[housing] n_modes`` and ``residual`` (default the full compliance);
    with ``modes`` the cached compliance is kept (the build is timed by the full run)."""
    from ehdfem.cases.build import bearing_from_case, contact_from_case, elastic_from_case
    from ehdfem.cases.kinds import case_path
    from ehdfem.ehd.instant import ehd_equilibrium
    from ehdfem.ehd.load_cycle import run_load_cycle
    from ehdfem.ehd.options import FilmOptions
    from ehdfem.film.results import film_metrics
    from ehdfem.structure.compliance import compliance_key, default_cache_dir
    from ehdfem.structure.coupling import ElasticModel, StructureBlock

    case = _case(mesh_name, load_transfer, film, modes, residual)
    geom, oil, mesh = bearing_from_case(case)
    sec = case.sections["housing"]
    if modes is None:
        # no cached matrix: the build is timed (the probe reads the one this build writes)
        key = compliance_key(sec.build(case_path(case, sec.mesh)), mesh)
        (default_cache_dir() / f"compliance-{key}.npz").unlink(missing_ok=True)
    t0 = time.perf_counter()
    elastic, info = elastic_from_case(case, mesh)
    t_build = time.perf_counter() - t0
    op = case.operating
    point = case.programme.build(op.temperature_C)[0]
    options = FilmOptions(temperature=op.temperature_C, ambient_pressure=op.ambient_pressure,
                       contact=contact_from_case(case), profile=np.zeros(mesh.n_dofs))
    t_peak = 0.5 * point.cycle.period
    t0 = time.perf_counter()
    eq = ehd_equilibrium(mesh, geom, oil, point.cycle.load(t_peak), point.cycle.speed(t_peak),
                         elastic, cavitation=op.cavitation, options=options)
    t_solve = time.perf_counter() - t0
    sol = eq.solution
    m = film_metrics(sol)
    B = geom.width
    z = mesh.z
    u = np.asarray(eq.displacement)
    edge = np.isclose(np.abs(z - (mesh.z_min + 0.5 * mesh.width)), 0.5 * B, atol=1e-9)
    z_mid = z[np.argmin(np.abs(z - (mesh.z_min + 0.5 * mesh.width)))]
    mid = np.isclose(z, z_mid, atol=1e-12)
    rec = {
        "mesh": mesh_name,
        "film": film or MAIN_FILM,
        "film_nodes": int(mesh.n_dofs),
        **_edge_sizes(mesh_name, mesh),
        "load_transfer": load_transfer,
        "modes": int(info["housing_modes"]),
        "residual": residual,
        "residual_asperity_bound": float(sol.extras.get("residual_asperity_bound", 0.0)),
        "newton_iterations": len(getattr(sol.history, "steps", ())),
        "compliance_build_time": float(info["housing_compliance_time"]),
        "elastic_setup_time": t_build,
        "steady_solve_time": t_solve,
        "gap_min_edge_z0": m["gap_min_edge_z0"],
        "gap_min_edge_z1": m["gap_min_edge_z1"],
        "gap_min_mid_plane": m["gap_min_mid_plane"],
        "peak_asperity_pressure": float(sol.peak_asperity_pressure),
        "p_max": float(sol.p_max),
        "asperity_load_share": float(sol.asperity_load_share),
        "deflection_edge": float(u[edge].max()),
        "deflection_mid_plane": float(u[mid].max()),
        **_axial_profile(mesh, u, mid),
        "eccentricity_ratio": eq.eccentricity_ratio,
        "cycle_wall_time": None,
        # the fields, for a look at the compliance alone (not written to the json)
        "_fields": {"pressure": np.asarray(sol.pressure), "displacement": u,
                    "asperity_force": StructureBlock(mesh, ElasticModel(), 1.0).contact_loads(
                        sol.extras["asperity_q"])[2] if sol.extras.get("asperity_q") is not None
                    else np.zeros(mesh.n_dofs)},
    }
    if rec["modes"] <= cycle_max_modes:
        ri = case.running_in
        t0 = time.perf_counter()
        run_load_cycle(mesh, geom, oil, point.cycle, n_steps=ri.n_steps, initial=sol,
                       elastic=elastic, max_cycles=1, require_periodic=False,
                       periodic_tol=ri.periodic_tol, scheme=ri.scheme, cavitation=op.cavitation,
                       options=options)
        rec["cycle_wall_time"] = time.perf_counter() - t0
    return rec


def probe(mesh_name: str, load_transfer: str = "nodal", film: str | None = None) -> dict:
    """The compliance's response to three loads on the quick case's film at the loaded angle
    phi = 90 deg (the compliance read from the cache :func:`measure` filled), m: the
    mid-plane deflection under a smooth half-cosine pressure of 10 MPa peak; the edge
    deflection under a film-resolved edge patch (10 MPa, a raised cosine over 30 deg,
    falling linearly to 0 over the outer 1 mm of the width at z = -B/2); the compliance of
    a point force on the edge node, m/N (the diagonal of C)."""
    from ehdfem.cases.build import bearing_from_case
    from ehdfem.cases.kinds import case_path
    from ehdfem.structure.compliance import compliance_matrix

    case = _case(mesh_name, load_transfer, film)
    _, _, fm = bearing_from_case(case)
    sec = case.sections["housing"]
    return responses(compliance_matrix(sec.build(case_path(case, sec.mesh)), fm), fm)


def responses(C, fm) -> dict:
    """The three probe loads of :func:`probe` on the film ``fm`` through the compliance
    ``C`` (a :class:`ehdfem.structure.compliance.Compliance` on ``fm``), m and m/N."""
    A = fm.lumped_mass()
    dphi = np.mod(fm.phi - np.pi / 2 + np.pi, 2 * np.pi) - np.pi
    on = np.isclose(dphi, 0.0, atol=1e-9)
    k_mid = np.flatnonzero(on)[np.argmin(np.abs(fm.z[on]))]
    k_edge = np.flatnonzero(on)[np.argmin(fm.z[on])]
    smooth = C.apply(10e6 * np.maximum(np.cos(dphi), 0.0) * A)
    half = np.radians(15.0)
    bump = np.where(np.abs(dphi) < half, 0.5 * (1 + np.cos(np.pi * dphi / half)), 0.0)
    patch = C.apply(10e6 * bump * np.clip(1 - (fm.z - fm.z_min) / 1e-3, 0.0, None) * A)
    return {"smooth_mid": float(smooth[k_mid]),
            "smooth_edge_minus_mid": float(smooth[k_edge] - smooth[k_mid]),
            "patch_edge": float(patch[k_edge]),
            "point_edge": float(C.matrix[k_edge, k_edge])}


def analyse(records: dict, sequence=SEQUENCE) -> dict:
    """Richardson on ``sequence`` (record keys, coarse to fine; default :data:`SEQUENCE`)
    per quantity; each record's deviation from the extrapolated value and whether it meets
    the tolerance."""
    from ehdfem.validation.convergence import richardson

    out = {}
    for q, (unit, _) in QUANTITIES.items():
        seq = [records[n][q] for n in sequence if n in records]
        entry = {"values": seq, "meshes": [n for n in sequence if n in records]}
        if len(seq) >= 2:
            est = richardson(seq, ratio=RATIO, formal_order=FORMAL_ORDER)
            x = est.extrapolated
            entry.update(observed_order=est.observed_order, order=est.order, status=est.status,
                         extrapolated=x, gci=est.uncertainty)
            entry["deviation"] = {}
            for n, r in records.items():
                d = r[q] - x if math.isfinite(x) else float("nan")
                gapish = unit == "um"
                tol = GAP_TOL if gapish else REL_TOL * abs(x)
                entry["deviation"][n] = {"error": d, "relative": d / x if x else float("nan"),
                                         "tolerance": tol, "ok": bool(abs(d) <= tol)}
        out[q] = entry
    return out


def analyse_families(records: dict) -> dict:
    """Richardson (:func:`analyse`) on each family of :data:`FAMILIES` whose three runs are
    all in ``records``: family -> {"runs": keys, "analysis": analyse's table}."""
    out = {}
    for fam, runs in FAMILIES.items():
        keys = [run_name(m, f) for m, f in runs]
        if all(k in records for k in keys):
            sub = {k: records[k] for k in keys}
            out[fam] = {"runs": keys, "analysis": analyse(sub, keys)}
    return out


def _order(t: dict) -> str:
    order = t.get("status", "-")
    if t.get("order") is not None and t.get("status") == "asymptotic":
        order = f"{t['order']:.2f}"
    elif t.get("order") is not None:
        order = f"{t['order']:.2f} f ({t['status']})"
    return order


def family_report(families: dict) -> list[str]:
    """The lines of the report's table of the families (:func:`analyse_families`)."""
    if not families:
        return []
    lines = ["", "## Each side alone and both together", "",
             "Richardson on each family of three runs (ratio 2): the paired family, the",
             "housing's edge layer alone at the quick case's film, the film's axial intervals",
             "alone on `rod_edge_030` (12, 24, 48; and 24, 48, 96).", "",
             "| family | quantity | coarse | medium | fine | extrapolated | GCI | order |",
             "|---|---|---|---|---|---|---|---|"]
    for fam, entry in families.items():
        for q in FAMILY_QUANTITIES:
            unit, what = QUANTITIES[q]
            t = entry["analysis"][q]
            vals = " | ".join(_fmt(v, unit) for v in t["values"])
            lines.append(f"| {fam} | {what} ({unit}) | {vals} | {_fmt(t.get('extrapolated'), unit)}"
                         f" | {_fmt(t.get('gci'), unit)} | {_order(t)} |")
    return lines


def _fmt(v, unit):
    return "-" if v is None or not math.isfinite(v) else f"{v * SCALE[unit]:.4g}"


#: the machine the wall times of each report were measured on
CONDITIONS = ("Wall times on a shared 2-core machine (up to two of these runs at once beside",
              "other work, load average 2-6): indicative to a factor of about 2.")
CONDITIONS_PAIRED = ("Wall times on a shared 2-core machine (one of these runs at a time, beside",
                     "another user's load-cycle runs, load average 2-3; OMP/OpenBLAS one",
                     "thread): indicative to a factor of about 2.")


def _sizes(r: dict) -> str:
    """The film, its edge cell and the housing's edge layer of a record (older records: -)."""
    if "film_edge_cell" not in r:
        return f"{r.get('film', MAIN_FILM)} | - | -"
    return (f"{r['film']} | {r['film_edge_cell'] * 1e3:.3f} | "
            f"{r['housing_edge_layer'] * 1e3:.3f}")


def report(records: dict, table: dict, load_transfer: str = "nodal", sequence=SEQUENCE,
           *, paired: bool = False, families: dict | None = None) -> str:
    names = list(records)
    flags = (["--paired"] if paired else
             ([] if load_transfer == "nodal" else [f"--load-transfer {load_transfer}"]))
    run = "`" + " ".join(["python studies/housing_convergence/run.py", *flags]) + "`"
    changed = ("only `housing.mesh` changed" if load_transfer == "nodal" else
               f"`housing.mesh` changed and `housing.load_transfer = \"{load_transfer}\"`")
    if paired:
        changed = ("`housing.load_transfer = \"distributed\"`, and `housing.mesh` and the film's "
                   "`[mesh]` changed together (the film's axial intervals 12, 24, 48 at grading "
                   "0.6 with the rod meshes of edge layer 0.6, 0.3, 0.15 mm)")
    lines = ["# Convergence of the connecting-rod mesh" + (": film and housing edge refined "
                                                           "together" if paired else ""), "",
             f"From {run}: the quick case",
             f"(`studies/testrig/running_in.toml`, 96 x 24 film) with {changed};",
             "one coupled steady EHD solve at the rig's peak load, 80 kN towards the upper shell,",
             "3000 rpm, on the new shell.", "", "## Cost", "",
             *(CONDITIONS_PAIRED if paired else CONDITIONS),
             "Edge cell and edge layer: the film's axial cell and the housing mesh's layer at",
             "z = -B/2.", "",
             "| run | film | film edge cell (mm) | housing edge layer (mm) | modes | "
             "compliance build (s) | steady solve (s) | one 24-step cycle (s) |",
             "|---|---|---|---|---|---|---|---|"]
    for n in names:
        r = records[n]
        cyc = "-" if r["cycle_wall_time"] is None else f"{r['cycle_wall_time']:.0f}"
        lines.append(f"| {n} | {_sizes(r)} | {r['modes']} | {r['compliance_build_time']:.1f} | "
                     f"{r['steady_solve_time']:.1f} | {cyc} |")
    lines += ["", "## The compliance alone", "",
              "Responses at the loaded angle phi = 90 deg on each run's film: a smooth",
              "half-cosine pressure (10 MPa peak) at the mid-plane and the edge less the",
              "mid-plane; an edge patch (10 MPa over 30 deg and the outer 1 mm) at the edge;",
              "a point force on the edge film node (the diagonal of C).", "",
              "| mesh | smooth, mid-plane (um) | smooth, edge - mid (um) | edge patch, edge (um) |"
              " point force, edge (nm/N) |", "|---|---|---|---|---|"]
    for n in names:
        r = records[n]
        if "patch_edge" in r:
            lines.append(f"| {n} | {r['smooth_mid'] * 1e6:.4f} | "
                         f"{r['smooth_edge_minus_mid'] * 1e6:.4f} | {r['patch_edge'] * 1e6:.4f} | "
                         f"{r['point_edge'] * 1e9:.4g} |")
    lines += ["", "## The numbers at 80 kN", "",
              "| quantity | " + " | ".join(names) + " | extrapolated | GCI | order |",
              "|---|" + "---|" * (len(names) + 3)]
    for q, (unit, what) in QUANTITIES.items():
        t = table[q]
        vals = " | ".join(_fmt(records[n][q], unit) for n in names)
        order = _order(t)
        lines.append(f"| {what} ({unit}) | {vals} | {_fmt(t.get('extrapolated'), unit)} | "
                     f"{_fmt(t.get('gci'), unit)} | {order} |")
    what = ("the housing's edge layer and the film's axial intervals halved together" if paired
            else "axial layers 3, 6, 12")
    lines += ["", "Extrapolated: Richardson on " + ", ".join(sequence) + f" ({what};",
              "ratio 2; the observed order where the three levels give one in range, else the",
              "formal order 2, marked f). GCI: Roache's grid convergence index of the finest level.",
              "", "## Within tolerance of the extrapolated value", "",
              "Tolerance: 5 % of the extrapolated value, 0.05 um on gaps and deflections.", "",
              "| mesh | modes | " + " | ".join(QUANTITIES) + " |",
              "|---|---|" + "---|" * len(QUANTITIES)]
    for n in names:
        cells = []
        for q, (unit, _) in QUANTITIES.items():
            d = table[q].get("deviation", {}).get(n)
            if d is None or not math.isfinite(d["error"]):
                cells.append("-")
                continue
            err = (f"{d['error'] * SCALE[unit]:+.3g} um" if unit == "um"
                   else f"{100 * d['relative']:+.1f} %")
            cells.append(("ok " if d["ok"] else "NO ") + err)
        lines.append(f"| {n} | {records[n]['modes']} | " + " | ".join(cells) + " |")
    lines += family_report(families or {})
    return "\n".join(lines) + "\n"


def plot(records: dict, table: dict, path: Path, sequence=SEQUENCE) -> Path:
    """Each quantity against the modes of every record, the extrapolated value dashed, the
    Richardson ``sequence`` joined by a line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(records)
    fig, axes = plt.subplots(3, 4, figsize=(16, 9.5))
    for ax, (q, (unit, what)) in zip(axes.ravel(), QUANTITIES.items(), strict=False):
        for n in names:
            r = records[n]
            mk = "o" if n in sequence else "s"
            ax.plot(r["modes"], r[q] * SCALE[unit], mk, label=n)
        seq = [n for n in sequence if n in records]
        ax.plot([records[n]["modes"] for n in seq], [records[n][q] * SCALE[unit] for n in seq],
                "k-", lw=0.8)
        x = table[q].get("extrapolated")
        if x is not None and math.isfinite(x):
            ax.axhline(x * SCALE[unit], color="k", ls="--", lw=0.8)
        ax.set_title(what, fontsize=9)
        ax.set_xlabel("housing modes")
        ax.set_ylabel(unit)
    axes[0, 0].legend(fontsize=7)
    ax = axes.ravel()[len(QUANTITIES)]
    for n in names:
        r = records[n]
        z, w = np.array(r["profile_z"]), np.array(r["profile_deflection"])
        ax.plot(z * 1e3, (w - w[len(w) // 2]) * 1e6, ".-", label=n)
    ax.set_title("bore deflection less the mid-plane's, loaded angle", fontsize=9)
    ax.set_xlabel("z (mm)")
    ax.set_ylabel("um")
    ax.legend(fontsize=7)
    for ax in axes.ravel()[len(QUANTITIES) + 1:]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _runs(args) -> tuple[list[tuple[str, str | None]], list[str]]:
    """The (mesh, film) runs of the command line and the Richardson sequence (record keys)."""
    if args.paired:
        if args.film is not None or args.meshes is not None:
            raise ValueError("--paired runs the family PAIRED: give neither --film nor --meshes")
        runs = list(PAIRED) + (list(DECOMPOSE) if args.decompose else [])
        return runs, [run_name(m, f) for m, f in PAIRED]
    if args.decompose:
        raise ValueError("--decompose needs --paired")
    if args.film is not None:
        parse_film(args.film)  # a bad --film is named before any run
    meshes = MESHES if args.meshes is None else [n.strip() for n in args.meshes.split(",")
                                                 if n.strip()]
    runs = [(n, args.film) for n in meshes]
    return runs, [run_name(n, args.film) for n in SEQUENCE]


#: ``--modes``: the truncated study's default mesh and film (the edge-resolved running-in's)
TRUNCATED_MESH, TRUNCATED_FILM = "rod_edge_060", "96x48:0.6"
#: what the truncated study reports per run, with the full compliance's as the reference
TRUNCATED_QUANTITIES = ("gap_min_edge_z0", "gap_min_edge_z1", "gap_min_mid_plane",
                        "peak_asperity_pressure", "p_max")
#: a truncation matches the full compliance within 0.01 um on gaps and 1 % on pressures
MATCH_GAP, MATCH_REL = 0.01e-6, 0.01


def truncated_name(mesh_name: str, film: str, modes: int | None, residual: str) -> str:
    """The record key of one truncated run (``full`` for the full compliance)."""
    return run_name(mesh_name, film) + ("_full" if modes is None else f"_k{modes}_{residual}")


def parse_modes(text: str) -> list[int | None]:
    """``"full,600,300"`` -> [None, 600, 300] (None: the full compliance)."""
    out = []
    for v in (t.strip() for t in text.split(",") if t.strip()):
        if v == "full":
            out.append(None)
            continue
        try:
            k = int(v)
        except ValueError:
            raise ValueError(f"--modes takes integers or 'full', got {v!r}") from None
        if k < 1:
            raise ValueError(f"--modes must be >= 1, got {k}")
        out.append(k)
    return out


def truncated_deviations(records: dict, ref: str) -> dict:
    """Each record's deviation from the full compliance's record ``ref`` per quantity of
    :data:`TRUNCATED_QUANTITIES`: error (SI), relative error and whether it matches
    (0.01 um on gaps, 1 % on pressures)."""
    out = {}
    for n, r in records.items():
        row = {}
        for q in TRUNCATED_QUANTITIES:
            x = records[ref][q]
            d = r[q] - x
            gapish = QUANTITIES[q][0] == "um"
            row[q] = {"error": d, "relative": d / x if x else float("nan"),
                      "ok": bool(abs(d) <= (MATCH_GAP if gapish else MATCH_REL * abs(x)))}
        row["all_ok"] = all(v["ok"] for v in row.values())
        out[n] = row
    return out


def frozen_load_errors(mesh_name: str, film: str, lt: str, work: Path, ks) -> dict:
    """The compliance alone under the full compliance's solution (its film pressure p and
    asperity forces, ``work``'s npz of the full run): the largest error, at the edge
    nodes and anywhere, of the displacement of k modes (+ the diagonal or the lumped
    residual on the film forces M p, as the coupling carries them) against C's, m; and of
    a static correction with that load, the Galerkin projection of C on the k modes and
    (C - C_k) F (not a model of the package: what a load-dependent vector would restore)."""
    from ehdfem.cases.build import bearing_from_case
    from ehdfem.cases.kinds import case_path
    from ehdfem.structure.compliance import compliance_matrix, residual_compliance
    from ehdfem.structure.coupling import ElasticModel, StructureBlock

    case = _case(mesh_name, lt, film)
    _, _, fm = bearing_from_case(case)
    sec = case.sections["housing"]
    C = compliance_matrix(sec.build(case_path(case, sec.mesh)), fm)
    fields = np.load(work / f"{truncated_name(mesh_name, film, None, 'none')}.npz")
    Mc = StructureBlock(fm, ElasticModel(), 1.0).Mc
    fp = Mc @ fields["pressure"]
    F = fp + fields["asperity_force"]
    u = C.apply(F)
    edge = np.isclose(np.abs(fm.z - (fm.z_min + 0.5 * fm.width)), 0.5 * fm.width, atol=1e-9)
    out = {}
    for k in ks:
        low = C.low_rank(k)
        um = low.apply(F)
        row = {}
        for kind in ("none", "diagonal", "lumped"):
            r = residual_compliance(C, low, kind, areas=fm.lumped_mass())
            e = um - u if r is None else um + r * fp - u
            row[kind] = {"edge": float(np.abs(e[edge]).max()), "all": float(np.abs(e).max())}
        Rf = F @ C.matrix - ((low.modes.T @ F) * low.values) @ low.modes.T  # (C - C_k) F
        Q, _ = np.linalg.qr(np.column_stack([low.modes, Rf]))
        e = Q @ ((Q.T @ C.matrix @ Q) @ (Q.T @ F)) - u
        row["static_correction"] = {"edge": float(np.abs(e[edge]).max()),
                                    "all": float(np.abs(e).max())}
        out[str(k)] = row
    return out


def frozen_report(frozen: dict) -> list[str]:
    """The report's lines of :func:`frozen_load_errors`."""
    if not frozen:
        return []
    lines = ["", "## The compliance alone, under the full compliance's load", "",
             "The film pressure and asperity forces of the full compliance's solution, held",
             "fixed: the largest displacement error (um) against the full compliance at the",
             "edge nodes / anywhere, of the k modes alone, with each residual, and of a",
             "static correction by that load (the Galerkin projection of C on the k modes",
             "and (C - C_k) F: one load-dependent vector more; not a model of the package).",
             "", "| modes | none | diagonal | lumped | static correction (k + 1 vectors) |",
             "|---|---|---|---|---|"]
    for k, row in frozen.items():
        cells = " | ".join(f"{row[c]['edge'] * 1e6:.4f} / {row[c]['all'] * 1e6:.4f}"
                           for c in ("none", "diagonal", "lumped", "static_correction"))
        lines.append(f"| {k} | {cells} |")
    return lines


CONDITIONS_TRUNCATED = ("Wall times on a shared 2-core machine (one of these runs at a time, beside",
                        "another engineer's benchmark suite on the other core; OMP/OpenBLAS one",
                        "thread): indicative to a factor of about 2.")


def truncated_report(records: dict, dev: dict, ref: str, frozen: dict | None = None) -> str:
    """The truncated study's report: per (modes, residual) the edge and mid-plane gaps, the
    peak pressures, the deviations from the full compliance and the costs."""
    r0 = records[ref]
    lines = ["# Truncated housing modes with a residual compliance", "",
             "From `python studies/housing_convergence/run.py --modes ...`: the quick case with",
             f"`housing.mesh = {r0['mesh']}`, the {r0['film']} film and",
             "`housing.load_transfer = \"distributed\"` (the edge-resolved running-in's",
             "resolution), the housing's compliance truncated to `n_modes` eigen-modes with",
             "`residual` none, diagonal or lumped (docs/structures.md); one coupled steady EHD",
             "solve at the rig's peak load, 80 kN towards the upper shell, 3000 rpm, new shell.",
             "", *CONDITIONS_TRUNCATED, "",
             "## The numbers at 80 kN", "",
             "| modes | residual | edge gap z=-B/2 (um) | edge gap z=+B/2 (um) | mid-plane gap (um) "
             "| peak asperity p (MPa) | peak film p (MPa) | residual under p_c, bound (um) "
             "| steady solve (s) | one 24-step cycle (s) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in records.values():
        cyc = "-" if r["cycle_wall_time"] is None else f"{r['cycle_wall_time']:.0f}"
        vals = " | ".join(f"{r[q] * SCALE[QUANTITIES[q][0]]:.4f}" for q in TRUNCATED_QUANTITIES)
        lines.append(f"| {r['modes']} | {r['residual']} | {vals} | "
                     f"{r['residual_asperity_bound'] * 1e6:.4f} | {r['steady_solve_time']:.1f} | {cyc} |")
    lines += ["", "## Deviation from the full compliance", "",
              f"Against `{ref}` ({r0['modes']} modes); match: within 0.01 um on the gaps and",
              "1 % on the peak pressures.", "",
              "| modes | residual | " + " | ".join(TRUNCATED_QUANTITIES) + " | match |",
              "|---|---|" + "---|" * (len(TRUNCATED_QUANTITIES) + 1)]
    for n, r in records.items():
        cells = []
        for q in TRUNCATED_QUANTITIES:
            d = dev[n][q]
            err = (f"{d['error'] * 1e6:+.4f} um" if QUANTITIES[q][0] == "um"
                   else f"{100 * d['relative']:+.2f} %")
            cells.append(("ok " if d["ok"] else "NO ") + err)
        lines.append(f"| {r['modes']} | {r['residual']} | " + " | ".join(cells) +
                     f" | {'yes' if dev[n]['all_ok'] else 'no'} |")
    timed = [(n, r) for n, r in records.items() if r["cycle_wall_time"] is not None]
    if timed:
        lines += ["", "## The cost of one load cycle", "",
                  "One 24-step load cycle (`run_load_cycle`, the case's BDF2, one cycle from the",
                  "steady solution), timed in a second run with its own steady solve:", "",
                  "| modes | residual | steady solve, first run (s) | steady solve, second run (s) "
                  "| one 24-step cycle (s) |", "|---|---|---|---|---|"]
        for _n, r in timed:
            again = r.get("cycle_run_steady_check", {}).get("steady_solve_time")
            lines.append(f"| {r['modes']} | {r['residual']} | {r['steady_solve_time']:.1f} | "
                         f"{'-' if again is None else f'{again:.1f}'} | "
                         f"{r['cycle_wall_time']:.0f} |")
    lines += frozen_report(frozen or {})
    return "\n".join(lines) + "\n"


def main_truncated(args) -> int:
    """``--modes``: the truncated study (records in ``--work``, report into ``--out``)."""
    mesh_name = TRUNCATED_MESH if args.meshes is None else args.meshes.split(",")[0].strip()
    film = args.film or TRUNCATED_FILM
    parse_film(film)
    modes = parse_modes(args.modes)
    residuals = [r.strip() for r in args.residual.split(",") if r.strip()]
    for r in residuals:
        if r not in ("none", "diagonal", "lumped"):
            raise ValueError(f"--residual takes none, diagonal, lumped; got {r!r}")
    lt = args.load_transfer or "distributed"
    args.out = HERE / "results_truncated" if args.out is None else args.out
    args.work = HERE / "output_truncated" if args.work is None else args.work
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    args.work.mkdir(parents=True, exist_ok=True)
    os.environ["EHDFEM_CACHE"] = str(args.work / "cache")
    runs = [(k, r) for k in modes for r in (["none"] if k is None else residuals)]
    for k, res in runs:
        path = args.work / f"{truncated_name(mesh_name, film, k, res)}.json"
        if path.is_file() or args.analyse_only:
            continue
        rec = measure(mesh_name, cycle_max_modes=args.cycle_max_modes, load_transfer=lt,
                      film=film, modes=k, residual=res)
        np.savez(path.with_suffix(".npz"), **rec.pop("_fields"))
        path.write_text(json.dumps(rec, indent=1) + "\n")
        print(f"{path.stem}: edge gaps {rec['gap_min_edge_z0'] * 1e6:.4f} / "
              f"{rec['gap_min_edge_z1'] * 1e6:.4f} um, p_c {rec['peak_asperity_pressure'] / 1e6:.4g}"
              f" MPa, {rec['steady_solve_time']:.0f} s", flush=True)
    found = {p.stem: json.loads(p.read_text()) for p in sorted(args.work.glob("*.json"))
             if p.stem != "frozen_load_errors"}
    ref = truncated_name(mesh_name, film, None, "none")
    if ref not in found:
        raise SystemExit(f"the full compliance's record {ref} is missing: run --modes full first")
    records = dict(sorted(found.items(), key=lambda kv: (-kv[1]["modes"],
                                                         ("none", "diagonal", "lumped").index(
                                                             kv[1].get("residual", "none")))))
    dev = truncated_deviations(records, ref)
    ks = sorted({r["modes"] for n, r in records.items() if n != ref}, reverse=True)
    frozen_path = args.work / "frozen_load_errors.json"
    if not frozen_path.is_file() and (args.work / f"{ref}.npz").is_file():
        frozen_path.write_text(json.dumps(frozen_load_errors(mesh_name, film, lt, args.work, ks),
                                          indent=1) + "\n")
    frozen = json.loads(frozen_path.read_text()) if frozen_path.is_file() else {}
    args.out.mkdir(parents=True, exist_ok=True)
    doc = {"case": str(CASE.relative_to(ROOT)), "mesh": mesh_name, "film": film,
           "load_transfer": lt, "reference": ref, "match_gap": MATCH_GAP,
           "match_relative": MATCH_REL, "records": records, "deviations": dev,
           "frozen_load_errors": frozen}
    (args.out / "truncated.json").write_text(json.dumps(doc, indent=1) + "\n")
    (args.out / "report.md").write_text(truncated_report(records, dev, ref, frozen))
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--meshes", default=None,
                    help="comma-separated rod meshes (default: " + ",".join(MESHES) + ")")
    ap.add_argument("--film", default=None,
                    help=f"the film mesh NCxNA:G of every run (default: the case's, {MAIN_FILM})")
    ap.add_argument("--paired", action="store_true",
                    help="run the paired family PAIRED (film and housing edge refined together)")
    ap.add_argument("--decompose", action="store_true",
                    help="with --paired, also DECOMPOSE: each side refined alone")
    ap.add_argument("--load-transfer", choices=("nodal", "distributed"), default=None,
                    help="[housing] load_transfer of every run (default: the case's, nodal; "
                         "distributed with --paired)")
    ap.add_argument("--out", type=Path, default=None,
                    help="default results/ (nodal), results_distributed/ (distributed), "
                         "results_paired/ (--paired)")
    ap.add_argument("--work", type=Path, default=None,
                    help="default output/, output_distributed/, output_paired/ as --out")
    ap.add_argument("--cycle-max-modes", type=int, default=1500,
                    help="time one load cycle for meshes with at most this many modes")
    ap.add_argument("--analyse-only", action="store_true")
    ap.add_argument("--modes", default=None,
                    help="the truncated study: comma-separated [housing] n_modes, 'full' the full "
                         "compliance (on --meshes' first, default rod_edge_060, and --film, default "
                         "96x48:0.6, distributed; into results_truncated/)")
    ap.add_argument("--residual", default="none,diagonal,lumped",
                    help="with --modes: comma-separated [housing] residual of each truncation")
    args = ap.parse_args(argv)
    if args.modes is not None:
        if args.paired or args.decompose:
            raise ValueError("--modes runs its own study: give neither --paired nor --decompose")
        return main_truncated(args)
    lt = args.load_transfer or ("distributed" if args.paired else "nodal")
    suffix = "_paired" if args.paired else ("" if lt == "nodal" else f"_{lt}")
    args.out = HERE / f"results{suffix}" if args.out is None else args.out
    args.work = HERE / f"output{suffix}" if args.work is None else args.work
    runs, sequence = _runs(args)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    args.work.mkdir(parents=True, exist_ok=True)
    os.environ["EHDFEM_CACHE"] = str(args.work / "cache")  # a fresh cache: the build is timed
    for name, film in runs:
        path = args.work / f"{run_name(name, film)}.json"
        if path.is_file() or args.analyse_only:
            continue
        rec = measure(name, cycle_max_modes=args.cycle_max_modes, load_transfer=lt, film=film)
        rec.pop("_fields")
        rec |= probe(name, lt, film)
        path.write_text(json.dumps(rec, indent=1) + "\n")
        print(f"{run_name(name, film)}: {rec['modes']} modes, edge gaps "
              f"{rec['gap_min_edge_z0'] * 1e6:.3f} / {rec['gap_min_edge_z1'] * 1e6:.3f} um, p_c "
              f"{rec['peak_asperity_pressure'] / 1e6:.3g} MPa", flush=True)
    for path in sorted(args.work.glob("*.json")):
        rec = json.loads(path.read_text())
        if "patch_edge" not in rec:  # records of before the probe: the compliance is cached
            path.write_text(json.dumps(rec | probe(rec["mesh"], lt, rec.get("film")), indent=1)
                            + "\n")
    found = {p.stem: json.loads(p.read_text()) for p in sorted(args.work.glob("*.json"))}
    order = [run_name(n, f) for n, f in runs] + [k for k in sorted(found)
                                                 if k not in {run_name(n, f) for n, f in runs}]
    records = {k: found[k] for k in order if k in found}
    table = analyse(records, sequence)
    families = analyse_families(records) if args.paired else {}
    args.out.mkdir(parents=True, exist_ok=True)
    doc = {"case": str(CASE.relative_to(ROOT)), "load_transfer": lt,
           "sequence": list(sequence), "ratio": RATIO,
           "formal_order": FORMAL_ORDER, "records": records, "analysis": table,
           "families": families}
    (args.out / "housing_convergence.json").write_text(json.dumps(doc, indent=1) + "\n")
    (args.out / "report.md").write_text(report(records, table, lt, sequence, paired=args.paired,
                                               families=families))
    plot(records, table, args.out / "housing_convergence.png", sequence)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
