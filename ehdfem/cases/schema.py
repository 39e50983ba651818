"""Case-file key types and table parsing: the declarative schema a section is written in.

A section is usually a frozen dataclass whose fields are declared with :func:`key`
(default, value type, unit, doc); :func:`parse_table` validates a TOML table
against it. The value types (:class:`Real`, :class:`Integer`, :class:`Choice`,
:class:`Text`, :class:`Flag`, :class:`Vector`, :class:`Array`, :class:`Tables`,
:class:`StringTable`) check one value each; tables with variants
(``[[geometry.supply]]`` with ``type``, ``[lubricant]`` with ``model``) use
:class:`Variants`. A :class:`Section` tells a case kind how to parse one table
(:func:`section`, :func:`variant_section`).

Every problem in a file -- an unknown key, a wrong type, a value out of range,
a missing required key -- raises :class:`CaseError`, whose message starts with
the full dotted key (``geometry.supply[0].diameter``) and ends with the
offending value.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Mapping
from contextlib import contextmanager
from dataclasses import MISSING, dataclass, field, fields, is_dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

__all__ = [
    "Array",
    "CaseError",
    "Section",
    "Tables",
    "Variants",
    "key",
    "parse_table",
    "section",
    "variant_section",
]

_NO_VALUE = object()
#: the smallest normal float: a nonzero key must be at least this large in magnitude
_FLOAT_TINY = 2.2250738585072014e-308


class CaseError(ValueError):
    """An invalid case file: the message names the dotted key and the offending value.

    The only exception :func:`load_case` and :func:`parse_case` raise for bad input (a
    ValueError; the CLI turns it into exit status 2). The message is
    ``"<key>: <problem>, got <value repr>"`` (the repr shortened beyond 200 characters),
    or for file-level problems a sentence naming the file (and the line, for text that
    is not TOML or not UTF-8).

    Attributes
    ----------
    key : str or None
        Full dotted key (``"geometry.supply[0].diameter"``), a section name when a check of
        the whole section fails, None for file-level problems.
    problem : str
        The message without the key and the value.
    value : object
        The offending value (None for a missing key).
    """

    def __init__(self, key: str | None, problem: str, value: Any = _NO_VALUE):
        self.key = key
        self.problem = problem
        self.value = None if value is _NO_VALUE else value
        text = problem if key is None else f"{key}: {problem}"
        if value is not _NO_VALUE:
            text += f", got {_shown(value)}"
        super().__init__(text)


def _shown(value, limit: int = 200) -> str:
    """repr of an offending value for a message, shortened beyond ``limit`` characters."""
    try:
        text = repr(value)
    except ValueError:  # an integer of more than sys.get_int_max_str_digits() digits
        if isinstance(value, int):
            text = f"<an integer of about {int(value.bit_length() * 0.30103) + 1} digits>"
        else:
            text = f"<a {type(value).__name__} holding an integer of too many digits to print>"
    if len(text) > limit:
        text = f"{text[: limit - 20]} ... {text[-12:]} ({len(text)} characters)"
    return text


# ---------------------------------------------------------------------------------------------
# value types


@contextmanager
def _rejected_as(k: str, where: Callable[[str], str] | None = None, also: tuple = ()):
    """What a builder rejects among values the schema lets through -> :class:`CaseError` at ``k``.

    The builders' TypeError and ValueError, and arithmetic out of the floating-point range
    (Python's OverflowError, numpy's overflow and invalid operations, raised here instead
    of leaving an inf or NaN in the built object). ``where(message)`` may name a more
    precise key; ``also`` adds exception types.
    """
    try:
        with np.errstate(over="raise", divide="raise", invalid="raise"):
            yield
    except CaseError:
        raise
    except (TypeError, ValueError, ArithmeticError, *also) as err:
        if isinstance(err, ArithmeticError):
            detail = err.args[-1] if err.args else ""
            message = f"values out of the floating-point range ({type(err).__name__}: {detail})"
        else:
            message = str(err)
        raise CaseError(where(message) if where else k, message) from None


def _is_number(v) -> bool:
    # a bool is an int in Python (TOML true is not a number); numpy scalars come from sweeps
    return isinstance(v, int | float | np.integer | np.floating) and not isinstance(
        v, bool | np.bool_
    )


@dataclass(frozen=True)
class Real:
    """A finite real number (TOML float or integer), optionally bounded."""

    min: float | None = None
    max: float | None = None
    min_inclusive: bool = True
    max_inclusive: bool = True
    nonzero: bool = False

    def parse(self, v, k: str) -> float:
        if not _is_number(v):
            raise CaseError(k, f"must be a number{self._range()}", v)
        try:
            x = float(v)
        except OverflowError:  # an integer beyond the floating-point range
            raise CaseError(k, "must be finite (beyond the floating-point range)", v) from None
        if not math.isfinite(x):
            raise CaseError(k, "must be finite", v)
        if self.min is not None and (x < self.min or (x == self.min and not self.min_inclusive)):
            raise CaseError(k, f"out of range: must be{self._range()}", v)
        if self.max is not None and (x > self.max or (x == self.max and not self.max_inclusive)):
            raise CaseError(k, f"out of range: must be{self._range()}", v)
        if self.nonzero and abs(x) < _FLOAT_TINY:  # a subnormal is zero once scaled to SI
            raise CaseError(k, "must be non-zero", v)
        return x

    def _range(self) -> str:
        parts = []
        if self.min is not None:
            parts.append(f"{'>=' if self.min_inclusive else '>'} {self.min:g}")
        if self.max is not None:
            parts.append(f"{'<=' if self.max_inclusive else '<'} {self.max:g}")
        if self.nonzero:
            parts.append("!= 0")
        return (" " + " and ".join(parts)) if parts else ""

    def describe(self) -> str:
        return "float" + self._range()


@dataclass(frozen=True)
class Integer:
    """A TOML integer in [``min``, ``max``] (a float, even 30.0, and a boolean are not integers)."""

    min: int | None = None
    max: int | None = None

    def parse(self, v, k: str) -> int:
        if not isinstance(v, int | np.integer) or isinstance(v, bool):
            raise CaseError(k, f"must be an {self.describe()}", v)
        if (self.min is not None and v < self.min) or (self.max is not None and v > self.max):
            raise CaseError(k, f"out of range: must be an {self.describe()}", v)
        return int(v)

    def describe(self) -> str:
        parts = [f">= {self.min}"] if self.min is not None else []
        parts += [f"<= {self.max:_}".replace("_", " ")] if self.max is not None else []
        return "integer" + (" " + " and ".join(parts) if parts else "")


@dataclass(frozen=True)
class Choice:
    """One string of a fixed set."""

    options: tuple

    def parse(self, v, k: str) -> str:
        if v not in self.options or not isinstance(v, str):
            raise CaseError(k, f"must be one of {', '.join(map(repr, self.options))}", v)
        return v

    def describe(self) -> str:
        return " \\| ".join(f'"{o}"' for o in self.options)


@dataclass(frozen=True)
class Text:
    """A string."""

    def parse(self, v, k: str) -> str:
        if not isinstance(v, str):
            raise CaseError(k, "must be a string", v)
        return v

    def describe(self) -> str:
        return "string"


@dataclass(frozen=True)
class Flag:
    """A TOML boolean."""

    def parse(self, v, k: str) -> bool:
        if not isinstance(v, bool):
            raise CaseError(k, "must be true or false", v)
        return v

    def describe(self) -> str:
        return "boolean"


@dataclass(frozen=True)
class Vector:
    """A fixed-length array of finite numbers."""

    n: int
    nonzero: bool = False

    def parse(self, v, k: str) -> tuple:
        if not isinstance(v, list | tuple) or len(v) != self.n:
            raise CaseError(k, f"must be an array of {self.n} numbers", v)
        out = tuple(Real().parse(x, f"{k}[{i}]") for i, x in enumerate(v))
        if self.nonzero and not any(out):
            raise CaseError(k, "must not be all zeros", v)
        return out

    def describe(self) -> str:
        return f"array of {self.n} floats" + (", not all zero" if self.nonzero else "")


@dataclass(frozen=True)
class Array:
    """An array of any length >= ``min_len`` whose entries are parsed by ``item``."""

    item: Any
    min_len: int = 0
    max_len: int | None = None

    def parse(self, v, k: str) -> tuple:
        if not isinstance(v, list | tuple):
            raise CaseError(k, f"must be {self.describe()}", v)
        if len(v) < self.min_len:
            raise CaseError(k, f"must have at least {self.min_len} entries", v)
        if self.max_len is not None and len(v) > self.max_len:
            raise CaseError(k, f"must have at most {self.max_len} entries", v)
        return tuple(self.item.parse(x, f"{k}[{i}]") for i, x in enumerate(v))

    def describe(self) -> str:
        inner = self.item.describe()
        if self.max_len is not None and self.max_len == self.min_len:
            n = f"{self.min_len} "
        else:
            n = f">= {self.min_len} " if self.min_len else ""
        if inner.startswith("float"):  # "array of floats >= 0 and < 1"
            return f"array of {n}floats{inner[len('float') :]}"
        return f"array of {n}({inner})"


@dataclass(frozen=True)
class Tables:
    """An array of tables (``[[shaft.sections]]`` in TOML), each parsed against ``schema``."""

    schema: Any
    min_len: int = 0

    def parse(self, v, k: str) -> tuple:
        if not isinstance(v, list | tuple):
            raise CaseError(k, "must be an array of tables ([[...]] in TOML)", v)
        if len(v) < self.min_len:
            raise CaseError(k, f"must have at least {self.min_len} entries", v)
        return tuple(parse_table(self.schema, e, f"{k}[{i}]") for i, e in enumerate(v))

    def describe(self) -> str:
        n = f" (at least {self.min_len})" if self.min_len else ""
        return f"array of tables{n}, keys below"


@dataclass(frozen=True)
class StringTable:
    """A table of free-text entries (key -> string)."""

    def parse(self, v, k: str) -> Mapping:
        if not isinstance(v, Mapping):
            raise CaseError(k, "must be a table of strings", v)
        for name, text in v.items():
            if not isinstance(text, str):
                raise CaseError(f"{k}.{name}", "must be a string", text)
        return MappingProxyType(dict(v))

    def describe(self) -> str:
        return "table of strings"


@dataclass(frozen=True)
class Variants:
    """A table (or, with ``many=True``, an array of tables) whose ``tag`` key selects its schema.

    ``options`` maps each tag value to a section dataclass (parsed by :func:`parse_table`).
    """

    tag: str
    options: Mapping
    default: str | None = None
    many: bool = False

    def parse_one(self, v, k: str):
        if not isinstance(v, Mapping):
            raise CaseError(k, "must be a table", v)
        name = v.get(self.tag, self.default)
        if name is None:
            raise CaseError(
                f"{k}.{self.tag}", f"is required: one of {', '.join(map(repr, self.options))}"
            )
        if not isinstance(name, str) or name not in self.options:
            raise CaseError(
                f"{k}.{self.tag}", f"must be one of {', '.join(map(repr, self.options))}", name
            )
        body = {kk: vv for kk, vv in v.items() if kk != self.tag}
        return parse_table(self.options[name], body, k)

    def parse(self, v, k: str):
        if not self.many:
            return self.parse_one(v, k)
        if not isinstance(v, list | tuple):
            raise CaseError(k, "must be an array of tables ([[...]] in TOML)", v)
        return tuple(self.parse_one(e, f"{k}[{i}]") for i, e in enumerate(v))

    def describe(self) -> str:
        kinds = ", ".join(f'"{o}"' for o in self.options)
        return (
            f"array of tables, `{self.tag}` = {kinds}"
            if self.many
            else f"table, `{self.tag}` = {kinds}"
        )


def key(default=MISSING, type=None, unit: str = "-", doc: str = ""):
    """Declare a case-file key as a dataclass field.

    Parameters
    ----------
    default :
        Value when the key is absent; omit for a required key.
    type :
        A value type (:class:`Real`, :class:`Integer`, :class:`Choice`, ...).
    unit : str
        Unit of the value in the file.
    doc : str
        One line for the reference table.
    """
    meta = {"type": type, "unit": unit, "doc": doc}
    if isinstance(default, list | dict):
        raise TypeError("use tuples or None for container defaults")
    return field(default=default, metadata=meta)


def _schema_fields(cls):
    return [f for f in fields(cls) if f.metadata.get("type") is not None]


def _unknown(k: str, name, known) -> CaseError:
    name = str(name)  # a dict given to parse_case may have keys of any type
    close = difflib.get_close_matches(name, list(known), n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    return CaseError(
        f"{k}.{name}" if k else name, f"unknown key (known: {', '.join(known) or 'none'}){hint}"
    )


def parse_table(cls, table, k: str):
    """Validate a TOML table against the section dataclass ``cls`` (fields from :func:`key`).

    Unknown keys, missing required keys and invalid values raise :class:`CaseError`
    naming ``k.<key>``. ``None`` stands for an absent key where the default is None
    (so a resolved dict from :meth:`Case.to_dict` parses back). After the fields,
    the class's ``validate(self, k)`` (if any) checks relations between them and may
    return a resolved copy (e.g. a load given by magnitude and direction as a vector).
    """
    if not isinstance(table, Mapping):
        raise CaseError(k, "must be a table", table)
    spec = {f.name: f for f in _schema_fields(cls)}
    for name in table:
        if name not in spec:
            raise _unknown(k, name, spec)
    values = {}
    for name, f in spec.items():
        kk = f"{k}.{name}"
        v = table.get(name)
        if v is None:
            if f.default is MISSING:
                raise CaseError(
                    kk,
                    f"is required ({f.metadata['type'].describe()}, "
                    f"{f.metadata['unit']}): {f.metadata['doc']}",
                )
            if name in table and f.default is not None:
                raise CaseError(kk, f"must be {f.metadata['type'].describe()}", v)
            values[name] = f.default
        else:
            values[name] = f.metadata["type"].parse(v, kk)
    obj = cls(**values)
    check = getattr(obj, "validate", None)
    if check is not None:
        # validate(k) raises CaseError, or returns a resolved replacement (or None to keep obj)
        obj = check(k) or obj
    return obj


def _to_plain(obj):
    """A section object (or value) -> plain dicts, lists and scalars (JSON and TOML friendly)."""
    if is_dataclass(obj):
        out = {}
        tag = getattr(type(obj), "TAG", None)
        if tag is not None:
            out[tag[0]] = tag[1]
        for f in _schema_fields(type(obj)):
            out[f.name] = _to_plain(getattr(obj, f.name))
        return out
    if isinstance(obj, Mapping):
        return {k: _to_plain(v) for k, v in obj.items()}
    if isinstance(obj, tuple | list):
        return [_to_plain(v) for v in obj]
    return obj


def _cos_sin_deg(angle_deg: float) -> tuple[float, float]:
    """cos and sin of an angle in degrees, exact at multiples of 90 deg."""
    q, r = divmod(angle_deg, 90.0)
    if r == 0.0:
        return [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)][int(q) % 4]
    a = math.radians(angle_deg)
    return math.cos(a), math.sin(a)


POSITIVE = Real(min=0.0, min_inclusive=False)




@dataclass(frozen=True)
class Section:
    """One section of a case kind: how to parse its table and whether it is required.

    ``schema`` (a dataclass) or ``variants`` (a :class:`Variants`) describes its keys
    for :func:`schema_reference`. An optional section is parsed from an empty table
    when absent (its defaults), or with ``absent_is_none`` is None when absent (a
    feature the case switches on by giving the section, like ``[contact]``).
    """

    parse: Callable[[Any, str], Any]
    required: bool = True
    doc: str = ""
    schema: type | None = None
    variants: Variants | None = None
    absent_is_none: bool = False


def section(cls, required: bool = True, *, absent_is_none: bool = False) -> Section:
    """A :class:`Section` for a dataclass schema (parsed by :func:`parse_table`)."""
    return Section(
        parse=lambda table, k: parse_table(cls, table, k),
        required=required and not absent_is_none,
        doc=(cls.__doc__ or "").strip(),
        schema=cls,
        absent_is_none=absent_is_none,
    )


def variant_section(variants: Variants, required: bool = True, doc: str = "") -> Section:
    """A :class:`Section` whose ``variants.tag`` key selects its schema (``[lubricant] model``)."""
    return Section(parse=variants.parse_one, required=required, doc=doc, variants=variants)

