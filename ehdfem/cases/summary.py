"""summary.json and the table on stdout: the result units, the document, the table.

:data:`RESULT_UNITS` gives the SI unit of every result key a runner writes;
:func:`summary_dict` makes the summary.json document (docs/output.md) of a run;
:func:`format_table` the summary the ``ehdfem run`` command prints, by the rows of
:data:`TABLES` (kind -> rows).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .. import __version__
from ..ehd.load_cycle import metric_keys
from ..running_in.summary import STEP_METRICS
from .kinds import Case

__all__ = ["KIND_SUFFIXES", "RESULT_UNITS", "TABLES", "format_table", "summary_dict", "unit_of"]

#: SI unit of every result key the runners write (summary.json ``units``).
RESULT_UNITS = {
    "eccentricity_ratio": "-",
    "attitude_angle": "rad",
    "eccentricity": "m",
    "equilibrium_residual": "-",
    "equilibrium_iterations": "-",
    "film_solves": "-",
    "p_max": "Pa",
    "p_max_phi": "rad",
    "p_max_z": "m",
    "gap_min": "m",
    "gap_min_phi": "rad",
    "gap_min_z": "m",
    "load": "N",
    "applied_load": "N",
    "force": "N",
    "moment": "N m",
    "speed": "rad/s",
    "viscosity": "Pa s",
    "specific_load": "Pa",
    "sommerfeld_number": "-",
    "friction_force": "N",
    "friction_torque": "N m",
    "friction_power": "W",
    "friction_coefficient": "-",
    "side_flow": "m^3/s",
    "side_flow_per_edge": "m^3/s",
    "supply_flow": "m^3/s",
    "cavity_volume": "m^3",
    "mass_balance_residual": "-",
    "newton_iterations": "-",
    # mixed lubrication ([contact])
    "peak_asperity_pressure": "Pa",
    "asperity_load": "N",
    "asperity_load_share": "-",
    "asperity_force": "N",
    "hydrodynamic_force": "N",
    "friction_torque_hydrodynamic": "N m",
    "friction_torque_asperity": "N m",
    "max_contact_area_ratio": "-",
    "contact_model_out_of_range": "-",
    # load cycles
    "time": "s",
    "period": "s",
    "time_step": "s",
    "n_steps": "-",
    "cycles": "-",
    "periodicity_residual": "-",
    "periodicity_residuals": "-",
    "load_max": "N",
    "load_min": "N",
    "eccentricity_ratio_min": "-",
    "gap_min_time": "s",
    "p_max_time": "s",
    "friction_torque_max": "N m",
    "friction_power_max": "W",
    "newton_iterations_per_step": "-",
    "newton_iterations_max": "-",
    "fraction": "-",
    "step": "-",
    # elastic bearings (kind "ehd")
    "shaft_deflection_center": "m",
    "shaft_deflection_edge_to_center": "m",
    "z_stations": "m",
    "deflection_x": "m",
    "deflection_y": "m",
    "housing_displacement_max": "m",
    "housing_displacement_min": "m",
    "housing_modes": "-",
    "housing_residual": "-",
    "housing_compliance_error": "-",
    "housing_compliance_time": "s",
    "continuation": "-",
    # running-in
    "steps": "-",
    "steps_resumed": "-",
    "operating_points": "-",
    "operating_time": "s",
    "run_in": "-",
    "stopped_by": "-",
    "point": "-",
    "point_name": "-",
    "duration": "s",
    "max_wear_depth": "m",
    "max_wear_location": "rad, m",
    "max_wear_depth_mid_plane": "m",
    "max_wear_depth_filtered": "m",
    "max_wear_phi": "rad",
    "max_wear_z": "m",
    "max_increment": "m",
    "worn_volume": "m^3",
    "worn_area": "m^2",
    "worn_zone_axial_extent": "m",
    "worn_zone_axial_extent_per_edge": "m",
    "worn_zone_circumferential_extent": "rad",
    "worn_zone_threshold": "-",
    "peak_asperity_pressure_first": "Pa",
    "asperity_load_share_first": "-",
    "gap_min_first": "m",
    "p_max_first": "Pa",
    "friction_power_first": "W",
    "friction_torque_first": "N m",
    "final_peak_load": "per entry",
    "resolution": "per entry (counts; max_depth_increment in m)",
    "discretisation_error": "per entry (each headline's unit, SI)",
    # where the extremes are, contact areas, line gaps and edge flows (load cycles, running-in)
    "peak_asperity_pressure_phi": "rad",
    "peak_asperity_pressure_z": "m",
    "contact_area": "m^2",
    "asperity_area": "m^2",
    "gap_min_ratio": "-",
    "gap_min_mid_plane": "m",
    "gap_min_mid_plane_phi": "rad",
    "gap_min_edge_z0": "m",
    "gap_min_edge_z0_phi": "rad",
    "gap_min_edge_z1": "m",
    "gap_min_edge_z1_phi": "rad",
    "side_flow_z0": "m^3/s",
    "side_flow_z1": "m^3/s",
    "supply_volume": "m^3",
    "side_volume_z0": "m^3",
    "side_volume_z1": "m^3",
    "film_content_change": "m^3",
    "flow_balance": "-",
    "mass_balance": "-",
    "kinds": "-",
    # the heat balance ([thermal])
    "effective_temperature": "degC",
    "outlet_temperature": "degC",
    "supply_temperature": "degC",
    "heat_to_oil": "W",
    "heat_conducted": "W",
    "energy_balance_residual": "-",
    "thermal_iterations": "-",
    "thermal_history": "per entry",
    "temperature": "degC",
    "implied_temperature": "degC",
    "residual": "K",
    # composite results: their units are given per entry (a table in summary.json's units)
    "history": "per series",
    "snapshots": "per entry",
    "shaft_deflection": "per entry",
}

#: the suffixes that say what kind of number a scalar is (docs/output.md): over the load
#: cycle, or the first and final running-in step's
KIND_SUFFIXES = ("_cycle_max", "_cycle_min", "_cycle_mean", "_cycle_integral", "_final", "_first")


def unit_of(key: str) -> str | None:
    """The SI unit of a result key: :data:`RESULT_UNITS`, or that of the key without its kind
    suffixes, with ``_phi`` (rad), ``_z`` (m) and ``_time`` (s) for where and when."""
    if key in RESULT_UNITS:
        return RESULT_UNITS[key]
    for where, unit in (("_phi", "rad"), ("_z", "m"), ("_time", "s")):
        if key.endswith(where) and unit_of(key[: -len(where)]) is not None:
            return unit
    for kind in KIND_SUFFIXES:
        if key.endswith(kind):
            return unit_of(key[: -len(kind)])
    return None


def _derived_units() -> dict:
    """The units of the cycle scalars with their kind in the key, and of the running-in
    step metrics of the first and the final step."""
    keys = list(metric_keys()) + [f"{k}{end}" for k in STEP_METRICS for end in ("_first", "_final")]
    return {k: unit_of(k) for k in keys if k not in RESULT_UNITS}


RESULT_UNITS.update(_derived_units())

# what the table on stdout shows: key, label, factor from SI, display unit, format
_TABLE = [
    ("eccentricity_ratio", "eccentricity ratio", 1.0, "-", ".4f"),
    ("attitude_angle", "attitude angle", 180.0 / np.pi, "deg", ".2f"),
    ("p_max", "peak pressure p_max", 1e-6, "MPa", ".3f"),
    ("gap_min", "minimum gap", 1e6, "um", ".3f"),
    ("gap_min_phi", "  at phi", 180.0 / np.pi, "deg", ".1f"),
    ("gap_min_z", "  at z", 1e3, "mm", ".2f"),
    ("viscosity", "oil viscosity (low shear)", 1e3, "mPa s", ".4g"),
    ("sommerfeld_number", "Sommerfeld number", 1.0, "-", ".4g"),
    ("friction_torque", "friction torque", 1.0, "N m", ".4g"),
    ("friction_power", "friction power", 1.0, "W", ".4g"),
    ("friction_coefficient", "friction coefficient", 1.0, "-", ".4g"),
    ("side_flow", "side flow", 6e4, "l/min", ".4g"),
    ("supply_flow", "supply flow", 6e4, "l/min", ".4g"),
    ("equilibrium_residual", "|F + W| / |W|", 1.0, "-", ".1e"),
    ("mass_balance_residual", "mass balance residual", 1.0, "-", ".1e"),
]

# rows shown only when the case has a [contact] section
_CONTACT_TABLE = [
    ("peak_asperity_pressure", "peak asperity pressure", 1e-6, "MPa", ".4g"),
    ("asperity_load_share", "asperity share of the load", 1.0, "-", ".4g"),
    ("friction_torque_asperity", "  asperity friction torque", 1.0, "N m", ".4g"),
]

# rows shown only when the case's [thermal] heat balance is on
_THERMAL_TABLE = [
    ("effective_temperature", "effective film temperature", 1.0, "degC", ".2f"),
    ("supply_temperature", "  supply temperature", 1.0, "degC", ".2f"),
    ("outlet_temperature", "  outlet temperature", 1.0, "degC", ".2f"),
    ("heat_to_oil", "heat carried by the oil", 1.0, "W", ".4g"),
    ("heat_conducted", "heat conducted (journal, housing)", 1.0, "W", ".4g"),
    ("energy_balance_residual", "energy balance residual", 1.0, "-", ".1e"),
    ("thermal_iterations", "  film solves of the balance", None, "-", "d"),
]

_CYCLE_TABLE = [
    ("cycles", "cycles to periodicity", None, "-", "d"),
    ("periodicity_residual", "  periodicity residual", 1.0, "-", ".1e"),
    ("period", "load period T", 1e3, "ms", ".4g"),
    ("load_max", "largest load", 1e-3, "kN", ".4g"),
    ("eccentricity_ratio", "eccentricity ratio (max)", 1.0, "-", ".4f"),
    ("gap_min", "minimum gap (min over cycle)", 1e6, "um", ".3f"),
    ("gap_min_time", "  at t", 1e3, "ms", ".3f"),
    ("gap_min_cycle_min_phi", "  at phi", 180.0 / np.pi, "deg", ".1f"),
    ("gap_min_cycle_min_z", "  at z", 1e3, "mm", ".2f"),
    ("gap_min_ratio_cycle_min", "  over the clearance (min)", 1.0, "-", ".4f"),
    ("gap_min_mid_plane_cycle_min", "  on the mid-plane (min)", 1e6, "um", ".3f"),
    ("gap_min_edge_z0_cycle_min", "  on the edge z = -B/2 (min)", 1e6, "um", ".3f"),
    ("gap_min_edge_z1_cycle_min", "  on the edge z = +B/2 (min)", 1e6, "um", ".3f"),
    ("p_max", "peak pressure (max over cycle)", 1e-6, "MPa", ".3f"),
    ("p_max_time", "  at t", 1e3, "ms", ".3f"),
    ("p_max_cycle_max_phi", "  at phi", 180.0 / np.pi, "deg", ".1f"),
    ("p_max_cycle_max_z", "  at z", 1e3, "mm", ".2f"),
    ("friction_torque", "friction torque (mean)", 1.0, "N m", ".4g"),
    ("friction_torque_hydrodynamic_cycle_mean", "  film shear (mean)", 1.0, "N m", ".4g"),
    ("friction_torque_asperity_cycle_mean", "  asperity friction (mean)", 1.0, "N m", ".4g"),
    ("friction_power", "friction power (mean)", 1.0, "W", ".4g"),
    ("friction_power_max", "  (max)", 1.0, "W", ".4g"),
    ("supply_flow", "supply flow (mean)", 6e4, "l/min", ".4g"),
    ("side_flow", "side flow (mean)", 6e4, "l/min", ".4g"),
    ("side_flow_z0_cycle_mean", "  through z = -B/2 (mean)", 6e4, "l/min", ".4g"),
    ("side_flow_z1_cycle_mean", "  through z = +B/2 (mean)", 6e4, "l/min", ".4g"),
    ("flow_balance_cycle_integral", "flow balance (cycle)", 1.0, "-", ".1e"),
    ("mass_balance_residual", "mass balance residual (cycle)", 1.0, "-", ".1e"),
    ("newton_iterations_per_step", "Newton iterations per step", 1.0, "-", ".2f"),
]

# the contact rows of a load cycle, each saying what kind of number it is
_CYCLE_CONTACT_TABLE = [
    ("peak_asperity_pressure", "peak asperity pressure (max)", 1e-6, "MPa", ".4g"),
    ("peak_asperity_pressure_cycle_max_phi", "  at phi", 180.0 / np.pi, "deg", ".1f"),
    ("peak_asperity_pressure_cycle_max_z", "  at z", 1e3, "mm", ".2f"),
    ("asperity_load_share", "asperity share of the load (max)", 1.0, "-", ".4g"),
    ("asperity_load_share_cycle_mean", "  (mean)", 1.0, "-", ".4g"),
    ("contact_area_cycle_max", "overlap area, gap < 0 (max)", 1e6, "mm^2", ".4g"),
    ("asperity_area_cycle_max", "asperity-carrying area (max)", 1e6, "mm^2", ".4g"),
    ("friction_torque_asperity", "asperity friction torque (max)", 1.0, "N m", ".4g"),
]

_EHD_TABLE = [
    ("eccentricity_ratio", "eccentricity ratio (mid-plane)", 1.0, "-", ".4f"),
    ("attitude_angle", "attitude angle", 180.0 / np.pi, "deg", ".2f"),
    ("p_max", "peak pressure p_max", 1e-6, "MPa", ".4g"),
    ("p_max_z", "  at z", 1e3, "mm", ".2f"),
    ("gap_min", "minimum gap", 1e6, "um", ".3f"),
    ("gap_min_phi", "  at phi", 180.0 / np.pi, "deg", ".1f"),
    ("gap_min_z", "  at z", 1e3, "mm", ".2f"),
    ("shaft_deflection_center[1]", "shaft deflection wY at z = 0", 1e6, "um", ".3f"),
    ("shaft_deflection_edge_to_center[1]", "  centre relative to the edges", 1e6, "um", ".3f"),
    ("housing_displacement_max", "housing radial displacement max", 1e6, "um", ".3f"),
    ("housing_displacement_min", "  min", 1e6, "um", ".3f"),
    ("housing_modes", "  compliance modes", None, "-", "d"),
    ("friction_torque", "friction torque", 1.0, "N m", ".4g"),
    ("friction_power", "friction power", 1.0, "W", ".4g"),
    ("side_flow", "side flow", 6e4, "l/min", ".4g"),
    ("supply_flow", "supply flow", 6e4, "l/min", ".4g"),
    ("equilibrium_residual", "|F + W| / |W|", 1.0, "-", ".1e"),
]

_RUNNING_IN_TABLE = [
    ("steps", "running-in steps", None, "-", "d"),
    ("steps_resumed", "  taken from the checkpoint", None, "-", "d"),
    ("operating_time", "operating time", 1.0 / 3600.0, "h", ".4g"),
    ("max_wear_depth", "deepest wear", 1e6, "um", ".3f"),
    ("max_wear_location[0]", "  at phi", 180.0 / np.pi, "deg", ".1f"),
    ("max_wear_location[1]", "  at z", 1e3, "mm", ".2f"),
    ("max_wear_depth_mid_plane", "  deepest on the mid-plane", 1e6, "um", ".3f"),
    ("max_wear_depth_filtered", "  deepest, filtered around", 1e6, "um", ".3f"),
    ("worn_zone_axial_extent", "worn zone (> 5 % of max): axial", 1e3, "mm", ".3g"),
    ("worn_zone_axial_extent_per_edge[0]", "  from z = -B/2", 1e3, "mm", ".3g"),
    ("worn_zone_axial_extent_per_edge[1]", "  from z = +B/2", 1e3, "mm", ".3g"),
    ("worn_zone_circumferential_extent", "  circumferential", 180.0 / np.pi, "deg", ".1f"),
    ("worn_volume", "worn volume", 1e9, "mm^3", ".4g"),
    ("peak_asperity_pressure_first", "peak asperity pressure, first step", 1e-6, "MPa", ".4g"),
    ("peak_asperity_pressure", "  last step", 1e-6, "MPa", ".4g"),
    ("asperity_load_share_first", "asperity share of the load, first", 1.0, "-", ".3g"),
    ("asperity_load_share", "  last", 1.0, "-", ".3g"),
    ("gap_min", "minimum gap, last step", 1e6, "um", ".3f"),
    ("p_max", "peak film pressure, last step", 1e-6, "MPa", ".4g"),
    ("friction_power_first", "friction power (cycle mean), first", 1.0, "W", ".4g"),
    ("friction_power", "  last", 1.0, "W", ".4g"),
    ("gap_min_mid_plane_cycle_min_final", "mid-plane gap (cycle min), last", 1e6, "um", ".3f"),
    ("gap_min_edge_z0_cycle_min_final", "  edge z = -B/2", 1e6, "um", ".3f"),
    ("gap_min_edge_z1_cycle_min_final", "  edge z = +B/2", 1e6, "um", ".3f"),
    ("contact_area_cycle_max_first", "overlap area gap < 0 (cycle max), first", 1e6, "mm^2", ".4g"),
    ("contact_area_cycle_max_final", "  last", 1e6, "mm^2", ".4g"),
    ("asperity_area_cycle_max_first", "asperity-carrying area (cycle max), first", 1e6, "mm^2",
     ".4g"),
    ("asperity_area_cycle_max_final", "  last", 1e6, "mm^2", ".4g"),
    ("asperity_load_share_cycle_mean_final", "asperity share (cycle mean), last", 1.0, "-", ".3g"),
    ("friction_torque_hydrodynamic_cycle_mean_final", "film friction torque (mean), last", 1.0,
     "N m", ".4g"),
    ("friction_torque_asperity_cycle_mean_final", "asperity friction torque (mean), last", 1.0,
     "N m", ".4g"),
    ("supply_flow_cycle_mean_final", "supply flow (cycle mean), last", 6e4, "l/min", ".4g"),
    ("side_flow_z0_cycle_mean_final", "  out through z = -B/2", 6e4, "l/min", ".4g"),
    ("side_flow_z1_cycle_mean_final", "  out through z = +B/2", 6e4, "l/min", ".4g"),
]

# the per-step table of a running-in run: history key, heading, factor from SI, format
_STEP_COLUMNS = [
    ("step", "step", None, "d"),
    ("point_name", "point", None, "s"),
    ("operating_time", "t (h)", 1.0 / 3600.0, ".4g"),
    ("duration", "dt (s)", 1.0, ".4g"),
    ("cycles", "cycles", None, "d"),
    ("peak_asperity_pressure", "p_c max (MPa)", 1e-6, ".4g"),
    ("asperity_load_share", "p_c share", 1.0, ".3g"),
    ("gap_min", "gap_min (um)", 1e6, ".3f"),
    ("p_max", "p_max (MPa)", 1e-6, ".4g"),
    ("friction_power", "P_f (W)", 1.0, ".4g"),
    ("gap_min_mid_plane_cycle_min", "h mid (um)", 1e6, ".3f"),
    ("gap_min_edge_z0_cycle_min", "h -B/2 (um)", 1e6, ".3f"),
    ("gap_min_edge_z1_cycle_min", "h +B/2 (um)", 1e6, ".3f"),
    ("contact_area_cycle_max", "A h<0 (mm2)", 1e6, ".3g"),
    ("asperity_area_cycle_max", "A p_c (mm2)", 1e6, ".3g"),
    ("asperity_load_share_cycle_mean", "share mean", 1.0, ".3g"),
    ("friction_torque_hydrodynamic_cycle_mean", "M_h (N m)", 1.0, ".3g"),
    ("friction_torque_asperity_cycle_mean", "M_c (N m)", 1.0, ".3g"),
    ("supply_flow_cycle_mean", "Q_in (l/min)", 6e4, ".3g"),
    ("side_flow_z0_cycle_mean", "Q -B/2", 6e4, ".3g"),
    ("side_flow_z1_cycle_mean", "Q +B/2", 6e4, ".3g"),
    ("max_wear_depth", "wear (um)", 1e6, ".3f"),
]

#: kind -> the rows of the summary table on stdout (key, label, factor from SI, unit, format);
#: a key may index a list result (``"max_wear_location[1]"``).
TABLES = {
    "static": _TABLE,
    "load_cycle": _CYCLE_TABLE,
    "ehd": _EHD_TABLE,
    "running_in": _RUNNING_IN_TABLE,
}

# top-level keys of summary.json that are not results (the results are mirrored beside them)
_RESERVED = ("ehdfem_version", "kind", "name", "source", "case", "results", "units", "files")


def summary_dict(case: Case, results: dict, files: dict, out_dir: Path) -> dict:
    """The summary.json document (docs/output.md): metadata, the results at top level
    and under ``results``, their ``units``, the written ``files`` (relative to
    ``out_dir``) and the resolved ``case``."""
    clash = sorted(set(results) & set(_RESERVED))
    if clash:
        raise KeyError(f"result keys {clash} clash with summary.json's reserved keys")
    out = {
        "ehdfem_version": __version__,
        "kind": case.kind,
        "name": case.name,
        "source": case.source,
    }
    out.update(results)
    out["results"] = results
    out["units"] = {
        k: (_units_of(v) if _is_composite(v) and k != "kinds" else unit_of(k))
        for k, v in results.items()
        if unit_of(k) is not None
    }
    out["files"] = {label: _relative(p, out_dir) for label, p in files.items()}
    out["case"] = case.to_dict()
    return out


def _is_composite(v) -> bool:
    return isinstance(v, Mapping) or (
        isinstance(v, list | tuple) and bool(v) and all(isinstance(e, Mapping) for e in v)
    )


def _units_of(v) -> dict:
    """Units of a composite result: a table (``history``) or a list of tables (``snapshots``)."""
    names = {}
    for entry in [v] if isinstance(v, Mapping) else v:
        for k in entry:
            names.setdefault(k, unit_of(k))
    return names


def _relative(path: Path, base: Path) -> str:
    path = Path(path)
    try:
        return path.relative_to(base).as_posix()
    except ValueError:
        return path.as_posix()


def format_table(summary: dict, out_dir: Path) -> str:
    """The summary table the ``ehdfem run`` command prints (engineering units; per step for
    running-in) and the list of written files."""
    lines = [
        f"ehdfem {summary['kind']} case {summary['name']!r}"
        + (f" ({summary['source']})" if summary.get("source") else "")
    ]
    res = summary["results"]
    rows = list(TABLES.get(summary["kind"], _TABLE))
    if (summary.get("case") or {}).get("contact") and summary["kind"] != "running_in":
        rows += _CYCLE_CONTACT_TABLE if summary["kind"] == "load_cycle" else _CONTACT_TABLE
    rows += _thermal_rows(summary)
    width = max(len(label) for _, label, *_ in rows)
    for key, label, factor, unit, fmt in rows:
        v = _lookup(res, key)
        if isinstance(v, bool) or not isinstance(v, int | float):
            continue
        text = format(v, fmt) if factor is None else format(v * factor, fmt)
        lines.append(f"  {label:<{width}}  {text:>12}  {unit}")
    if summary["kind"] == "running_in":
        if "stopped_by" in res:
            lines.append(f"  {'stopped by':<{width}}  {res['stopped_by']:>12}")
        lines += _resolution_lines(res)
        lines += _step_table(res.get("history") or {})
    lines.append(f"wrote {len(summary['files'])} files to {out_dir}/: " + _file_list(summary))
    return "\n".join(lines)


#: headline -> (label, factor from SI, unit) of the discretisation error lines
_ERROR_LINES = {"max_wear_depth": ("deepest wear", 1e6, "um"),
                "friction_power": ("friction power", 1.0, "W")}


def _resolution_lines(res: Mapping) -> list:
    """The running-in's resolution and, from its convergence study, the estimated
    discretisation error of its headline numbers."""
    r = res.get("resolution")
    if not r:
        return []
    text = (f"{r['n_circumferential']} x {r['n_axial']} film, {r['n_steps']} steps per cycle, "
            f"{r['max_depth_increment'] * 1e6:.3g} um per step")
    lines = [f"  resolution: {text}"]
    err = res.get("discretisation_error")
    if not err:
        return lines
    for key, (label, factor, unit) in _ERROR_LINES.items():
        e = err.get(key)
        if not isinstance(e, Mapping) or e.get("relative_error") is None:
            continue
        lines.append(f"  {label}: estimated discretisation error {e['base_error'] * factor:+.3g} "
                     f"{unit} ({100 * e['relative_error']:.1f} %), extrapolated "
                     f"{e['extrapolated'] * factor:.4g} {unit}")
    if not any(isinstance(err.get(k), Mapping) for k in _ERROR_LINES):
        lines.append(f"  discretisation error: {err.get('status')}")
    else:
        lines.insert(1, f"  error estimates {err.get('status')}")
    return lines


def _thermal_rows(summary: dict) -> list:
    """The heat balance's rows of the table when the case's [thermal] is on."""
    thermal = (summary.get("case") or {}).get("thermal") or {}
    return list(_THERMAL_TABLE) if thermal.get("enabled") else []


def _lookup(res: Mapping, key: str):
    """``res[key]``, or an entry of a list result for ``"name[i]"`` (None when absent)."""
    if key.endswith("]") and "[" in key:
        name, index = key[:-1].split("[", 1)
        v = res.get(name)
        try:
            return v[int(index)]
        except (TypeError, IndexError, ValueError):
            return None
    return res.get(key)


def _step_table(history: Mapping) -> list:
    """The per-step lines of a running-in run (engineering units)."""
    cols = [c for c in _STEP_COLUMNS if c[0] in history]
    if not cols or not history.get("step"):
        return []
    cells = []
    for i in range(len(history["step"])):
        row = []
        for key, _, factor, fmt in cols:
            v = history[key][i]
            if v is None:
                row.append("-")
            elif factor is None:
                row.append(format(v, fmt))
            else:
                row.append(format(v * factor, fmt))
        cells.append(row)
    widths = [max(len(head), *(len(r[j]) for r in cells)) for j, (_, head, *_) in enumerate(cols)]
    out = ["  per step (the load cycle each step was computed on):"]
    out.append("    " + "  ".join(f"{head:>{w}}" for (_, head, *_), w in zip(cols, widths, strict=True)))
    for r in cells:
        out.append("    " + "  ".join(f"{c:>{w}}" for c, w in zip(r, widths, strict=True)))
    return out


def _file_list(summary: dict) -> str:
    """The written files, those in sub-folders and a series' parts counted, not listed."""
    shown, folders, parts = [], {}, 0
    for label, name in summary["files"].items():
        if label.startswith("series_"):
            parts += 1
        elif "/" in name:
            folder = name.split("/", 1)[0] + "/"
            folders[folder] = folders.get(folder, 0) + 1
        else:
            shown.append(name)
    shown += [f"{folder} ({n} files)" for folder, n in folders.items()]
    if parts:
        shown.append(f"{parts} series data files")
    return ", ".join(shown)
