"""Regenerate the variable tables of ``docs/fmus.md`` and the variable lists of
``README.md`` from the modelDescription.xml of freshly built FMUs.

    python -m flexfmu.fmi.docgen [docs/fmus.md [README.md]]

Replaces the text between ``<!-- BEGIN GENERATED VARIABLES -->`` and
``<!-- END GENERATED VARIABLES -->`` with one table per FMU (``sfu``, ``orbit``,
``controller``; ``pmc`` is listed by ``flexfmu inspect fmus/pmc.fmu``).
"""
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from .build import build_controller_fmu, build_orbit_fmu, build_spacecraft_fmu

BEGIN = "<!-- BEGIN GENERATED VARIABLES -->"
END = "<!-- END GENERATED VARIABLES -->"


def variable_rows(md) -> list[tuple]:
    """(name, causality, variability, type, start, unit, description) of each variable of
    fmpy's ModelDescription ``md``, as text."""
    rows = []
    for v in md.modelVariables:
        start = "" if v.start is None else str(v.start)
        rows.append((v.name, v.causality, v.variability, v.type, start, v.unit or "", v.description or ""))
    return rows


def markdown_table(md) -> str:
    """The variables of ``md`` as a Markdown table (docs/fmus.md, ``flexfmu inspect --markdown``)."""
    head = "| name | causality | variability | type | start | unit | description |\n|---|---|---|---|---|---|---|\n"
    return head + "".join("| " + " | ".join(f"`{c}`" if i == 0 else c.replace("|", "\\|") for i, c in enumerate(r))
                          + " |\n" for r in variable_rows(md))


def tables(fmu_paths) -> str:
    from fmpy import read_model_description

    parts = []
    for p in fmu_paths:
        md = read_model_description(str(p))
        parts.append(f"### `{Path(p).name}` ({md.coSimulation.modelIdentifier})\n\n{md.description}\n\n"
                     + markdown_table(md))
    return "\n".join(parts)


def compact(fmu_paths) -> str:
    """Per FMU, its inputs, parameters and outputs as one line each: ``name [unit]``."""
    from fmpy import read_model_description

    parts = []
    for p in fmu_paths:
        md = read_model_description(str(p))
        parts.append(f"**`{Path(p).name}`**")
        for causality in ("input", "parameter", "output"):
            vs = [v for v in md.modelVariables if v.causality == causality]
            if vs:
                items = ", ".join(f"`{v.name}`" + (f" [{v.unit or (v.declaredType.unit if v.declaredType else '')}]"
                                                   if (v.unit or (v.declaredType is not None and v.declaredType.unit))
                                                   else "") for v in vs)
                parts.append(f"- {causality}s ({len(vs)}): {items}")
        parts.append("")
    return "\n".join(parts)


def _replace(doc: Path, body: str) -> None:
    text = doc.read_text(encoding="utf-8")
    if BEGIN not in text or END not in text:
        raise SystemExit(f"{doc}: markers {BEGIN} / {END} not found")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    doc.write_text(f"{head}{BEGIN}\n\n{body}\n{END}{tail}", encoding="utf-8")


def regenerate_readme(readme: Path) -> None:
    with tempfile.TemporaryDirectory() as td:
        paths = [build_spacecraft_fmu("sfu", td), build_spacecraft_fmu("pmc", td), build_orbit_fmu(td),
                 build_controller_fmu(td)]
        _replace(readme, compact(paths))


def regenerate(doc: Path) -> None:
    text = doc.read_text(encoding="utf-8")
    if BEGIN not in text or END not in text:
        raise SystemExit(f"{doc}: markers {BEGIN} / {END} not found")
    with tempfile.TemporaryDirectory() as td:
        paths = [build_spacecraft_fmu("sfu", td), build_orbit_fmu(td), build_controller_fmu(td)]
        body = tables(paths)
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    doc.write_text(f"{head}{BEGIN}\n\n{body}\n{END}{tail}", encoding="utf-8")


if __name__ == "__main__":
    regenerate(Path(sys.argv[1] if len(sys.argv) > 1 else "docs/fmus.md"))
    regenerate_readme(Path(sys.argv[2] if len(sys.argv) > 2 else "README.md"))
