"""The FMI 3.0 modelDescription.xml and sources/buildDescription.xml of a native spacecraft
FMU (``native_build.build_native_fmu(..., fmi_version=3)``).

The variables are the FMI 2.0 FMU's (``native_build._Tables.variables``: the same names, value
references, causalities, variabilities, units, descriptions and start values), as FMI 3.0
``<Float64>`` and ``<Boolean>`` elements, plus the two FMI 3.0 needs (``fmi3/fmi3_api.c``):

* ``time`` (causality ``independent``: FMI 3.0 requires exactly one);
* ``tumble_margin``: the event indicator's variable, ``tumble_limit - max(|pitch|, |roll|,
  |yaw|)`` [rad] (FMI 3.0 declares event indicators as variables in ``<ModelStructure>``).

``<ModelStructure>``: ``<Output>`` as the FMI 2.0 FMU (the continuous states and inputs each
output depends on, ``dependenciesKind`` "dependent"), ``<ContinuousStateDerivative>`` with the
dependencies the builder found by perturbation (value references of states and inputs),
``<InitialUnknown>`` for the outputs (their initial dependencies) and the states and
derivatives (no attribute: they depend on every parameter), ``<EventIndicator>``.
"""
from __future__ import annotations

from typing import Any
from xml.dom.minidom import parseString
from xml.etree.ElementTree import Element, SubElement, tostring

TIME_NAME = "time"
MARGIN_NAME = "tumble_margin"


def extra_variables(n_vars: int) -> list[dict]:
    """The variables FMI 3.0 adds after the FMI 2.0 table (value references n_vars, n_vars + 1)."""
    return [
        dict(name=TIME_NAME, valueReference=n_vars, type="Real", causality="independent", variability="continuous",
             initial=None, start=None, unit="s", description="simulation time"),
        dict(name=MARGIN_NAME, valueReference=n_vars + 1, type="Real", causality="local", variability="continuous",
             initial="calculated", start=None, unit="rad",
             description="event indicator: tumble_limit - max(|pitch|, |roll|, |yaw|); the tumble limit is reached "
                         "where it crosses zero"),
    ]


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(float(v))


def model_description_3(variables: list[dict], *, units_xml, units: dict, token: str, model_identifier: str,
                        model_name: str, description: str, initial_deps: dict, default_experiment: dict,
                        generation_tool: str, log_categories) -> bytes:
    """The FMI 3.0 modelDescription.xml (bytes) of ``variables`` (the FMI 2.0 table plus
    :func:`extra_variables`); ``units_xml(root, used)`` writes ``<UnitDefinitions>``."""
    root = Element("fmiModelDescription", {
        "fmiVersion": "3.0", "modelName": model_name, "instantiationToken": token, "description": description,
        "author": "flexfmu", "generationTool": generation_tool, "variableNamingConvention": "structured"})
    common = {"modelIdentifier": model_identifier, "needsExecutionTool": "false",
              "canBeInstantiatedOnlyOncePerProcess": "false", "canGetAndSetFMUState": "true",
              "canSerializeFMUState": "true", "providesDirectionalDerivatives": "true",
              "providesAdjointDerivatives": "false", "providesPerElementDependencies": "false"}
    SubElement(root, "ModelExchange", {**common, "needsCompletedIntegratorStep": "false",
                                       "providesEvaluateDiscreteStates": "false"})
    SubElement(root, "CoSimulation", {**common, "canHandleVariableCommunicationStepSize": "true",
                                      "maxOutputDerivativeOrder": "0", "providesIntermediateUpdate": "false",
                                      "mightReturnEarlyFromDoStep": "false",
                                      "canReturnEarlyAfterIntermediateUpdate": "false", "hasEventMode": "false",
                                      "providesEvaluateDiscreteStates": "false"})
    units_xml(root, [v.get("unit") for v in variables])
    lc = SubElement(root, "LogCategories")
    for name, text in log_categories:
        SubElement(lc, "Category", name=name, description=text)
    SubElement(root, "DefaultExperiment", {k: _fmt(v) for k, v in default_experiment.items()})
    mv = SubElement(root, "ModelVariables")
    vr = {v["name"]: v["valueReference"] for v in variables}
    for v in sorted(variables, key=lambda v: v["valueReference"]):
        _variable(mv, v, vr, units)
    ms = SubElement(root, "ModelStructure")
    by_vr = sorted(variables, key=lambda v: v["valueReference"])
    outs = [v for v in by_vr if v["causality"] == "output"]
    derivs = [v for v in by_vr if v.get("derivative_of")]
    states = [vv for vv in by_vr if vv["name"] in {d["derivative_of"] for d in derivs}]
    for v in outs:      # as the FMI 2.0 FMU: the states and inputs of model exchange
        deps = sorted(vr[n] for n in v["dependencies"])
        kinds = {"dependenciesKind": " ".join(["dependent"] * len(deps))} if deps else {}   # no structure
        SubElement(ms, "Output", valueReference=str(v["valueReference"]), dependencies=" ".join(map(str, deps)),
                   **kinds)
    for v in derivs:
        deps = sorted(vr[n] for n in v["dependencies"])
        SubElement(ms, "ContinuousStateDerivative", valueReference=str(v["valueReference"]),
                   dependencies=" ".join(map(str, deps)))
    initial: list[tuple[int, Any]] = []
    for v in outs:
        deps = sorted(vr[n] for n in initial_deps.get(v["name"], []))
        initial.append((v["valueReference"], " ".join(map(str, deps))))
    for v in states + derivs:       # computed from every parameter and input: no dependencies attribute (= all)
        initial.append((v["valueReference"], None))
    for ref, deps in sorted(initial, key=lambda r: r[0]):
        attrs = {"valueReference": str(ref)}
        if deps is not None:
            attrs["dependencies"] = deps
        SubElement(ms, "InitialUnknown", attrs)
    SubElement(ms, "EventIndicator", valueReference=str(vr[MARGIN_NAME]))
    return parseString(tostring(root, "UTF-8")).toprettyxml(indent="  ", encoding="UTF-8")


def _variable(parent, v: dict, vr: dict, units: dict) -> None:
    tag = "Boolean" if v["type"] == "Boolean" else "Float64"
    attrs = {"name": v["name"], "valueReference": str(v["valueReference"]), "description": v["description"],
             "causality": v["causality"], "variability": v["variability"]}
    if v.get("initial"):
        attrs["initial"] = v["initial"]
    if v.get("start") is not None:
        attrs["start"] = _fmt(bool(v["start"]) if tag == "Boolean" else v["start"])
    if tag == "Float64" and v.get("unit"):
        attrs["unit"] = v["unit"]
        if units[v["unit"]][2] and v["unit"].startswith("rad"):
            attrs["displayUnit"] = units[v["unit"]][2][0][0]
    if v.get("derivative_of"):
        attrs["derivative"] = str(vr[v["derivative_of"]])
    if v.get("reinit"):
        attrs["reinit"] = "true"
    SubElement(parent, tag, attrs)


def build_description_3(model_identifier: str, sources: list[str]) -> bytes:
    """sources/buildDescription.xml: the C99 sources of the binary, linked with libm."""
    root = Element("fmiBuildDescription", fmiVersion="3.0")
    bc = SubElement(root, "BuildConfiguration", modelIdentifier=model_identifier)
    fs = SubElement(bc, "SourceFileSet", language="C99")
    for name in sources:
        SubElement(fs, "SourceFile", name=name)
    SubElement(bc, "Library", name="m")
    return parseString(tostring(root, "UTF-8")).toprettyxml(indent="  ", encoding="UTF-8")
