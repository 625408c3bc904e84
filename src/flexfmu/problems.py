"""Problems with an input, reported together: :class:`Problem` (file, dotted key path,
what), :class:`ConfigError` (every problem of an input, raised at once) and
:class:`Collector` (accumulates problems before raising).

The base of every layer that checks input: the description readers (:mod:`flexfmu.config`,
with the table reader of :mod:`flexfmu.config.schema`), the loads, the FE stages, the
controller, the output folders.  Pure Python, no flexfmu import: it runs inside an FMU's
embedded copy of the package.
"""
from __future__ import annotations

import dataclasses
from typing import Any, Iterable, Optional, Union

__all__ = ["Problem", "ConfigError", "Collector"]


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
