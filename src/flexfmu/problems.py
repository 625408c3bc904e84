"""Problems with an input, reported together: :class:`Problem` (file, dotted key path,
what), :class:`ConfigError` (every problem of an input, raised at once) and
:class:`Collector` (accumulates problems before raising); for the finite-element
objects of :mod:`flexfmu.fem`, :class:`FEMError` (a ConfigError keyed by the object's
fields) and :class:`Problems` (its collector, with the checks of numbers).

The base of every layer that checks input: the description readers (:mod:`flexfmu.config`,
with the table reader of :mod:`flexfmu.config.schema`), the loads, the FE stages, the
controller, the output folders.  Pure Python, no flexfmu import: it runs inside an FMU's
embedded copy of the package.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any, Iterable, Optional, Union

__all__ = ["Problem", "ConfigError", "Collector", "FEMError", "Problems"]


@dataclasses.dataclass(frozen=True)
class Problem:
    """One problem in a description: where (``file``, dotted ``key`` path) and what."""

    key: str
    message: str
    file: Optional[str] = None

    def located(self, prefix: str = "", file: Optional[str] = None) -> "Problem":
        key = f"{prefix}.{self.key}" if prefix and self.key else (prefix or self.key)
        return Problem(key, self.message, file if file is not None else self.file)

    def __str__(self) -> str:
        where = f"{self.file}: " if self.file else ""
        key = f"{self.key}: " if self.key else ""
        return f"{where}{key}{self.message}"


def _owner_text(owner: Any) -> Optional[str]:
    """Where a problem of the Python API lies: ``Member(name='B1', ...)`` for a dataclass
    being constructed (its problems are keyed by field), or the text given."""
    if owner is None or isinstance(owner, str):
        return owner
    cls = owner if isinstance(owner, type) else type(owner)
    name = getattr(owner, "name", None) if not isinstance(owner, type) else None
    args = f"name={name!r}, ..." if isinstance(name, str) else "..."
    return f"{cls.__name__}({args}) (keys are its fields)"


def _heading(problems: list[Problem], where: Optional[str]) -> str:
    n = len(problems)
    count = f"{n} problem{'s' if n != 1 else ''}"
    files = list(dict.fromkeys(p.file for p in problems if p.file))
    if files:
        return f"{count} in {', '.join(files)}:"
    if where:
        return f"{count} in {where}:"
    return f"{count}:"


class ConfigError(ValueError):
    """A description is invalid; ``problems`` lists every problem found.

    The heading names where: the file(s) of the problems, else ``where`` (for a
    description built in Python: the dataclass, whose fields are the keys)."""

    where: Optional[str] = None       # (a subclass may set problems itself, without __init__)

    def __init__(self, problems: Union[list[Problem], Problem, str], where: Any = None):
        if isinstance(problems, str):
            problems = [Problem("", problems)]
        elif isinstance(problems, Problem):
            problems = [problems]
        self.problems: list[Problem] = list(problems)
        self.where: Optional[str] = _owner_text(where)
        super().__init__("\n  ".join([_heading(self.problems, self.where)] + [str(p) for p in self.problems]))

    def located(self, prefix: str = "", file: Optional[str] = None) -> "ConfigError":
        return ConfigError([p.located(prefix, file) for p in self.problems], None if (file or prefix) else self.where)


class Collector:
    """Accumulates problems (each with ``file``); ``raise_if_any`` raises one ConfigError
    with all of them.  ``owner`` (a dataclass instance being validated, or a text) names
    where the problems lie when there is no file (the Python API)."""

    def __init__(self, owner: Any = None, file: Optional[str] = None) -> None:
        self.problems: list[Problem] = []
        self.owner = owner
        self.file = file

    def __len__(self) -> int:
        return len(self.problems)

    def add(self, key: str, message: str) -> None:
        self.problems.append(Problem(key, message, self.file))

    def check(self, ok: bool, key: str, message: str) -> bool:
        if not ok:
            self.add(key, message)
        return ok

    def extend(self, err: Union[ConfigError, Iterable[Problem]], prefix: str = "",
               skip: Iterable[str] = ()) -> None:
        """The problems of ``err`` under ``prefix`` (in this file unless they name one);
        those whose first key part is in ``skip`` are left out (caused by a stand-in for a
        value already reported)."""
        skip = frozenset(skip)
        for p in (err.problems if isinstance(err, ConfigError) else err):
            if skip and p.key.split(".")[0] in skip:
                continue
            q = p.located(prefix)
            self.problems.append(q if q.file or not self.file else Problem(q.key, q.message, self.file))

    def error(self, cls: type = ConfigError) -> ConfigError:
        return cls(self.problems, None if self.file else self.owner)

    def raise_if_any(self, cls: type = ConfigError) -> None:
        if self.problems:
            raise self.error(cls)


class FEMError(ConfigError):
    """Invalid finite-element input (:mod:`flexfmu.fem`): ``owner`` names the object or
    function that validated it (``"BeamSection"``, ``"lumped_modes"``), ``problems`` one
    Problem per bad field (its key the field's name, no file: the FE objects are built in
    Python; a stage file's reader adds its file and key path, Collector.extend).  The
    message is ``owner: field: what; field: what``."""

    def __init__(self, owner: str, problems: Iterable[Union[Problem, tuple[str, str]]]):
        """``problems``: Problems or ``(field, message)`` pairs."""
        self.owner = owner
        self.problems = [p if isinstance(p, Problem) else Problem(str(p[0]), str(p[1])) for p in problems]
        self.where = owner
        ValueError.__init__(self, f"{owner}: " + "; ".join(f"{p.key}: {p.message}" for p in self.problems))

    def __reduce__(self):
        # rebuilt from owner and problems (the default would call FEMError(message))
        return type(self), (self.owner, self.problems)

    @property
    def fields(self) -> tuple[str, ...]:
        """Names of the offending fields, in the order they were found."""
        return tuple(p.key for p in self.problems)


class Problems(Collector):
    """The problems of one finite-element object being validated, keyed by field; one
    FEMError with all of them::

        p = Problems("BeamSection")
        p.positive("EA", self.EA)
        p.raise_if_any()
    """

    def __init__(self, owner: str) -> None:
        super().__init__(owner)

    @property
    def items(self) -> list[tuple[str, str]]:
        """The ``(field, message)`` pairs so far."""
        return [(p.key, p.message) for p in self.problems]

    def number(self, name: str, value: object) -> Optional[float]:
        """``value`` as a float, or None with a problem recorded (not a real number, NaN)."""
        if isinstance(value, bool):
            self.add(name, f"must be a real number, got {value!r}")
            return None
        try:
            x = float(value)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            self.add(name, f"must be a real number, got {value!r}")
            return None
        if math.isnan(x):
            self.add(name, "must not be NaN")
            return None
        return x

    def positive(self, name: str, value: object, *, allow_inf: bool = False) -> None:
        """A finite number > 0 (``allow_inf``: +inf too, a rigid limit)."""
        x = self.number(name, value)
        if x is None:
            return
        if math.isinf(x) and not (allow_inf and x > 0):
            self.add(name, f"must be finite, got {x!r}")
        elif x <= 0.0:
            self.add(name, f"must be > 0, got {x!r}")

    def non_negative(self, name: str, value: object) -> None:
        """A finite number >= 0."""
        x = self.number(name, value)
        if x is None:
            return
        if math.isinf(x):
            self.add(name, f"must be finite, got {x!r}")
        elif x < 0.0:
            self.add(name, f"must be >= 0, got {x!r}")

    def error(self, cls: type = FEMError) -> FEMError:
        return cls(self.owner, self.problems)

    def raise_if_any(self, cls: type = FEMError) -> None:
        if self.problems:
            raise self.error(cls)
