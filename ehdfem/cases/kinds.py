"""Case kinds and case files: which sections a kind has, parsing and loading, the reference.

A case file is a TOML document with a ``[case]`` table naming its ``kind`` and
one table per section of that kind (for ``kind = "static"``: ``[geometry]``,
``[lubricant]``, ``[mesh]``, ``[operating]`` and the optional ``[contact]``; for
``kind = "load_cycle"`` the same with ``[load_cycle]`` giving the load over the
cycle instead of ``operating.load_N``; ``kind = "ehd"`` adds the elastic
``[shaft]`` and ``[housing]``; ``kind = "running_in"`` has ``[programme]``,
``[wear]``, ``[criteria]`` and ``[running_in]`` with the bearing, ``[contact]``
and the structure), plus an optional free-text ``[assumptions]`` table that
travels into ``summary.json``. Files a case names (``housing.mesh``,
``geometry.profile_file``) are found relative to the case file's folder
(:func:`case_path`).

Units: every key without a unit suffix is SI (m, Pa, Pa s, kg/m^3, s); a suffix
names the unit of the file value (``_deg`` degrees, ``_rpm`` rev/min,
``_C`` degC, ``_N`` newton, ``_s`` second, ``_Hz`` hertz). The section objects
convert to SI for the solver (``OperatingSection.speed`` in rad/s,
``SupplyHoleEntry.angle`` in rad, ...).

Every problem in a file -- an unknown key, a wrong type, a value out of range,
a missing required key -- raises :class:`CaseError`, whose message starts with
the full dotted key (``geometry.supply[0].diameter``) and ends with the
offending value.

Extending
---------
Kinds are pluggable: :data:`CASE_KINDS` maps a kind to its sections
(name -> :class:`ehdfem.cases.schema.Section`), and :func:`register_case_kind` adds
one. The key types and :func:`ehdfem.cases.schema.parse_table` are in
:mod:`ehdfem.cases.schema`, the section dataclasses in :mod:`ehdfem.cases.sections`.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Callable, Mapping
from contextlib import suppress
from dataclasses import MISSING, dataclass, field
from pathlib import Path
from types import MappingProxyType

try:  # Python 3.11+
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib

from .schema import (
    CaseError,
    Section,
    StringTable,
    Tables,
    Text,
    Variants,
    _rejected_as,
    _schema_fields,
    _to_plain,
    key,
    parse_table,
    section,
)
from .sections import (
    CONTACT_SECTION,
    CYCLE_OPERATING_SECTION,
    HOUSING_SECTION,
    LOAD_CYCLE_SECTION,
    LUBRICANT_SECTION,
    PROGRAMME_SECTION,
    RUNNING_IN_OPERATING_SECTION,
    SHAFT_SECTION,
    THERMAL_SECTION,
    ContactSection,
    CriteriaSection,
    GeometrySection,
    MeshSection,
    OperatingSection,
    RunningInSection,
    WearSection,
)

__all__ = [
    "CASE_KINDS",
    "Case",
    "case_path",
    "load_case",
    "parse_case",
    "register_case_kind",
    "schema_reference",
]


def case_path(case, value) -> Path:
    """A path given in a case file: relative paths are taken from the case file's folder.

    A case without a source file (built from a dict) resolves them from the current folder.
    """
    p = Path(value)
    with suppress(RuntimeError):  # "~user/..." of an unknown user: kept as given (not found)
        p = p.expanduser()
    if not p.is_absolute() and getattr(case, "source", None):
        p = Path(case.source).parent / p
    return p


def _check_file(case, k: str, value) -> None:
    # a case parsed from a dict (no source) is checked when it runs
    if value is None or not case.source:
        return
    p = case_path(case, value)
    try:
        found = p.is_file()
    except (OSError, ValueError) as err:  # a name too long, a NUL character, ...
        raise CaseError(k, f"cannot be used as a file name ({err})", value) from None
    if not found:
        raise CaseError(k, f"file not found (looked for {str(p)!r})", value)


def _check_structure(case) -> None:
    """The shaft covers the bearing; the files named by the case exist."""
    _check_file(case, "geometry.profile_file", case.geometry.profile_file)
    shaft = case.sections.get("shaft")
    if shaft is not None:
        z0, z1 = shaft.span
        half = case.geometry.width / 2
        if z0 > -half * (1 - 1e-12) or z1 < half * (1 - 1e-12):
            raise CaseError(
                "shaft.sections",
                f"the shaft spans z = {z0:g} to {z1:g} m and must cover the bearing width, "
                f"z = {-half:g} to {half:g} m (z = 0: the bearing mid-plane)",
                [z0, z1],
            )
    housing = case.sections.get("housing")
    if housing is not None:
        _check_file(case, "housing.mesh", housing.mesh)




@dataclass(frozen=True)
class CaseHeader:
    """``[case]``: what the file is and which kind of computation it asks for."""

    kind: str = key(
        type=Text(),
        unit="-",
        doc='what to run: "static", "load_cycle", "ehd" or "running_in" '
        "(all kinds: `config.CASE_KINDS`)",
    )
    name: str | None = key(None, Text(), "-", "label of the case (default: the file's stem)")
    description: str = key("", Text(), "-", "free text")


def _check_oil(case: Case) -> None:
    if case.lubricant.temperature_dependent and case.operating.temperature_C is None:
        raise CaseError(
            "operating.temperature_C",
            f"is required by the temperature-dependent lubricant model {case.lubricant.TAG[1]!r}",
        )
    with _rejected_as("lubricant"):  # what Lubricant checks beyond the schema
        case.lubricant.build(case.operating.temperature_C)


def _check_static(case: Case) -> None:
    _check_oil(case)
    _check_file(case, "geometry.profile_file", case.geometry.profile_file)


def _check_load_cycle(case: Case) -> None:
    _check_oil(case)
    _check_file(case, "geometry.profile_file", case.geometry.profile_file)
    with _rejected_as("load_cycle"):  # what LoadCycle checks beyond the schema
        case.load_cycle.build(case.operating)


@dataclass(frozen=True)
class CaseKind:
    """The sections of a case kind and a cross-section check ``check(case)``."""

    sections: Mapping
    check: Callable | None = None
    doc: str = ""


#: kind -> :class:`CaseKind`; :func:`register_case_kind` adds one.
CASE_KINDS: dict[str, CaseKind] = {}


def register_case_kind(
    kind: str, sections: Mapping[str, Section], check: Callable | None = None, doc: str = ""
) -> None:
    """Add (or replace) a case kind: its sections by name and an optional ``check(case)``.

    ``case`` and ``assumptions`` are common to every kind and must not be listed.
    """
    for reserved in ("case", "assumptions"):
        if reserved in sections:
            raise ValueError(f"section name {reserved!r} is reserved")
    CASE_KINDS[kind] = CaseKind(sections=MappingProxyType(dict(sections)), check=check, doc=doc)


register_case_kind(
    "static",
    {
        "geometry": section(GeometrySection),
        "lubricant": LUBRICANT_SECTION,
        "mesh": section(MeshSection, required=False),
        "operating": section(OperatingSection),
        "contact": CONTACT_SECTION,
        "thermal": THERMAL_SECTION,
    },
    check=_check_static,
    doc="rigid bearing at one operating point: static equilibrium under a load",
)

register_case_kind(
    "load_cycle",
    {
        "geometry": section(GeometrySection),
        "lubricant": LUBRICANT_SECTION,
        "mesh": section(MeshSection, required=False),
        "operating": CYCLE_OPERATING_SECTION,
        "load_cycle": LOAD_CYCLE_SECTION,
        "contact": CONTACT_SECTION,
        "thermal": THERMAL_SECTION,
    },
    check=_check_load_cycle,
    doc="rigid bearing under a periodic load: load cycles until the cycle repeats",
)


def _check_ehd(case: Case) -> None:
    _check_oil(case)
    if case.sections.get("shaft") is None and case.sections.get("housing") is None:
        raise CaseError(
            "shaft",
            "kind 'ehd' needs a [shaft] section, a [housing] section or both (a rigid bearing "
            "is kind 'static')",
        )
    _check_structure(case)


def _check_running_in(case: Case) -> None:
    _check_oil(case)
    _check_structure(case)
    with _rejected_as("programme"):  # what LoadCycle and OperatingPoint check
        case.programme.build(case.operating.temperature_C)


register_case_kind(
    "ehd",
    {
        "geometry": section(GeometrySection),
        "lubricant": LUBRICANT_SECTION,
        "mesh": section(MeshSection, required=False),
        "operating": section(OperatingSection),
        "shaft": SHAFT_SECTION,
        "housing": HOUSING_SECTION,
        "contact": CONTACT_SECTION,
        "thermal": THERMAL_SECTION,
    },
    check=_check_ehd,
    doc="elastic bearing at one operating point: shaft bending and housing deformation in the "
    "film (ehdfem.ehd.instant.ehd_equilibrium)",
)

register_case_kind(
    "running_in",
    {
        "geometry": section(GeometrySection),
        "lubricant": LUBRICANT_SECTION,
        "mesh": section(MeshSection, required=False),
        "operating": RUNNING_IN_OPERATING_SECTION,
        "programme": PROGRAMME_SECTION,
        "contact": section(ContactSection),
        "wear": section(WearSection),
        "criteria": section(CriteriaSection, required=False),
        "running_in": section(RunningInSection, required=False),
        "shaft": SHAFT_SECTION,
        "housing": HOUSING_SECTION,
    },
    check=_check_running_in,
    doc="running-in: periodic load cycles alternating with Archard wear of the shell until "
    "contact is insignificant (ehdfem.running_in.loop.running_in)",
)


@dataclass(frozen=True)
class Case:
    """A validated case: its kind, label, parsed sections and assumptions.

    Sections are attributes: ``case.geometry``, ``case.operating``, ...
    """

    kind: str
    name: str
    description: str
    sections: Mapping
    assumptions: Mapping = field(default_factory=lambda: MappingProxyType({}))
    source: str | None = field(default=None, compare=False)

    def __getattr__(self, name):
        if name.startswith("__") or name == "sections":
            raise AttributeError(name)
        try:
            return self.sections[name]
        except KeyError:
            raise AttributeError(f"case of kind {self.kind!r} has no section {name!r}") from None

    def __getitem__(self, name):
        return self.sections[name]

    def to_dict(self) -> dict:
        """The resolved case: every key with its default filled in, in file units.

        Plain dicts, lists, numbers, strings and None (for optional keys left out);
        :func:`parse_case` reads it back into an equal case.
        """
        out = {"case": {"kind": self.kind, "name": self.name, "description": self.description}}
        for name, sec in self.sections.items():
            out[name] = _to_plain(sec) if sec is not None else None
        out["assumptions"] = dict(self.assumptions)
        return out


def parse_case(data: Mapping, *, name: str | None = None, source: str | None = None) -> Case:
    """Validate a case given as a dict (a parsed TOML document or a resolved ``to_dict``).

    Parameters
    ----------
    data : mapping
        Tables by section name.
    name : str, optional
        Default label when ``[case] name`` is absent.
    source : str, optional
        Where the data came from (kept on the case, for messages).

    Raises
    ------
    CaseError
    """
    if not isinstance(data, Mapping):
        raise CaseError(None, "a case must be a table of sections", data)
    if "case" not in data:
        raise CaseError(
            "case", f"section [case] is required (with kind = {' | '.join(map(repr, CASE_KINDS))})"
        )
    header = parse_table(CaseHeader, data["case"], "case")
    if header.kind not in CASE_KINDS:
        raise CaseError(
            "case.kind", f"must be one of {', '.join(map(repr, CASE_KINDS))}", header.kind
        )
    kind = CASE_KINDS[header.kind]
    known = ("case", *kind.sections, "assumptions")
    for sec in data:
        if sec not in known:
            sec = str(sec)  # a dict given to parse_case may have keys of any type
            close = difflib.get_close_matches(sec, known, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise CaseError(
                sec, f"unknown section for kind {header.kind!r} (known: {', '.join(known)}){hint}"
            )
    sections = {}
    for sec_name, spec in kind.sections.items():
        table = data.get(sec_name)
        if table is None:
            if spec.absent_is_none:
                sections[sec_name] = None
                continue
            if spec.required:
                raise CaseError(
                    sec_name, f"section [{sec_name}] is required for kind {header.kind!r}"
                )
            table = {}
        sections[sec_name] = spec.parse(table, sec_name)
    assumptions = data.get("assumptions")
    assumptions = StringTable().parse({} if assumptions is None else assumptions, "assumptions")
    case = Case(
        kind=header.kind,
        name=header.name or name or "case",
        description=header.description,
        sections=MappingProxyType(sections),
        assumptions=assumptions,
        source=source,
    )
    if kind.check is not None:
        kind.check(case)
    return case


def load_case(path) -> Case:
    """Read and validate a TOML case file.

    Raises
    ------
    CaseError
        For a missing or unreadable file, invalid TOML, or any invalid entry.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise CaseError(
            None, f"cannot read case file {str(path)!r}: {err.strerror or err}"
        ) from None
    try:
        text = raw.decode("utf-8-sig")  # a leading byte-order mark (Windows editors) is dropped
    except UnicodeDecodeError as err:
        line = raw[: err.start].count(b"\n") + 1
        raise CaseError(
            None,
            f"case file {str(path)!r} is not UTF-8 text: byte {raw[err.start]:#04x} at line "
            f"{line}",
        ) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        # tomllib names the line and column, except for problems it meets at the very end
        where = f"at end of document, line {text.count(chr(10)) + 1}"
        msg = str(err).replace("at end of document", where)
        raise CaseError(None, f"invalid TOML in {str(path)!r}: {msg}") from None
    except ValueError as err:  # tomllib lets int()'s digit limit through as a plain ValueError
        raise CaseError(
            None, f"invalid TOML in {str(path)!r}: {err} (at line {_longest_number_line(text)})"
        ) from None
    except RecursionError:  # tomllib parses nested arrays and inline tables recursively
        raise CaseError(
            None,
            f"invalid TOML in {str(path)!r}: arrays or inline tables nested too deeply "
            f"(at line {_deepest_line(text)})",
        ) from None
    if not data:
        raise CaseError(None, f"case file {str(path)!r} is empty: no [case] table")
    return parse_case(data, name=path.stem, source=str(path))


def _longest_number_line(text: str) -> int:
    """The line of the longest run of digits."""
    runs = [(len(m.group()), m.start()) for m in re.finditer(r"\d+", text)]
    return text.count("\n", 0, max(runs)[1]) + 1 if runs else 1


def _deepest_line(text: str) -> int:
    """The line on which brackets (outside strings and comments, roughly) nest deepest."""
    depth = best = 0
    where = line = 1
    quote = None
    comment = False
    for ch in text:
        if ch == "\n":
            line += 1
            comment = False
        elif comment:
            continue
        elif quote:
            quote = None if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch == "#":
            comment = True
        elif ch in "[{":
            depth += 1
            if depth > best:
                best, where = depth, line
        elif ch in "]}":
            depth -= 1
    return where


def schema_reference(kind: str = "static") -> str:
    """The keys of a kind as Markdown, a table (key, type, unit, default) per section/variant."""
    ck = CASE_KINDS[kind]
    head = "| key | type | unit | default | meaning |\n|---|---|---|---|---|"
    out = []

    def table(title, prefix, cls, note=""):
        rows = [f"### {title}", ""]
        if note:
            rows += [note, ""]
        rows.append(head)
        for f in _schema_fields(cls):
            t = f.metadata["type"]
            default = (
                "required"
                if f.default is MISSING
                else ("omitted" if f.default is None else f"`{_toml_literal(f.default)}`")
            )
            rows.append(
                f"| `{prefix}.{f.name}` | {t.describe()} | {f.metadata['unit']} | {default} "
                f"| {f.metadata['doc']} |"
            )
        out.append("\n".join(rows))

    def doc_of(cls):
        line = (cls.__doc__ or "").strip().split("\n")[0]
        return re.sub(r"^``[^`]*``: ", "", line)  # the heading already names the table

    table("[case]", "case", CaseHeader, doc_of(CaseHeader))
    for name, sec in ck.sections.items():
        if sec.absent_is_none:
            note = (
                "Optional section: without it the feature is off; with it, the keys marked "
                "required must be given."
            )
        else:
            note = "" if sec.required else "Optional section: every key has a default."
        if sec.schema is not None:
            table(f"[{name}]", name, sec.schema, (doc_of(sec.schema) + " " + note).strip())
            for f in _schema_fields(sec.schema):
                t = f.metadata["type"]
                if isinstance(t, Tables):
                    table(
                        f"[[{name}.{f.name}]]", f"{name}.{f.name}[]", t.schema, doc_of(t.schema)
                    )
                if isinstance(t, Variants):
                    brackets = ("[[", "]]") if t.many else ("[", "]")
                    for tag, cls in t.options.items():
                        table(
                            f'{brackets[0]}{name}.{f.name}{brackets[1]} {t.tag} = "{tag}"',
                            f"{name}.{f.name}[]" if t.many else f"{name}.{f.name}",
                            cls,
                            doc_of(cls),
                        )
        elif sec.variants is not None:
            t = sec.variants
            for tag, cls in t.options.items():
                dflt = " (the default)" if tag == t.default else ""
                table(f'[{name}] {t.tag} = "{tag}"{dflt}', name, cls, doc_of(cls))
    out.append(
        '### [assumptions]\n\nFree text, `name = "text"`, every value a string; carried into '
        "`summary.json` under `case.assumptions`."
    )
    return "\n\n".join(out) + "\n"


def _toml_literal(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, tuple):
        return "[" + ", ".join(_toml_literal(x) for x in v) + "]"
    if isinstance(v, float) and math.isfinite(v):
        # the shorter of repr and the shortest exact %g form (2.1e+11, not 210000000000.0)
        short = next(f"{v:.{p}g}" for p in range(1, 18) if float(f"{v:.{p}g}") == v)
        if len(repr(v)) >= 10 and "e" in short and len(short) < len(repr(v)):
            return short
    return repr(v)
