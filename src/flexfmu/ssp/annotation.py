"""The flexfmu annotation of an SSD: master settings SSP 1.0 has no element for.

Inside ``ssd:DefaultExperiment/ssd:Annotations``, one
``ssc:Annotation type="org.flexfmu.master"`` holding::

    <fx:Master xmlns:fx="urn:flexfmu:ssp:1" step="1.0" algorithm="gauss-seidel"
               extrapolation="0" orbitPeriod="5400.0">
      <fx:Adaptive rtol="..." atol="..." minTicks="1" maxTicks="1024"/>   (optional)
      <fx:Rate component="sc" rate="2"/>                                   (rates != 1)
      <fx:Record interval="1.0"> <fx:Variable name="sc.pitch"/> ... </fx:Record>
      <fx:Stop variable="sc.pitch" limit="1.5707963" verdict="tumbled"/>
    </fx:Master>

An SSP without it (one written by another tool) needs the step from ``flexfmu run --set
experiment.step=...``; :mod:`.reader` reads it back."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

from .schema import NS as SSP

TYPE = "org.flexfmu.master"
NS = "urn:flexfmu:ssp:1"


@dataclass(frozen=True)
class MasterSettings:
    """``step`` [s] and the other master settings of a flexfmu scenario."""

    step: float
    algorithm: str = "gauss-seidel"
    extrapolation: int = 0
    orbit_period: Optional[float] = None
    adaptive: Optional[dict] = None          # rtol, atol, min_ticks, max_ticks
    rates: dict = field(default_factory=dict)
    record: tuple = ()
    record_interval: Optional[float] = None
    stop: tuple = ()                         # (variable, limit, verdict)


def element(ms: MasterSettings):
    """The ssc:Annotation element (lxml) holding ``ms``."""
    from lxml import etree             # lazy: lxml loads only when an SSP is written

    ann = etree.Element(f"{{{SSP['ssc']}}}Annotation", type=TYPE)
    m = etree.SubElement(ann, f"{{{NS}}}Master", nsmap={"fx": NS}, step=repr(float(ms.step)),
                         algorithm=ms.algorithm, extrapolation=str(ms.extrapolation))
    if ms.orbit_period is not None:
        m.set("orbitPeriod", repr(float(ms.orbit_period)))
    if ms.adaptive is not None:
        a = ms.adaptive
        etree.SubElement(m, f"{{{NS}}}Adaptive", rtol=repr(float(a["rtol"])), atol=repr(float(a["atol"])),
                         minTicks=str(a["min_ticks"]), maxTicks=str(a["max_ticks"]))
    for comp, rate in ms.rates.items():
        if rate != 1:
            etree.SubElement(m, f"{{{NS}}}Rate", component=comp, rate=str(rate))
    if ms.record or ms.record_interval is not None:
        r = etree.SubElement(m, f"{{{NS}}}Record")
        if ms.record_interval is not None:
            r.set("interval", repr(float(ms.record_interval)))
        for v in ms.record:
            etree.SubElement(r, f"{{{NS}}}Variable", name=v)
    for var, limit, verdict in ms.stop:
        etree.SubElement(m, f"{{{NS}}}Stop", variable=var, limit=repr(float(limit)), verdict=verdict)
    return ann
