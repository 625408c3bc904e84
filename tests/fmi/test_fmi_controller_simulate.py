"""``flexfmu simulate``'s closed loop (flexfmu.closed_loop) against the co-simulation of the
spacecraft FMU and the controller FMU (the master's loop with fmpy: measure, torque, doStep),
PD and LQR, sfu with the pedals fixed, 1 s steps = the sample period.  Both integrate with
the same propagator and the same carried step size, so they agree to round-off (measured:
bitwise); the bound 1e-12 of each signal's peak leaves room for a different BLAS."""
from __future__ import annotations

import numpy as np
import pytest
from fmi_helpers import Runner

from flexfmu.closed_loop import simulate_controlled
from flexfmu.config import load_spacecraft
from flexfmu.control import Controller, LQRLaw, SampleClock, lqr_design, pd_defaults
from flexfmu.dynamics.structure import build

SIGNALS = ("pitch", "roll", "yaw", "B1.z1", "B2.z1_rate")
T, H = 120.0, 1.0


def cosim(fmus, law: int, **params):
    sc, c = Runner(fmus["sfu"], "sc"), Runner(fmus["controller"], "ctrl")
    try:
        sc.init(pitch0=0.05, roll0=0.02, **{"B1.deploy_enabled": False, "B2.deploy_enabled": False})
        xn = [v.name for v in c.md.modelVariables if v.causality == "input" and not v.name.endswith("_ref")]
        # the inputs set in initialization mode, as a master does: the sample at t0 is taken there
        c.init(law=law, sample_period=H, **params, **dict(zip(xn, sc.get(*xn))))
        ys, us = [sc.get(*SIGNALS)], []
        for _ in range(int(round(T / H))):
            c.set(**dict(zip(xn, sc.get(*xn))))
            u = c.get("torque_x", "torque_y", "torque_z")
            sc.set(torque_ctrl_x=u[0], torque_ctrl_y=u[1], torque_ctrl_z=u[2])
            sc.step(H)
            c.step(H)
            ys.append(sc.get(*SIGNALS))
            us.append(u)
        return np.array(ys), np.array(us)
    finally:
        sc.close()
        c.close()


@pytest.mark.parametrize("law", [1, 2], ids=["pd", "lqr"])
def test_simulate_closed_loop_equals_the_cosimulation(fmus, law):
    sc = load_spacecraft("sfu", overrides={"pitch": 0.05, "roll": 0.02, "B1.deploy.enabled": False,
                                           "B2.deploy.enabled": False})
    m = build(sc)
    if law == 1:
        ctl = Controller.of(m, pd_defaults(m))
    else:   # the controller FMU designs its gain on its own description: sfu as built (t = 0)
        base = Controller.of(m, pd_defaults(m))
        ctl = Controller(m, LQRLaw(), lqr_design(build(load_spacecraft("sfu")), LQRLaw()), base.names)
    run = simulate_controlled(m, sc.orbit.to_orbit(), T, ctl, SampleClock(H), output_interval=H)
    ys, us = cosim(fmus, law)
    got = np.column_stack([run.result.column(n) for n in SIGNALS])
    assert run.result.status == 0 and got.shape == ys.shape and run.torque.shape == us.shape
    peak = np.max(np.abs(ys), axis=0)
    assert np.all(peak > 0)
    assert np.all(np.max(np.abs(got - ys), axis=0) <= 1e-12 * peak)
    assert np.max(np.abs(run.torque - us)) <= 1e-12 * np.max(np.abs(us))
    assert np.max(np.abs(ys[-1, :3])) < 1e-3 * 0.05             # and the loop does stabilize


def _slave(tmp_path, toml: str, **params):
    from flexfmu.fmi.controller_slave import ControllerSlave

    res = tmp_path / "slave" / "resources"
    res.mkdir(parents=True)
    (res / "spacecraft.toml").write_text(toml, encoding="utf-8")
    s = ControllerSlave(instance_name="t", resources=str(res))
    s._p.update(params)
    s.setup_experiment(0.0)
    s.exit_initialization_mode()
    return s


RIGID = """name = "rigid"
[central]
mass = 1000.0
inertia = [100.0, 80.0, 60.0, 0.0, 0.0, 0.0]
"""


def test_the_control_table_sets_the_controller_fmus_start_values(tmp_path):
    s = _slave(tmp_path, RIGID + '[control]\nkind = "lqr"\nsample_period = 2.0\nq_rate = 7.0\ntorque_max = 0.3\n')
    start = {v["name"]: v["start"] for v in s.variable_table()}
    assert (start["law"], start["q_rate"], start["q_angle"], start["sample_period"], start["torque_max"]) == \
        (2, 7.0, 1e4, 2.0, 0.3)
    assert start["kp_x"] == pytest.approx(100.0 * 0.01, rel=1e-15)          # the PD defaults remain
    K, x_op, u_op = s._lqr()                                               # the gain of control.lqr_design
    g = lqr_design(s._model, LQRLaw(q_rate=7.0, torque_max=0.3))
    assert np.array_equal(K, g.K) and np.array_equal(x_op, g.x_op) and np.array_equal(u_op, g.u_op)
    plain = _slave(tmp_path / "plain", RIGID)
    assert {v["name"]: v["start"] for v in plain.variable_table()}["law"] == 1


def test_slave_torque_is_the_control_modules(tmp_path):
    """The slave's PD and LQR are flexfmu.control's, sampled by its SampleClock."""
    from flexfmu.control import PDLaw

    s = _slave(tmp_path, RIGID, law=1, sample_period=2.0, torque_max=0.05)
    x = {"pitch": 0.02, "roll": -0.01, "yaw": 0.03, "pitch_rate": 1e-3, "roll_rate": 0.0, "yaw_rate": -2e-3}
    s._u_in.update(x, pitch_ref=0.01)
    ctl = Controller(s._model, PDLaw(tuple(s._p[f"kp_{a}"] for a in "xyz"), tuple(s._p[f"kd_{a}"] for a in "xyz"),
                                     0.05), None, tuple(s._xnames))
    want = ctl.torque([x[n] for n in s._xnames], (0.01, 0.0, 0.0))
    assert np.array_equal(s._law(), want) and np.array_equal(s._torque, [0.0, 0.0, 0.0])   # sampled at init: zeros in
    assert s.do_step(0.0, 1.0) and s._output(0) == 0.0                    # held until t = 2
    assert s.do_step(1.0, 1.0) and np.array_equal([s._output(i) for i in range(3)], want)
