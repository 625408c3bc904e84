"""Parser of the study's reported results (../shared/reference/study-results.md).

The file has level-2 sections; each case is a row of a two-column markdown table
(``| case | reported |``), the finite-element results and the summary claims are bullets.
:func:`parse` returns one :class:`Cell` per table row or bullet, :func:`numbers` the numbers
of a text, and :func:`uncovered` the numbers of a cell that no quote of the report covers.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

# a number not glued to a name (B2, eps4x, MB-1, X_c): digits with optional decimals and exponent
_NUMBER = re.compile(r"(?<![\w.\-−])[−-]?\d+(?:\.\d+)?(?:e[−-]?\d+)?(?![\w.])")
_CASE = re.compile(r"^([AB]\d)\b")


class StudyResultsError(ValueError):
    """A study-results file that does not have the expected shape (names the file and line)."""


@dataclass(frozen=True)
class Cell:
    """One reported item: ``kind`` "case" (a table row), "bullet" (a result bullet), "summary"
    (a summary claim) or "requirements"; ``case`` the case id (A1..B8), "FE", "summary" or
    "requirements"; ``text`` the reported text; ``line`` its line number in the file."""

    kind: str
    section: str
    case: str
    text: str
    line: int


def numbers(text: str) -> list[str]:
    """The numbers in ``text`` as written (the Unicode minus made '-')."""
    return [m.group(0).replace("−", "-") for m in _NUMBER.finditer(text)]


def normalise(text: str) -> str:
    """``text`` with runs of white space made one space (quotes are compared this way)."""
    return " ".join(text.split())


def parse(path) -> list[Cell]:
    """Every reported item of the file at ``path``; StudyResultsError names file and line of a
    table row that does not have two cells or of a file with no case rows."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as e:
        raise StudyResultsError(f"{path}: cannot read it: {e.strerror or e}") from None
    cells: list[Cell] = []
    section, in_summary, bullet, bullet_line, bullet_kind = "", False, None, 0, ""

    def flush():
        nonlocal bullet
        if bullet is not None:
            kind = bullet_kind or ("summary" if in_summary else "bullet")
            case = {"requirements": "requirements", "summary": "summary"}.get(
                kind, "FE" if section.lower().startswith("finite") else section)
            cells.append(Cell(kind, section, case, normalise(bullet), bullet_line))
        bullet = None

    for i, raw in enumerate(lines, 1):
        line = raw.strip()
        if line.startswith("## "):
            flush()
            section, in_summary = line[3:].strip(), False
            continue
        if line.lower().startswith("summary claims"):
            flush()
            in_summary = True
            continue
        if line.startswith("- ") or line.startswith("Requirements:"):
            flush()
            bullet, bullet_line = (line[2:] if line.startswith("- ") else line), i
            bullet_kind = "requirements" if line.startswith("Requirements:") else ""
            continue
        if bullet is not None and line and not line.startswith("|"):
            bullet += " " + line                  # a bullet's continuation line
            continue
        flush()
        if line.startswith("|"):
            parts = [p.strip() for p in line.strip("|").split("|")]
            if set("".join(parts)) <= set("-: "):
                continue                          # the separator row
            if len(parts) != 2:
                raise StudyResultsError(f"{path}:{i}: a results table row needs 2 cells (case | reported), "
                                        f"got {len(parts)}: {line[:60]!r}")
            if parts[0].lower() == "case":
                continue                          # the header row
            m = _CASE.match(parts[0])
            if not m:
                raise StudyResultsError(f"{path}:{i}: case cell {parts[0]!r} does not start with a case id "
                                        "such as A1 or B7")
            cells.append(Cell("case", section, m.group(1), normalise(parts[1]), i))
    flush()
    if not any(c.kind == "case" for c in cells):
        raise StudyResultsError(f"{path}: no case rows (| A1 ... | ... |) found")
    return cells


def uncovered(cell: Cell, quotes: list[str]) -> list[str]:
    """Numbers of ``cell`` that appear in none of ``quotes`` (the quotes of the report's rows for
    that cell).  A quote that is not a part of the cell's text raises StudyResultsError."""
    have: list[str] = []
    for q in quotes:
        if normalise(q) not in cell.text:
            raise StudyResultsError(f"line {cell.line} ({cell.case}): quote {q!r} is not in the reported text "
                                    f"{cell.text!r}")
        have += numbers(q)
    missing = list(numbers(cell.text))
    for x in have:
        if x in missing:
            missing.remove(x)
    return missing
