"""The pieces the spacecraft slave is built from (issue 15, thin slaves): the one parameter table
(flexfmu.fmi.parameters) shared with the native builder, the Python twin of the propagator,
the linear stepper of dynamics/linear.py and the shared FMU-state helpers of slavebase."""
from __future__ import annotations

import math
import re

import numpy as np
import pytest

from flexfmu import native
from flexfmu.config import builtin_path, load_spacecraft
from flexfmu.dynamics.eom import Inputs
from flexfmu.dynamics.linear import HeldInputStepper, euler_state
from flexfmu.dynamics.structure import build
from flexfmu.fmi import native_build, parameters, slavebase
from flexfmu.orbit import HeldRates
from flexfmu.propagate import Propagator, PythonPropagator, start_state

# sfu's two booms deploy at constant velocity over [1, 3] s: velocity jumps at 1 s and 3 s
SHORT_DEPLOY = {f"{m}.deploy.{k}": v for m in ("B1", "B2") for k, v in (("start", 1.0), ("duration", 2.0))}


@pytest.fixture(scope="module")
def sfu_short():
    return build(load_spacecraft("sfu", overrides=SHORT_DEPLOY))


def _slave(tmp_path, name="sfu"):
    from flexfmu.fmi import spacecraft_slave

    res = tmp_path / "resources"
    res.mkdir(parents=True)
    (res / "spacecraft.toml").write_text(builtin_path(name).read_text(encoding="utf-8"), encoding="utf-8")
    return spacecraft_slave.SpacecraftSlave(instance_name="thin", resources=str(res))


# ------------------------------------------------------------------ the parameter table
def test_slave_registers_exactly_the_declared_parameters(tmp_path):
    s = _slave(tmp_path)
    declared = parameters.spacecraft_parameters(s._sc.model)
    got = [(v["name"], v["type"], v["variability"], v["unit"], v["start"]) for v in s.variable_table()
           if v["causality"] == "parameter"]
    assert got == [(p.name, p.type, p.variability, p.unit, p.start) for p in declared]
    assert {"B1.deploy_start", "B2.deploy_enabled", "rtol", "tumble_limit", "pitch0"} <= {p.name for p in declared}


def test_native_roles_come_from_the_table(tmp_path):
    s = _slave(tmp_path)
    slave_vars = sorted(s.variable_table(), key=lambda v: v["valueReference"])
    damped = native_build._damped_members(slave_vars)
    roles = {r[0]: r[3:5] for r in native_build._param_roles(s._sc.model, slave_vars, damped)}
    d = [dm.name for dm in s._sc.model.deploying].index("B2")
    assert roles["B2.deploy_acceleration"] == ("FFM_PAR_DEPLOY_ACCEL", d)
    assert roles["roll_rate0"] == ("FFM_PAR_INITIAL", 4)
    assert roles["tumble_limit"] == ("FFM_PAR_TUMBLE", 0)
    # a parameter the table does not declare has no native role: refused, named
    with pytest.raises(native_build.NativeBuildError, match="'bogus' of the spacecraft slave"):
        native_build._param_roles(s._sc.model, slave_vars + [dict(slave_vars[-1], name="bogus", causality="parameter")],
                                  damped)


def test_overrides_are_the_changed_parameters_with_zero_acceleration_as_none(sfu_short):
    table = parameters.spacecraft_parameters(sfu_short)
    values = {p.name: p.start for p in table}
    assert parameters.overrides(table, values) == {}
    values.update({"B1.deploy_start": 5.0, "rtol": 1e-6, "roll0": 0.02})
    assert parameters.overrides(table, values) == {"B1.deploy.start": 5.0, "roll": 0.02}   # rtol: no override
    accel = parameters.Parameter("a.deploy_acceleration", 0.2, "a.deploy.acceleration", "m/s2", "d",
                                 role="FFM_PAR_DEPLOY_ACCEL", none_at_zero=True)
    assert parameters.overrides([accel], {accel.name: 0.0}) == {"a.deploy.acceleration": None}   # constant velocity
    assert parameters.overrides([accel], {accel.name: 0.3}) == {"a.deploy.acceleration": 0.3}
    assert parameters.overrides([accel], {accel.name: 0.2}) == {}


@pytest.mark.parametrize("field, value, words", [
    ("variability", "continuous", "variability 'continuous' is not one of"),
    ("type", "Integer", "type 'Integer' is not one of"),
    ("start", 1, "start 1 is not a Real"),
    ("role", "PAR_X", "role 'PAR_X' is not a native FFM_PAR_* role"),
], ids=["variability", "type", "start-type", "role"])
def test_parameter_declaration_is_checked(field, value, words):
    kw = dict(name="p", start=1.0, key=None, unit=None, description="d", role="FFM_PAR_RTOL")
    kw[field] = value
    with pytest.raises(ValueError, match=re.escape("parameter p: " + words)):
        parameters.Parameter(**kw)


def test_input_table_maps_fmu_inputs_to_the_equations_by_role(sfu_short):
    table = parameters.spacecraft_inputs(sfu_short)
    names = [i.name for i in table]
    assert names[:8] == [f"torque_{k}_{a}" for k in ("dist", "ctrl") for a in "xyz"] + ["theta_dot", "mu_over_R3"]
    u = {n: float(k) for k, n in enumerate(names)}           # distinct values: a mix-up shows
    inp, thd, n2 = parameters.EquationInputs(sfu_short, table)(u)
    assert inp.torque.tolist() == [0.0 + 3.0, 1.0 + 4.0, 2.0 + 5.0]          # disturbance + control per axis
    assert (thd, n2) == (6.0, 7.0)
    assert inp.Q.tolist() == [u[f"{c.name}.Q"] for c in sfu_short.layout.coordinates] and inp.Q.size == 2


# ------------------------------------------------------------------ the Python twin
@pytest.mark.skipif(not native.available(), reason="needs the compiled core")
def test_python_twin_agrees_with_the_compiled_propagator_across_velocity_jumps(sfu_short):
    held = HeldRates(1.1e-3, 1.1e-3 ** 2)
    x0 = start_state(sfu_short, held)
    u = Inputs(np.array([1e-4, -2e-4, 5e-5]), np.zeros(sfu_short.layout.n), np.zeros(sfu_short.layout.n_wheels))
    c, py = Propagator(sfu_short, 1e-10), PythonPropagator(sfu_short, 1e-10)
    xc, xp, jumps_c, jumps_p, t = x0, x0, 0, 0, 0.0
    for dt in (0.7, 1.6, 1.2):            # the steps contain both breakpoints (1 s, 3 s) strictly inside
        rc = c.advance(xc, t, t + dt, u, theta_dot=1.1e-3, n2=1.1e-3 ** 2)
        rp = py.advance(xp, t, t + dt, u, theta_dot=1.1e-3, n2=1.1e-3 ** 2)
        assert rc.status == rp.status == "ok"
        xc, xp, t = rc.x, rp.x, t + dt
        jumps_c, jumps_p = jumps_c + rc.stats.jumps, jumps_p + rp.stats.jumps
    assert jumps_p == jumps_c == 2
    scale = np.maximum(np.abs(xc), 1e-6)
    assert np.max(np.abs(xp - xc) / scale) < 1e-6
    assert py.step > 0.0                   # carried to the next call


def test_python_twin_refuses_bad_arguments(sfu_short):
    py = PythonPropagator(sfu_short)
    x0 = start_state(sfu_short, HeldRates(1e-3, 1e-6))
    with pytest.raises(ValueError, match="t_end = 0.5 s is before t = 1.0 s"):
        py.advance(x0, 1.0, 0.5, theta_dot=1e-3, n2=1e-6)
    with pytest.raises(ValueError, match="give both theta_dot and n2"):
        py.advance(x0, 0.0, 1.0, theta_dot=1e-3)
    with pytest.raises(ValueError, match="no theta_dot/n2 and no orbit"):
        py.advance(x0, 0.0, 1.0)
    with pytest.raises(ValueError, match=f"x must have {x0.size} elements, got 3"):
        py.advance(np.zeros(3), 0.0, 1.0, theta_dot=1e-3, n2=1e-6)


# ------------------------------------------------------------------ the linear stepper
def test_linear_stepper_is_a_semigroup_and_keeps_the_equilibrium():
    model = build(load_spacecraft("pmc"))
    thd = 2 * math.pi / 5400.0
    st = HeldInputStepper.about_equilibrium(model, thd, thd ** 2)
    L = st.lin
    x_op = st.form.to_state(L.x_op)
    x, xe = st.advance(x_op, 7.0, L.u_op)                        # the operating point is a fixed point
    assert np.max(np.abs(xe - L.x_op)) < 1e-12
    rng = np.random.default_rng(3)
    xe0 = L.x_op + 1e-4 * rng.standard_normal(L.x_op.size)
    x0 = st.form.to_state(xe0)
    assert np.max(np.abs(euler_state(model, x0, thd) - xe0)) < 1e-12   # the two forms round-trip
    u = L.u_op + 1e-3 * rng.standard_normal(L.u_op.size)
    _, one = st.advance(x0, 10.0, u)
    x_half, _ = st.advance(x0, 5.0, u)
    _, two = st.advance(x_half, 5.0, u)                             # exact with u held: two halves = one step
    assert np.max(np.abs(one - two)) <= 1e-9 * np.max(np.abs(one - L.x_op))
    assert np.max(np.abs(one - xe0)) > 1e-6                         # and the step moved the state


# ------------------------------------------------------------------ FMU states (slavebase)
def test_packed_state_drops_local_objects_and_round_trips_arrays():
    st = {"_guid": "g", "_initialized": True, "_x": np.array([0.1, 1 / 3]), "_local_model": object()}
    back = slavebase.unpack_state(slavebase.pack_state(st))
    assert back == {"_guid": "g", "_initialized": True, "_x": [0.1, 1 / 3]}
    with pytest.raises(TypeError, match="entry of type object is not serializable"):
        slavebase.pack_state({"_guid": "g", "_obj": object()})


def test_python_and_c_slaves_step_the_same_way(tmp_path):
    # the slave on either engine: the same outputs to the tolerance after steps across sfu's deployment start
    out = {}
    for engine in ("c", "python") if native.available() else ("python",):
        s = _slave(tmp_path / engine)
        s.engine = engine
        s.setup_experiment(0.0)
        s._p["pitch0"] = 0.01
        s.exit_initialization_mode()
        assert s._init_error == ""
        t = 0.0
        for _ in range(3):
            assert s.do_step(t, 2.0)
            t += 2.0
        out[engine] = s._x.copy()
        assert type(s._sc.propagator(s._u, s._p)).__name__ == ("Propagator" if engine == "c" else "PythonPropagator")
    if len(out) == 2:
        assert np.max(np.abs(out["c"] - out["python"])) < 1e-7
