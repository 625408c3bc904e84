"""Import of an SSP 1.0 file (``flexfmu run system.ssp``): components, connections
(with unit conversions and linear transformations), parameter values (SSV files or
inline, with unit conversions), units and the default experiment, as a flexfmu
:class:`~flexfmu.cosim.scenario.Scenario` plus the affine maps of the connections.

Semantics (SSP 1.0, ssc:LinearTransformation): a connection carries the value of its
start connector, converted to the unit of its end connector (unless
``suppressUnitConversion``), then ``target = factor * source + offset``.  A
connector whose unit differs from its FMU variable's is converted between the
two (same dimension), so every step is applied, from the start FMU's value to the
value the end FMU gets.  A parameter value in another unit than its FMU
variable's is converted too.

Everything else is refused with a problem naming the element and its line:
signal dictionaries, sub-systems, parameter mappings, enumerations, binary types,
mapping transformations, components other than co-simulation FMUs, connections
to the system's own connectors, a start time other than 0.  Graphics and
annotations of other tools have no effect on a run; they are listed in the
run's warnings (``notes``), never dropped without a word.  The flexfmu
annotation (:mod:`.annotation`) gives the master settings; an SSP without
it needs ``--set experiment.step=SECONDS``.
"""
from __future__ import annotations

import math
import shutil
import tempfile
import zipfile
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Optional
from urllib.parse import unquote, urlparse

from ..problems import ConfigError, Problem
from ..cosim.run import override_pairs
from ..cosim.scenario import scenario_from_dict
from ..fmi.fmufile import FMUFileError, member_path_problems, read_description
from .annotation import NS as FX, TYPE as FX_TYPE
from .schema import NS, errors as schema_errors
from .units import BASES, UnitDef, UnitMismatch, compose, conversion, from_fmi

SSD_NAME = "SystemStructure.ssd"
SSD, SSC, SSV = NS["ssd"], NS["ssc"], NS["ssv"]
IDENTITY = (1.0, 0.0)

# elements flexfmu reads (qualified tags); anything under an ssc:Annotation is the annotation's own
SUPPORTED = {f"{{{SSD}}}{t}" for t in ("SystemStructureDescription", "System", "Elements", "Component", "Connectors",
                                       "Connector", "ParameterBindings", "ParameterBinding", "ParameterValues",
                                       "Connections", "Connection", "Units", "DefaultExperiment", "Annotations")}
SUPPORTED |= {f"{{{SSC}}}{t}" for t in ("Real", "Integer", "Boolean", "String", "LinearTransformation", "Unit",
                                        "BaseUnit", "Annotations", "Annotation")}
SUPPORTED |= {f"{{{SSV}}}{t}" for t in ("ParameterSet", "Parameters", "Parameter", "Real", "Integer", "Boolean",
                                        "String", "Units", "Annotations")}
GRAPHICS = {f"{{{SSD}}}{t}" for t in ("ElementGeometry", "ConnectorGeometry", "ConnectionGeometry", "SystemGeometry",
                                      "GraphicalElements", "Note")}
WHY = {"SignalDictionaries": "signal dictionaries are not supported", "SignalDictionary": "signal dictionaries "
       "are not supported", "SignalDictionaryReference": "signal dictionaries are not supported",
       "System": "sub-systems (a System inside Elements) are not supported: flatten the system",
       "ParameterMapping": "parameter mappings are not supported: give the values under the FMU's names",
       "Enumerations": "enumerations are not supported", "Enumeration": "enumeration types are not supported",
       "Binary": "binary types are not supported",
       "BooleanMappingTransformation": "mapping transformations are not supported",
       "IntegerMappingTransformation": "mapping transformations are not supported",
       "EnumerationMappingTransformation": "mapping transformations are not supported"}
PREFIX = {SSD: "ssd", SSC: "ssc", SSV: "ssv"}
# OSP (libcosim) annotation of the default experiment: its fixed-step master's step size, read when
# there is no flexfmu annotation; libcosim's fixed-step master exchanges after all units stepped: Jacobi
OSP_TYPE = "com.opensimulationplatform"
OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"
READ_ANNOTATIONS = (FX_TYPE, OSP_TYPE)


class SspError(ConfigError):
    """Problems of an SSP file, each keyed by element and line."""


def _qname(el) -> str:
    ns, _, local = el.tag[1:].partition("}") if el.tag.startswith("{") else ("", "", el.tag)
    return f"{PREFIX.get(ns, ns or '?')}:{local}" if ns else local


def _key(el, doc: str = SSD_NAME) -> str:
    return f"{doc} line {el.sourceline}: <{_qname(el)}>"


@dataclass(frozen=True)
class ImportedSystem:
    """An SSP read into a flexfmu scenario: ``scenario`` (file = the .ssp), ``fmu_paths``
    (instance -> extracted FMU file), ``transforms`` ("instance.variable" of an input
    -> (a, b): the input gets a * value + b), ``notes`` (what has no effect on a run),
    ``folder`` (the extraction, removed by :func:`open_ssp`)."""

    scenario: object
    fmu_paths: dict
    transforms: dict
    notes: tuple
    folder: Path
    input_units: dict = field(default_factory=dict)     # "inst.var" -> unit the wrapped input presents


@contextmanager
def open_ssp(path, overrides=None, stop_time: Optional[float] = None):
    """The :class:`ImportedSystem` of the SSP file ``path`` (extracted into a temporary
    folder, removed on exit); SspError for every problem found, together."""

    overrides = override_pairs(overrides)          # a mapping, pairs or "NAME=VALUE" strings
    folder = Path(tempfile.mkdtemp(prefix="flexfmu_ssp_"))
    try:
        yield read_ssp(path, folder, overrides, stop_time)
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def read_ssp(path, folder: Path, overrides=None, stop_time: Optional[float] = None) -> ImportedSystem:
    path = Path(path)
    _extract(path, folder)
    return _Reader(path, folder).read(overrides, stop_time)


def _extract(path: Path, folder: Path) -> None:

    file = str(path)
    if not path.is_file():
        raise SspError(Problem("", f"no SSP file {file!r}", file))
    try:
        with zipfile.ZipFile(path) as z:
            names = z.namelist()
            bad = member_path_problems(names)
            if bad:
                raise SspError([Problem("", b, file) for b in bad])
            if SSD_NAME not in names:
                raise SspError(Problem("", f"the archive has no {SSD_NAME} at its root (members: "
                                           f"{', '.join(names[:8]) or 'none'})", file))
            z.extractall(folder)
    except (zipfile.BadZipFile, OSError, EOFError) as e:
        raise SspError(Problem("", f"not a readable SSP (zip) file: {e}", file)) from None


class _Reader:
    def __init__(self, path: Path, folder: Path):
        self.path, self.folder, self.file = path, folder, str(path)
        self.problems: list[Problem] = []
        self.notes: list[str] = []
        self.units: dict[str, UnitDef] = {}

    def add(self, el, message: str, doc: str = SSD_NAME) -> None:
        self.problems.append(Problem(_key(el, doc), message, self.file))

    def fail_if_any(self) -> None:
        if self.problems:
            raise SspError(self.problems)

    # -- documents ------------------------------------------------------------------------------
    def parse(self, member: str, kind: str):
        from lxml import etree

        p = self.folder / member
        try:
            root = etree.parse(str(p)).getroot()
        except etree.XMLSyntaxError as e:
            raise SspError(Problem(f"{member} line {e.lineno}", f"XML syntax error: {e.msg}", self.file)) from None
        except OSError as e:
            raise SspError(Problem(member, f"cannot be read: {e}", self.file)) from None
        errs = schema_errors(root, kind)
        if errs:
            raise SspError([Problem(member, f"not valid against the SSP 1.0 schema: {e}", self.file) for e in errs])
        self.check_elements(root, member)
        return root

    def check_elements(self, root, doc: str) -> None:
        """Every element supported, graphical (noted) or inside an annotation; else a problem."""
        def walk(el):
            for child in el:
                if not isinstance(child.tag, str):          # comments, processing instructions
                    continue
                if child.tag == f"{{{SSC}}}Annotation":
                    if child.get("type") not in READ_ANNOTATIONS:
                        self.notes.append(f"{doc} line {child.sourceline}: annotation of type "
                                          f"{child.get('type')!r} has no effect on a flexfmu run")
                    continue
                if child.tag in GRAPHICS:
                    self.notes.append(f"{doc} line {child.sourceline}: <{_qname(child)}> is graphical only")
                    continue
                nested_system = child.tag == f"{{{SSD}}}System" and el.tag == f"{{{SSD}}}Elements"
                if child.tag not in SUPPORTED or nested_system:
                    local = child.tag.rpartition("}")[2]
                    self.add(child, WHY.get(local, "element not supported by flexfmu"), doc)
                    continue
                walk(child)
        if root.tag not in SUPPORTED:
            self.add(root, "not an SSP system structure document", doc)
        walk(root)

    # -- units ----------------------------------------------------------------------------------
    def read_units(self, parent, doc: str) -> dict:
        out = {}
        tag = f"{{{SSD}}}Units" if parent.tag.startswith(f"{{{SSD}}}") else f"{{{SSV}}}Units"
        for units in parent.findall(tag):
            for u in units.findall(f"{{{SSC}}}Unit"):
                b = u.find(f"{{{SSC}}}BaseUnit")
                try:
                    exps = tuple(int(b.get(k, "0")) for k in BASES) if b is not None else (0,) * len(BASES)
                    out[u.get("name")] = UnitDef(u.get("name"), exps, float(b.get("factor", "1")) if b is not None
                                                 else 1.0, float(b.get("offset", "0")) if b is not None else 0.0)
                except ValueError as e:
                    self.add(u, str(e), doc)
        return out

    def unit(self, name: Optional[str], el, doc: str, local: Optional[dict] = None) -> Optional[UnitDef]:
        """The definition of ``name`` (the document's own units first), None when none is
        given; a problem when it is used but defined nowhere."""
        if not name:
            return None
        u = (local or {}).get(name) or self.units.get(name)
        if u is None:
            self.add(el, f"unit {name!r} is not defined (no ssc:Unit of that name in the Units)", doc)
        return u

    # -- the system -------------------------------------------------------------------------------
    def read(self, overrides, stop_time) -> ImportedSystem:

        root = self.parse(SSD_NAME, "ssd")
        self.units = self.read_units(root, SSD_NAME)
        system = root.find(f"{{{SSD}}}System")
        for c in system.findall(f"{{{SSD}}}Connectors"):
            self.add(c, "connectors of the system itself are not supported (only components' connectors)")
        comps = self.components(system)
        self.fail_if_any()
        connections, transforms, input_units = self.connections(system, comps)
        exp = self.experiment(root, overrides, stop_time)
        for name, rate in getattr(self, "rates", {}).items():
            if name in comps:
                comps[name].rate = rate
            else:
                self.problems.append(Problem(f"{SSD_NAME}: <fx:Rate>", f"no component named {name!r}", self.file))
        self.fail_if_any()
        d = {"name": root.get("name") or self.path.stem, "description": root.get("description", ""),
             "experiment": exp.pop("experiment"), "fmus": [], "connections": connections, **exp}
        for name, c in comps.items():
            d["fmus"].append({"name": name, "fmu": str(c.path), "rate": c.rate, "parameters": c.parameters})
        try:
            sc = scenario_from_dict(d, file=self.file, overrides=overrides)
        except ConfigError as e:
            raise SspError(e.problems) from None
        return ImportedSystem(sc, {n: c.path for n, c in comps.items()}, transforms, tuple(self.notes), self.folder,
                              input_units)

    def components(self, system) -> dict:
        out: dict[str, _Component] = {}
        elements = system.find(f"{{{SSD}}}Elements")
        for el in [] if elements is None else elements.findall(f"{{{SSD}}}Component"):
            name = el.get("name", "")
            if "." in name or not name.replace("_", "").replace("-", "").isalnum():
                self.add(el, f"component name {name!r} must be an identifier without dots "
                             "(letters, digits, _ and -) for flexfmu's instance.variable names")
                continue
            if name in out:
                self.add(el, f"component name {name!r} is given twice")
                continue
            typ = el.get("type", "application/x-fmu-sharedlibrary")
            if typ != "application/x-fmu-sharedlibrary":
                self.add(el, f"component type {typ!r} is not supported (only FMUs, application/x-fmu-sharedlibrary)")
                continue
            if el.get("implementation", "any") == "ModelExchange":
                self.add(el, "implementation ModelExchange is not supported (co-simulation FMUs only)")
                continue
            c = self.component(el, name)
            if c is not None:
                out[name] = c
        if not out and not self.problems:
            self.add(system, "the system has no components")
        return out

    def component(self, el, name: str):

        src = self.resolve(el.get("source", ""), el)
        if src is None:
            return None
        try:
            md = read_description(str(src), need_co_simulation=True)
        except FMUFileError as e:
            self.add(el, f"{el.get('source')}: " + "; ".join(e.problems))
            return None
        c = _Component(name, src, {v.name: v for v in md.modelVariables}, from_fmi(md.unitDefinitions))
        for conns in el.findall(f"{{{SSD}}}Connectors"):
            for conn in conns.findall(f"{{{SSD}}}Connector"):
                self.connector(c, conn)
        for binds in el.findall(f"{{{SSD}}}ParameterBindings"):
            for b in binds.findall(f"{{{SSD}}}ParameterBinding"):
                self.binding(c, b, el)
        return c

    def resolve(self, source: str, el, base: Optional[PurePosixPath] = None) -> Optional[Path]:
        """A file inside the archive named by a relative URI (relative to the SSD or ``base``)."""
        u = urlparse(source)
        if u.scheme not in ("", "file") or u.netloc or source.startswith("/"):
            self.add(el, f"source {source!r}: only files inside the SSP (relative paths) are supported")
            return None
        rel = PurePosixPath(unquote(u.path))
        rel = (base / rel) if base is not None else rel
        if ".." in rel.parts:
            self.add(el, f"source {source!r} leaves the SSP archive")
            return None
        p = self.folder / rel
        if not p.is_file():
            self.add(el, f"source {source!r}: no such file in the SSP")
            return None
        return p

    def connector(self, c: "_Component", conn) -> None:
        name = conn.get("name")
        v = c.variables.get(name)
        if v is None:
            self.add(conn, f"component {c.name}: its FMU has no variable {name!r}")
            return
        kind = conn.get("kind")
        want = {"input": ("input",), "output": ("output",), "parameter": ("parameter", "input"),
                "calculatedParameter": ("calculatedParameter",), "inout": ()}.get(kind, ())
        if v.causality not in want:
            self.add(conn, f"connector {c.name}.{name} is of kind {kind!r} but the FMU's variable is "
                           f"{_a(v.causality)}")
            return
        types = [t for t in conn if isinstance(t.tag, str) and t.tag.startswith(f"{{{SSC}}}")]
        unit_name = None
        if types:
            t = types[0]
            local = t.tag.rpartition("}")[2]
            if local != v.type:
                self.add(t, f"connector {c.name}.{name} is declared {local} but the FMU's variable is {v.type}")
                return
            unit_name = t.get("unit") if local == "Real" else None
        c.connectors[name] = (conn, unit_name)
        fmu_unit = _fmu_unit(c, v)
        own = self.unit(unit_name, conn, SSD_NAME)
        if own is not None and fmu_unit is not None:
            try:
                conversion(own, fmu_unit)
            except UnitMismatch as e:
                self.add(conn, f"connector {c.name}.{name}: {e} (the FMU's unit)")
        elif own is not None and (own.exponents != (0,) * len(BASES) or own.factor != 1.0 or own.offset != 0.0):
            self.add(conn, f"connector {c.name}.{name} has unit {unit_name!r} but its FMU variable declares none")

    # -- parameters -----------------------------------------------------------------------------
    def binding(self, c: "_Component", b, comp_el) -> None:
        typ = b.get("type", "application/x-ssp-parameter-set")
        if typ != "application/x-ssp-parameter-set":
            self.add(b, f"parameter binding type {typ!r} is not supported (application/x-ssp-parameter-set only)")
            return
        prefix = b.get("prefix", "")
        src = b.get("source")
        values = b.find(f"{{{SSD}}}ParameterValues")
        if src:
            base = None
            if b.get("sourceBase", "SSD") == "component":
                base = PurePosixPath(comp_el.get("source", "")).parent
            p = self.resolve(src, b, base)
            if p is None:
                return
            doc = str(p.relative_to(self.folder))
            try:
                pset = self.parse(doc, "ssv")
            except SspError as e:
                self.problems += e.problems
                return
        elif values is not None:
            sets = values.findall(f"{{{SSV}}}ParameterSet")
            if len(sets) != 1:
                self.add(values, "inline ParameterValues must hold exactly one ssv:ParameterSet")
                return
            pset, doc = sets[0], SSD_NAME
        else:
            self.add(b, "a ParameterBinding needs a source or inline ParameterValues")
            return
        local = self.read_units(pset, doc)
        params = pset.find(f"{{{SSV}}}Parameters")
        for p in [] if params is None else params.findall(f"{{{SSV}}}Parameter"):
            self.parameter(c, p, prefix, local, doc)

    def parameter(self, c: "_Component", p, prefix: str, local: dict, doc: str) -> None:
        name = prefix + p.get("name", "")
        v = c.variables.get(name)
        if v is None or v.causality not in ("parameter", "input"):
            why = "no variable of that name" if v is None else f"{_a(v.causality)}, not a parameter or input"
            self.add(p, f"parameter {name!r} of component {c.name}: its FMU has {why}", doc)
            return
        vals = [t for t in p if isinstance(t.tag, str) and t.tag.startswith(f"{{{SSV}}}") and
                t.tag != f"{{{SSV}}}Annotations"]
        t = vals[0]
        local_type = t.tag.rpartition("}")[2]
        raw = t.get("value")
        try:
            value = _typed(local_type, raw, v.type)
        except ValueError as e:
            self.add(t, f"parameter {c.name}.{name}: {e}", doc)
            return
        if local_type == "Real":
            own = self.unit(t.get("unit"), t, doc, local)
            fmu_unit = _fmu_unit(c, v)
            if own is not None:
                if fmu_unit is None:
                    if own.exponents != (0,) * len(BASES) or own.factor != 1.0 or own.offset != 0.0:
                        self.add(t, f"parameter {c.name}.{name} is given in {own.name!r} but its FMU variable "
                                    "declares no unit to convert to", doc)
                        return
                else:
                    try:
                        a, b0 = conversion(own, fmu_unit)
                    except UnitMismatch as e:
                        self.add(t, f"parameter {c.name}.{name}: {e} (the FMU's unit)", doc)
                        return
                    value = a * value + b0
        c.parameters[name] = value                 # a later binding overrides an earlier one

    # -- connections ----------------------------------------------------------------------------
    def connections(self, system, comps: dict):
        out, transforms, input_units = [], {}, {}
        conns = system.find(f"{{{SSD}}}Connections")
        for el in [] if conns is None else conns.findall(f"{{{SSD}}}Connection"):
            ends = []
            for side in ("start", "end"):
                comp, conn = el.get(f"{side}Element"), el.get(f"{side}Connector")
                if comp is None:
                    self.add(el, f"{side}Element missing: connections to the system's own connectors are not "
                                 "supported")
                    break
                if comp not in comps:
                    self.add(el, f"{side}Element {comp!r}: no component of that name (components: "
                                 f"{', '.join(comps)})")
                    break
                c = comps[comp]
                v = c.variables.get(conn)
                if v is None:
                    self.add(el, f"{side}Connector {conn!r}: component {comp} has no such variable")
                    break
                want = "output" if side == "start" else "input"
                if v.causality != want:
                    self.add(el, f"{side}Connector {comp}.{conn} is {_a(v.causality)}; a connection goes from an "
                                 "output to an input")
                    break
                ends.append((c, v))
            if len(ends) != 2:
                continue
            (cs, vs), (ce, ve) = ends
            m = self.connection_map(el, cs, vs, ce, ve)
            if m is None:
                continue
            a, b = f"{cs.name}.{vs.name}", f"{ce.name}.{ve.name}"
            out.append({"from": a, "to": b})
            if m != IDENTITY or (_fmu_unit_name(vs) != _fmu_unit_name(ve)):
                if vs.type != "Real" and m != IDENTITY:
                    self.add(el, f"{a} -> {b}: a {vs.type} connection cannot be transformed")
                    continue
                transforms[b] = m
                input_units[b] = _fmu_unit_name(vs)
        return out, transforms, input_units

    def connection_map(self, el, cs, vs, ce, ve):
        """(a, b): the value the end FMU gets is a * (the start FMU's value) + b.  A connector
        without a unit has its FMU variable's; a variable without a unit is not converted."""
        fs, fe = _fmu_unit(cs, vs), _fmu_unit(ce, ve)
        us, ue = self.connector_unit(cs, vs) or fs, self.connector_unit(ce, ve) or fe
        try:
            m = IDENTITY
            if fs is not None and us is not None:
                m = conversion(fs, us)                                       # FMU -> start connector
            if el.get("suppressUnitConversion", "false") not in ("true", "1") and us and ue:
                m = compose(m, conversion(us, ue))                           # start -> end connector
            lt = el.find(f"{{{SSC}}}LinearTransformation")
            if lt is not None:
                factor, offset = float(lt.get("factor", "1.0")), float(lt.get("offset", "0.0"))
                if not (math.isfinite(factor) and math.isfinite(offset)):
                    self.add(lt, f"factor and offset must be finite, got {factor!r}, {offset!r}")
                    return None
                m = compose(m, (factor, offset))
            if ue is not None and fe is not None:
                m = compose(m, conversion(ue, fe))                           # end connector -> FMU
        except UnitMismatch as e:
            self.add(el, f"{cs.name}.{vs.name} -> {ce.name}.{ve.name}: {e}")
            return None
        return m

    def connector_unit(self, c, v) -> Optional[UnitDef]:
        decl = c.connectors.get(v.name)
        return None if decl is None or not decl[1] else self.units.get(decl[1])

    # -- experiment -----------------------------------------------------------------------------
    def experiment(self, root, overrides, stop_time) -> dict:
        exp: dict = {}
        rest: dict = {}
        de = root.find(f"{{{SSD}}}DefaultExperiment")
        given = {k for k, _ in overrides or []}
        if de is not None:
            if float(de.get("startTime", "0")) != 0.0:
                self.add(de, f"startTime = {de.get('startTime')} s: flexfmu runs start at 0 s")
            if de.get("stopTime") is not None:
                exp["stop_time"] = float(de.get("stopTime"))
        if "stop_time" not in exp and stop_time is None and not given & {"experiment.stop_time",
                                                                          "experiment.stop_orbits"}:
            self.problems.append(Problem(f"{SSD_NAME}: <ssd:DefaultExperiment>", "no stopTime: give it in the SSD "
                                         "or with --stop-time SECONDS", self.file))
        if "stop_time" not in exp:
            exp["stop_time"] = stop_time or 1.0       # replaced by --stop-time or the override
        master = root.find(f".//{{{SSC}}}Annotation[@type='{FX_TYPE}']/{{{FX}}}Master")
        osp = root.find(f".//{{{SSC}}}Annotation[@type='{OSP_TYPE}']//{{{OSP}}}FixedStepMaster")
        if master is not None:
            rest = self.master_settings(master, exp)
        elif osp is not None and osp.get("stepSize") is not None:
            try:
                exp["step"] = float(osp.get("stepSize"))
            except ValueError:
                self.add(osp, f"stepSize {osp.get('stepSize')!r} is not a number")
            exp["algorithm"] = "jacobi"
            self.notes.append(f"{SSD_NAME} line {osp.sourceline}: OSP FixedStepMaster: step "
                              f"{osp.get('stepSize')} s, run with flexfmu's jacobi master (values exchanged "
                              "after all components stepped, as libcosim's fixed-step master)")
        elif "experiment.step" not in given:
            self.problems.append(Problem(f"{SSD_NAME}: <ssd:DefaultExperiment>",
                                         f"no communication step: SSP 1.0 has no element for it and there is no "
                                         f"{FX_TYPE!r} or {OSP_TYPE!r} (FixedStepMaster stepSize) annotation; "
                                         "give --set experiment.step=SECONDS", self.file))
        else:
            exp["step"] = 1.0                          # replaced by the override
        return {"experiment": exp, **rest}

    def master_settings(self, m, exp: dict) -> dict:
        rest: dict = {}
        try:
            exp["step"] = float(m.get("step"))
            exp["algorithm"] = m.get("algorithm", "gauss-seidel")
            exp["extrapolation"] = int(m.get("extrapolation", "0"))
            if m.get("orbitPeriod") is not None:
                exp["orbit_period"] = float(m.get("orbitPeriod"))
            a = m.find(f"{{{FX}}}Adaptive")
            if a is not None:
                exp["adaptive"] = {"rtol": float(a.get("rtol")), "atol": float(a.get("atol")),
                                   "min_ticks": int(a.get("minTicks")), "max_ticks": int(a.get("maxTicks"))}
            self.rates = {r.get("component"): int(r.get("rate")) for r in m.findall(f"{{{FX}}}Rate")}
            r = m.find(f"{{{FX}}}Record")
            if r is not None:
                rest["record"] = {"variables": [v.get("name") for v in r.findall(f"{{{FX}}}Variable")]}
                if r.get("interval") is not None:
                    rest["record"]["interval"] = float(r.get("interval"))
            rest["stop"] = [{"variable": s.get("variable"), "limit": float(s.get("limit")),
                             "verdict": s.get("verdict", "tumbled")} for s in m.findall(f"{{{FX}}}Stop")]
        except (TypeError, ValueError) as e:
            self.add(m, f"flexfmu master settings: {e}")
        return rest


@dataclass
class _Component:
    name: str
    path: Path
    variables: dict
    fmu_units: dict
    connectors: dict = field(default_factory=dict)       # name -> (element, unit name or None)
    parameters: dict = field(default_factory=dict)
    rate: int = 1


def _fmu_unit_name(v) -> str:
    return v.unit or (v.declaredType.unit if v.declaredType is not None else None) or ""


def _fmu_unit(c: _Component, v) -> Optional[UnitDef]:
    n = _fmu_unit_name(v)
    if not n:
        return None
    return c.fmu_units.get(n, UnitDef(n))


def _a(word: str) -> str:
    return ("an " if word[:1].lower() in "aeiou" else "a ") + word


def _typed(ssv_type: str, raw: str, fmu_type: str):
    """An SSV value as the FMU variable's type; ValueError saying why it does not fit."""
    if ssv_type == "Real":
        if fmu_type != "Real":
            raise ValueError(f"a Real value for {_a(fmu_type)} variable")
        v = float(raw)
        if not math.isfinite(v):
            raise ValueError(f"value {raw!r} is not finite")
        return v
    if ssv_type == "Integer":
        if fmu_type not in ("Integer", "Real"):
            raise ValueError(f"an Integer value for {_a(fmu_type)} variable")
        return int(raw) if fmu_type == "Integer" else float(int(raw))
    if ssv_type == "Boolean":
        if fmu_type != "Boolean":
            raise ValueError(f"a Boolean value for {_a(fmu_type)} variable")
        return raw in ("true", "1")
    if ssv_type == "String":
        if fmu_type != "String":
            raise ValueError(f"a String value for {_a(fmu_type)} variable")
        return raw
    raise ValueError(f"{ssv_type} values are not supported")
