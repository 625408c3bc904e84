"""``flexfmu ssp export SCENARIO --out system.ssp``: a scenario as an SSP 1.0 file.

The zip holds ``SystemStructure.ssd`` and, under ``resources/``, every FMU the
scenario uses (built when missing, as ``flexfmu run`` does) and, with
``parameters="ssv"`` (default), one ``<instance>.ssv`` per instance with
parameter values.  The SSD has:

* one ``ssd:Component`` per instance (CoSimulation FMU) with a connector for
  each input, output and parameter of its FMU, typed and with its unit;
* one ``ssd:Connection`` per scenario connection;
* ``ssd:ParameterBindings``: the scenario's parameter values (SSV file or inline
  ``ssd:ParameterValues``), with units;
* ``ssd:Units``: every unit used, from the FMUs' unit definitions;
* ``ssd:DefaultExperiment`` (start 0, stop the scenario's stop time [s], a
  ``stop_orbits`` scenario converted with its orbit period) and, as its annotation,
  the flexfmu master settings (:mod:`.annotation`).

The SSD and the SSVs are validated against the SSP 1.0 schemas before the zip is
written (atomically: a failed export leaves no file)."""
from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path

from ..problems import ConfigError, Problem
from ..cosim.run import _times, _value_problem, scenario_fmus, start_value_problem
from ..cosim.scenario import Scenario, load_scenario, with_overrides
from ..fmi.fmufile import FMUFileError, read_description
from ..outdir import OutputError, replacing
from .annotation import MasterSettings, element as master_element
from .schema import NS, check
from .units import BASES, from_fmi

SSD_NAME = "SystemStructure.ssd"
FMU_TYPE = "application/x-fmu-sharedlibrary"
# every component's SSV has this set name (as the OSP reference examples): engines that select one
# named set for the whole system (ecos: init(parameter_set=...)) then get every component's values
PARAMETER_SET = "initialValues"
CONNECTOR_KINDS = {"input": "input", "output": "output", "parameter": "parameter",
                   "calculatedParameter": "calculatedParameter"}
# the causalities an SSV parameter binding may set (a calculated parameter is the FMU's to compute)
SSP_CAUSALITIES = ("parameter", "input")


@dataclass(frozen=True)
class ExportReport:
    """What was written: ``path`` of the .ssp, component names, numbers of connections
    and of parameter values, and the archive's member names."""

    path: Path
    components: tuple
    connections: int
    parameters: int
    members: tuple


def export_ssp(scenario, out, overrides=None, fmu_dir="fmus", rebuild: bool = False,
               parameters: str = "ssv") -> ExportReport:
    """Export ``scenario`` (a TOML path or a Scenario; ``overrides`` as for ``flexfmu run
    --set``) to the SSP file ``out``; ConfigError for bad input, before anything is written."""

    if parameters not in ("ssv", "inline"):
        raise ValueError(f"parameters must be 'ssv' or 'inline', got {parameters!r}")
    out = Path(out)
    if out.suffix.lower() != ".ssp":
        raise ConfigError(Problem("--out", f"{str(out)!r}: an SSP file name ends with .ssp"))
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    sc = with_overrides(sc, overrides)
    period, T = _times(sc, None)
    paths = scenario_fmus(sc, Path(fmu_dir), rebuild)          # a controller: for its spacecraft
    mds = {n: _description(n, p, sc.file) for n, p in paths.items()}
    ssd, ssvs, n_par = build_documents(sc, T, period, paths, mds, parameters)
    check(ssd, "ssd", f"the exported {SSD_NAME}")
    for name, doc in ssvs.items():
        check(doc, "ssv", f"the exported {name}")
    members = _write_zip(out, ssd, ssvs, paths)
    return ExportReport(out, tuple(f.name for f in sc.fmus), len(sc.connections), n_par, members)


def _description(name: str, path: Path, file):

    try:
        md = read_description(str(path), need_co_simulation=True)
    except FMUFileError as e:
        raise ConfigError(Problem(f"fmus ({name})", f"{path}: " + "; ".join(e.problems), file)) from None
    return md


def resource_names(paths: dict) -> dict:
    """instance -> ``resources/<file>.fmu`` (instances of one FMU file share it; two
    different files of one name get distinct names)."""
    by_file, used, out = {}, set(), {}
    for inst, p in paths.items():
        key = str(Path(p).resolve())
        if key not in by_file:
            stem, k = Path(p).stem, 1
            name = f"{stem}.fmu"
            while name in used:
                k += 1
                name = f"{stem}_{k}.fmu"
            used.add(name)
            by_file[key] = f"resources/{name}"
        out[inst] = by_file[key]
    return out


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _num(v) -> str:
    return repr(float(v))


def build_documents(sc, T: float, period, paths: dict, mds: dict, parameters: str):
    """(SSD bytes, {member name: SSV bytes}, number of parameter values)."""
    from lxml import etree

    units = _units(sc, mds)
    used: set = set()
    root = etree.Element(_q("ssd", "SystemStructureDescription"), nsmap={"ssd": NS["ssd"], "ssc": NS["ssc"],
                                                                        "ssv": NS["ssv"]},
                         version="1.0", name=sc.name, generationTool=f"flexfmu {_version()}")
    if sc.description:
        root.set("description", sc.description)
    system = etree.SubElement(root, _q("ssd", "System"), name=sc.name)
    elements = etree.SubElement(system, _q("ssd", "Elements"))
    sources = resource_names(paths)
    ssvs, n_par = {}, 0
    for i, f in enumerate(sc.fmus):
        md = mds[f.name]
        comp = etree.SubElement(elements, _q("ssd", "Component"), name=f.name, type=FMU_TYPE,
                                source=sources[f.name], implementation="CoSimulation")
        conns = etree.SubElement(comp, _q("ssd", "Connectors"))
        for v in md.modelVariables:
            kind = CONNECTOR_KINDS.get(v.causality)
            if kind is None or v.type not in ("Real", "Integer", "Boolean", "String"):
                continue
            c = etree.SubElement(conns, _q("ssd", "Connector"), name=v.name, kind=kind)
            t = etree.SubElement(c, _q("ssc", v.type))
            u = _unit_of(v)
            if v.type == "Real" and u in units:      # a unit the FMU does not define is left out, not guessed
                t.set("unit", u)
                used.add(u)
        if len(conns) == 0:
            comp.remove(conns)
        if f.parameters:
            pset, pu = _parameter_set(sc, i, f, md, units, paths[f.name].name)
            used |= pu
            n_par += len(f.parameters)
            binds = etree.SubElement(comp, _q("ssd", "ParameterBindings"))
            if parameters == "ssv":
                member = f"resources/{f.name}.ssv"
                etree.SubElement(binds, _q("ssd", "ParameterBinding"), source=member)
                ssvs[member] = etree.tostring(pset, xml_declaration=True, encoding="UTF-8", pretty_print=True)
            else:
                b = etree.SubElement(binds, _q("ssd", "ParameterBinding"))
                etree.SubElement(b, _q("ssd", "ParameterValues")).append(pset)
    if sc.connections:
        cs = etree.SubElement(system, _q("ssd", "Connections"))
        for a, b in sc.connections:
            (ea, _, ca), (eb, _, cb) = a.partition("."), b.partition(".")
            etree.SubElement(cs, _q("ssd", "Connection"), startElement=ea, startConnector=ca,
                             endElement=eb, endConnector=cb)
    if used:
        root.append(_units_element(sorted(used), units, "ssd"))
    exp = etree.SubElement(root, _q("ssd", "DefaultExperiment"), startTime="0.0", stopTime=_num(T))
    anns = etree.SubElement(exp, _q("ssd", "Annotations"))
    anns.append(master_element(_settings(sc, period)))
    ssd = etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)
    return ssd, ssvs, n_par


def _version() -> str:
    try:
        from importlib.metadata import version  # lazy: ~12 ms to import, for the one line that names the version

        return version("flexfmu")
    except Exception:  # noqa: BLE001 - not installed (a source tree on sys.path)
        return "(source tree)"


def _unit_of(v) -> str:
    return v.unit or (v.declaredType.unit if v.declaredType is not None else None) or ""


def _units(sc, mds: dict) -> dict:
    """Every FMU's unit definitions by name; one name defined two ways is an error."""
    out: dict = {}
    problems = []
    for f in sc.fmus:
        for name, u in from_fmi(mds[f.name].unitDefinitions).items():
            if name in out and out[name][0] != u:
                problems.append(Problem(f"fmus ({f.name})", f"unit {name!r} is defined differently by "
                                                           f"{out[name][1]} and {f.name}", sc.file))
            out.setdefault(name, (u, f.name))
    if problems:
        raise ConfigError(problems)
    return {k: v[0] for k, v in out.items()}


def _units_element(names, units: dict, prefix: str):
    from lxml import etree

    el = etree.Element(_q(prefix, "Units"))
    for n in names:
        u = units[n]
        ue = etree.SubElement(el, _q("ssc", "Unit"), name=n)
        b = etree.SubElement(ue, _q("ssc", "BaseUnit"))
        for base, e in zip(BASES, u.exponents):
            if e:
                b.set(base, str(e))
        if u.factor != 1.0:
            b.set("factor", _num(u.factor))
        if u.offset != 0.0:
            b.set("offset", _num(u.offset))
    return el


def _parameter_set(sc, i: int, f, md, units: dict, fmu_file: str):
    """The ssv:ParameterSet of one instance's parameter values; ConfigError for a name
    that is no parameter or input of the FMU (its file name ``fmu_file``), or a value of the
    wrong type."""
    from lxml import etree

    variables = {v.name: v for v in md.modelVariables}
    pset = etree.Element(_q("ssv", "ParameterSet"), nsmap={"ssv": NS["ssv"], "ssc": NS["ssc"]}, version="1.0",
                         name=PARAMETER_SET)
    params = etree.SubElement(pset, _q("ssv", "Parameters"))
    used, problems = set(), []
    causality = {n: v.causality for n, v in variables.items()}
    for k, value in f.parameters.items():
        key = f"fmus[{i}] ({f.name}).parameters.{k}"
        why = start_value_problem(f.name, fmu_file, k, causality, allowed=SSP_CAUSALITIES)
        if why:
            problems.append(Problem(key, why, sc.file))
            continue
        v = variables[k]
        why = _value_problem(v, value) if v.type != "Enumeration" else "enumerations are not exported"
        if why:
            problems.append(Problem(key, f"{f.name}.{why}", sc.file))
            continue
        p = etree.SubElement(params, _q("ssv", "Parameter"), name=k)
        if v.type == "Real":
            t = etree.SubElement(p, _q("ssv", "Real"), value=_num(value))
            u = _unit_of(v)
            if u in units:
                t.set("unit", u)
                used.add(u)
        elif v.type == "Boolean":
            etree.SubElement(p, _q("ssv", "Boolean"), value="true" if value else "false")
        elif v.type == "Integer":
            etree.SubElement(p, _q("ssv", "Integer"), value=str(int(value)))
        else:
            etree.SubElement(p, _q("ssv", "String"), value=str(value))
    if problems:
        raise ConfigError(problems)
    if used:
        pset.append(_units_element(sorted(used), units, "ssv"))
    return pset, used


def _settings(sc, period) -> MasterSettings:
    ad = None if sc.adaptive is None else {k: getattr(sc.adaptive, k) for k in ("rtol", "atol", "min_ticks",
                                                                                "max_ticks")}
    return MasterSettings(sc.step, sc.algorithm, sc.extrapolation, period, ad, {f.name: f.rate for f in sc.fmus},
                          tuple(sc.record), sc.record_interval, tuple((s.variable, s.limit, s.verdict)
                                                                     for s in sc.stop))


def _write_zip(out: Path, ssd: bytes, ssvs: dict, paths: dict) -> tuple:

    sources = resource_names(paths)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OutputError(out.parent, f"cannot create it: {e.strerror or e}") from None
    members = [SSD_NAME]
    with replacing(out) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr(SSD_NAME, ssd)
        for inst in paths:
            if sources[inst] not in members:
                z.write(paths[inst], sources[inst])
                members.append(sources[inst])
        for name, doc in ssvs.items():
            z.writestr(name, doc)
            members.append(name)
    return tuple(members)
