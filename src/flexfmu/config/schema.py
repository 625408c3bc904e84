"""One schema reader for every description file (spacecraft, scenario, stage, batch).

* :class:`Problem`, :class:`ConfigError`, :class:`Collector` - the problems of an input
  (defined in :mod:`flexfmu.problems`, the base every checking layer imports; named here
  as part of the reader's API);
* :class:`Table` - reads one TOML table into the fields of a frozen dataclass: the
  allowed keys and the defaults are the dataclass fields' (only aliases are explicit,
  as field metadata), unknown keys are reported with a "did you mean", wrong types
  with what was expected, and every problem is collected with file and key path;
* :func:`read_toml` - a TOML file as a dict (missing file, encoding and syntax
  problems as ConfigError naming the file);
* :class:`Builtins` - the built-in descriptions of a kind (``src/flexfmu/data``);
* :func:`override_items`, :func:`parse_value` - the overrides (``--set NAME=VALUE``)
  common to every kind of file.

Field metadata understood by the reader (all optional)::

    from_length: float = field(metadata={"key": "from"})          # TOML key differs
    step: float = field(metadata={"table": "experiment"})          # read from a sub-table
    file: str = field(default=None, metadata={"toml": False})      # not a TOML key

Pure Python (no dependency): it runs inside an FMU's embedded copy of the package.
"""
from __future__ import annotations

import dataclasses
import math
import numbers
import re
import sys
import typing
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Optional, Union

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

from ..problems import Collector, ConfigError, Problem

__all__ = [
    "Problem", "ConfigError", "Collector", "Table", "construct", "BadValue", "Reported", "FROM_FIELD", "SAME", "Builtins",
    "read_toml", "parse_toml",
    "parse_value", "override_text", "override_items", "dotted",
    "describe", "did_you_mean", "label", "join", "table_keys", "toml_key", "field_default", "REQUIRED",
    "number", "integer", "boolean", "string", "numbers_", "vector", "choice", "any_value", "is_real",
]


# ---------------------------------------------------------------------------
# messages

def describe(v: Any) -> str:
    """A value as a message shows it: ``string 'x'``, ``number 3``, ``boolean true``, ``a table``."""
    if isinstance(v, bool):
        return f"boolean {str(v).lower()}"
    if isinstance(v, str):
        return f"string {v!r}"
    if isinstance(v, numbers.Number):
        return f"number {v!r}"
    if isinstance(v, (list, tuple)):
        return f"array {list(v)!r}"
    if isinstance(v, Mapping):
        return "a table"
    return f"{type(v).__name__} {v!r}"


def did_you_mean(name: str, known: Iterable[str], n: int = 3) -> str:
    """`` (did you mean 'x'?)`` for the closest known names, ``''`` if none is close."""
    import difflib  # lazy: only a misspelt name's message needs it (flexfmu simulate's start-up)

    known = [str(k) for k in known]
    close = difflib.get_close_matches(name, known, n=n, cutoff=0.6)
    if not close:
        low = {k.lower(): k for k in known}
        close = [low[name.lower()]] if name.lower() in low else []
    return f" (did you mean {' or '.join(repr(c) for c in close)}?)" if close else ""


def label(section: str, i: int, raw: Any) -> str:
    """``members[1] (B2)``: an entry of an array of tables, by index and name."""
    name = raw.get("name") if isinstance(raw, Mapping) else None
    return f"{section}[{i}] ({name})" if isinstance(name, str) and name else f"{section}[{i}]"


def join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


# ---------------------------------------------------------------------------
# typed values: a converter takes the TOML value and returns the field's value, or
# raises BadValue saying what was expected

class BadValue(Exception):
    """A value of the wrong type or range (the message says what was expected)."""


class Reported(Exception):
    """A nested table's problems were already recorded in the collector (the key is bad)."""


Conv = Callable[[Any], Any]


def is_real(v: Any, *, finite: bool = False) -> bool:
    """Whether ``v`` is a real number: a :class:`numbers.Real` (int, float, numpy integer and
    floating scalars, ``fractions.Fraction``) that is not a boolean (``true`` is no number in a
    description file; numpy's ``bool_`` is no ``numbers.Real``).  Not a string, an array or a
    ``decimal.Decimal``.  ``finite``: also not nan or +-inf, and convertible to a float (an int
    beyond the float range, e.g. ``10**400`` - tomllib reads integers of any size - is not).
    The one such check of the package (issue 15): every reader and checker calls it."""
    if not isinstance(v, numbers.Real) or isinstance(v, bool):
        return False
    if not finite:
        return True
    try:
        return math.isfinite(v)
    except OverflowError:       # an int too large for a float
        return False


def number(*, positive: bool = False, non_negative: bool = False, allow_inf: bool = False) -> Conv:
    """A finite real (``allow_inf``: +inf too) -> float, optionally > 0 or >= 0."""
    def conv(v):
        if not is_real(v):
            raise BadValue(f"must be a number, got {describe(v)}")
        if isinstance(v, numbers.Integral) and not is_real(v, finite=True):     # float(v) would overflow
            raise BadValue(f"must be a finite number (|x| < 1.8e308), got an integer of {len(str(abs(int(v))))} digits")
        x = float(v)
        if math.isnan(x) or (math.isinf(x) and not (allow_inf and x > 0)):
            raise BadValue(f"must be a finite number, got {v!r}")
        if positive and not x > 0:
            raise BadValue(f"must be > 0, got {v!r}")
        if non_negative and not x >= 0:
            raise BadValue(f"must be >= 0, got {v!r}")
        return x
    return conv


def integer(minimum: Optional[int] = None, maximum: Optional[int] = None) -> Conv:
    """An integer (not a boolean), optionally in ``minimum..maximum``."""
    if minimum is not None and maximum is not None:
        what = f"an integer in {minimum}..{maximum}"
    elif minimum is not None:
        what = f"an integer >= {minimum}"
    else:
        what = "an integer"

    def conv(v):
        if not isinstance(v, numbers.Integral) or isinstance(v, bool):
            raise BadValue(f"must be {what}, got {describe(v)}")
        if (minimum is not None and v < minimum) or (maximum is not None and v > maximum):
            raise BadValue(f"must be {what}, got {v!r}")
        return int(v)
    return conv


def boolean(v):
    if not isinstance(v, bool):
        raise BadValue(f"must be true or false, got {describe(v)}")
    return v


def string(nonempty: bool = False) -> Conv:
    def conv(v):
        if not isinstance(v, str):
            raise BadValue(f"must be a {'non-empty ' if nonempty else ''}string, got {describe(v)}")
        if nonempty and not v.strip():
            raise BadValue(f"must be a non-empty string, got {v!r}")
        return v
    return conv


def choice(options: Iterable[str]) -> Conv:
    """One of ``options`` (strings), with a did-you-mean."""
    options = tuple(options)

    def conv(v):
        if not isinstance(v, str) or v not in options:
            near = did_you_mean(v, options) if isinstance(v, str) else ""
            raise BadValue(f"must be one of {', '.join(options)}, got {v!r}{near}")
        return v
    return conv


def numbers_(v):
    """An array of finite numbers -> tuple of floats."""
    if not isinstance(v, (list, tuple)) or not all(is_real(x, finite=True) for x in v):
        raise BadValue(f"must be an array of finite numbers, got {describe(v)}")
    return tuple(float(x) for x in v)


def vector(n: int, what: str = "", *, nonzero: bool = False) -> Conv:
    """An array of ``n`` finite numbers -> tuple of floats (``nonzero``: not all 0)."""
    def conv(v):
        if not isinstance(v, (list, tuple)) or len(v) != n or not all(is_real(x, finite=True) for x in v):
            raise BadValue(f"must be an array of {n} finite numbers{' ' + what if what else ''}, got {describe(v)}")
        out = tuple(float(x) for x in v)
        if nonzero and not any(out):
            raise BadValue("must not be zero")
        return out
    return conv


def any_value(v):
    return v


_SIMPLE: dict = {float: number(), int: integer(), bool: boolean, str: string()}


def _converter_for(tp: Any) -> Optional[Conv]:
    """The converter of a field annotation: float, int, bool, str, Optional[...] of these,
    tuple[float, ...] and tuple[float, float, float]; None for others (give one)."""
    if tp in _SIMPLE:
        return _SIMPLE[tp]
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is Union and type(None) in args:
        rest = [a for a in args if a is not type(None)]
        return _converter_for(rest[0]) if len(rest) == 1 else None
    if origin is tuple and args and all(a is float for a in args if a is not Ellipsis):
        return numbers_ if Ellipsis in args else vector(len(args))
    return None


# ---------------------------------------------------------------------------
# keys and defaults from dataclass fields

def toml_key(f: dataclasses.Field) -> str:
    """The TOML key of a field: its name unless the metadata gives an alias ``key``."""
    return f.metadata.get("key", f.name)


def _schema_fields(cls: type, table: str = "", exclude: Iterable[str] = ()) -> list[dataclasses.Field]:
    exclude = set(exclude)
    return [f for f in dataclasses.fields(cls)
            if f.init and f.metadata.get("toml", True) and f.metadata.get("table", "") == table
            and f.name not in exclude and toml_key(f) not in exclude]


def table_keys(cls: type, table: str = "", exclude: Iterable[str] = (), extra: Iterable[str] = ()) -> tuple:
    """The allowed keys of (sub-)``table`` of ``cls``'s TOML form, in field order: the keys of
    its fields, the sub-tables named by other fields' ``table`` metadata, then ``extra``."""
    exclude = set(exclude)
    keys: list[str] = []
    for f in dataclasses.fields(cls):
        if not f.init or not f.metadata.get("toml", True) or f.name in exclude or toml_key(f) in exclude:
            continue
        t = f.metadata.get("table", "")
        if t == table:
            keys.append(toml_key(f))
        elif t.startswith(table + "." if table else "") and t:
            sub = t[len(table) + 1:] if table else t
            keys.append(sub.split(".")[0])
    keys += [k for k in extra]
    return tuple(dict.fromkeys(keys))


REQUIRED = dataclasses.MISSING


def field_default(f: dataclasses.Field) -> Any:
    """The default of a field (a fresh one from its factory), or REQUIRED."""
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
        return f.default_factory()                     # type: ignore[misc]
    return REQUIRED


_HINTS: dict = {}


def _hints(cls: type) -> dict:
    if cls not in _HINTS:
        try:
            _HINTS[cls] = typing.get_type_hints(cls)
        except Exception:            # an annotation naming a type not importable here: give convs
            _HINTS[cls] = {}
    return _HINTS[cls]


FROM_FIELD = object()     # Table.get's default: the field's default (required if it has none)
SAME = object()           # Table.get's stand-in: the default


class Table:
    """A TOML table being read into (some of) the fields of dataclass ``cls``.

    Unknown keys are reported at construction (with a did-you-mean and the allowed
    keys); :meth:`get` reads one key typed by the field's annotation (or ``conv``),
    defaulting to the field's default; a bad value is reported at ``file: path.key``
    and the key remembered in ``bad`` (so checks that depend on it are skipped).
    ``table`` selects the fields of a sub-table (metadata ``table``), ``exclude``
    leaves fields out, ``extra`` allows keys that are no field (read with ``conv``).
    A value that is not a table is reported at ``path`` (``what`` says what it should
    be) and reads as an empty table with ``ok`` false.  An unknown key is reported as
    ``unknown {noun} 'k'{context}`` (e.g. noun "block", context " in a range")."""

    def __init__(self, col: Collector, data: Any, path: str, cls: Optional[type] = None, *,
                 table: str = "", exclude: Iterable[str] = (), extra: Iterable[str] = (),
                 keys: Optional[Iterable[str]] = None, what: str = "a table", noun: str = "key",
                 context: str = ""):
        self.col, self.path, self.cls = col, path, cls
        self.bad: set[str] = set()
        self.fields = {toml_key(f): f for f in _schema_fields(cls, table, exclude)} if cls else {}
        if keys is not None:
            self.allowed = tuple(keys)
        else:
            self.allowed = (table_keys(cls, table, exclude, extra) if cls else tuple(extra))
        self.ok = isinstance(data, Mapping)
        if not self.ok:
            col.add(path, f"must be {what}, got {describe(data)}")
            data = {}
        self.data: Mapping = data
        for k in data:
            if k not in self.allowed:
                col.add(join(path, str(k)), f"unknown {noun} {k!r}{context}{did_you_mean(str(k), self.allowed)}; "
                        f"allowed {noun}s: {', '.join(self.allowed)}")

    def key(self, k: str) -> str:
        return join(self.path, k)

    def has(self, k: str) -> bool:
        return self.data.get(k) is not None

    def unknown(self) -> list[str]:
        return [k for k in self.data if k not in self.allowed]

    def default(self, k: str) -> Any:
        f = self.fields.get(k)
        return field_default(f) if f is not None else REQUIRED

    def get(self, k: str, conv: Optional[Conv] = None, default: Any = FROM_FIELD, sub: Any = SAME,
            missing: str = "missing required value") -> Any:
        """The value of key ``k`` converted by ``conv`` (default: by the field's type);
        ``default`` if absent (default: the field's default; REQUIRED: a problem
        ``missing``).  On a problem, returns ``sub`` (default: the default, else None), a
        stand-in so that reading goes on.  ``conv`` may raise BadValue, ConfigError (a
        nested table's problems, reported under ``k``) or Reported (already recorded)."""
        if default is FROM_FIELD:
            default = self.default(k)
        stand_in = (None if default is REQUIRED else default) if sub is SAME else sub
        if not self.has(k):
            if default is REQUIRED:
                self.col.add(self.key(k), missing)
                self.bad.add(k)
                return stand_in
            return default
        if conv is None:
            conv = self._conv(k)
        n0 = len(self.col)
        try:
            value = conv(self.data[k])
        except BadValue as e:
            self.col.add(self.key(k), str(e))
        except ConfigError as e:                  # a nested table's problems, under this key
            self.col.extend(e, self.key(k))
        except Reported:
            pass
        else:
            if len(self.col) == n0:
                return value
        self.bad.add(k)
        return stand_in

    def _conv(self, k: str) -> Conv:
        f = self.fields.get(k)
        conv = _converter_for(_hints(self.cls).get(f.name)) if f is not None else None
        if conv is None:
            raise TypeError(f"{self.cls.__name__ if self.cls else 'table'}.{k}: no converter for its type; "
                            "pass conv=")
        return conv

    def read(self, **convs: Conv) -> dict:
        """``{field name: value}`` of every field of this table (``convs`` by TOML key)."""
        return {f.name: self.get(k, convs.get(k)) for k, f in self.fields.items()}

    def build(self, kwargs: dict, cls: Optional[type] = None, skip: Iterable[str] = ()) -> Any:
        """``cls(**kwargs)`` (default the table's dataclass) by :func:`construct`, skipping the
        problems of the keys already reported (``bad``, ``skip``)."""
        return construct(self.col, cls or self.cls, self.path, kwargs, set(skip) | self.bad)

    def array(self, k: str) -> list:
        """The entries of array of tables ``k`` (``[]`` if absent or not an array: reported)."""
        v = self.data.get(k)
        if v is None:
            return []
        if not isinstance(v, (list, tuple)):
            self.col.add(self.key(k), f"must be an array of tables ([[{join(self.path, k)}]]), got {describe(v)}")
            self.bad.add(k)
            return []
        return list(v)


def construct(col: Collector, cls: type, path: str, kwargs: dict, skip: Iterable[str] = ()) -> Any:
    """``cls(**kwargs)``: its problems (keyed by field; reported at the field's TOML key) are
    recorded under ``path``, except those about keys in ``skip`` (already reported, a
    stand-in was used).  Returns None if construction failed or any stand-in was used."""
    skip = set(skip)
    alias = {f.name: toml_key(f) for f in dataclasses.fields(cls)}
    try:
        obj = cls(**kwargs)
    except ConfigError as e:
        fixed = []
        for p in e.problems:
            head, dot, rest = p.key.partition(".")
            fixed.append(Problem(alias.get(head, head) + dot + rest, p.message, p.file))
        col.extend(fixed, path, skip)
        return None
    return None if skip else obj


# ---------------------------------------------------------------------------
# files

def parse_toml(text: str, file: Optional[str]) -> dict:
    """``text`` as TOML; a syntax error is a ConfigError at ``file``, key ``line N``."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        line = getattr(e, "lineno", None)
        if line is None:
            m = re.search(r"line (\d+)", str(e))
            line = int(m.group(1)) if m else None
        raise ConfigError(Problem(f"line {line}" if line is not None else "", f"TOML syntax error: {e}",
                                  file)) from None


def read_toml(path: Union[str, Path], kind: str) -> dict:
    """The TOML file ``path`` (a ``kind`` file: "scenario", "stage", ...) as a dict; a
    missing or unreadable file or a syntax error is a ConfigError naming the file."""
    path = Path(path)
    file = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(Problem("", f"no {kind} file {file!r} (file not found)", file)) from None
    except IsADirectoryError:
        raise ConfigError(Problem("", f"is a directory, not a {kind} TOML file: {path}", file)) from None
    except UnicodeDecodeError as e:
        raise ConfigError(Problem("", f"not a UTF-8 text file: {e}", file)) from None
    except OSError as e:
        raise ConfigError(Problem("", f"cannot read {path}: {e.strerror or e}", file)) from None
    return parse_toml(text, file)


def dotted(table: Mapping, leaf: Optional[Callable[[Mapping], bool]] = None) -> tuple[dict, list]:
    """``({dotted name: value}, names given twice)`` of a table keyed by dotted names: TOML
    reads an unquoted dotted key (``B1.deploy_duration = 5``) as nested tables, which are
    joined back into ``"B1.deploy_duration"``; ``leaf(table)`` says whether a nested table
    is a value itself (a range, a distribution).  A name given twice (once quoted, once as
    a dotted key) keeps its first value and is listed, for the reader to report."""
    out: dict = {}
    twice: list = []

    def walk(t: Mapping, prefix: str) -> None:
        for k, v in t.items():
            name = f"{prefix}{k}"
            if isinstance(v, Mapping) and not (leaf is not None and leaf(v)):
                walk(v, name + ".")
            elif name in out:
                twice.append(name)
            else:
                out[name] = v
    walk(table, "")
    return out, twice


# ---------------------------------------------------------------------------
# overrides (``--set NAME=VALUE``): the same grammar for every kind of file

def parse_value(text: str) -> Any:
    """Parse a command-line value: ``true``/``false`` -> bool, ``none`` -> None
    (the key's default), integers, floats (``1e-3``), TOML arrays
    (``[1, 0, 0]``), quoted strings, else the string itself."""
    if not isinstance(text, str):
        return text
    t = text.strip()
    low = t.lower()
    if low == "true":
        return True
    if low == "false":
        return False
    if low in ("none", "null"):
        return None
    try:
        return int(t)
    except ValueError:
        pass
    try:
        return float(t)
    except ValueError:
        pass
    if t.startswith("[") or (len(t) >= 2 and t[0] == t[-1] and t[0] in "\"'"):
        try:
            return tomllib.loads(f"v = {t}")["v"]
        except tomllib.TOMLDecodeError:
            pass
    return t


def override_text(name: Any, value: Any, typed: bool = False) -> str:
    """An override as typed: ``NAME=VALUE`` (a string value verbatim unless ``typed``, others by repr)."""
    return f"{name}={value if isinstance(value, str) and not typed else repr(value)}"


def override_items(overrides: Any, file: Optional[str], problems: list, typed: bool = False):
    """The well-formed overrides of ``overrides`` (a mapping or a sequence of (name, value)
    pairs) as ``(name, value, shown)``: the name stripped, the value parsed from text
    (:func:`parse_value`) unless ``typed`` (a tuple as a list), ``shown`` the override as
    typed.  Each malformed one (not a pair, a name that is no string or empty, an empty
    value, a name given twice) is appended to ``problems``, keyed ``override NAME=VALUE``."""
    items = list(overrides.items()) if isinstance(overrides, Mapping) else list(overrides)
    first: dict = {}
    for item in items:
        if not (isinstance(item, (tuple, list)) and len(item) == 2):
            problems.append(Problem("override", f"must be a (name, value) pair, got {item!r}", file))
            continue
        name, value = item
        shown = override_text(name, value, typed)
        key = f"override {shown}"
        if not isinstance(name, str):
            problems.append(Problem(key, f"an override name must be a string, got {describe(name)}", file))
            continue
        name = name.strip()
        if not name:
            problems.append(Problem(key, "empty name (expected NAME=VALUE)", file))
            continue
        if isinstance(value, str) and not value.strip() and not typed:
            problems.append(Problem(key, f"empty value for {name!r} (give a value, or none for the key's default)",
                                    file))
            continue
        if name in first:
            problems.append(Problem(key, f"{name!r} is given twice (also {first[name]}); give each name once", file))
            continue
        first[name] = shown
        value = parse_value(value) if isinstance(value, str) and not typed else value
        yield name, list(value) if isinstance(value, tuple) else value, shown


def package_data() -> Path:
    """The package's data folder, src/flexfmu/data: what ``importlib.resources.files("flexfmu")
    .joinpath("data")`` gives for a package on the file system (flexfmu, with its compiled core,
    is never imported from a zip), without importing importlib.resources and its readers
    (zipfile, tempfile: ~5 ms of every process)."""
    return Path(__file__).parent.parent / "data"


class Builtins:
    """The built-in descriptions of one ``kind`` (``src/flexfmu/data/<folder>/<name>.toml``):
    their names, paths, and :meth:`resolve` of a name or a file path."""

    def __init__(self, kind: str, *folder: str, plural: Optional[str] = None,
                 root: Optional[Callable[[], Any]] = None):
        self.kind, self.folder = kind, folder
        self.plural = plural or f"{kind}s"
        self.root = root          # the data folder, looked up at each use (default flexfmu/data)

    def _dir(self):
        d = self.root() if self.root is not None else package_data()
        for part in self.folder:
            d = d.joinpath(part)
        return d

    def names(self) -> list[str]:
        try:
            entries = list(self._dir().iterdir())
        except (FileNotFoundError, NotADirectoryError):
            return []
        return sorted(e.name[:-5] for e in entries if e.name.endswith(".toml") and e.is_file())

    def _listing(self) -> str:
        names = self.names()
        return f"built-in {self.plural}: {', '.join(names) if names else '(none installed)'}"

    def path(self, name: str) -> Path:
        """Path of built-in ``name``; ConfigError if there is none."""
        if name not in self.names():
            raise ConfigError(Problem("", f"unknown built-in {self.kind} {name!r}{did_you_mean(name, self.names())}; "
                                          f"{self._listing()}"))
        return Path(str(self._dir().joinpath(f"{name}.toml")))

    def text(self, name: str) -> str:
        return self._dir().joinpath(f"{name}.toml").read_text(encoding="utf-8")

    @staticmethod
    def looks_like_path(source: str) -> bool:
        return (source.endswith(".toml") or "/" in source or "\\" in source or source.startswith(".")
                or Path(source).exists())

    def resolve(self, source: Union[str, Path]) -> Path:
        """The path of a built-in name or of a file path; ConfigError for a string that is
        neither a built-in name nor looks like a path."""
        if isinstance(source, str) and source in self.names():
            return self.path(source)
        s = str(source)
        if isinstance(source, str) and not self.looks_like_path(s):
            raise ConfigError(Problem("", f"unknown built-in {self.kind} {s!r} (and no file of that name)"
                                          f"{did_you_mean(s, self.names())}; {self._listing()}"))
        return Path(s)
