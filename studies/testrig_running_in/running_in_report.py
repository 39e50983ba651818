"""The markdown report of the test-rig running-in study: every number comes from the run."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

#: expected direction of each output as a parameter grows (physics; Sander et al. 2016, abstract)
EXPECTED = {
    "speed": ("falls", "higher speed: more hydrodynamic entrainment, a thicker film, less contact"),
    "temperature": ("rises", "hotter oil: lower viscosity (Vogel), a thinner film, more contact"),
    "roughness": ("rises", "rougher surfaces: the asperities touch at a larger gap, more contact"),
}
#: the smallest nominal gap: it sits at an edge in mixed lubrication (h / sigma about 1), where
#: a rougher surface carries more of the load at a given gap (Greenwood-Tripp is a function of
#: h / sigma) and lowers the pressure flow (Patir-Cheng phi_x < 1 for isotropic roughness below
#: h / sigma of about 3): both raise the gap under the same load
_GAP_EXPECTED = {"speed": "rises", "temperature": "falls", "roughness": "rises"}


#: the stage-1 case of the converged settings (``--converged``)
_CONVERGED_CASE = "running_in_edge_zone.toml"


def _resolution_word(n_circumferential: int, case: str = "") -> str:
    """What the film's resolution is, against the quick case's 96 around."""
    if case == _CONVERGED_CASE:
        return ("the zone-resolved case's, within 5 % of its convergence study's extrapolation "
                "in the deepest wear and the friction power")
    if n_circumferential <= 48:
        return "coarse"
    if n_circumferential <= 96:
        return "the quick case's resolution, whose discretisation error the convergence study estimates"
    return "twice the quick case's resolution in space and time"


def _resolution_note(n_circumferential: int, case: str = "") -> str:
    """The discussion's line on how far the run is from converged."""
    if case == _CONVERGED_CASE:
        return ("- The resolution is the zone-resolved case's (`studies/testrig/"
                "running_in_edge_zone.toml`: 128 x 48 film, twice as fine from phi = 20 to "
                "140 deg, edge cells 0.15 mm, `rod_edge_060.msh` with the distributed load "
                "transfer). Its convergence study (`docs/running_in_convergence.md`, three levels "
                "around, in time and in the wear increment, two across) puts the running-in's "
                "deepest wear 4.6 % and its friction power 1.9 % from their extrapolated values, "
                "the worn zone within 0.03 mm; the stage-2 cycles share the film and the rod, "
                "not a study of their own.")
    if n_circumferential <= 48:
        return ("- The film mesh is coarse: the first step's peak asperity pressure changes by a "
                "factor of several with the mesh (`studies/testrig/README.md`); the trends, the edge "
                "location and the fall over the running-in steps are robust, the absolute peaks are "
                "not.")
    if n_circumferential <= 96:
        return ("- The resolution is the quick case's (96 x 24 film, 24 steps per cycle, "
                "`rod_coarse.msh`). Its discretisation error (`docs/running_in_convergence.md`): the "
                "friction power within 5 % of its extrapolation; the new shell's edge contact, the "
                "sharpest feature, is not converged: at the peak load the edge gap is about 0.1 um "
                "larger than on a film with twice the axial intervals and a housing with 0.6 mm "
                "edge layers, so the absolute peak asperity pressures and wear depths are low; the "
                "trends, the edge location and the fall over the running-in steps do not depend on "
                "the resolution.")
    return ("- The film mesh has twice the quick case's resolution in both directions and in time: "
            "the new shell's edge contact, the sharpest feature, still changes with it (compare "
            "the first step's peak asperity pressure with the default run's `results/report.md`), "
            "so the absolute peaks are not converged; the trends, the edge location and the fall "
            "over the running-in steps do not depend on the grid.")


def _flags(settings) -> list[str]:
    """The ``run.py`` options that give ``settings``."""
    flag = getattr(settings, "flag", "")
    if flag:
        return flag.split()
    out = ["--fine"] if settings.n_circumferential > 96 else []  # the default: 96 around
    return out + ([] if settings.housing else ["--rigid"])


def _f(v, scale=1.0, digits=3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    x = v * scale
    if x == 0:
        return "0"
    return f"{x:.{digits}g}"


def _setup(results: dict, settings) -> list[str]:
    c = results["case"]
    g, ct, pr, w = c["geometry"], c["contact"], c["programme"], c["wear"]
    sup = (g.get("supply") or [{}])[0]
    s0, t0, r0 = settings.baseline
    visc = results["stage2"]["new"]
    base = next((e for e in visc.values() if (e["speed_rpm"], e["temperature_C"],
                                               e["roughness_factor"]) == (s0, t0, r0)), None)
    eta = "-" if base is None or "viscosity" not in base else f"{base['viscosity'] * 1e3:.3g} mPa s"
    hs = c.get("housing") or {}
    transfer = hs.get("load_transfer", "nodal")
    housing = (f"elastic connecting rod, `meshes/{Path(hs.get('mesh', 'rod_coarse.msh')).name}`, "
               "full compliance" + ("" if transfer == "nodal" else f", {transfer} load transfer")
               if settings.housing else "rigid (shell and rod), elastic shaft only")
    rows = [
        ("bearing", f"D = {g['diameter'] * 1e3:g} mm, B = {g['width'] * 1e3:g} mm, radial "
                    f"clearance {g['radial_clearance'] * 1e6:g} um (assumed)"),
        ("supply", f"one hole, {sup.get('diameter', 0) * 1e3:g} mm, at phi = "
                   f"{sup.get('angle_deg', 0):g} deg, {sup.get('pressure', 0) * 1e-5:g} bar (assumed)"),
        ("load", f"raised cosine {pr['minimum_N'] * 1e-3:g} (assumed) to {pr['peak_N'] * 1e-3:g} kN "
                 f"at {pr['frequency_Hz']:g} Hz, towards the upper shell"),
        ("baseline", f"{s0:g} rpm, {t0:g} degC (low-shear viscosity {eta}), roughness x{r0:g}"),
        ("oil", _oil_row(c)),
        ("roughness", f"sigma {ct['sigma_journal'] * 1e6 / r0:g} um (journal), "
                      f"{ct['sigma_shell'] * 1e6 / r0:g} um (shell) at x1; eta beta sigma "
                      f"{ct['eta_beta_sigma']:g}, sigma/beta {ct['sigma_over_beta']:g} (assumed), "
                      f"E_shell {ct['E_shell'] * 1e-9:g} GPa (assumed), boundary friction "
                      f"{ct['boundary_friction']:g}"),
        ("shaft", "Timoshenko, test journal 47.8 mm, support journals 54 mm x 25 mm, rigid "
                  "supports at z = +-23.1 mm (assumed)"),
        ("housing", housing),
        ("wear", f"Archard, k_w = {w['coefficient']:g} m^2/N (assumed; depths scale with it, "
                 f"times inversely), at most {w['max_depth_increment'] * 1e6:g} um per step"),
        ("run-in criterion", f"peak asperity pressure below "
                             f"{c['criteria']['peak_asperity_pressure'] * 1e-6:g} MPa"
                             + (f" or asperity share below {c['criteria']['asperity_load_share']:g}"
                                if c['criteria']['asperity_load_share'] > 0 else
                                " (no criterion on the asperity share)")),
        ("resolution", f"{c['mesh']['n_circumferential']} x {c['mesh']['n_axial']} film (axial "
                       f"grading {c['mesh']['axial_grading']:g}), {settings.n_steps} steps per "
                       "load cycle: " + _resolution_word(c['mesh']['n_circumferential'],
                                                         getattr(settings, "case", ""))),
    ]
    out = ["| item | value |", "|---|---|"]
    out += [f"| {a} | {b} |" for a, b in rows]
    out += ["", "The case's own list of assumed values (`[assumptions]`):", ""]
    out += [f"- **{k}**: {v}" for k, v in c.get("assumptions", {}).items()]
    return out


def _has_pressure_law(results: dict) -> bool:
    """Whether the stage-1 case has a pressure-viscosity law."""
    law = results["case"]["lubricant"].get("pressure_law", "none")
    return law not in (None, "none")


def _oil_row(c: dict) -> str:
    """The setup table's oil: the preset and the case's pressure, density and flow laws."""
    lub, ct = c["lubricant"], c["contact"]
    law = lub.get("pressure_law", "none")
    parts = [f"`{lub.get('model')}` preset: Vogel in temperature, Cross shear thinning",
             "no pressure-viscosity law" if law in (None, "none")
             else f"{law.capitalize()} pressure-viscosity",
             "Dowson-Higginson density (compressible film)" if lub.get("density_law") == "dowson_higginson"
             else "constant density",
             "Patir-Cheng flow factors" if ct.get("flow_factors") else "no flow factors"]
    return ", ".join(parts) + "; one uniform film temperature"


def _stage1(results: dict, figures: dict) -> list[str]:
    s = results["stage1"]
    h = s["history"]
    phi, z = s["max_wear_location"]
    per_edge = s["worn_zone_axial_extent_per_edge"]
    p = h["peak_asperity_pressure"]
    monotone = all(b < a for a, b in zip(p[:-1], p[1:], strict=True))
    lines = [
        f"{s['steps']} running-in steps ({s['steps_resumed']} from the checkpoint), stopped by "
        f"{s['stopped_by'].replace('_', ' ')} (run in: {'yes' if s['run_in'] else 'no'}) after "
        f"{s['operating_time'] / 3600:.3g} h of operation. The peak asperity pressure of the load "
        f"cycle fell from {_f(s['peak_asperity_pressure_first'], 1e-6)} MPa to "
        f"{_f(s['peak_asperity_pressure'], 1e-6)} MPa "
        f"({'falling at every step' if monotone else 'not at every step'}), the largest asperity "
        f"share of the load from {_f(s['asperity_load_share_first'], 100)} % to "
        f"{_f(s['asperity_load_share'], 100)} %, the smallest nominal gap rose from "
        f"{_f(s['gap_min_first'], 1e6)} um to {_f(s['gap_min'], 1e6)} um, the peak film pressure "
        f"went from {_f(s['p_max_first'], 1e-6)} to {_f(s['p_max'], 1e-6)} MPa and the mean "
        f"friction power from {_f(s['friction_power_first'])} W to {_f(s['friction_power'])} W.",
        "",
        f"The deepest wear, {_f(s['max_wear_depth'], 1e6)} um, is at phi = "
        f"{math.degrees(phi):.1f} deg, z = {z * 1e3:.2f} mm (the edges are at z = +-"
        f"{results['case']['geometry']['width'] * 500:g} mm); on the mid-plane the wear is "
        f"{_f(s['max_wear_depth_mid_plane'], 1e6)} um. The worn zone (wear above 5 % of the "
        "deepest) "
        + ("spans the whole width" if min(per_edge) >= results["case"]["geometry"]["width"]
           * (1 - 1e-9) else
           f"reaches {_f(per_edge[0], 1e3)} mm and {_f(per_edge[1], 1e3)} mm in from the two edges")
        + f" and {_f(math.degrees(s['worn_zone_circumferential_extent']), 1)} deg around "
        f"the circumference; worn volume {_f(s['worn_volume'], 1e9)} mm^3.",
        "",
        "| step | operating time (h) | peak asperity pressure (MPa) | asperity share, max (%) "
        "| min nominal gap (um) | peak film pressure (MPa) | friction power (W) "
        "| deepest wear (um) | at z (mm) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for i in range(len(h["step"])):
        lines.append(
            f"| {h['step'][i]} | {h['operating_time'][i] / 3600:.3g} "
            f"| {_f(h['peak_asperity_pressure'][i], 1e-6)} "
            f"| {_f(h['asperity_load_share'][i], 100)} | {_f(h['gap_min'][i], 1e6)} "
            f"| {_f(h['p_max'][i], 1e-6)} | {_f(h['friction_power'][i])} "
            f"| {_f(h['max_wear_depth'][i], 1e6)} | {_f(h['max_wear_z'][i], 1e3)} |")
    lines += ["", "Each step's numbers are those of the load cycle the step was computed on (the "
              "wear of the step comes after it); the operating time is after the step."]
    lines += _stage1_metrics(h)
    fp = s.get("final_peak_load")
    if fp:
        lines += ["", f"On the worn shell at the peak load ({np.linalg.norm(fp['load']) * 1e-3:.3g} "
                  f"kN, quasi-static): peak asperity pressure "
                  f"{_f(fp['peak_asperity_pressure'], 1e-6)} MPa, asperity share "
                  f"{_f(fp['asperity_load_share'], 100)} %, minimum gap {_f(fp['gap_min'], 1e6)} "
                  f"um at z = {_f(fp['gap_min_z'], 1e3)} mm."]
    lines.append("")
    captions = {
        "stage1_wear": "Wear map of the shell (phi against z), the worn zone dashed",
        "stage1_wear_axial_profile": "Axial wear profile at the angle of the deepest wear, "
                                     "after each step",
        "stage1_wear_circumferential_profile": "Circumferential wear profile at the two edges",
        "stage1_history": "Peak asperity pressure, asperity share, minimum gap, friction and "
                          "wear over the running-in steps",
        "stage1_final_asperity_pressure": "Asperity pressure at peak load on the worn shell",
    }
    for key, cap in captions.items():
        if key in figures:
            lines += [f"![{cap}]({figures[key]})", "", f"*{cap}.*", ""]
    return lines


_COLUMNS = [
    ("peak_asperity_pressure", 1e-6, "peak p_c (MPa)"),
    ("asperity_load_share_max", 100, "share max (%)"),
    ("asperity_load_share_mean", 100, "share mean (%)"),
    ("gap_min", 1e6, "min gap (um)"),
    ("p_max", 1e-6, "p_max (MPa)"),
    ("friction_power", 1, "friction power (W)"),
    ("friction_coefficient", 1, "mu mean"),
    ("wear_rate_max", 1e6, "wear rate deepest (um/h)"),
    ("wear_rate_edge", 1e6, "at the edges (um/h)"),
    ("wear_rate_mid_plane", 1e6, "mid-plane (um/h)"),
]


def _stage1_metrics(h: dict) -> list[str]:
    """Where the film is thinnest, the contact areas, the friction split and the flows of each
    step's load cycle (a run written before they were kept has none: no table)."""
    if "gap_min_mid_plane_cycle_min" not in h:
        return []
    lines = [
        "",
        "Where the contact is, per step: the smallest gap over the cycle on the mid-plane and "
        "on each edge (cycle minima); the largest overlap area (nominal gap < 0) and "
        "asperity-carrying area (asperity pressure above 1 % of the specific load) over the "
        "cycle; the "
        "cycle-mean asperity share of the load; the cycle-mean film-shear and asperity friction "
        "torques; the cycle-mean supply inflow and outflow through each edge.",
        "",
        "| step | gap mid-plane, min (um) | gap z = -B/2, min (um) | gap z = +B/2, min (um) "
        "| overlap area, max (mm^2) | asperity area, max (mm^2) | share, mean (%) "
        "| film torque, mean (N m) | asperity torque, mean (N m) | supply, mean (l/min) "
        "| out z = -B/2 (l/min) | out z = +B/2 (l/min) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for i in range(len(h["step"])):
        def v(k, scale=1.0, i=i):
            return _f(h.get(k, [None] * (i + 1))[i], scale)
        lines.append(
            f"| {h['step'][i]} | {v('gap_min_mid_plane_cycle_min', 1e6)} "
            f"| {v('gap_min_edge_z0_cycle_min', 1e6)} | {v('gap_min_edge_z1_cycle_min', 1e6)} "
            f"| {v('contact_area_cycle_max', 1e6)} | {v('asperity_area_cycle_max', 1e6)} "
            f"| {v('asperity_load_share_cycle_mean', 100)} "
            f"| {v('friction_torque_hydrodynamic_cycle_mean')} "
            f"| {v('friction_torque_asperity_cycle_mean')} | {v('supply_flow_cycle_mean', 6e4)} "
            f"| {v('side_flow_z0_cycle_mean', 6e4)} | {v('side_flow_z1_cycle_mean', 6e4)} |")
    return lines


def _series_table(stage2: dict, name: str, settings, series_of) -> list[str]:
    from running_in_study import PARAMETERS

    field = {"speed": "speed_rpm", "temperature": "temperature_C",
             "roughness": "roughness_factor"}[name]
    head = f"| {PARAMETERS[name][1]} ({PARAMETERS[name][2]}) | shell | " + \
        " | ".join(c[2] for c in _COLUMNS) + " | deepest at z (mm) | cycles |"
    lines = [head, "|" + "---|" * (len(_COLUMNS) + 4)]
    rows = []
    for pname in stage2:
        rows += [(e[field], pname, e) for e in series_of(stage2, pname, name, settings)]
    for v, pname, e in sorted(rows, key=lambda r: (r[0], r[1])):
        if not e["converged"]:
            lines.append(f"| {v:g} | {pname} | did not converge: {e['error'][:80]} |"
                         + " |" * (len(_COLUMNS) + 1))
            continue
        cells = " | ".join(_f(e[k], s) for k, s, _ in _COLUMNS)
        z = _f(e["wear_rate_max_z"], 1e3) if e["wear_rate_max"] > 0 else "-"
        lines.append(f"| {v:g} | {pname} | {cells} | {z} | {e['cycles']} |")
    return lines


def _verdicts(trends_, test) -> str:
    """'yes'/'no' per shell ('-' where a series has a single value)."""
    return "/".join("-" if t in ("single value", "-") else ("yes" if test(t) else "no")
                    for t in trends_)


def _ratio(a, b) -> str:
    if b is None or a is None:
        return "-"
    if b == 0:
        return "inf" if a > 0 else "-"
    return f"{a / b:.3g}"


def write_report(path: Path, results: dict, stage2: dict, settings) -> Path:
    """Write report.md for a finished study run."""
    from running_in_study import case_label, series

    s1 = results["stage1"]
    tr = results["trends"]
    tm = results["timing"]
    figures = results["figures"]
    s0, t0, r0 = settings.baseline
    base = case_label({"speed_rpm": s0, "temperature_C": t0, "roughness_factor": r0})
    new, worn = stage2["new"].get(base), stage2["worn"].get(base)
    lines = [
        "# Running-in of the test-rig bearing, and the influence of speed, temperature and "
        "roughness",
        "",
        "Written by `python studies/testrig_running_in/run.py"
        + "".join(f" {f}" for f in _flags(settings)) + "` (settings "
        f"`{settings.label}`); every number below comes from that run. The study after Sander "
        "et al. (2016), *Edge loading and running-in wear in dynamically loaded journal "
        "bearings*: stage 1 runs the new shell in by the iterative EHD + Archard approach until "
        "the asperity contact is insignificant; stage 2 runs one periodic load cycle on the new "
        "and on the worn shell for a range of shaft speeds, oil temperatures and roughnesses.",
        "",
        f"Computing these results took {tm['stage1_compute']:.0f} s for the running-in and "
        f"{tm['stage2_compute']:.0f} s for the {tm['stage2_computed'] + tm['stage2_reused']} "
        "load cycles of stage 2 (wall clock, as measured when each was computed). "
        f"Wall clock of this run: {tm['wall_time']:.0f} s (stage 1: {tm['stage1']:.0f} s with "
        f"{s1['steps_resumed']} of {s1['steps']} steps resumed; stage 2: {tm['stage2']:.0f} s, "
        f"{tm['stage2_computed']} load cycles computed, {tm['stage2_reused']} reused from an "
        "earlier run).",
        "",
        "## Setup",
        "",
        *_setup(results, settings),
        "",
        ("The connecting rod's full compliance is solved with the film in every time step of "
         "every load cycle (its modes above round-off are global unknowns of the film Newton). "
         "The rod's local compliance spreads the edge peak of the film pressure and keeps the "
         "wear at the edges as on the rig; `--rigid` runs the same study with a rigid housing, "
         "which keeps the mechanism of the paper (the bending shaft loads the shell edges, the "
         "edges wear first) but puts the higher edge film pressure of a rigid shell and, once the "
         "edges are worn, a little wear across the whole width (see `studies/testrig/README.md`)."
         if settings.housing else
         "This run has a rigid housing (`--rigid`): it keeps the mechanism of the paper (the "
         "bending shaft loads the shell edges, the edges wear first) but puts the higher edge "
         "film pressure of a rigid shell and, once the edges are worn, a little wear across the "
         "whole width; the default runs both stages with the elastic rod, which keeps the wear "
         "at the edges as on the rig (see `studies/testrig/README.md`)."),
        "",
        "## Stage 1: running-in to the adapted profile",
        "",
        *_stage1(results, figures),
        "## Stage 2: speed, temperature and roughness on the new and the worn shell",
        "",
        "One load cycle per row, run until periodic, with the baseline values for the two "
        "parameters not varied; "
        + ("every cycle starts from the film state and orbit of stage 1's last load cycle "
           "(the same periodic state as from its own static equilibrium, to the periodicity "
           "tolerance; a sensitive output such as the baseline's peak asperity pressure "
           "moves by up to about 1 % with the start). "
           if results.get("stage2_start") == "stage1_last_cycle"
           else "every cycle starts from its static equilibrium at t = 0. ")
        + "*peak p_c*: the largest asperity pressure over the cycle; "
        "*share*: the asperities' share of the load (largest and cycle mean); *min gap*: the "
        "smallest nominal gap (negative while the rough surfaces' mean planes overlap); "
        "*friction power*: cycle mean; *mu mean*: the cycle-mean friction force over the "
        "cycle-mean load; *wear rate*: Archard's cycle-mean wear depth rate at the deepest "
        "point, the deepest on the two edge rows of nodes and on the mid-plane row, with "
        f"k_w = {results['case']['wear']['coefficient']:g} m^2/N.",
        "",
    ]
    for name, heading in (("speed", "Shaft speed"), ("temperature", "Oil temperature"),
                          ("roughness", "Roughness (both sigmas scaled)")):
        lines += [f"### {heading}", "", *_series_table(stage2, name, settings, series), ""]
    if "sensitivity" in figures:
        lines += [f"![Trends against speed, temperature and roughness]({figures['sensitivity']})",
                  "", "*Trends against speed, temperature and roughness, new (red) and worn "
                  "(blue) shell; on log axes a zero is left out.*", ""]
    if "baseline_cycle" in figures:
        lines += [f"![The baseline load cycle]({figures['baseline_cycle']})", "",
                  "*The baseline load cycle on the new and the worn shell.*", ""]

    # ---- checks
    lines += ["## Checks against physics and the paper", "",
              "| expectation | output | new shell | worn shell | agrees |", "|---|---|---|---|---|"]
    agree_all = {}
    for name, (want, why) in EXPECTED.items():
        for q, label in (("peak_asperity_pressure", "peak p_c"),
                         ("asperity_load_share_max", "share max"),
                         ("asperity_load_share_mean", "share mean"),
                         ("wear_rate_max", "wear rate")):
            got = [tr.get(f"{p}/{name}/{q}", "-") for p in ("new", "worn")]
            ok = [g == want for g in got]
            agree_all[(name, q)] = ok
            if name == "speed" and q == "wear_rate_max":
                # Archard's depth rate k_w p_c U: the contact falls with speed, U grows with it
                lines.append(f"| wear rate per hour = k_w p_c U: falling p_c against rising U, "
                             f"no expected direction | wear rate | {got[0]} | {got[1]} | - |")
                continue
            lines.append(f"| {why}: {label} {want} | {label} | {got[0]} | {got[1]} | "
                         f"{_verdicts(got, lambda g, w=want: g == w)} |")
        g = [tr.get(f"{p}/{name}/gap_min", "-") for p in ("new", "worn")]
        lines.append(f"| min gap {_GAP_EXPECTED[name]} with {name} | min gap | {g[0]} | {g[1]} "
                     f"| {_verdicts(g, lambda x, n=name: x in _GAP_EXPECTED[n])} |")
    h = s1["history"]["peak_asperity_pressure"]
    lines.append(f"| running-in lowers the peak asperity pressure step by step (paper) | peak p_c "
                 f"per step | {_f(h[0], 1e-6)} -> {_f(h[-1], 1e-6)} MPa | | "
                 f"{'yes' if h[-1] < h[0] else 'no'} |")
    edge = s1["max_wear_depth"] > s1["max_wear_depth_mid_plane"]
    lines.append(f"| wear at the edges of the loaded shell, caused by shaft bending (paper) | "
                 f"deepest / mid-plane wear | {_f(s1['max_wear_depth'], 1e6)} / "
                 f"{_f(s1['max_wear_depth_mid_plane'], 1e6)} um | | {'yes' if edge else 'no'} |")
    if new and worn and new["converged"] and worn["converged"]:
        lines.append(
            f"| the adapted profile cuts the contact (paper) | baseline new / worn: peak p_c, "
            f"share mean, wear rate | "
            f"{_ratio(new['peak_asperity_pressure'], worn['peak_asperity_pressure'])}, "
            f"{_ratio(new['asperity_load_share_mean'], worn['asperity_load_share_mean'])}, "
            f"{_ratio(new['wear_rate_max'], worn['wear_rate_max'])} | | "
            f"{'yes' if worn['peak_asperity_pressure'] < new['peak_asperity_pressure'] else 'no'} |")
    lines += ["", *_discussion(results, stage2, settings, agree_all, new, worn), ""]
    lines += _timing(results)
    lines += ["## Files", "",
              "`results.json` holds every number of this report (SI units) and the resolved "
              "case; the PNGs are the figures above. The bulky outputs (stage 1's "
              "`summary.json`, VTU series, worn profile and checkpoint; one JSON per stage-2 "
              "cycle) are in the work folder, which is not committed.", ""]
    Path(path).write_text("\n".join(lines), encoding="utf-8")
    return Path(path)


def _timing(results: dict) -> list[str]:
    """The stage-2 cycles as independent tasks: where they ran, and the ideal speed-up."""
    tm = results["timing"]
    rows = tm.get("stage2_ideal_speedup") or []
    where = tm.get("stage2_scheduler", "serial")
    if where == "LocalCluster":
        where = f"a dask LocalCluster of {tm.get('stage2_workers')} worker processes"
    elif where != "serial":
        where = f"the dask scheduler at {where}"
    else:
        where = "this process, one after the other"
    ran = (f"this run computed {tm['stage2_computed']} of them on {where} in "
           f"{tm['stage2']:.0f} s wall clock ({tm['stage2_reused']} read back from an earlier run)"
           if tm["stage2_computed"] else
           f"this run read all {tm['stage2_reused']} back from an earlier run")
    lines = ["## Computing time of stage 2 on more workers", "",
             "Stage 1 is sequential: each running-in step starts from the wear of the one "
             f"before. The stage-2 load cycles are independent tasks; {ran}. From the cycles' own "
             "wall times (as measured when each was computed), the ideal speed-up on W workers "
             "is their sum over the makespan of the longest-first (LPT) schedule of the cycles "
             "on W workers: an upper bound that leaves out the start-up of the workers, the "
             "bearing's set-up on each (seconds) and a machine's cores shared by other jobs.",
             ""]
    if rows:
        lines += ["| workers | makespan (s) | ideal speed-up |", "|---|---|---|"]
        lines += [f"| {r['workers']} | {r['makespan']:.0f} | {r['speedup']:.2f} |" for r in rows]
        lines.append("")
    return lines


def _discussion(results, stage2, settings, agree, new, worn) -> list[str]:
    tr = results["trends"]
    s1 = results["stage1"]
    out = ["## Discussion", ""]
    # where it agrees
    for name, (want, why) in EXPECTED.items():
        got = {p: tr.get(f"{p}/{name}/peak_asperity_pressure") for p in ("new", "worn")}
        if all(v in (None, "single value") for v in got.values()):
            continue
        shares = {p: tr.get(f"{p}/{name}/asperity_load_share_mean") for p in ("new", "worn")}
        verdict = ", ".join(f"on the {p} shell the peak asperity pressure {got[p]} and the mean "
                            f"share {shares[p]}" for p in ("new", "worn"))
        ok = all(got[p] == want and shares[p] == want for p in ("new", "worn"))
        text = f"- **{name.capitalize()}** ({why}): {verdict} as the {name} grows: "
        if ok:
            text += "as expected."
        elif name == "roughness":
            bad = [p for p in ("new", "worn") if got[p] != want or shares[p] != want]
            text += (f"not as expected on the {' and the '.join(bad)} shell. ")
            if "new" in bad:
                text += ("On the new shell the bending shaft pushes the journal into the edges "
                         "by more than any of the sigmas (the smallest nominal gap is "
                         "negative, a mean-plane overlap): the edge contact is then set by that "
                         "overlap, not by the roughness, and at the same overlap a smoother "
                         "surface is a stiffer contact (the Greenwood-Tripp pressure is a steep "
                         "function of gap / sigma), so its contact is narrower and its peak "
                         "higher. ")
            if "worn" not in bad:
                text += ("On the worn shell, where the film separates the surfaces by more "
                         "than the roughness, rougher surfaces touch more, as the paper "
                         "says: the paper's statement holds once the edge overlap is worn "
                         "away.")
        else:
            text += ("not everywhere as expected (see the table; a 'mixed' trend on a coarse "
                     "mesh often means that the peak moves between mesh nodes or that the "
                     "contact is near zero).")
        out.append(text)
    if new and worn and new["converged"] and worn["converged"]:
        f_p = _ratio(new["peak_asperity_pressure"], worn["peak_asperity_pressure"])
        f_w = _ratio(new["wear_rate_max"], worn["wear_rate_max"])
        decades = (math.log10(new["wear_rate_max"] / worn["wear_rate_max"])
                   if worn["wear_rate_max"] > 0 and new["wear_rate_max"] > 0 else None)
        out.append(
            f"- **Running-in**: at the baseline the worn shell has a {f_p} times lower peak "
            f"asperity pressure and a {f_w} times lower wear rate than the new one"
            + (f" ({decades:.1f} orders of magnitude in the wear rate)" if decades else "")
            + f", and a {_ratio(new['asperity_load_share_mean'], worn['asperity_load_share_mean'])}"
            " times lower mean asperity share of the load. The paper reports that the contact "
            "becomes insignificant after running-in: the worn profile here was run until the "
            "peak asperity pressure of the cycle fell below the run-in threshold, so the "
            "remaining contact is what that threshold leaves (a lower threshold runs in "
            "further).")
    half = 0.5 * results["case"]["geometry"]["width"]
    z_deep = s1["max_wear_location"][1]
    at_edge = abs(abs(z_deep) - half) < 0.05 * half
    mid = s1["max_wear_depth_mid_plane"]
    out.append(
        f"- **Edge wear**: the deepest wear ({_f(s1['max_wear_depth'], 1e6)} um) is at z = "
        f"{z_deep * 1e3:.2f} mm, "
        + ("an axial edge of the loaded upper shell, as in the paper: the shaft bends between "
           "its supports and tilts the journal into the edges. " if at_edge else
           "not at an axial edge, unlike the paper. ")
        + (f"The mid-plane wears too ({_f(mid, 1e6)} um, "
           f"{_f(mid / s1['max_wear_depth'], 100)} % of the deepest)"
           + (": once the edges are open, the whole width of the rigid shell runs in mixed "
              "lubrication at the peak load; the paper's measured profile is worn at the edges "
              "only, which the elastic rod (the default without `--rigid`, or "
              "`studies/testrig/running_in.toml`) reproduces." if not settings.housing else ".")
           if mid > 1e-3 * s1["max_wear_depth"] else
           f"The mid-plane does not wear ({_f(mid, 1e6)} um, below 0.1 % of the deepest), as on the rig."))
    off = [f"{lab}" for lab, e in stage2.get("worn", {}).items()
           if e["converged"] and e["wear_rate_max"] > 0
           and abs(abs(e["wear_rate_max_z"]) - half) > 0.05 * half]
    if off:
        out.append(
            f"- **Where the worn shell wears on**: in {len(off)} of {len(stage2['worn'])} "
            f"stage-2 cases on the worn shell ({', '.join(off)}) the deepest wear rate is no "
            "longer at an edge but inside the width: with the edges opened by running-in, the "
            "remaining, much weaker contact " + ("of the rigid shell " if not settings.housing else "")
            + "peaks inside the width, "
            + ", ".join(f"{(half - abs(stage2['worn'][lab]['wear_rate_max_z'])) * 1e3:.2f} mm"
                        for lab in off)
            + " in from the nearer edge. "
            + ("The rigid housing makes this likelier than on the rig (see Edge wear)."
               if not settings.housing else ""))
    neg = sorted(f"{e['profile']} shell at {lab}" for cases in stage2.values()
                 for lab, e in cases.items() if e["converged"] and e["friction_power"] < 0)
    if neg or any(v < 0 for v in s1["history"]["friction_power"]):
        out.append(
            "- **Negative friction power** in " + (", ".join(neg) if neg else "stage 1") + ": "
            "the film's mean shear on the journal (Patir and Cheng's Couette and Poiseuille "
            "parts) has a Poiseuille part that drives the journal where the pressure falls "
            "steeply, and at "
            "the steep edge peaks of mixed lubrication on a coarse mesh it seems to outweigh "
            "the Couette part (not investigated further here). A journal bearing dissipates: "
            "treat these friction values as unresolved, not as a result.")
    out += [
        "",
        "Where ehdfem differs from the paper, and why:",
        "",
        "- The paper's film is thermo-elasto-hydrodynamic, with the measured pressure and "
        "shear-rate dependence of the 0W20 oil; here the film has one uniform temperature per "
        "case, so the temperature series is a change of the effective viscosity only (no local "
        "heating at the edges, which would thin the film there)"
        + ("; the pressure-viscosity law is an assumed Roelands fit of a typical engine oil, "
           "not the rig oil's measured one." if _has_pressure_law(results) else
           "; there is no pressure-viscosity law (no viscosity rise under the edge pressure, "
           "which would thicken the film there): the contact at high temperature and low speed "
           "is therefore likely overestimated."),
        "- The roughness does not change during running-in here (the paper notes that the shell "
        "roughness smooths towards the journal's); the worn shell of stage 2 keeps the new "
        "shell's sigma, so the worn-shell contact is an upper bound.",
        "- The roughness series scales both sigmas at fixed eta beta sigma and sigma / beta "
        "(self-similar surfaces): the contact pressure is then a function of gap / sigma only. "
        "The wear rates of the roughness series are those of the shell worn with the x1 "
        "roughness; a rougher shell would run in to a different profile.",
        "- The wear coefficient (1e-17 m^2/N) is assumed: the wear depths per hour scale with "
        "it, the profiles after running-in do not (with no fixed durations).",
        _resolution_note(settings.n_circumferential, getattr(settings, "case", "")),
        "- The paper's text available to this project (abstract, introduction and test method) "
        "gives the findings qualitatively; its figures of the worn profile and of the parameter "
        "study are not in it, so the comparison here is of trends and locations, not numbers.",
    ]
    return out
