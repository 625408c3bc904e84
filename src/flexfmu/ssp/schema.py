"""Validation of SSDs and SSVs against the normative SSP 1.0 XML schemas (XML Schema 1.0).

The schemas are those fmpy (a core dependency) ships in ``fmpy/ssp/schema``: the
Modelica Association's SSP 1.0 files (SystemStructureCommon, -Description,
-ParameterValues, ...), read from disk, never downloaded.  An inline
``ssv:ParameterSet`` (matched by the SSD schema's ``xs:any``) is validated
against the SSV schema on its own."""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
FILES = {"ssd": "SystemStructureDescription.xsd", "ssv": "SystemStructureParameterValues.xsd"}


class SchemaInvalid(ValueError):
    """A document that the SSP 1.0 schema rejects; ``errors`` are 'line N: message'."""

    def __init__(self, what: str, errors: list[str]):
        self.errors = list(errors)
        super().__init__(f"{what} is not valid against the SSP 1.0 schema: " + "; ".join(self.errors[:5])
                         + (f" (and {len(self.errors) - 5} more)" if len(self.errors) > 5 else ""))


def schema_dir() -> Path:
    import fmpy

    d = Path(fmpy.__file__).parent / "ssp" / "schema"
    if not (d / FILES["ssd"]).is_file():
        raise RuntimeError(f"the SSP 1.0 schemas are missing from the installed fmpy ({d})")
    return d


@lru_cache(maxsize=None)
def _schema(kind: str):
    from lxml import etree

    return etree.XMLSchema(etree.parse(str(schema_dir() / FILES[kind])))


def errors(doc, kind: str) -> list[str]:
    """Schema errors of ``doc`` (bytes or an lxml element/tree) as 'line N: message'; [] when valid.
    ``kind`` "ssd" also checks every inline ssv:ParameterSet."""
    from lxml import etree

    root = etree.fromstring(doc) if isinstance(doc, (bytes, str)) else doc
    tree = root.getroottree() if hasattr(root, "getroottree") else root
    s = _schema(kind)
    out = [] if s.validate(tree) else [f"line {e.line}: {e.message}" for e in s.error_log]
    if kind == "ssd":
        for ps in tree.getroot().iter(f"{{{NS['ssv']}}}ParameterSet"):
            sub = etree.fromstring(etree.tostring(ps))
            v = _schema("ssv")
            if not v.validate(sub):
                out += [f"line {ps.sourceline} (inline ParameterSet): {e.message}" for e in v.error_log]
    return out


def check(doc, kind: str, what: str) -> None:
    """Raise :class:`SchemaInvalid` naming ``what`` when ``doc`` is not valid."""
    errs = errors(doc, kind)
    if errs:
        raise SchemaInvalid(what, errs)
