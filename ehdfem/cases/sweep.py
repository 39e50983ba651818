"""Parameter studies: one case file, many values, run on dask.distributed (docs/sweep.md).

    result = sweep("studies/testrig/static.toml", ["speed=1000:7000:7", "temperature=60,100"],
                   out_dir="out/static_sweep")

A parameter is ``name=start:stop:count`` (``count`` values from ``start`` to
``stop``, both included), ``name=v1,v2,...`` (a list) or ``name=value``; the
name is a dotted key of the case file (``operating.speed_rpm``,
``mesh.n_circumferential``, ``geometry.supply[0].pressure``) or a short alias of
the case kind (:data:`ALIASES`: ``speed``, ``temperature``, ``load``,
``roughness``, ...). Several parameters combine as a Cartesian product, or
position by position with ``mode="zip"``.

Every generated case is validated by :func:`ehdfem.cases.kinds.parse_case` before
anything runs; each then runs through :func:`ehdfem.cases.runners.run_case` into its own
folder of ``out_dir`` (named after its values and a fingerprint of its content),
on a dask ``LocalCluster`` (default), an existing dask scheduler, or in this
process (``scheduler="serial"``), through :func:`ehdfem.cases.parallel.run_tasks`.
One table, ``out_dir/sweep.csv`` (and ``sweep.json`` with the units), gathers the
inputs and every scalar result. A case whose folder already holds a finished run of
the same content is not run again (resume). Failed cases are recorded in the table;
the others finish.
"""

from __future__ import annotations

import copy
import csv
import itertools
import json
import logging
import math
import os
import re
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from threadpoolctl import threadpool_limits
from tqdm.auto import tqdm

from .. import __version__
from ..io import file_digest, to_json_compatible
from ..io import fingerprint as io_fingerprint
from .kinds import CASE_KINDS, Case, case_path, load_case, parse_case
from .parallel import check_workers, run_tasks
from .runners import run_case
from .schema import Array, CaseError, Integer, Tables, Variants
from .summary import RESULT_UNITS

try:  # Python 3.11+
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10 (pyproject pulls in tomli)
    import tomli as tomllib

__all__ = [
    "ALIASES",
    "MARKER_NAME",
    "TABLE_NAME",
    "VECTOR_RESULTS",
    "Alias",
    "Parameter",
    "SweepPoint",
    "SweepResult",
    "fingerprint",
    "parse_parameter",
    "parse_parameters",
    "sweep",
    "sweep_points",
]

logger = logging.getLogger(__name__)

#: the table of a sweep in its output folder (and ``sweep.json`` beside it)
TABLE_NAME = "sweep.csv"
#: written into a case's folder when its run has finished (fingerprint, status, wall time)
MARKER_NAME = "sweep_case.json"

_MODES = ("product", "zip")


# ---------------------------------------------------------------------------------------------
# parameters: the grammar


@dataclass(frozen=True)
class Parameter:
    """One swept parameter: a name (dotted key or alias) and its values, in order."""

    name: str
    values: tuple

    def __post_init__(self):
        # numpy scalars and arrays (np.linspace(...)) as plain Python values
        values = tuple(v.tolist() if hasattr(v, "tolist") else v for v in self.values)
        object.__setattr__(self, "values", values)
        if not self.values:
            raise CaseError(self.name, "has no values")


_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\[\d+\])*(\.[A-Za-z_][A-Za-z0-9_]*(\[\d+\])*)*$")


def _scalar(text: str, name: str):
    """One value of a parameter: int, float, bool, a TOML array or string, or a bare string."""
    s = text.strip()
    if not s:
        raise CaseError(name, "has an empty value", text)
    try:
        return int(s)
    except ValueError:
        pass
    try:
        return float(s)
    except ValueError:
        pass
    if s in ("true", "false"):
        return s == "true"
    if s[0] in "[\"'":
        try:
            return tomllib.loads(f"v = {s}")["v"]
        except tomllib.TOMLDecodeError as err:
            raise CaseError(name, f"cannot read the value as TOML ({err})", s) from None
    return s


def _split_list(text: str) -> list:
    """Split at the commas outside brackets and quotes."""
    parts, depth, quote, cur = [], 0, None, []
    for ch in text:
        if quote:
            quote = None if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch == "[":
            depth += 1
        elif ch == "]":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append("".join(cur))
            cur = []
            continue
        cur.append(ch)
    parts.append("".join(cur))
    return parts


def _linspace(text: str, name: str) -> tuple:
    parts = text.split(":")
    if len(parts) != 3:
        raise CaseError(name, "a range is start:stop:count (count values, both ends included)", text)
    try:
        start, stop = float(parts[0]), float(parts[1])
    except ValueError:
        raise CaseError(name, "the start and stop of a range must be numbers", text) from None
    try:
        count = int(parts[2])
    except ValueError:
        raise CaseError(name, "the count of a range (start:stop:count) must be an integer", text) from None
    if count < 2:
        raise CaseError(name, "the count of a range (start:stop:count) must be >= 2", text)
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise CaseError(name, "the start and stop of a range must be finite", text)
    # start + i (stop - start) / (count - 1): exact at both ends, as numpy.linspace
    step = (stop - start) / (count - 1)
    values = [start + i * step for i in range(count - 1)] + [stop]
    return tuple(float(v) for v in values)


def parse_parameter(text: str) -> Parameter:
    """``"name=start:stop:count"``, ``"name=v1,v2,..."`` or ``"name=value"`` -> :class:`Parameter`.

    Values read as int, float, ``true``/``false``, a TOML array (``[0, 8000]``) or
    string (``"jfo"``), else as a bare string (``jfo``). Integer-typed keys get
    ints later, when the parameter meets a case (:func:`sweep_points`).

    Raises
    ------
    CaseError
        Naming the parameter, for text not of that form.
    """
    if not isinstance(text, str) or "=" not in text:
        raise CaseError(
            f"--param {text!r}" if isinstance(text, str) else "parameter",
            "must be NAME=START:STOP:COUNT, NAME=V1,V2,... or NAME=VALUE",
        )
    name, spec = (s.strip() for s in text.split("=", 1))
    if not _NAME.match(name):
        raise CaseError(
            f"--param {text!r}", "the name must be a dotted case-file key or an alias", name
        )
    spec_s = spec.strip()
    if ":" in spec_s and spec_s[:1] not in "[\"'":
        return Parameter(name, _linspace(spec_s, name))
    return Parameter(name, tuple(_scalar(s, name) for s in _split_list(spec_s)))


def parse_parameters(params) -> list:
    """A list of :class:`Parameter` from strings (``"speed=1000:7000:7"``), Parameters, or a
    mapping name -> value, sequence of values, or grammar string (``{"speed": [1000, 2000]}``)."""
    if isinstance(params, Mapping):
        items = []
        for name, v in params.items():
            v = v.tolist() if hasattr(v, "tolist") else v  # a numpy array or scalar
            if isinstance(v, str):
                items.append(parse_parameter(f"{name}={v}"))
            elif isinstance(v, Sequence):
                items.append(Parameter(str(name), tuple(v)))
            else:
                items.append(Parameter(str(name), (v,)))
    elif isinstance(params, str | Parameter):
        items = [params if isinstance(params, Parameter) else parse_parameter(params)]
    else:
        items = [p if isinstance(p, Parameter) else parse_parameter(p) for p in params]
    if not items:
        raise CaseError(None, "a sweep needs at least one parameter")
    seen = set()
    for p in items:
        if p.name in seen:
            raise CaseError(p.name, "is given twice; give all its values in one parameter")
        seen.add(p.name)
    return items


# ---------------------------------------------------------------------------------------------
# setting a value in a resolved case


_SEGMENT = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)|\[(\d+)\]")


def _segments(dotted: str) -> list:
    return [m.group(1) if m.group(1) is not None else int(m.group(2))
            for m in _SEGMENT.finditer(dotted)]


def _key_type(kind: str, data: Mapping, segs: list):
    """The value type (:class:`ehdfem.cases.schema.Real`, :class:`Integer`, ...) and unit of a key."""
    spec = CASE_KINDS[kind].sections.get(segs[0])
    if spec is None:
        return None, None
    node = data.get(segs[0])
    cls = spec.schema
    if spec.variants is not None:
        tag = (node or {}).get(spec.variants.tag, spec.variants.default)
        cls = spec.variants.options.get(tag)
    t = unit = None
    for i, s in enumerate(segs[1:]):
        if isinstance(s, int):
            node = node[s] if isinstance(node, list) and s < len(node) else None
            if isinstance(t, Tables):
                cls = t.schema
            elif isinstance(t, Variants) and t.many:
                cls = t.options.get((node or {}).get(t.tag, t.default))
            elif isinstance(t, Array) and i == len(segs) - 2:
                return t.item, unit
            else:
                return None, None
            continue
        if cls is None:
            return None, None
        f = getattr(cls, "__dataclass_fields__", {}).get(s)
        if f is None or f.metadata.get("type") is None:
            return None, None
        t, unit = f.metadata["type"], f.metadata["unit"]
        node = node.get(s) if isinstance(node, Mapping) else None
    return t, unit


def _assign(data: dict, kind: str, name: str, dotted: str, value) -> None:
    """Set the dotted key in the resolved case ``data``; ints for integer keys."""
    segs = _segments(dotted)
    if segs[0] in ("case", "assumptions"):
        raise CaseError(name, f"[{segs[0]}] cannot be swept (it names the case, not its inputs)")
    sections = CASE_KINDS[kind].sections
    if segs[0] in sections and data.get(segs[0]) is None:
        raise CaseError(
            name,
            f"the case has no [{segs[0]}] section to vary; give the section in the case file",
            value,
        )
    if len(segs) < 2:
        raise CaseError(name, "must name a key inside a section (section.key)", value)
    t, _ = _key_type(kind, data, segs)
    if isinstance(t, Integer) and isinstance(value, float) and value.is_integer():
        value = int(value)
    node = data
    for i, s in enumerate(segs[:-1]):
        here = ".".join(str(x) for x in segs[: i + 1])
        if isinstance(s, int):
            if not isinstance(node, list) or s >= len(node):
                n = len(node) if isinstance(node, list) else 0
                raise CaseError(name, f"index {s} out of range: the case has {n} entries there")
            node = node[s]
        else:
            if not isinstance(node, dict):
                raise CaseError(name, f"{here!r} is not a table", value)
            if i == 0 and s not in node:
                node[s] = {}  # an unknown section: parse_case names it (with a suggestion)
            nxt = node.get(s)
            if not isinstance(nxt, dict | list):
                raise CaseError(name, f"{here!r} is not a table or an array of tables", value)
            node = nxt
    last = segs[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or last >= len(node):
            raise CaseError(name, f"index {last} out of range", value)
    elif not isinstance(node, dict):
        raise CaseError(name, "is not a key of a table", value)
    node[last] = value


# ---------------------------------------------------------------------------------------------
# aliases


@dataclass(frozen=True)
class Alias:
    """A short parameter name: what it sets (``doc``), its unit, and ``apply(data, name, value)``
    changing a resolved case dict in place."""

    doc: str
    unit: str
    apply: Callable[[dict, str, Any], None]


def _positive(name: str, value, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
        raise CaseError(name, f"must be a number > 0 ({what})", value)
    return float(value)


def _set(dotted: str, kind: str) -> Callable:
    def apply(data, name, value):
        _assign(data, kind, name, dotted, value)

    return apply


def _section(data, name, sec, value) -> dict:
    table = data.get(sec)
    if table is None:
        raise CaseError(name, f"needs a [{sec}] section in the case file", value)
    return table


def _static_load(data, name, value):
    w = _positive(name, value, "the load magnitude, N")
    op = _section(data, name, "operating", value)
    x, y = op["load_N"]
    m = math.hypot(x, y)
    op["load_N"] = [w * (x / m), w * (y / m)]  # same direction; exact on the axes


def _scale_pulsating(table, w):
    f = w / table["peak_N"]
    table["peak_N"] = w
    table["minimum_N"] = table["minimum_N"] * f


def _cycle_load(data, name, value):
    w = _positive(name, value, "the largest load magnitude over the cycle, N")
    lc = _section(data, name, "load_cycle", value)
    if lc["type"] == "pulsating":
        _scale_pulsating(lc, w)
    elif lc["type"] == "rotating":
        lc["magnitude_N"] = w
    elif lc["type"] == "table":
        m = max(math.hypot(x, y) for x, y in lc["load_N"])
        lc["load_N"] = [[w * (x / m), w * (y / m)] for x, y in lc["load_N"]]
    else:  # pragma: no cover - a load-cycle type added without an alias
        raise CaseError(name, f"no load alias for load_cycle type {lc['type']!r}", value)


def _programme_load(data, name, value):
    w = _positive(name, value, "the peak load magnitude, N")
    _scale_pulsating(_section(data, name, "programme", value), w)


def _programme_speed(data, name, value):
    prog = _section(data, name, "programme", value)
    if prog["type"] != "single":
        raise CaseError(
            name,
            f"programme type {prog['type']!r} runs a sequence of speeds (programme.speeds_rpm); "
            "sweep that key instead",
            value,
        )
    _assign(data, "running_in", name, "programme.speed_rpm", value)


def _roughness(data, name, value):
    s = _positive(name, value, "the combined rms roughness sqrt(sigma_journal^2 + sigma_shell^2), m")
    c = _section(data, name, "contact", value)
    f = s / math.hypot(c["sigma_journal"], c["sigma_shell"])
    c["sigma_journal"] = c["sigma_journal"] * f
    c["sigma_shell"] = c["sigma_shell"] * f


def _common(kind: str) -> dict:
    return {
        "temperature": Alias("operating.temperature_C", "degC", _set("operating.temperature_C", kind)),
        "clearance": Alias("geometry.radial_clearance", "m", _set("geometry.radial_clearance", kind)),
        "roughness": Alias(
            "contact.sigma_journal and contact.sigma_shell, scaled together so that their "
            "combined rms roughness sqrt(sigma_journal^2 + sigma_shell^2) is the value",
            "m",
            _roughness,
        ),
        "sigma_journal": Alias("contact.sigma_journal", "m", _set("contact.sigma_journal", kind)),
        "sigma_shell": Alias("contact.sigma_shell", "m", _set("contact.sigma_shell", kind)),
    }


def _point_aliases(kind: str) -> dict:
    return {
        "speed": Alias("operating.speed_rpm", "rev/min", _set("operating.speed_rpm", kind)),
        "load": Alias(
            "operating.load_N: its magnitude, the direction kept", "N", _static_load
        ),
        **_common(kind),
    }


#: kind -> alias -> :class:`Alias`. A new kind adds its own entry (dotted keys always work).
ALIASES: dict[str, dict[str, Alias]] = {
    "static": _point_aliases("static"),
    "ehd": _point_aliases("ehd"),
    "load_cycle": {
        "speed": Alias("operating.speed_rpm", "rev/min", _set("operating.speed_rpm", "load_cycle")),
        "load": Alias(
            "the largest load magnitude over the cycle, the shape kept: pulsating peak_N with "
            "minimum_N scaled in proportion; rotating magnitude_N; table rows scaled together",
            "N",
            _cycle_load,
        ),
        **_common("load_cycle"),
    },
    "running_in": {
        "speed": Alias("programme.speed_rpm (programme type \"single\")", "rev/min", _programme_speed),
        "load": Alias(
            "programme.peak_N, with programme.minimum_N scaled in proportion", "N", _programme_load
        ),
        **_common("running_in"),
    },
}


def _apply(data: dict, kind: str, name: str, value) -> None:
    if "." in name:
        _assign(data, kind, name, name, value)
        return
    alias = ALIASES.get(kind, {}).get(name)
    if alias is None:
        known = ", ".join(ALIASES.get(kind, {})) or "none"
        raise CaseError(
            name,
            f"unknown parameter: neither a dotted case-file key (section.key) nor an alias of "
            f"kind {kind!r} (aliases: {known})",
            value,
        )
    alias.apply(data, name, value)


def _unit_of(kind: str, data: Mapping, name: str) -> str | None:
    if "." in name:
        return _key_type(kind, data, _segments(name))[1]
    alias = ALIASES.get(kind, {}).get(name)
    return None if alias is None else alias.unit


# ---------------------------------------------------------------------------------------------
# the points of a sweep


@dataclass(frozen=True)
class SweepPoint:
    """One case of a sweep: its index, parameter values, validated case, fingerprint, folder name."""

    index: int
    values: Mapping
    case: Case
    fingerprint: str
    folder: str


def _named_file_digest(case: Case, value) -> str | None:
    """The digest of a file a case names (None: none named, or unreadable)."""
    if value is None:
        return None
    try:
        return file_digest(case_path(case, value))
    except OSError:
        return None


def fingerprint(case: Case) -> str:
    """The identity of a case's run: a sha256 (hex) of the resolved case, the ehdfem version
    and the content of the files it names (``geometry.profile_file``, ``housing.mesh``).

    ``running_in.error_estimate`` does not count: it names where the run's error estimates
    are read from, it does not change the run (the fingerprint is that of the same case
    without it)."""
    files = {"geometry.profile_file": _named_file_digest(case, case.geometry.profile_file)}
    housing = case.sections.get("housing")
    if housing is not None:
        files["housing.mesh"] = _named_file_digest(case, housing.mesh)
    data = case.to_dict()
    ri = data.get("running_in")
    if isinstance(ri, dict) and ri.get("error_estimate") is not None:
        data["running_in"] = {**ri, "error_estimate": None}
    return io_fingerprint({"ehdfem": __version__, "case": data, "files": files})


def _format_value(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list | tuple):
        return "_".join(_format_value(x) for x in v)
    return str(v)


def _folder_name(values: Mapping, fp: str) -> str:
    parts = [f"{name.split('.')[-1]}={_format_value(v)}" for name, v in values.items()]
    slug = re.sub(r"[^A-Za-z0-9._=+-]+", "-", "_".join(parts))[:80]
    return f"{slug}_{fp[:10]}"


def _as_case(case) -> Case:
    if isinstance(case, Case):
        return case
    return load_case(case)


def sweep_points(case, params, *, mode: str = "product") -> list:
    """Every case of a sweep, validated: a list of :class:`SweepPoint` in sweep order.

    Parameters
    ----------
    case : Case, str or Path
        The base case (a case file is read with :func:`ehdfem.cases.kinds.load_case`).
    params :
        Parameters as :func:`parse_parameters` takes them.
    mode : {"product", "zip"}
        ``"product"``: every combination (the last parameter varying fastest);
        ``"zip"``: the i-th values of all parameters together (equal counts).

    Raises
    ------
    CaseError
        An unknown parameter name, a bad value (naming the case-file key and the
        value), or parameters of unequal length with ``mode="zip"``.
    """
    if mode not in _MODES:
        raise ValueError(f"mode must be one of {_MODES}, got {mode!r}")
    base = _as_case(case)
    params = parse_parameters(params)
    if mode == "zip":
        counts = {p.name: len(p.values) for p in params}
        if len(set(counts.values())) > 1:
            first = params[0]
            odd = next(p for p in params if len(p.values) != len(first.values))
            raise CaseError(
                odd.name,
                "with zip every parameter needs the same number of values ("
                + ", ".join(f"{k}: {n}" for k, n in counts.items()) + ")",
            )
        combos = list(zip(*(p.values for p in params), strict=True))
    else:
        combos = list(itertools.product(*(p.values for p in params)))
    source = str(Path(base.source).resolve()) if base.source else None
    resolved = base.to_dict()
    points = []
    for index, combo in enumerate(combos):
        data = copy.deepcopy(resolved)
        values = {}
        for p, v in zip(params, combo, strict=True):
            t, _ = _key_type(base.kind, data, _segments(p.name)) if "." in p.name else (None, None)
            if isinstance(t, Integer) and isinstance(v, float) and v.is_integer():
                v = int(v)
            _apply(data, base.kind, p.name, v)
            values[p.name] = v
        where = ", ".join(f"{k}={_format_value(v)}" for k, v in values.items())
        try:
            generated = parse_case(data, name=base.name, source=source)
        except CaseError as err:
            problem = f"{err.problem} (in the sweep case {where})"
            if err.key is not None and err.value is not None:
                raise CaseError(err.key, problem, err.value) from None
            raise CaseError(err.key, problem) from None
        fp = fingerprint(generated)
        points.append(SweepPoint(index, values, generated, fp, _folder_name(values, fp)))
    return points


# ---------------------------------------------------------------------------------------------
# running one point (in a dask worker or in this process)


def _write_json_atomic(path: Path, doc) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    os.replace(tmp, path)


def _run_point(case_data: dict, source: str | None, folder: str, fp: str, blas_threads: int = 1) -> dict:
    """Run one case into ``folder``; the outcome as plain data (never raises for the case's own
    errors: they come back as ``status = "failed"`` with ``error`` and ``traceback``)."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    marker = out / MARKER_NAME
    marker.unlink(missing_ok=True)
    t0 = time.perf_counter()
    try:
        with threadpool_limits(limits=blas_threads):
            case = parse_case(case_data, source=source)
            summary = run_case(case, out)
        results = to_json_compatible(summary["results"])
    except Exception as err:  # noqa: BLE001 - any failure of the case is recorded, not raised
        wall = time.perf_counter() - t0
        tb = traceback.format_exc()
        error = f"{type(err).__name__}: {err}"
        (out / "error.txt").write_text(tb, encoding="utf-8")
        _write_json_atomic(marker, {"fingerprint": fp, "status": "failed", "error": error,
                                    "wall_time": wall})
        return {"status": "failed", "error": error, "traceback": tb, "wall_time": wall}
    wall = time.perf_counter() - t0
    (out / "error.txt").unlink(missing_ok=True)
    _write_json_atomic(marker, {"fingerprint": fp, "status": "ok", "wall_time": wall})
    return {"status": "ok", "results": results, "wall_time": wall}


def _finished(folder: Path, fp: str) -> dict | None:
    """The outcome of an earlier finished run of the same case in ``folder`` (None: run it)."""
    try:
        marker = json.loads((folder / MARKER_NAME).read_text(encoding="utf-8"))
        if marker.get("fingerprint") != fp or marker.get("status") != "ok":
            return None
        summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return {"status": "ok", "results": summary["results"], "wall_time": marker.get("wall_time")}


# ---------------------------------------------------------------------------------------------
# the table


#: results that are vectors of a fixed length (x and y, phi and z, the two edges): one column
#: per component in the table; every other array (histories, stations, residuals per cycle,
#: whose length varies from case to case) stays in the case's summary.json
VECTOR_RESULTS = frozenset({
    "eccentricity", "force", "moment", "applied_load", "hydrodynamic_force", "asperity_force",
    "load", "max_wear_location", "worn_zone_axial_extent_per_edge", "shaft_deflection_center",
    "shaft_deflection_edge_to_center",
})


def _flatten(results: Mapping, prefix: str = "") -> dict:
    """Scalar results, with dotted names for nested tables and ``name[i]`` for the components
    of the :data:`VECTOR_RESULTS`; the other arrays and the ``history`` are left out."""
    out = {}
    for k, v in results.items():
        name = f"{prefix}{k}"
        if k == "history":
            continue
        if isinstance(v, Mapping):
            out.update(_flatten(v, name + "."))
        elif isinstance(v, list | tuple):
            if k in VECTOR_RESULTS:
                out.update({f"{name}[{i}]": x for i, x in enumerate(v)})
        else:
            out[name] = v
    return out


def _result_unit(column: str) -> str | None:
    parts = [re.sub(r"\[\d+\]$", "", part) for part in column.removeprefix("result.").split(".")]
    for name in (parts[-1], parts[0]):  # final_peak_load.p_max: Pa; side_flow_per_edge.z0: m^3/s
        unit = RESULT_UNITS.get(name)
        if unit not in (None, "per entry", "per series"):
            return unit
    return None


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, list | tuple):
        return json.dumps(v)
    return str(v)


@dataclass(frozen=True)
class SweepResult:
    """The outcome of :func:`sweep`.

    Attributes
    ----------
    out_dir : Path
        The sweep's folder (one sub-folder per case, ``sweep.csv``, ``sweep.json``).
    parameters : tuple of str
        The input columns (the parameter names as given).
    columns : tuple of str
        Every column of the table, in order: the inputs, ``status``, the scalar results
        (SI, dotted names for nested ones), ``error``, ``wall_time`` (s), ``folder``.
    rows : tuple of dict
        One per case, in sweep order (column -> value; results absent for a failed case).
    table : Path
        ``out_dir/sweep.csv``.
    resumed : int
        Cases read back from an earlier run instead of being run.
    wall_time : float
        Duration of the whole sweep, s.
    units : mapping
        Column -> unit (the parameters in the case file's units, the results in SI; None
        where a column has none).
    """

    out_dir: Path
    parameters: tuple
    columns: tuple
    rows: tuple
    table: Path
    resumed: int = 0
    wall_time: float = 0.0
    units: Mapping = field(default_factory=dict)

    @property
    def failed(self) -> tuple:
        """The rows of the failed cases."""
        return tuple(r for r in self.rows if r["status"] != "ok")

    @property
    def ok(self) -> bool:
        """True when every case finished."""
        return not self.failed

    def column(self, name: str) -> list:
        """One column over the rows (None where a row has no value)."""
        return [r.get(name) for r in self.rows]

    def summary_line(self) -> str:
        n, bad = len(self.rows), len(self.failed)
        resumed = f" ({self.resumed} from an earlier run)" if self.resumed else ""
        return (
            f"sweep of {n} cases: {n - bad} ok{resumed}, {bad} failed, in {self.wall_time:.1f} s; "
            f"table: {self.table}"
        )


_FIXED_COLUMNS = ("status", "error", "wall_time", "folder")


def _build_rows(points, params, outcomes) -> tuple:
    names = [p.name for p in params]
    taken = {*names, *_FIXED_COLUMNS}
    rows, outputs = [], {}
    for pt in points:
        o = outcomes.get(pt.index)
        row = dict(pt.values)
        if o is None:  # not run (interrupted sweep)
            row.update(status="not run", error=None, wall_time=None)
        else:
            # a result named like an input or a fixed column (the result "speed" in rad/s
            # beside the input "speed" in rev/min) becomes "result.speed"
            flat = {(f"result.{k}" if k in taken else k): v
                    for k, v in _flatten(o.get("results") or {}).items()}
            for k in flat:
                outputs.setdefault(k, None)
            row.update(flat)
            row.update(status=o["status"], error=o.get("error"), wall_time=o.get("wall_time"))
        row["folder"] = pt.folder
        rows.append(row)
    columns = [*names, "status", *outputs, "error", "wall_time", "folder"]
    return tuple(rows), tuple(columns)


def _write_table(out_dir: Path, columns, rows, units, meta) -> Path:
    path = out_dir / TABLE_NAME
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        for r in rows:
            w.writerow([_cell(r.get(c)) for c in columns])
    os.replace(tmp, path)
    doc = {**meta, "columns": list(columns), "units": units,
           "rows": [{c: r.get(c) for c in columns} for r in rows]}
    _write_json_atomic(out_dir / "sweep.json", to_json_compatible(doc))
    return path


# ---------------------------------------------------------------------------------------------
# the sweep


def sweep(
    case,
    params,
    *,
    out_dir,
    scheduler=None,
    n_workers: int | None = None,
    progress: bool = True,
    mode: str = "product",
    resume: bool = True,
    cluster_options: Mapping | None = None,
) -> SweepResult:
    """Run a parameter study of a case and gather its results in one table.

    Parameters
    ----------
    case : Case, str or Path
        The base case or its TOML file; files it names stay relative to its folder.
    params :
        ``["speed=1000:7000:7", "temperature=60,100"]``, or a mapping
        ``{"speed": [1000, 2000], "temperature": "60:100:3"}`` (:func:`parse_parameters`).
    out_dir : str or Path
        The sweep's folder: one sub-folder per case, ``sweep.csv`` and ``sweep.json``.
        With a remote scheduler it must be on a file system the workers share.
    scheduler : None, "serial", str or distributed.Client
        None: a dask ``LocalCluster`` of ``n_workers`` processes with one thread each
        (default ``min(cores, cases to run)``), closed at the end; ``"serial"``: in this
        process, one case after the other, without dask; an address
        (``"tcp://host:8786"``): a ``Client`` connected to that scheduler; a ``Client``:
        used as it is (not closed).
    n_workers : int, optional
        Worker processes of the ``LocalCluster`` (ignored otherwise).
    progress : bool
        A tqdm bar over the finished cases (stderr).
    mode : {"product", "zip"}
        Every combination of the values, or the i-th values together.
    resume : bool
        Skip cases whose folder holds a finished run of the same content (same
        fingerprint: the resolved case, the files it names, the ehdfem version).
    cluster_options : mapping, optional
        More keywords for ``distributed.LocalCluster`` (``memory_limit``, ``dashboard_address``).

    Returns
    -------
    SweepResult
        The rows; failed cases have ``status = "failed"`` and ``error`` ("Type: message").

    Raises
    ------
    CaseError
        Before anything runs: a bad parameter or a generated case that is not valid.
    """
    t_start = time.perf_counter()
    check_workers(n_workers)
    params = parse_parameters(params)
    base = _as_case(case)
    points = sweep_points(base, params, mode=mode)
    shown = Path(out_dir)  # as given, for the result and messages
    out_dir = shown.resolve()  # for the workers, whatever their current folder
    out_dir.mkdir(parents=True, exist_ok=True)

    outcomes = {}
    if resume:
        for pt in points:
            o = _finished(out_dir / pt.folder, pt.fingerprint)
            if o is not None:
                outcomes[pt.index] = o
    resumed = len(outcomes)
    todo = [pt for pt in points if pt.index not in outcomes]
    logger.info("sweep of %d cases into %s: %d from an earlier run, %d to run",
                len(points), out_dir, resumed, len(todo))

    base_data = base.to_dict()
    units = {p.name: _unit_of(base.kind, base_data, p.name) for p in params}
    meta = {"case": base.source, "kind": base.kind, "mode": mode,
            "parameters": {p.name: list(p.values) for p in params}}

    def record(pt, o):
        outcomes[pt.index] = o
        if o["status"] == "ok":
            logger.info("sweep case %s finished in %.2f s", pt.folder, o["wall_time"])
        else:
            logger.warning("sweep case %s failed: %s", pt.folder, o["error"])

    bar = tqdm(total=len(points), initial=resumed, disable=not progress, desc="sweep", unit="case")
    try:
        if todo:
            _execute(todo, out_dir, scheduler, n_workers, cluster_options, record, bar)
    finally:
        bar.close()
        rows, columns = _build_rows(points, params, outcomes)
        all_units = {**units, **{c: _result_unit(c) for c in columns if c not in units}}
        all_units.update(status=None, error=None, folder=None, wall_time="s")
        table = _write_table(out_dir, columns, rows, all_units, meta)
    result = SweepResult(
        out_dir=shown,
        parameters=tuple(p.name for p in params),
        columns=columns,
        rows=rows,
        table=shown / table.name,
        resumed=resumed,
        wall_time=time.perf_counter() - t_start,
        units=all_units,
    )
    if result.failed:
        logger.warning(
            "%d of %d sweep cases failed: %s", len(result.failed), len(rows),
            "; ".join(f"{r['folder']}: {_short(r['error'])}" for r in result.failed),
        )
    return result


def _short(text, limit: int = 200) -> str:
    line = " ".join(str(text).split())
    return line if len(line) <= limit else line[: limit - 4] + " ..."


def _task_args(pt: SweepPoint, out_dir: Path) -> tuple:
    return (pt.case.to_dict(), pt.case.source, str(out_dir / pt.folder), pt.fingerprint)


def _execute(todo, out_dir, scheduler, n_workers, cluster_options, record, bar) -> None:
    def done(pt, outcome, error):
        if error is not None:  # the worker itself died or the task was lost: no outcome
            outcome = {"status": "failed", "error": error, "wall_time": None}
        record(pt, outcome)
        bar.update(1)

    run_tasks(_run_point, [(pt, _task_args(pt, out_dir)) for pt in todo], done,
              scheduler=scheduler, n_workers=n_workers, cluster_options=cluster_options,
              key_prefix="ehdfem-sweep")
