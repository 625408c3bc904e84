"""Build native spacecraft FMUs: Model Exchange and Co-Simulation in one FMU, FMI 2.0 or 3.0,
compiled from the C core (``src/flexfmu/native/c``) and its FMI wrapper (``native/c/fmi2``;
FMI 3.0: the same instance logic ``fmi2/ffm_instance.c`` under ``native/c/fmi3/fmi3_api.c``,
model description by ``native_md3``); no Python at run time.

    from flexfmu.fmi.native_build import build_native_fmu
    path = build_native_fmu("sfu", "fmus")                   # -> fmus/sfu.fmu (FMI 2.0)
    path = build_native_fmu("sfu", "fmus/3", fmi_version=3)  # -> fmus/3/sfu.fmu (FMI 3.0)

The interface is the pythonfmu spacecraft FMU's (``spacecraft_slave.py``): the builder
instantiates that slave and takes its variable table (names, value references, causality,
variability, units, descriptions, start values) and its initial dependencies, so that both
kinds of FMU have the same variables, parameters and ``<ModelStructure>`` outputs.  Model
exchange adds one local variable per continuous state (``state.q0``, ``state.omega_x``,
``state.<coordinate>``, ``state.<coordinate>_rate``, ``state.<wheel>.speed``, the loads'
auxiliary states ``state.<load>.<state>``: a thermal lag's ``kappa_x/y/z``, a thruster's
``dv_x/y/z``) and its derivative (``der(state.q0)``, ...), appended after the slave's value
references, and one event indicator (the tumble limit).

Parameters without Python: the wrapper applies at ``fmi2ExitInitializationMode``

* the initial libration angles and rates (computed in C as ``simulate.initial_state``);
* the tip initial values: ``p0`` is linear in each tip (the member's first eigenmode scaled to
  the tip, ``structure._initial_shape``), so the builder stores one shape per tip (from two
  variant builds, checked linear with a third);
* the deployment schedule (start, duration, from, to, acceleration, enabled): runtime data of
  the block's deploying-member rows, breakpoints and velocity jumps recomputed in C;
* the modal damping ratios: the damping matrices are linear in each ratio, so the builder
  stores per ratio the block entries it changes per unit (checked linear likewise);
* ``rtol`` and ``tumble_limit`` (tunable);
* the loads' auxiliary states: each a constant, or the load's state at rest solved from the
  compiled derivative at t0 with the current inputs (:func:`_aux_starts`).

Structural parameters are fixed at build time: ``stiffening`` (it changes the point tables)
accepts only the value built with (rebuild with ``overrides={"options.stiffening": False}``),
and ``linear = true`` (the linear equations are computed in Python) is refused with a message
that names the pythonfmu FMU.

The model data is compiled in (``sources/ffm_data.c``, hex-float literals: exact), not read
from ``resources/``: the binary cannot disagree with its data, nothing is opened at
``fmi2Instantiate`` whatever ``fmuResourceLocation`` a host passes, and ``sources/`` rebuilds
the identical FMU elsewhere (``fmpy.build.build_platform_binary``).  The GUID is hashed from
the sources, the data and the model description.  ``binaries/linux64/<id>.so`` is compiled
with the system C compiler (``-Wall -Wextra -Werror``, ``-fvisibility=hidden`` and a version
script: only the ``fmi2*`` (``fmi3*``) functions are exported; libc and libm only).
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import platform
import re
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any, Mapping, Optional, Union
from xml.dom.minidom import parseString
from xml.etree.ElementTree import Element, SubElement, tostring

import numpy as np

from .. import native
from ..config import CENTRAL, builtin_names, builtin_path, load_spacecraft, loads_spacecraft
from ..config.loader import variant_toml
from ..config.model import MAX_TIP_FRACTION
from ..dynamics.eom import Inputs, derivative
from ..dynamics.outputs import core_output_specs, needs_dynamics
from ..dynamics.structure import build
from ..loads import registry
from ..loads.native import NativeLoads, _lib
from ..loads.table import Load
from ..native import Core, pack
from ..native import build as core_build
from ..propagate import absolute_tolerances, initial_state
from . import native_md3
from .build import BUILD_INFO, UNITS, _build_lock, _ident, _write_atomically, read_build_info
from .build import _units_xml as _unit_definitions
from .parameters import spacecraft_inputs, spacecraft_parameters

HERE = Path(__file__).resolve().parent
PACKAGE_DIR = HERE.parent
CORE_DIR = PACKAGE_DIR / "native" / "c"
WRAPPER_DIR = CORE_DIR / "fmi2"
WRAPPER3_DIR = CORE_DIR / "fmi3"
# the environment and actuator loads come from the core's own list (native/build.py), flattened into sources/
CORE_SOURCES = ("flexcore.c", "dop853.c", "propagate.c") + tuple(Path(f).name for f in core_build.LOAD_SOURCES)
CORE_HEADERS = ("flexcore.h", "dop853.h", "propagate.h") + tuple(Path(f).name for f in core_build.LOAD_HEADERS)
_CORE_PATHS = {Path(f).name: f for f in core_build.LOAD_SOURCES + core_build.LOAD_HEADERS}
WRAPPER_SOURCES = ("ffm_instance.c", "ffm_wrap.c", "fmi2_api.c")
WRAPPER_HEADERS = ("ffm.h", "ffm_instance.h", "ffm_wrap.h", "fmi2Functions.h", "fmi2FunctionTypes.h",
                   "fmi2TypesPlatform.h", "fmi2_cosim.h")
# FMI 3.0: the same instance logic (fmi2/ffm_instance.c, ffm.h, ffm_wrap.c), the FMI 3.0 layer and headers
INSTANCE_FILES = ("ffm_instance.c", "ffm_wrap.c", "ffm.h", "ffm_instance.h", "ffm_wrap.h")
WRAPPER3_FILES = ("fmi3_api.c", "fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h", "fmi3_absent.h")
# what every FMI wrapper shares (logging, state names, FMU-state functions), either version
COMMON_DIR = CORE_DIR / "fmi_common"
COMMON_FILES = ("fmi_common.c", "fmi_common.h")
FMI_VERSIONS = (2, 3)
DATA_SOURCE = "ffm_data.c"
GUID_PLACEHOLDER = "@FLEXFMU-NATIVE-GUID@"
FINGERPRINT_PLACEHOLDER = "0x0123456789abcdefULL /* @FINGERPRINT@ */"
NATIVE_KIND = "spacecraft-native"
# the parts of flexfmu a native FMU's tables are computed from (its rebuild fingerprint)
FINGERPRINTED = ("config", "data", "dynamics", "fem", "native", "loads", "fmi/spacecraft_slave.py", "fmi/slavebase.py",
                 "fmi/parameters.py", "fmi/model_equations.py",
                 "fmi/native_build.py", "fmi/native_md3.py", "fmi/build.py", "simulate.py", "orbit.py")
# units the states and derivatives add to the slave's
EXTRA_UNITS = {"1/s": ({"s": -1}, 1.0, []), "1/(m.s)": ({"m": -1, "s": -1}, 1.0, [])}
DERIVATIVE_UNIT = {None: "1/s", "1": "1/s", "rad": "rad/s", "rad/s": "rad/s2", "m": "m/s", "m/s": "m/s2",
                   "1/m": "1/(m.s)"}
# how the FMU starts a load's auxiliary state (ffm.h FFM_AUX_*, _aux_starts)
AUX_VALUE, AUX_REST = "FFM_AUX_VALUE", "FFM_AUX_REST"
AUX_REST_TOLERANCE = 1e-9   # |x_dot| at the load's initial value, per unit slope x state scale: "at rest"
LOG_CATEGORIES = (
    ("logEvents", "time events (deployment breakpoints, velocity jumps) and state events (tumble limit)"),
    ("logStatusWarning", "messages with fmi2Warning status"),
    ("logStatusDiscard", "messages with fmi2Discard status (always forwarded)"),
    ("logStatusError", "messages with fmi2Error status (always forwarded)"),
    ("logStatusFatal", "messages with fmi2Fatal status (always forwarded)"),
    ("logAll", "all messages"),
)
TIP_PROBE = 1e-4           # [m] tip of the variant builds that measure the tip shapes (linear: any small value)
ZETA_PROBE = 0.5           # damping ratio of the variant builds that measure the damping patches


class NativeBuildError(RuntimeError):
    """The native FMU cannot be built (no compiler, the compiler failed, a table without a
    native equivalent); the message says what and where."""


# ------------------------------------------------------------------------------ the source
def _source_text(spacecraft: Union[str, Path], overrides: Optional[Mapping[str, Any]], name: Optional[str]):
    """(TOML text, file label, Spacecraft) of a built-in name or TOML path, with ``overrides``
    applied (a variant renamed ``name``, default the spacecraft's own name)."""
    src = str(spacecraft)
    sc = load_spacecraft(src, overrides=overrides)      # ConfigError (unknown name, missing file, invalid) first
    path = builtin_path(src) if src in builtin_names() else Path(src)
    if overrides or name:
        text = variant_toml(src, dict(overrides or {}), name or sc.name)
    else:
        text = Path(path).read_text(encoding="utf-8")
    sc = loads_spacecraft(text, file=str(path))
    if sc.name == "spacecraft" and src not in builtin_names() and not re.search(r"^name\s*=", text, re.M):
        text = f'name = "{Path(path).stem}"\n' + text         # the pythonfmu builder's rule
        sc = loads_spacecraft(text, file=str(path))
    # a load's schedule (on) is not in FMUs; its auxiliary states are states of this FMU (_aux_starts)
    registry.refuse_in_fmu(sc, str(path))
    return text, str(path), sc


def _slave(text: str, work: Path):
    """The pythonfmu slave of ``text``, initialized: the authority on the variables."""
    from . import spacecraft_slave  # lazy: it imports pythonfmu (heavy, optional) and runs the FMU bootstrap

    res = work / "slave" / "resources"          # its parent holds no modelDescription.xml
    res.mkdir(parents=True)
    (res / "spacecraft.toml").write_text(text, encoding="utf-8")
    slave = spacecraft_slave.SpacecraftSlave(instance_name="flexfmu-native-build", resources=str(res))
    slave.setup_experiment(0.0)
    slave.exit_initialization_mode()
    if slave._init_error:
        raise NativeBuildError(f"the spacecraft slave does not initialize: {slave._init_error}")
    return slave


# ------------------------------------------------------------------------------ the tables
@dataclass(frozen=True)
class _Tables:
    """Everything ffm_data.c and modelDescription.xml are written from."""

    model: Any                      # SystemModel
    variables: list                 # the slave's variable dicts (by value reference) + states + derivatives
    n_slave: int                    # value references below this are the slave's
    inputs: list                    # (name, role, index, start, nominal)
    params: list                    # (name, type, tunable, role, index, start)
    outputs: list                   # (name, dynamic)
    var_kind: list                  # per value reference (kind, index)
    state_names: list
    atol: np.ndarray
    nominal: np.ndarray
    tips: list                      # (has_shape, deploy, bound_length, bound_what)
    tip_shape: np.ndarray           # (n_tips, n)
    damp_first: list
    damp_patch: list                # (offset, unit)
    deploys: list                   # (name, L, rigid_below, flexible)
    block: Any                      # flexfmu.native.Block
    loads: tuple                    # (fl iv, fl dv, n load inputs, fp_orbit constants): _loads_data
    tables: tuple                   # (tables, doubles, break times) of the [[loads]] time tables: _table_data
    aux_starts: list                # per auxiliary state of the loads: (FFM_AUX_*, value): _aux_starts


def _input_roles(model, slave_vars, env=None) -> list:
    """(name, role, index, start, nominal) of the slave's inputs, in value-reference order: the roles
    of the one input table (flexfmu.fmi.parameters.spacecraft_inputs; ``env``: the model's loads,
    whose inputs are FFM_IN_LOAD)."""
    table = {i.name: i for i in spacecraft_inputs(model, env)}
    floor = {"FFM_IN_THETA_DOT": 1e-3, "FFM_IN_N2": 1e-6, "FFM_IN_LOAD": 1.0}   # nominal of a zero start
    out = []
    for v in slave_vars:
        if v["causality"] != "input":
            continue
        n, start, i = v["name"], float(v["start"]), table.get(v["name"])
        if i is None:
            raise NativeBuildError(f"input {n!r} of the spacecraft slave has no native equivalent")
        out.append((n, i.role, i.index, start, (abs(start) or floor[i.role]) if i.role in floor else 1.0))
    return out


def _param_roles(model, slave_vars, damp_names, env=None) -> list:
    """(name, type, tunable, role, index, start, check) of the slave's parameters, in value-reference
    order: the roles of the one parameter table (flexfmu.fmi.parameters.spacecraft_parameters;
    ``env``: the model's loads, whose parameters are FFM_PAR_LOAD at their loads-data offset)."""
    table = {p.name: p for p in spacecraft_parameters(model, env)}
    damp = {f"{name}.damping_ratio": g for g, name in enumerate(damp_names)}
    out = []
    for v in slave_vars:
        if v["causality"] != "parameter":
            continue
        n, p = v["name"], table.get(v["name"])
        if p is None:
            raise NativeBuildError(f"parameter {n!r} of the spacecraft slave has no native equivalent")
        index = damp[n] if p.role == "FFM_PAR_DAMPING" else p.index     # the order of _damping_patches
        out.append((n, "FFM_BOOLEAN" if v["type"] == "Boolean" else "FFM_REAL", int(v["variability"] == "tunable"),
                    p.role, index, float(v["start"]), p.check))
    return out


def _state_variables(model, first_vr: int) -> tuple[list, list]:
    """(state variable dicts, derivative variable dicts) of model exchange, value references from first_vr."""
    spec = {s.name: s for s in core_output_specs(model)}
    lay = model.layout
    rows = [(f"q{i}", spec[f"q{i}"]) for i in range(4)] + [(f"omega_{a}", spec[f"omega_{a}"]) for a in "xyz"]
    rows += [(c.name, spec[c.name]) for c in lay.coordinates] + [(f"{c.name}_rate", spec[f"{c.name}_rate"])
                                                                 for c in lay.coordinates]
    rows += [(f"{w}.speed", spec[f"{w}.speed"]) for w in lay.wheel_names]
    rows += [(a.name, spec[a.name]) for a in lay.aux_states]       # the loads' states (thermal lag, delta-v)
    if len(rows) != lay.size:
        raise NativeBuildError(f"{len(rows)} state names for a state of {lay.size}")
    velocity = set(range(4, 7)) | set(range(7 + lay.n, 7 + 2 * lay.n))        # what a velocity jump changes
    states, derivs = [], []
    for i, (name, s) in enumerate(rows):
        unit = None if s.unit == "1" else s.unit
        states.append(dict(name=f"state.{name}", valueReference=first_vr + i, type="Real", causality="local",
                           variability="continuous", initial="calculated", start=None, unit=unit,
                           reinit=i in velocity,
                           description=f"continuous state (model exchange): {s.description}"))
    for i, (name, s) in enumerate(rows):
        unit = None if s.unit == "1" else s.unit
        if unit not in DERIVATIVE_UNIT:
            raise NativeBuildError(f"state {name!r} has the unit {unit!r}, whose time derivative has no unit here "
                                   f"(flexfmu.fmi.native_build.DERIVATIVE_UNIT: {sorted(map(str, DERIVATIVE_UNIT))})")
        derivs.append(dict(name=f"der(state.{name})", valueReference=first_vr + lay.size + i, type="Real",
                           causality="local", variability="continuous", initial="calculated", start=None,
                           unit=DERIVATIVE_UNIT[unit], derivative_of=f"state.{name}",
                           description=f"time derivative of state.{name}"))
    return states, derivs


def _nominals(model, theta_dot: float) -> np.ndarray:
    """Typical magnitudes of the state (fmi2GetNominalsOfContinuousStates: CVode's absolute
    tolerance is rtol times these): quaternion 1, rates the orbital rate, elastic coordinates
    1 cm (or 0.01 rad) and their rates 1 mm/s, wheel speeds 1 rad/s or their initial value,
    the loads' auxiliary states their declared size (AuxState.scale: kappa0 [1/m], 1 mm/s)."""
    lay = model.layout
    nom = np.ones(lay.size)
    nom[lay.omega] = abs(theta_dot) or 1e-3
    nom[lay.p] = 1e-2
    nom[lay.p_dot] = 1e-3
    speeds = [abs(w.speed) for w in model.spacecraft.wheels]
    nom[lay.wheels] = [max(1.0, s) for s in speeds]
    nom[lay.aux] = [a.scale for a in lay.aux_states]
    return nom


def _aux_probes(model, orbit) -> list:
    """(t [s], x) where :func:`_aux_starts` asks the loads for their initial states: the built
    start, and two other attitudes at a third and two thirds of the orbit (never all in eclipse)."""
    lay = model.layout
    period = getattr(orbit, "period", math.inf)
    dt = period / 3 if math.isfinite(period) and period > 0 else 100.0
    rng = np.random.default_rng(3)
    x0 = initial_state(model, orbit)
    probes = [(0.0, x0)]
    for k in (1, 2):
        x = x0.copy()
        q = np.array([1.0, *(0.4 * rng.standard_normal(3))])
        x[lay.quaternion] = q / np.linalg.norm(q)
        probes.append((k * dt, x))
    return probes


def _aux_starts(model, env, orbit) -> list:
    """Per auxiliary state of the loads (layout order), how the FMU starts it at initialization,
    measured from the loads' own initial values (flexfmu.loads.registry aux_initial, as
    flexfmu.propagate.initial_state) at :func:`_aux_probes`:

    * (FFM_AUX_REST, 0): the load's state at rest, where its own derivative vanishes (a thermal lag
      from the quasi-static curvature, which depends on the attitude, the Sun input and the orbit):
      the FMU solves x_dot = 0 for it with the compiled derivative at t0 and the inputs then;
    * (FFM_AUX_VALUE, v): an initial value v that does not depend on the state or time (a thruster's
      delta-v 0, a thermal lag's ``initial_curvature``).

    NativeBuildError names the state whose initial value is neither."""
    lay = model.layout
    if not lay.n_aux:
        return []
    probes = _aux_probes(model, orbit)
    starts = [env.aux_initial(x, orbit, t) for t, x in probes]
    out = []
    for j, a in enumerate(lay.aux_states):
        values = [float(st[j]) for st in starts]
        at_rest = True
        for (t, x), st in zip(probes, starts):
            xr = x.copy()
            xr[lay.aux] = st
            f0 = env.aux_derivative(t, xr, orbit)[j]
            xr[lay.aux.start + j] += a.scale
            slope = env.aux_derivative(t, xr, orbit)[j] - f0
            at_rest &= bool(slope != 0.0 and abs(f0) <= AUX_REST_TOLERANCE * abs(slope))
        if at_rest:
            out.append((AUX_REST, 0.0))
        elif all(v == values[0] for v in values):
            out.append((AUX_VALUE, values[0]))
        else:
            raise NativeBuildError(f"the initial value of the load state {a.name!r} ({values}) depends on the "
                                   "attitude or time and is not the load's state at rest: the native FMU cannot start "
                                   "it (flexfmu.fmi.native_build._aux_starts)")
    return out


def _tip_override_keys(slave) -> dict:
    """tip parameter name -> its configuration override key, from the slave's parameter table
    (flexfmu.fmi.parameters: it alone decides a tip's direction)."""
    return {n: p.key for n, p in slave._params.items() if p.role == "FFM_PAR_TIP"}


def _member_config(sc, member: str):
    return sc.central.beam if member == CENTRAL else sc.member(member)


def _tip_tables(text, file, sc, model, slave):
    """Per tip parameter: (has_shape, deploy index, bound length, bound words) and its shape
    d p0 / d tip (n,), from variant builds with every tip at 0, TIP_PROBE and 2 TIP_PROBE."""
    keys = _tip_override_keys(slave)
    names = [f"{t}0" for t in model.tips]
    dep_index = {dm.name: d for d, dm in enumerate(model.deploying)}
    info, shaped = [], []
    for nm in names:
        key = keys.get(nm)
        if key is None:
            raise NativeBuildError(f"tip parameter {nm!r}: the slave gives no override key")
        member = key.split(".")[0]
        cfg = _member_config(sc, member)
        has = not cfg.initial_modes
        if member == CENTRAL:
            bound = (cfg.length / 2, "half-length", -1)
        elif cfg.deploy is not None:
            bound = (cfg.deploy.from_length, "initial length deploy.from", dep_index[member])
        else:
            bound = (cfg.length, "length", -1)
        info.append((int(has), bound[2], float(bound[0]), bound[1]))
        if has:
            shaped.append(key)
    n = model.layout.n
    shape = np.zeros((len(names), n))
    if shaped:
        p = {}
        for k in (0.0, 1.0, 2.0):
            ov = {key: k * TIP_PROBE for key in shaped}
            p[k] = build(loads_spacecraft(text, file=file, overrides=ov)).p0
        diff = (p[1.0] - p[0.0]) / TIP_PROBE
        if not np.allclose(p[2.0] - p[0.0], 2.0 * (p[1.0] - p[0.0]), rtol=1e-12, atol=1e-300):
            raise NativeBuildError("the initial elastic state is not linear in the tip values: the native FMU "
                                   "cannot apply them")
        for j, t in enumerate(model.tips):
            if info[j][0]:
                shape[j] = diff * (np.asarray(model.tips[t]) != 0.0)
    return info, shape


def _damped_members(slave_vars) -> list:
    """Member names of the damping-ratio parameters (``<member>.damping_ratio``, the
    configuration's override key too), in value-reference order."""
    return [v["name"][:-len(".damping_ratio")] for v in slave_vars
            if v["causality"] == "parameter" and v["name"].endswith(".damping_ratio")]


def _damping_patches(text, file, model, block, damp_names):
    """Per damping ratio: the block entries it changes, per unit ratio (damp_first, patches),
    from variant builds with every ratio at 0, ZETA_PROBE and ZETA_PROBE / 2."""
    if not damp_names:
        return [0], []
    dv = {}
    for z in (0.0, ZETA_PROBE, ZETA_PROBE / 2):
        b = pack(build(loads_spacecraft(text, file=file, overrides={f"{m}.damping_ratio": z for m in damp_names})))
        if not np.array_equal(b.iv, block.iv):
            raise NativeBuildError("the damping ratios change the layout of the data block: the native FMU cannot "
                                   "apply them")
        dv[z] = b.dv
    unit = (dv[ZETA_PROBE] - dv[0.0]) / ZETA_PROBE
    half = dv[0.0] + unit * (ZETA_PROBE / 2)
    scale = np.abs(dv[ZETA_PROBE]).max(initial=0.0) + 1e-300
    if np.abs(half - dv[ZETA_PROBE / 2]).max(initial=0.0) > 1e-10 * scale:
        raise NativeBuildError("the damping matrices are not linear in the damping ratios: the native FMU cannot "
                               "apply them")
    # which member each changed entry belongs to: the off_D table by its row's coordinate, a
    # deploying member's D_hat table by that member
    h = block.header()
    n = h["n"]
    owner = {}
    member_of = [c.member for c in model.layout.coordinates]
    for i in range(n * n):
        owner[h["off_D"] + i] = member_of[i // n]
    dep_fields = native.block.DEP_FIELDS
    for d, dm in enumerate(model.deploying):
        row = block.iv[h["off_deps_i"] + d * len(dep_fields): h["off_deps_i"] + (d + 1) * len(dep_fields)]
        k, off_dhat = int(row[dep_fields.index("k")]), int(row[dep_fields.index("off_Dhat")])
        for i in range(k * k):
            owner[off_dhat + i] = dm.name
    changed = np.flatnonzero(unit != 0.0)
    stray = [int(o) for o in changed if int(o) not in owner]
    if stray:
        raise NativeBuildError(f"the damping ratios change block entries outside the damping tables ({stray[:5]})")
    first, patches = [0], []
    for name in damp_names:
        patches += [(int(o), float(unit[o])) for o in changed if owner[int(o)] == name]
        first.append(len(patches))
    return first, patches


def _derivative_dependencies(model, inputs, env=None, orbit=None) -> list:
    """Per state derivative: the state indices and input indices it depends on, found by
    perturbing each at two generic states (mid-deployment when members deploy).  With loads
    (``env`` on ``orbit``) the compiled core evaluates the derivatives (the loads are in C only)."""
    lay = model.layout
    rng = np.random.default_rng(7)
    t = 0.0
    for dm in model.deploying:
        if dm.profile is not None:
            t = dm.profile.start + 0.5 * dm.profile.duration
            break
    size, n_in = lay.size, len(inputs)
    deps_x = np.zeros((size, size), bool)
    deps_u = np.zeros((size, n_in), bool)

    def f(x, u):
        torque = np.zeros(3)
        Q, wheel = np.zeros(lay.n), np.zeros(lay.n_wheels)
        thd = n2 = 0.0
        u_loads = np.zeros(env.n_inputs if env is not None else 0)
        for (name, role, index, _, _), val in zip(inputs, u):
            if role in ("FFM_IN_TORQUE_DIST", "FFM_IN_TORQUE_CTRL"):
                torque[index] += val
            elif role == "FFM_IN_THETA_DOT":
                thd = val
            elif role == "FFM_IN_N2":
                n2 = val
            elif role == "FFM_IN_Q":
                Q[index] = val
            elif role == "FFM_IN_LOAD":
                u_loads[index] = val
            else:
                wheel[index] = val
        if loads is None:
            return derivative(model, t, x, Inputs(torque, Q, wheel), thd, n2)[0]
        loads.set_inputs(u_loads)
        return np.array(core.derivative(t, x, Inputs(torque, Q, wheel), thd, n2)[0])

    core = loads = None
    if env is not None:
        core, loads = Core(model), NativeLoads(env, orbit)
        loads.attach(core)
        theta, _, _, R, _ = orbit.state_scalar(t)
        loads.set_orbit_state(theta, R)

    for _ in range(2):
        x = 0.05 * rng.standard_normal(size)
        x[lay.quaternion] = [1.0, 0.02, -0.03, 0.01] + 0.01 * rng.standard_normal(4)
        x[lay.quaternion] /= np.linalg.norm(x[lay.quaternion])
        x[lay.omega] *= 0.01
        u = np.array([start or 0.1 for (_, _, _, start, _) in inputs]) * (1 + 0.1 * rng.standard_normal(n_in))
        f0 = f(x, u)
        for j in range(size):
            xp = x.copy()
            xp[j] += 1e-4 * max(1.0, abs(x[j]))
            deps_x[:, j] |= f(xp, u) != f0
        for j in range(n_in):
            up = u.copy()
            up[j] *= 1.01                   # u is nonzero everywhere
            deps_u[:, j] |= f(x, up) != f0
    return [(list(np.flatnonzero(deps_x[i])), list(np.flatnonzero(deps_u[i]))) for i in range(size)]


def _tables(text, file, sc, slave) -> _Tables:
    model = build(sc)
    block = pack(model)
    slave_vars = sorted(slave.variable_table(), key=lambda v: v["valueReference"])
    vrs = [v["valueReference"] for v in slave_vars]
    if vrs != list(range(len(vrs))):
        raise NativeBuildError("the slave's value references are not 0 .. N-1: the native variable table needs them "
                               "contiguous")
    env = registry.resolve(model)
    inputs = _input_roles(model, slave_vars, env)
    damp_names = _damped_members(slave_vars)
    params = _param_roles(model, slave_vars, damp_names, env)
    names = [s.name for s in core_output_specs(model)]     # the core's outputs: the FMU's
    dyn = needs_dynamics(model)[:len(names)]
    out_names = [v["name"] for v in slave_vars if v["causality"] == "output"]
    if out_names != names:
        raise NativeBuildError("the slave's outputs are not flexfmu.dynamics.outputs.core_output_specs in order "
                               "(an output group added with register_group is not computed by the core)")
    outputs = [(n, int(d)) for n, d in zip(names, dyn)]
    states, derivs = _state_variables(model, len(slave_vars))
    kinds = {"input": ("FFM_VAR_INPUT", [i[0] for i in inputs]), "parameter": ("FFM_VAR_PARAM", [p[0] for p in params]),
             "output": ("FFM_VAR_OUTPUT", names)}
    var_kind = []
    for v in slave_vars:
        kind, order = kinds[v["causality"]]
        var_kind.append((kind, order.index(v["name"])))
    var_kind += [("FFM_VAR_STATE", i) for i in range(len(states))] + [("FFM_VAR_DERIV", i) for i in range(len(derivs))]
    theta0 = next(i[3] for i in inputs if i[1] == "FFM_IN_THETA_DOT")
    tips, tip_shape = _tip_tables(text, file, sc, model, slave)
    damp_first, damp_patch = _damping_patches(text, file, model, block, damp_names)
    deploys = []
    for dm in model.deploying:
        mem = sc.member(dm.name)
        # the longest deployable length: all of the material less the channel to the stowage point
        deploys.append((dm.name, float(mem.length - mem.channel_length()), float(mem.rigid_below), int(mem.flexible)))
    orbit = sc.orbit.to_orbit()
    deps = _derivative_dependencies(model, inputs, env, orbit)
    for d, (dx, du) in zip(derivs, deps):
        d["dependencies"] = [states[j]["name"] for j in dx] + [inputs[j][0] for j in du]
    out_deps = slave.output_dependency_table()      # the pythonfmu FMU's inputs, plus the states
    for v in slave_vars:
        if v["causality"] == "output":
            dx, du = out_deps[v["name"]]
            v["dependencies"] = [states[j]["name"] for j in dx] + list(du)
    return _Tables(model=model, variables=slave_vars + states + derivs, n_slave=len(slave_vars), inputs=inputs,
                   params=params, outputs=outputs, var_kind=var_kind, state_names=[s["name"] for s in states],
                   atol=absolute_tolerances(model), nominal=_nominals(model, theta0), tips=tips, tip_shape=tip_shape,
                   damp_first=damp_first, damp_patch=damp_patch, deploys=deploys, block=block,
                   loads=_loads_data(env, orbit), tables=_table_data(model),
                   aux_starts=_aux_starts(model, env, orbit))


def _table_data(model) -> tuple:
    """(tables (coord, linear, n, off, dir), doubles (times then values per table), break times) of the
    [[loads]] time tables for ffm_data.c: every shape as a table (a step: one held row; a pulse: the
    value held from start, 0 from start + duration), checked against Load.value_at."""
    names = [c.name for c in model.layout.coordinates]
    tables, data, breaks = [], [], set()
    for ld in model.spacecraft.loads:
        if ld.shape == "step":
            ts, vs, linear = (ld.time,), (ld.value,), 0
        elif ld.shape == "pulse":
            ts, vs, linear = (ld.start, ld.start + ld.duration), (ld.value, 0.0), 0
        else:
            ts, vs, linear = ld.times, ld.values, int(ld.interpolation == "linear" and len(ld.times) > 1)
        as_table = Load(torque=ld.torque, coordinate=ld.coordinate, times=ts, values=vs,
                        interpolation="linear" if linear else "constant")
        probe = sorted({*ts, *(t + 0.5 for t in ts), *(max(t - 0.5, 0.0) for t in ts)})
        if any(as_table.value_at(t) != ld.value_at(t) for t in probe):   # pragma: no cover - a table.py change
            raise NativeBuildError(f"the {ld.shape} load on {ld.target} has no exact table form")
        coord = names.index(ld.coordinate) if ld.coordinate is not None else -1
        d = (0.0, 0.0, 0.0) if ld.coordinate is not None else tuple(float(v) for v in ld.direction_B)
        tables.append((coord, linear, len(ts), len(data), d))
        data += [float(t) for t in ts] + [float(v) for v in vs]
        breaks |= {float(b) for b in ld.breaks()}
    return tables, data, sorted(breaks)


def _loads_data(env, orbit) -> tuple:
    """(iv, dv, n_inputs, orbit constants) of the loads for ffm_data.c: Environment.packed with the C
    registry's kind indices, and the fp_orbit their centre of mass moves on; empty without loads."""
    o = native.Orbit.of(orbit)
    consts = [float(getattr(o, f)) for f, _ in native.Orbit._fields_]
    if env is None:
        return [], [], 0, consts
    lib = _lib()
    iv, dv = env.packed(lambda k: lib.fl_kind_index(k.encode()))
    return [int(v) for v in iv], [float(v) for v in dv], env.n_inputs, consts


# ------------------------------------------------------------------------------ ffm_data.c
def _c_double(x: float) -> str:
    x = float(x)
    if not math.isfinite(x):
        raise NativeBuildError(f"a table value is not finite ({x!r}): it cannot go into the FMU")
    return x.hex()


def _c_string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _c_array(ctype: str, name: str, items: list, fmt, per_line: int = 4) -> str:
    if not items:
        return f"static const {ctype} {name}[1] = {{0}};   /* empty */\n"
    lines = [", ".join(fmt(v) for v in items[i:i + per_line]) for i in range(0, len(items), per_line)]
    return f"static const {ctype} {name}[{len(items)}] = {{\n    " + ",\n    ".join(lines) + "\n};\n"


def _c_data(tb: _Tables, model_identifier: str, model_name: str, stop_time: float) -> str:
    lay = tb.model.layout
    b = tb.block
    h = b.header()
    parts = [f"/* Generated by flexfmu.fmi.native_build for {model_name}: the model of this FMU (ffm.h).\n"
             " * Do not edit: rebuild the FMU.  Doubles are hex-float literals (exact). */\n",
             '#include <stdint.h>\n\n#include "ffm.h"\n\n']
    parts.append(_c_array("int32_t", "IV", [int(v) for v in b.iv], str, 12))
    parts.append(_c_array("double", "DV", list(b.dv), _c_double, 4))
    parts.append(_c_array("ffm_var", "VARS", tb.var_kind, lambda kv: f"{{{kv[0]}, {kv[1]}}}", 4))
    parts.append(_c_array("ffm_input", "INPUTS", tb.inputs,
                          lambda i: f"{{{_c_string(i[0])}, {i[1]}, {i[2]}, {_c_double(i[3])}, {_c_double(i[4])}}}", 1))
    parts.append(_c_array("ffm_param", "PARAMS", tb.params,
                          lambda p: f"{{{_c_string(p[0])}, {p[1]}, {p[2]}, {p[3]}, {p[4]}, {_c_double(p[5])}, {p[6]}}}",
                          1))
    parts.append(_c_array("ffm_output", "OUTPUTS", tb.outputs, lambda o: f"{{{_c_string(o[0])}, {o[1]}}}", 3))
    parts.append(_c_array("char *const", "STATE_NAMES", tb.state_names, _c_string, 4))
    parts.append(_c_array("char *const", "DERIV_NAMES", [f"der({s})" for s in tb.state_names], _c_string, 4))
    parts.append(_c_array("double", "ATOL", list(tb.atol), _c_double))
    parts.append(_c_array("double", "NOMINAL", list(tb.nominal), _c_double))
    parts.append(_c_array("double", "P0", list(tb.model.p0), _c_double))
    parts.append(_c_array("double", "PDOT0", list(tb.model.pdot0), _c_double))
    parts.append(_c_array("double", "WHEEL0", [w.speed for w in tb.model.spacecraft.wheels], _c_double))
    parts.append(_c_array("ffm_tip", "TIPS", tb.tips,
                          lambda t: f"{{{t[0]}, {t[1]}, {_c_double(t[2])}, {_c_string(t[3])}}}", 1))
    parts.append(_c_array("double", "TIP_SHAPE", list(tb.tip_shape.ravel()), _c_double))
    parts.append(_c_array("int32_t", "DAMP_FIRST", tb.damp_first, str, 12))
    parts.append(_c_array("ffm_patch", "DAMP_PATCH", tb.damp_patch, lambda p: f"{{{p[0]}, {_c_double(p[1])}}}", 2))
    fl_iv, fl_dv, n_fl_inputs, orbit = tb.loads
    tabs, tab_data, tab_bp = tb.tables
    parts.append(_c_array("ffm_table", "TABLES", tabs, lambda t: f"{{{t[0]}, {t[1]}, {t[2]}, {t[3]}, "
                          f"{{{', '.join(map(_c_double, t[4]))}}}}}", 1))
    parts.append(_c_array("double", "TABLE_DATA", tab_data, _c_double, 4))
    parts.append(_c_array("double", "TABLE_BP", tab_bp, _c_double, 4))
    parts.append(_c_array("int32_t", "FL_IV", fl_iv, str, 12))
    parts.append(_c_array("double", "FL_DV", fl_dv, _c_double, 4))
    parts.append(_c_array("ffm_aux_start", "AUX_STARTS", tb.aux_starts, lambda a: f"{{{a[0]}, {_c_double(a[1])}}}", 2))
    parts.append(_c_array("ffm_deploy", "DEPLOYS", tb.deploys,
                          lambda d: f"{{{_c_string(d[0])}, {_c_double(d[1])}, {_c_double(d[2])}, {d[3]}}}", 1))
    fields = [
        ("version", "FFM_DESC_VERSION"), ("guid", _c_string(GUID_PLACEHOLDER)),
        ("model_identifier", _c_string(model_identifier)), ("model_name", _c_string(model_name)),
        ("fingerprint", FINGERPRINT_PLACEHOLDER),
        ("iv", "IV"), ("n_iv", str(b.iv.size)), ("dv", "DV"), ("n_dv", str(b.dv.size)),
        ("n", str(lay.n)), ("n_wheels", str(lay.n_wheels)), ("n_dep", str(h["n_dep"])), ("size", str(lay.size)),
        ("n_outputs", str(len(tb.outputs))), ("n_vars", str(len(tb.var_kind))), ("vars", "VARS"),
        ("n_inputs", str(len(tb.inputs))), ("inputs", "INPUTS"), ("n_params", str(len(tb.params))),
        ("params", "PARAMS"), ("outputs", "OUTPUTS"), ("state_names", "STATE_NAMES"),
        ("deriv_names", "DERIV_NAMES"), ("atol", "ATOL"),
        ("nominal", "NOMINAL"), ("p0", "P0"), ("pdot0", "PDOT0"), ("wheel0", "WHEEL0"),
        ("n_tips", str(len(tb.tips))), ("tips", "TIPS"), ("tip_shape", "TIP_SHAPE"),
        ("n_damp", str(len(tb.damp_first) - 1)), ("damp_first", "DAMP_FIRST"), ("damp_patch", "DAMP_PATCH"),
        ("deploys", "DEPLOYS"), ("max_tip_fraction", _c_double(MAX_TIP_FRACTION)),
        ("stop_time_default", _c_double(stop_time)),
        ("fl_iv", "FL_IV"), ("n_fl_iv", str(len(fl_iv))), ("fl_dv", "FL_DV"), ("n_fl_dv", str(len(fl_dv))),
        ("n_fl_inputs", str(n_fl_inputs)), ("loads_orbit", "{" + ", ".join(map(_c_double, orbit)) + "}"),
        ("n_tables", str(len(tabs))), ("tables", "TABLES"), ("table_data", "TABLE_DATA"),
        ("n_table_bp", str(len(tab_bp))), ("table_bp", "TABLE_BP"),
        ("n_aux", str(lay.n_aux)), ("aux_starts", "AUX_STARTS"),
    ]
    parts.append("\nconst ffm_desc ffm_model = {\n" + ",\n".join(f"    .{k} = {v}" for k, v in fields) + "\n};\n")
    return "".join(parts)


# ------------------------------------------------------------------------------ modelDescription.xml
def _fmt(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return repr(float(v))


def _units_xml(root: Element, used) -> None:
    try:
        _unit_definitions(root, used, {**UNITS, **EXTRA_UNITS})
    except ValueError as e:
        raise NativeBuildError(str(e)) from None


def _model_description(tb: _Tables, *, guid, model_identifier, model_name, description, initial_deps,
                       default_experiment, generation_tool, source_files) -> bytes:
    units = {**UNITS, **EXTRA_UNITS}
    root = Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": model_name, "guid": guid, "description": description,
        "author": "flexfmu", "generationTool": generation_tool, "variableNamingConvention": "structured",
        "numberOfEventIndicators": "1"})
    common = {"modelIdentifier": model_identifier, "needsExecutionTool": "false",
              "canBeInstantiatedOnlyOncePerProcess": "false", "canNotUseMemoryManagementFunctions": "true",
              "canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true", "providesDirectionalDerivative": "true"}
    me = SubElement(root, "ModelExchange", {**common, "completedIntegratorStepNotNeeded": "true"})
    cs = SubElement(root, "CoSimulation", {**common, "canHandleVariableCommunicationStepSize": "true",
                                           "canInterpolateInputs": "false", "maxOutputDerivativeOrder": "0",
                                           "canRunAsynchronuously": "false"})
    for el in (me, cs):
        sf = SubElement(el, "SourceFiles")
        for name in source_files:
            SubElement(sf, "File", name=name)
    _units_xml(root, [v.get("unit") for v in tb.variables])
    lc = SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES:
        SubElement(lc, "Category", name=name, description=text)
    SubElement(root, "DefaultExperiment", {k: _fmt(v) for k, v in default_experiment.items()})
    mv = SubElement(root, "ModelVariables")
    index = {}
    for i, v in enumerate(tb.variables):
        index[v["name"]] = i + 1
    for v in tb.variables:
        attrs = {"name": v["name"], "valueReference": str(v["valueReference"]), "description": v["description"],
                 "causality": v["causality"], "variability": v["variability"]}
        if v.get("initial"):
            attrs["initial"] = v["initial"]
        sv = SubElement(mv, "ScalarVariable", attrs)
        t = {}
        if v.get("derivative_of"):
            t["derivative"] = str(index[v["derivative_of"]])
        if v.get("start") is not None:
            t["start"] = _fmt(v["start"])
        if v["type"] == "Real" and v.get("unit"):
            t["unit"] = v["unit"]
            if units[v["unit"]][2] and v["unit"].startswith("rad"):
                t["displayUnit"] = units[v["unit"]][2][0][0]
        if v.get("reinit"):
            t["reinit"] = "true"
        SubElement(sv, v["type"], t)
    ms = SubElement(root, "ModelStructure")
    outs = [v for v in tb.variables if v["causality"] == "output"]
    derivs = [v for v in tb.variables if v.get("derivative_of")]
    states = [v for v in tb.variables if v["name"].startswith("state.")]
    o = SubElement(ms, "Outputs")
    for v in outs:      # the states and inputs of model exchange (the pythonfmu FMU: its inputs)
        deps = sorted(index[n] for n in v["dependencies"])
        kinds = {"dependenciesKind": " ".join(["dependent"] * len(deps))} if deps else {}   # no structure
        SubElement(o, "Unknown", index=str(index[v["name"]]), dependencies=" ".join(map(str, deps)), **kinds)
    d = SubElement(ms, "Derivatives")
    for v in derivs:
        deps = sorted(index[n] for n in v["dependencies"])
        SubElement(d, "Unknown", index=str(index[v["name"]]), dependencies=" ".join(map(str, deps)))
    iu = SubElement(ms, "InitialUnknowns")
    for v in outs:
        deps = sorted(index[n] for n in initial_deps.get(v["name"], []))
        SubElement(iu, "Unknown", index=str(index[v["name"]]), dependencies=" ".join(map(str, deps)))
    for v in states + derivs:       # computed from every parameter and input: no dependencies attribute (= all)
        SubElement(iu, "Unknown", index=str(index[v["name"]]))
    return parseString(tostring(root, "UTF-8")).toprettyxml(indent="  ", encoding="UTF-8")


# ------------------------------------------------------------------------------ compiling
def compile_flags() -> list[str]:
    """The flags of the native FMU binary: the core's (C99, -O3, no FP contraction, generic
    x86-64) plus warnings as errors and hidden symbols."""
    return core_build.flags() + ["-Wall", "-Wextra", "-Werror", "-fvisibility=hidden"]


def _run(cmd: list[str]) -> None:
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        raise NativeBuildError(f"{' '.join(cmd)} failed ({res.returncode}):\n{res.stderr.strip()}")


def _cached_objects(cc: str, src: Path, shared: list[str]) -> list[Path]:
    """The object files of the sources every native FMU shares (the core and the wrapper),
    compiled once per content, flags and compiler into $XDG_CACHE_HOME/flexfmu/native-fmu/<hash>/
    (written atomically: concurrent builds share them)."""
    h = hashlib.sha256(f"{cc}\0{' '.join(compile_flags())}\0".encode())
    for name in sorted(p.name for p in src.iterdir() if p.name != DATA_SOURCE and p.suffix in (".c", ".h")):
        h.update(name.encode() + b"\0" + (src / name).read_bytes() + b"\0")
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    cache = Path(base) / "flexfmu" / "native-fmu" / h.hexdigest()[:20]
    cache.mkdir(parents=True, exist_ok=True)
    objects = []
    for name in shared:
        obj = cache / (Path(name).stem + ".o")
        if not obj.is_file():
            tmp = cache / f".{obj.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp"
            try:
                _run(cc.split() + compile_flags() + ["-c", "-I", str(src), str(src / name), "-o", str(tmp)])
                os.replace(tmp, obj)
            finally:
                if tmp.exists():
                    tmp.unlink()
        objects.append(obj)
    return objects


def _compile(src: Path, out: Path, sources: list[str], work: Path, fmi_version: int = 2) -> None:
    """Compile ``sources`` (in ``src``) into the shared library ``out``; only fmi2* (fmi3*) exported.
    The shared sources' objects are cached; the FMU's own data (ffm_data.c) is compiled each time."""
    cc = core_build.find_compiler()
    if cc is None:
        raise NativeBuildError("no C compiler found (set CC, or install cc/gcc/clang): a native FMU is compiled")
    exports = work / "exports.map"
    exports.write_text(f"{{\n  global: fmi{fmi_version}*;\n  local: *;\n}};\n", encoding="ascii")
    link = [f"-Wl,--version-script={exports}", "-Wl,-z,defs", "-Wl,--as-needed"] if platform.system() == "Linux" else []
    objects = _cached_objects(cc, src, [s for s in sources if s != DATA_SOURCE])
    data_obj = work / "ffm_data.o"
    _run(cc.split() + compile_flags() + ["-c", "-I", str(src), str(src / DATA_SOURCE), "-o", str(data_obj)])
    _run(cc.split() + compile_flags() + [str(o) for o in objects] + [str(data_obj)] + link + ["-o", str(out), "-lm"])


def _platform_dir(fmi_version: int = 2) -> str:
    """binaries/ folder of this platform: FMI 2.0 names (linux64) or FMI 3.0 tuples (x86_64-linux)."""
    machine = platform.machine().lower()
    system = platform.system()
    if fmi_version == 3:
        arch = {"amd64": "x86_64", "arm64": "aarch64"}.get(machine, machine)
        return f"{arch}-{system.lower()}"          # x86_64-linux, aarch64-darwin, x86_64-windows
    if system == "Linux" and machine in ("x86_64", "amd64"):
        return "linux64"
    if system == "Darwin":
        return "darwin64"
    if system == "Windows":
        return "win64"
    return f"{machine}-{system.lower()}"


# ------------------------------------------------------------------------------ fingerprint
def native_source_fingerprint(toml_text: str) -> str:
    """sha256 of what a native spacecraft FMU is built from: the TOML, the flexfmu parts
    its tables come from (FINGERPRINTED) and the compiler flags."""
    h = hashlib.sha256(f"{NATIVE_KIND}\0{' '.join(compile_flags())}\0".encode())
    h.update(toml_text.encode() + b"\0")
    files = set()
    for item in FINGERPRINTED:
        p = PACKAGE_DIR / item
        files |= {f for f in p.rglob("*") if f.is_file()} if p.is_dir() else {p}
    for f in sorted(files):
        if "__pycache__" in f.parts or f.suffix in (".pyc", ".so", ".nbi", ".nbc", ".tmp") or "_lib" in f.parts:
            continue
        h.update(f.relative_to(PACKAGE_DIR).as_posix().encode() + b"\0" + hashlib.sha256(f.read_bytes()).digest())
    return h.hexdigest()


def native_fmu_is_current(path: Union[str, Path], toml_text: Optional[str] = None, fmi_version: int = 2) -> bool:
    """Whether the native FMU at ``path`` was built by these sources (and from ``toml_text``) for
    ``fmi_version`` (an FMU built before FMI 3.0 existed counts as FMI 2.0)."""
    read = read_build_info(path)
    if read is None or read[1] is None:
        return False
    info, embedded = read
    if info.get("kind") != NATIVE_KIND or (toml_text is not None and embedded != toml_text):
        return False
    if info.get("fmi_version", 2) != fmi_version:
        return False
    return info.get("fingerprint") == native_source_fingerprint(embedded)


# ------------------------------------------------------------------------------ the build
def _zip_fmu(stage: Path, dest_file) -> None:
    """The staged folder as an FMU: sorted entries, fixed timestamps (a rebuild gives the same bytes)."""
    with zipfile.ZipFile(dest_file, "w", zipfile.ZIP_DEFLATED) as z:
        for p in sorted(stage.rglob("*")):
            if p.is_dir():
                continue
            zi = zipfile.ZipInfo(p.relative_to(stage).as_posix(), date_time=(1980, 1, 1, 0, 0, 0))
            zi.compress_type = zipfile.ZIP_DEFLATED
            zi.external_attr = (0o755 if p.suffix in (".so", ".dylib", ".dll") else 0o644) << 16
            z.writestr(zi, p.read_bytes())


def _guid(stage_sources: Path, md_without_guid: bytes) -> tuple[str, int]:
    """(GUID, 64-bit fingerprint) hashed from the sources (data included) and the model description."""
    h = hashlib.sha256()
    for p in sorted(stage_sources.iterdir()):
        h.update(p.name.encode() + b"\0" + hashlib.sha256(p.read_bytes()).digest())
    h.update(md_without_guid)
    digest = h.digest()
    return "{" + str(uuid.UUID(bytes=digest[:16])) + "}", int.from_bytes(digest[16:24], "little")


def _stage_sources(src: Path, fmi_version: int) -> list[str]:
    """Copy the core and the wrapper of ``fmi_version`` into ``src``; the C files compiled (the
    generated ffm_data.c last)."""
    for f in CORE_SOURCES + CORE_HEADERS:
        shutil.copy2(CORE_DIR / _CORE_PATHS.get(f, f), src / f)
    for f in COMMON_FILES:
        shutil.copy2(COMMON_DIR / f, src / f)
    if fmi_version == 2:
        for f in WRAPPER_SOURCES + WRAPPER_HEADERS:
            shutil.copy2(WRAPPER_DIR / f, src / f)
        return list(CORE_SOURCES + WRAPPER_SOURCES) + ["fmi_common.c", DATA_SOURCE]
    for f in INSTANCE_FILES:
        shutil.copy2(WRAPPER_DIR / f, src / f)
    for f in WRAPPER3_FILES:
        shutil.copy2(WRAPPER3_DIR / f, src / f)
    c_files = [f for f in INSTANCE_FILES + WRAPPER3_FILES + COMMON_FILES if f.endswith(".c")]
    return list(CORE_SOURCES) + c_files + [DATA_SOURCE]


def _md3_factory(tb: _Tables, md_args: dict):
    """fmi_version 3: a function token -> modelDescription.xml (FMI 3.0)."""
    variables = tb.variables + native_md3.extra_variables(len(tb.var_kind))
    args = {k: v for k, v in md_args.items() if k != "source_files"}
    return lambda token: native_md3.model_description_3(
        variables, units_xml=_units_xml, units={**UNITS, **EXTRA_UNITS}, token=token, log_categories=LOG_CATEGORIES,
        **args)


def build_native_fmu(spacecraft: Union[str, Path], out_dir: Union[str, Path] = "fmus", *, fmi_version: int = 2,
                     overrides: Optional[Mapping[str, Any]] = None, name: Optional[str] = None) -> Path:
    """One native spacecraft FMU (Model Exchange + Co-Simulation, FMI 2.0 or, with
    ``fmi_version=3``, FMI 3.0) from a built-in name or a TOML path -> ``out_dir/<name>.fmu``.
    ``overrides`` (override names -> values, as ``flexfmu simulate --set``) are built in,
    making a variant named ``name`` (default the spacecraft's name).  Raises ConfigError for a
    bad description, NativeBuildError when the FMU cannot be built, ValueError for an
    fmi_version other than 2 or 3."""
    if fmi_version not in FMI_VERSIONS:
        raise ValueError(f"fmi_version = {fmi_version!r}: native FMUs are FMI 2.0 or 3.0 (2 or 3)")
    try:
        ff_version = version("flexfmu")
    except PackageNotFoundError:        # an uninstalled tree
        ff_version = "unknown"
    text, file, sc = _source_text(spacecraft, overrides, name)
    ident = _ident(sc.name)
    model_identifier = f"flexfmu_{ident}_native" + ("" if fmi_version == 2 else "3")
    model_name = f"flexfmu_{ident}"
    stop = 2700.0 if any(m.deploy is not None for m in sc.members) else 600.0
    experiment = {"startTime": 0.0, "stopTime": stop, "stepSize": 1.0, "tolerance": 1e-9}
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    dest = out / f"{ident}.fmu"
    with _build_lock(out, ident), tempfile.TemporaryDirectory(prefix="flexfmu_native_") as td:
        work = Path(td)
        slave = _slave(text, work)
        tb = _tables(text, file, sc, slave)
        description = slave.description or f"flexfmu spacecraft '{sc.name}'"
        initial_deps = slave.initial_dependencies()
        stage = work / "fmu"
        src = stage / "sources"
        src.mkdir(parents=True)
        sources = _stage_sources(src, fmi_version)
        data = _c_data(tb, model_identifier, model_name, stop)
        (src / DATA_SOURCE).write_text(data, encoding="utf-8")
        md_args = dict(model_identifier=model_identifier, model_name=model_name, description=description,
                       initial_deps=initial_deps, default_experiment=experiment,
                       generation_tool=f"flexfmu {ff_version} (native, C core)", source_files=sources)
        if fmi_version == 2:
            make_md = lambda guid: _model_description(tb, guid=guid, **md_args)      # noqa: E731
        else:
            make_md = _md3_factory(tb, md_args)
            (src / "buildDescription.xml").write_bytes(native_md3.build_description_3(model_identifier, sources))
        guid, fingerprint = _guid(src, make_md(GUID_PLACEHOLDER))
        (src / DATA_SOURCE).write_text(data.replace(GUID_PLACEHOLDER, guid).replace(
            FINGERPRINT_PLACEHOLDER, f"0x{fingerprint:016x}ULL"), encoding="utf-8")
        (stage / "modelDescription.xml").write_bytes(make_md(guid))
        res = stage / "resources"
        res.mkdir()
        (res / "spacecraft.toml").write_text(text, encoding="utf-8")
        (res / BUILD_INFO).write_text(json.dumps({"kind": NATIVE_KIND, "fmi_version": fmi_version,
                                                  "fingerprint": native_source_fingerprint(text), "guid": guid},
                                                 indent=1, sort_keys=True), encoding="utf-8")
        plat = _platform_dir(fmi_version)
        bindir = stage / "binaries" / plat
        bindir.mkdir(parents=True)
        suffix = {"Darwin": ".dylib", "Windows": ".dll"}.get(platform.system(), ".so")
        _compile(src, bindir / f"{model_identifier}{suffix}", sources, work, fmi_version)
        _write_atomically(dest, lambda f: _zip_fmu(stage, f))
    return dest


def fmi3_validation_problems(path: Union[str, Path]) -> list[str]:
    """Every problem of the FMI 3.0 FMU at ``path``: an unreadable archive, no binary for this
    platform (binaries/<FMI 3.0 platform tuple>/<modelIdentifier>), then fmpy's validation
    (schema, variables, model structure).  Never raises."""
    try:
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
            bad = z.testzip()
    except (OSError, zipfile.BadZipFile) as e:
        return [f"{path}: not a readable FMU archive ({e})"]
    problems = [f"{path}: member {bad} is corrupted (CRC-32)"] if bad else []
    try:
        from fmpy import read_model_description  # lazy: fmpy is heavy and optional (the test extra)
        from fmpy.validation import validate_fmu  # lazy: as fmpy

        problems += validate_fmu(str(path))
        md = read_model_description(str(path), validate=False)
    except Exception as e:  # noqa: BLE001 - fmpy's own failure is one more problem, not a traceback
        return problems + [f"fmpy's validation failed: {type(e).__name__}: {e}"]
    if md.fmiVersion != "3.0":
        problems.append(f"{path}: fmiVersion = {md.fmiVersion!r}, not 3.0")
    plat = _platform_dir(3)
    suffix = {"Darwin": ".dylib", "Windows": ".dll"}.get(platform.system(), ".so")
    for kind in (md.modelExchange, md.coSimulation):
        lib = f"binaries/{plat}/{kind.modelIdentifier}{suffix}" if kind is not None else None
        if lib is not None and lib not in names:
            problems.append(f"{path}: has no binary for this platform: {lib} is missing")
    return sorted(set(problems), key=problems.index)
