"""The registry of environment and actuator loads, and a spacecraft's loads bound to its model.

Each kind is a description (a frozen dataclass of :mod:`flexfmu.config.environment`, listed in
its ``DESCRIPTIONS``: what the spacecraft loader reads, below the dynamics), one module of this
package (the readable reference: eqs., ``resolve`` and ``apply``) and one C file of
``native/c/loads/`` (its compiled twin, listed in the C registry ``FL_KINDS`` of ``fl_loads.c``).
:data:`ENVIRONMENT` / :data:`ACTUATORS` here pair each description with its module.

- :func:`from_mapping`: a ``[[environment]]`` / ``[[actuators]]`` TOML table -> a description.
- :class:`Environment`: the descriptions of a spacecraft resolved on its model (facets,
  packed parameters, inputs): :meth:`Environment.generalized_force` is the reference
  evaluation (eqs. L1, L2 of :mod:`flexfmu.loads.envbase`), :meth:`Environment.packed` the
  data of the compiled twin.

Auxiliary states: a kind whose loads carry states of their own (a thermal lag's curvature, a
thruster's delta-v, a CMG's gimbal angle) declares them in its description's ``aux_rows(name)`` (the fields of
:class:`~flexfmu.dynamics.layout.AuxState`: names, units, sizes; empty for a load without, so the
dynamics read them from config without the load physics) and defines in its module
``aux_initial(res, ctx, u)`` and ``aux_derivative(res, ctx, u)``.  :func:`aux_states`
puts them at the end of the model's state (``StateLayout.aux``), :meth:`Environment.aux_derivative`
is their reference derivative, the C twin writes them in its apply function (``fl_ctx.aux_dot``).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Optional

import numpy as np

from ..config.environment import (DESCRIPTIONS, aux_rows, check_in, default_name, describe_loads,  # noqa: F401
                                  from_mapping, kind_of as _kind_of)
from ..dynamics import eom
from ..dynamics.layout import AuxState
from ..problems import Collector, ConfigError, Problem
from . import cmg, drag, magnetic, srp, thermal, thruster
from .envbase import Accumulator, Probes, context, flow_table

_PHYSICS = {m.KIND: m for m in (srp, drag, magnetic, thermal, thruster, cmg)}
#: [[environment]] kinds: module (KIND, PAR, INPUTS, resolve, apply) and its description class
#: (config.environment.DESCRIPTIONS: the descriptions live in config, below the dynamics)
ENVIRONMENT = {kind: (_PHYSICS[kind], cls) for kind, cls in DESCRIPTIONS["environment"].items()}
#: [[actuators]] kinds
ACTUATORS = {kind: (_PHYSICS[kind], cls) for kind, cls in DESCRIPTIONS["actuators"].items()}
TABLES = {"environment": ENVIRONMENT, "actuators": ACTUATORS}
#: the kinds flexfmu ships, each with its compiled twin (checked when the core loads)
BUILTIN = frozenset(_PHYSICS)
FL_MAGIC = 0x4C464C46          # "FLFL" as a little-endian int32 (c/loads/fl_loads.h)
FL_VERSION = 3
FL_HEADER_INTS = 11
FL_ROW_INTS = 9


def kinds() -> dict:
    """Every kind name -> (module, description class)."""
    return {**ENVIRONMENT, **ACTUATORS}


def register(table: str, description: type, physics) -> None:
    """Add a load kind from outside flexfmu (a user's module, a test) to ``table``
    ("environment" or "actuators"): ``description`` its frozen dataclass (its fields are the
    TOML keys; a ``name`` field, ``problems_in(sc, c)`` and ``requests(sc)``, as
    :class:`flexfmu.config.environment.MagneticTorque`), ``physics`` its reference (``KIND``,
    ``PAR``, ``INPUTS``, ``resolve``, ``apply``; optionally ``schedule``, ``aux_initial``,
    ``aux_derivative``, ``inputs_of(spec)`` (when its inputs depend on the description, as a
    CMG's gimbal mode), as :mod:`flexfmu.loads.magnetic`).  Without a compiled twin it runs on
    simulate's Python engine; the compiled core refuses a spacecraft that uses it, naming the
    kind.  Raises ValueError on a bad table or a taken kind name."""
    if table not in TABLES:
        raise ValueError(f"table must be one of {', '.join(map(repr, TABLES))}, got {table!r}")
    kind = getattr(physics, "KIND", None)
    if not isinstance(kind, str) or not kind:
        raise ValueError(f"the physics of a load kind needs a KIND name, got {kind!r}")
    if kind in kinds():
        raise ValueError(f"a load kind named {kind!r} is already registered")
    missing = [a for a in ("PAR", "INPUTS", "resolve", "apply") if not hasattr(physics, a)]
    if missing:
        raise ValueError(f"load kind {kind!r}: its physics lacks {', '.join(missing)}")
    DESCRIPTIONS[table][kind] = description
    _PHYSICS[kind] = physics
    TABLES[table][kind] = (physics, description)


def unregister(kind: str) -> None:
    """Remove a kind added by :func:`register` (the built-in kinds stay); KeyError if absent."""
    if kind in BUILTIN:
        raise KeyError(f"{kind!r} is a built-in load kind")
    for table, reg in TABLES.items():
        if kind in reg:
            del reg[kind], DESCRIPTIONS[table][kind], _PHYSICS[kind]
            return
    raise KeyError(f"no added load kind named {kind!r}")


def _aux_of(spec, name: str) -> tuple:
    """The auxiliary states the load ``spec`` named ``name`` declares (its description's ``aux_rows``),
    as AuxState declarations."""
    return tuple(AuxState(*row) for row in getattr(spec, "aux_rows", lambda _: ())(name))


def aux_states(sc) -> tuple:
    """Every auxiliary state of ``sc``'s loads (config.environment.aux_rows) as AuxState declarations,
    in load order: the ``aux`` block of its state layout (empty without such loads)."""
    return tuple(AuxState(*row) for row in aux_rows(sc))


@dataclass(frozen=True)
class FmuVariable:
    """A load's input or parameter as an FMU variable: ``name`` '<load>.<input>', ``unit`` (None:
    dimensionless), ``description``, ``start`` its built value, ``offset`` (an input: its index in
    the input vector; a parameter: its index in the packed doubles), ``check`` of a parameter
    ('' finite, 'nonneg' >= 0, 'unit' in [0, 1])."""

    name: str
    unit: Optional[str]
    description: str
    start: float
    offset: int
    check: str


@dataclass(frozen=True)
class Environment:
    """A spacecraft's environment and actuator loads resolved on ``model``: ``loads`` (Resolved),
    ``input_names`` ('<name>.<input>') with ``offsets`` of each load's inputs and their
    ``defaults``."""

    model: object
    loads: tuple
    input_names: tuple
    offsets: tuple
    defaults: np.ndarray

    @property
    def n_inputs(self) -> int:
        return len(self.input_names)

    def inputs_of(self, u: np.ndarray, i: int) -> np.ndarray:
        return u[self.offsets[i]:self.offsets[i] + len(self.loads[i].inputs)]

    def inputs_at(self, t: float) -> np.ndarray:
        """The input vector at t [s]: the defaults, with the inputs of every kind that has a
        schedule (its module's ``schedule(spec, t)``: thruster throttles, CMG gimbal angles)."""
        u = self.defaults.copy()
        for i, ld in enumerate(self.loads):
            sched = getattr(kinds()[ld.kind][0], "schedule", None)
            if sched is not None:
                u[self.offsets[i]:self.offsets[i] + len(ld.inputs)] = sched(ld.spec, t)
        return u

    def breaks(self, stop_time: float) -> list:
        """Every switching time of a schedule (the descriptions' ``breaks()``) inside (0, stop_time)
        [s], sorted: the integration restarts there."""
        return sorted({float(t) for ld in self.loads if hasattr(ld.spec, "breaks") for t in ld.spec.breaks()
                       if 0.0 < t < stop_time})

    @property
    def n_aux(self) -> int:
        """The auxiliary states of the loads (the model layout's aux block)."""
        return self.model.layout.n_aux

    def _aux_eval(self, what: str, t: float, x: np.ndarray, orbit, u, lengths=None) -> np.ndarray:
        """Per load with states, its module's ``aux_<what>``, into the layout's aux order."""
        lay = self.model.layout
        u = self.inputs_at(t) if u is None else np.asarray(u, float)
        ctx = context(self.model, t, x, orbit, lengths)
        out = np.zeros(lay.size)
        for i, ld in enumerate(self.loads):
            if ld.aux is not None:
                out[ld.aux] = getattr(kinds()[ld.kind][0], f"aux_{what}")(ld, ctx, self.inputs_of(u, i))
        return out[lay.aux]

    def aux_derivative(self, t: float, x: np.ndarray, orbit, u: Optional[np.ndarray] = None,
                       lengths=None) -> np.ndarray:
        """Reference derivative (n_aux,) of the loads' auxiliary states x[layout.aux] at (t [s], x);
        ``lengths`` of the deploying members as :func:`envbase.context` takes them."""
        return self._aux_eval("derivative", t, x, orbit, u, lengths)

    def aux_initial(self, x: np.ndarray, orbit, t: float = 0.0) -> np.ndarray:
        """The auxiliary states (n_aux,) at the start t [s] of a run from state x (attitude etc.)."""
        return self._aux_eval("initial", t, x, orbit, None)

    def reference_derivative(self, t: float, x: np.ndarray, orbit, u: Optional[np.ndarray] = None) -> np.ndarray:
        """dx/dt of the Python reference with these loads: eom.derivative with the loads' torque
        and generalized forces as inputs, and the loads' auxiliary derivatives (what fc_rhs with
        the loads attached computes)."""
        tau, Q = self.generalized_force(t, x, orbit, u)
        _, thd, _, _, n2 = orbit.state_scalar(t)
        lay = self.model.layout
        xd, _ = eom.derivative(self.model, t, x, eom.Inputs(tau, Q, np.zeros(lay.n_wheels)), thd, n2)
        xd[lay.aux] = self.aux_derivative(t, x, orbit, u)
        return xd

    def generalized_force(self, t: float, x: np.ndarray, orbit, u: Optional[np.ndarray] = None, lengths=None):
        """Reference evaluation: (tau_cm (3,) [N m] about the CM in B, Q (n,)) of every load at
        state x, time t [s] on ``orbit`` with inputs ``u`` (default :meth:`inputs_at`) and the
        deploying members' ``lengths`` (default the profile at t; a one-sided limit at a breakpoint)."""
        u = self.inputs_at(t) if u is None else np.asarray(u, float)
        ctx = context(self.model, t, x, orbit, lengths)
        acc = Accumulator.zero(self.model.layout.n)
        for i, ld in enumerate(self.loads):
            kinds()[ld.kind][0].apply(ld, ctx, self.inputs_of(u, i), acc)
        return acc.generalized(ctx)

    def _offsets(self) -> list:
        """Per load (off_facets, off_par) in the packed doubles (:meth:`packed`)."""
        out, k = [], 0
        for ld in self.loads:
            n_f = ld.facets.packed().size if ld.facets is not None else 0
            out.append((k, k + n_f))
            k += n_f + len(ld.par)
        return out

    def fmu_inputs(self) -> list:
        """The loads' inputs as FMU input variables (:class:`FmuVariable`, ``offset`` the index in
        the input vector), names '<load name>.<input>', in :attr:`input_names` order."""
        out = []
        for i, ld in enumerate(self.loads):
            meta = kinds()[ld.kind][0].INPUT_META
            for j, v in enumerate(ld.inputs):
                unit, text = meta[v]
                out.append(FmuVariable(f"{ld.name}.{v}", None if unit == "1" else unit,
                                       f"{ld.kind} load {ld.name}: {text}", float(self.defaults[self.offsets[i] + j]),
                                       self.offsets[i] + j, ""))
        return out

    def fmu_parameters(self) -> list:
        """The loads' main parameters as FMU parameters (:class:`FmuVariable`, ``offset`` the index in
        the packed doubles of :meth:`packed`), names '<load name>.<parameter>' (each kind's
        ``FMU_PARAMETERS``)."""
        out = []
        for ld, (off_f, off_p) in zip(self.loads, self._offsets()):
            for name, (where, k), unit, text, check in kinds()[ld.kind][0].FMU_PARAMETERS:
                off = off_p + k if where == "par" else off_f + k
                value = ld.par[k] if where == "par" else ld.facets.packed()[k]
                out.append(FmuVariable(f"{ld.name}.{name}", None if unit == "1" else unit,
                                       f"{ld.kind} load {ld.name}: {text}", float(value), off, check))
        return out

    def parameter_problems(self, dv: np.ndarray) -> list:
        """What is wrong with the FMU parameters written into the packed doubles ``dv``: each
        value's check (finite; ``nonneg`` >= 0; ``unit`` in [0, 1]) and an srp load's
        specular + diffuse <= 1 (the same checks as the native FMU's, ffm_instance.c)."""
        out = []
        for p in self.fmu_parameters():
            v = float(dv[p.offset])
            if not np.isfinite(v):
                out.append(f"parameter {p.name} = {v!r}: must be finite")
            elif p.check in ("nonneg", "unit") and v < 0.0:
                out.append(f"parameter {p.name} = {v!r}: must be >= 0")
            elif p.check == "unit" and v > 1.0:
                out.append(f"parameter {p.name} = {v!r}: must be <= 1")
        for ld, (_, off_p) in zip(self.loads, self._offsets()):
            if ld.kind == "srp" and float(dv[off_p + 1]) + float(dv[off_p + 2]) > 1.0:
                out.append(f"parameters {ld.name}.specular + {ld.name}.diffuse = "
                           f"{float(dv[off_p + 1]) + float(dv[off_p + 2])!r}: must be <= 1 (the rest is absorbed)")
        return out

    def packed(self, kind_index) -> tuple[np.ndarray, np.ndarray]:
        """(iv int32, dv float64): the data of c/loads/fl_loads.h.  ``kind_index(name)`` gives
        the C registry index of a kind."""
        n = self.model.layout.n
        rows, dv = [], []
        for i, ld in enumerate(self.loads):
            fac = ld.facets.packed() if ld.facets is not None else np.zeros(0)
            off_f = len(dv)
            dv.extend(fac.tolist())
            off_p = len(dv)
            dv.extend(np.asarray(ld.par, float).tolist())
            a = ld.aux if ld.aux is not None else slice(self.model.layout.aux.start, self.model.layout.aux.start)
            rows.append([kind_index(ld.kind), ld.facets.count if ld.facets is not None else 0, off_f,
                         len(ld.par), off_p, self.offsets[i], a.stop - a.start, a.start - self.model.layout.aux.start,
                         ld.dep])
        # the deployment-flow table (envbase.flow_table: the CM velocity's share of l'), after the loads
        # so that the loads' offsets (FMU parameters) do not depend on it
        off_flow = len(dv)
        dv.extend(flow_table(self.model).reshape(-1).tolist())
        n_ints = FL_HEADER_INTS + FL_ROW_INTS * len(rows)
        head = [FL_MAGIC, FL_VERSION, FL_HEADER_INTS, n_ints, len(dv), n, len(self.loads), self.n_inputs, self.n_aux,
                len(self.model.deploying), off_flow]
        iv = np.array(head + [v for r in rows for v in r], np.int32)
        return iv, np.array(dv, float)


def resolve(model, environment=None, actuators=None) -> Optional[Environment]:
    """The :class:`Environment` of ``model``'s spacecraft (or of the given descriptions); None
    when there is no load."""
    sc = model.spacecraft
    env = tuple(getattr(sc, "environment", ()) if environment is None else environment)
    act = tuple(getattr(sc, "actuators", ()) if actuators is None else actuators)
    if not env and not act:
        return None
    # names and checks need the descriptions on the spacecraft
    sc2 = dataclasses.replace(sc, environment=env, actuators=act) if (environment is not None
                                                                      or actuators is not None) else sc
    c = Collector()
    check_in(sc2, c)
    c.raise_if_any()
    specs = [(t, i, s) for t, group in (("environment", env), ("actuators", act)) for i, s in enumerate(group)]
    probes = Probes(model, [r for _, _, s in specs for r in s.requests(sc2)])
    loads, names, offsets, defaults = [], [], [], []
    for table, i, spec in specs:
        name = default_name(sc2, table, i)
        mod = kinds()[_kind_of(spec)][0]
        ld = mod.resolve(spec, model, probes, name)
        if _aux_of(spec, name):
            declared = [a.name for a in _aux_of(spec, name)]
            if [a.name for a in model.layout.aux_states if a.load == name] != declared:
                raise ValueError(f"{table}[{i}] {ld.kind} {name!r} has the states {', '.join(declared)}, which the "
                                 "model's state layout does not hold: build the model with this load on its spacecraft")
            ld = dataclasses.replace(ld, aux=model.layout.aux_slice(name))
        offsets.append(len(names))
        names += [f"{name}.{v}" for v in ld.inputs]
        defaults += list(ld.defaults)
        loads.append(ld)
    return Environment(model, tuple(loads), tuple(names), tuple(offsets), np.array(defaults, float))


def aux_initial(model, orbit, x: np.ndarray) -> np.ndarray:
    """The initial auxiliary states (n_aux,) of ``model``'s loads for a run from state x at t = 0
    (empty without such loads)."""
    if not model.layout.n_aux:
        return np.zeros(0)
    return resolve(model).aux_initial(x, orbit)


def _inputs_of(spec) -> tuple:
    """The input names of the load ``spec`` (its module's ``inputs_of(spec)``, else its INPUTS)."""
    mod = kinds()[_kind_of(spec)][0]
    return mod.inputs_of(spec) if hasattr(mod, "inputs_of") else tuple(mod.INPUTS)


def refuse_in_fmu(sc, file: str = "") -> None:
    """ConfigError naming ``file`` and the key of what an FMU cannot honour: a thruster's or CMG's
    schedule ``on`` (an FMU takes the throttle and the gimbal motion as inputs, and a schedule
    accepted there must not be silently dropped).  Everything else of the environment and
    actuator loads is in both FMU kinds: their inputs and main parameters are FMU variables
    (:meth:`Environment.fmu_inputs`), their auxiliary states FMU states, and the time-table
    ``[[loads]]`` are added to the torque and force inputs."""
    problems = []
    for table in TABLES:
        for i, spec in enumerate(getattr(sc, table, ())):
            if getattr(spec, "on", ()):
                name = default_name(sc, table, i)
                inputs = ", ".join(_inputs_of(spec))
                problems.append(Problem(f"{table}[{i}].on", f"the schedule of {_kind_of(spec)} {name!r} is applied "
                                        "by flexfmu simulate only: in an FMU drive its inputs "
                                        f"{name}.{{{inputs}}} from the master instead, or remove 'on' to build "
                                        "an FMU", file or None))
    if problems:
        raise ConfigError(problems)
