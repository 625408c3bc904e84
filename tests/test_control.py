"""flexfmu.control and flexfmu.closed_loop against closed forms: the LQR gain of a rigid pitch
axis (the 2 x 2 Riccati equation solved by hand) and the Riccati residual of the full design,
a sampled PD on a rigid single axis (exact ZOH recursion, and the damped oscillator
sqrt(kp/J), kd / (2 sqrt(kp J)) as the sample period goes to 0), the zero-order hold, the
[control] table and ``flexfmu simulate`` with it."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.linalg import solve_continuous_are

from flexfmu.cli import main
from flexfmu.closed_loop import control_for_run, simulate_controlled
from flexfmu.config import load_spacecraft, loads_spacecraft
from flexfmu.config.control import ControlSpec
from flexfmu.control import (Controller, LQRLaw, PDLaw, SampleClock, ZeroOrderHold, law_of, lqr_design,
                             pd_defaults)
from flexfmu.dynamics.linear import linearize
from flexfmu.dynamics.structure import build

J = (100.0, 80.0, 60.0)            # kg m^2, principal


def rigid(gravity: bool = True, extra: str = "", pitch: float = 0.0):
    sc = loads_spacecraft(f"""
name = "rigid"
[central]
mass = 1000.0
inertia = [{J[0]}, {J[1]}, {J[2]}, 0.0, 0.0, 0.0]
[orbit]
period = 5400.0
[initial]
pitch = {pitch}
[options]
gravity = {str(gravity).lower()}
{extra}""")
    return sc, build(sc)


# ------------------------------------------------------------------ LQR
def test_lqr_pitch_row_is_the_closed_form_of_the_2x2_riccati_equation():
    """Rigid pitch in a circular orbit: theta'' = -a theta + u / J_x with a = -3 n^2 (J_y - J_z) / J_x.
    For Q = diag(q1, q2), R = r: p2 = r/b^2 (-a + sqrt(a^2 + q1 b^2 / r)), p3 = sqrt(r (2 p2 + q2)) / b,
    K = (b / r) [p2, p3], b = 1 / J_x; roll and yaw (coupled among themselves) do not enter the pitch row."""
    sc, m = rigid()
    law = LQRLaw(q_angle=1e4, q_rate=5e3, r_torque=2.0)
    g = lqr_design(m, law)
    n = 2 * math.pi / 5400.0
    a, b, q1, q2, r = -3 * n * n * (J[1] - J[2]) / J[0], 1 / J[0], law.q_angle, law.q_rate, law.r_torque
    p2 = r / b ** 2 * (-a + math.sqrt(a * a + q1 * b * b / r))
    p3 = math.sqrt(r * (2 * p2 + q2)) / b
    k = b / r * np.array([p2, p3])
    assert not g.rigid_only and g.K.shape == (3, 6)
    assert np.allclose(g.K[0, [0, 3]], k, rtol=1e-6, atol=0)          # the A, B Jacobians: central differences
    assert np.max(np.abs(g.K[0, [1, 2, 4, 5]])) <= 1e-9 * k[0] and np.max(np.abs(g.K[1:, [0, 3]])) <= 1e-9 * k[0]


@pytest.mark.parametrize("law", [LQRLaw(), LQRLaw(q_angle=1e3, q_rate=1e4, r_torque=0.5, q_modal=1.0)],
                         ids=["default-weights", "other-weights"])
def test_lqr_gain_satisfies_the_riccati_equation_and_stabilizes(law):
    sc, m = rigid()
    lin = linearize(m, sc.orbit.to_orbit())
    g = lqr_design(m, law, linear=lin)
    A, B = lin.A, lin.B[:, :3]
    Q = np.diag([law.q_angle] * 3 + [law.q_rate] * 3)
    R = law.r_torque * np.eye(3)
    P = solve_continuous_are(A, B, Q, R)
    res = A.T @ P + P @ A - P @ B @ np.linalg.solve(R, B.T @ P) + Q
    scale = np.max(np.abs(A.T @ P)) + np.max(np.abs(Q)) + np.max(np.abs(P @ B @ np.linalg.solve(R, B.T @ P)))
    assert np.max(np.abs(res)) <= 1e-9 * scale
    assert np.max(np.abs(g.K - np.linalg.solve(R, B.T @ P))) <= 1e-12 * np.max(np.abs(g.K))
    assert np.all(np.linalg.eigvals(A - B @ g.K).real < 0)
    assert np.array_equal(g.x_op, lin.x_op) and np.array_equal(g.u_op, lin.u_op[:3])


def test_lqr_falls_back_to_the_rigid_libration_when_a_mode_is_not_stabilizable():
    """sfu's two pedals bend symmetrically: the torques cannot reach that mode."""
    sc = load_spacecraft("sfu")
    m = build(sc)
    g = lqr_design(m)
    n = m.layout.n
    assert g.rigid_only and "gain designed on the rigid libration" in g.note
    assert np.all(g.K[:, 3:3 + n] == 0) and np.all(g.K[:, 6 + n:] == 0)
    lin = linearize(m, sc.orbit.to_orbit())
    idx = np.r_[0:3, 3 + n:6 + n]
    Ar, Br = lin.A[np.ix_(idx, idx)], lin.B[idx, :3]
    assert np.all(np.linalg.eigvals(Ar - Br @ g.K[:, idx]).real < 0)


def test_lqr_torque_is_u_op_minus_k_times_the_error_saturated():
    sc, m = rigid()
    c = Controller.of(m, LQRLaw(torque_max=0.3))
    x = np.array([0.01, -0.02, 0.005, 1e-3, 0.0, -2e-3])
    ref = np.array([0.002, 0.0, 0.001])
    dx = x - c.gain.x_op
    dx[:3] -= ref
    assert np.array_equal(c.torque(x, ref), np.clip(c.gain.u_op - c.gain.K @ dx, -0.3, 0.3))
    assert np.max(np.abs(c.torque(x, ref))) == 0.3


# ------------------------------------------------------------------ PD
def test_pd_torque_maps_the_euler_angles_to_body_axes():
    """pitch about body x, yaw about body y, roll about body z."""
    sc, m = rigid()
    law = PDLaw((1.0, 2.0, 3.0), (10.0, 20.0, 30.0))
    c = Controller.of(m, law)
    x = np.array([0.1, 0.2, 0.3, 0.01, 0.02, 0.03])       # pitch, roll, yaw, their rates
    u = c.torque(x, (0.05, 0.0, 0.0))
    assert np.allclose(u, [-1.0 * 0.05 - 10 * 0.01, -2.0 * 0.3 - 20 * 0.03, -3.0 * 0.2 - 30 * 0.02], rtol=1e-15)
    assert pd_defaults(m).kp == pytest.approx([j * 0.01 for j in J], rel=1e-15)
    assert pd_defaults(m).kd == pytest.approx([2 * 0.7 * 0.1 * j for j in J], rel=1e-15)
    with pytest.raises(ValueError, match="non-finite input roll, yaw_ref"):
        c.torque([0, math.nan, 0, 0, 0, 0], (0, 0, math.inf))


WN, ZETA, THETA0 = 0.2, 0.3, 0.05       # rad/s, 1, rad


def _pd_run(ts: float, stop: float = 40.0):
    sc, m = rigid(gravity=False, pitch=THETA0)
    kp, kd = J[0] * WN ** 2, 2 * ZETA * WN * J[0]
    law = PDLaw((kp, 1.0, 1.0), (kd, 1.0, 1.0))
    run = simulate_controlled(m, sc.orbit.to_orbit(), stop, Controller.of(m, law), SampleClock(ts),
                              output_interval=ts, rtol=1e-11, atol=1e-14)
    assert run.result.status == 0
    return run, kp, kd


def test_sampled_pd_on_a_rigid_axis_is_the_exact_zoh_recursion():
    """No gravity, pure pitch about the principal axis x: J theta'' = u exactly, and the sampled
    loop is x_{k+1} = (Phi - Gamma K) x_k with Phi, Gamma the exact ZOH discretization."""
    ts = 0.2
    run, kp, kd = _pd_run(ts)
    res = run.result
    Phi = np.array([[1.0, ts], [0.0, 1.0]])
    Gam = np.array([[ts * ts / (2 * J[0])], [ts / J[0]]])
    M = Phi - Gam @ np.array([[kp, kd]])
    x = np.array([THETA0, 0.0])
    want = []
    for _ in range(res.t.size):
        want.append(x)
        x = M @ x
    want = np.array(want)
    assert np.allclose(res.t, ts * np.arange(res.t.size), rtol=0, atol=1e-12)
    assert np.max(np.abs(res.column("pitch") - want[:, 0])) <= 1e-9 * THETA0
    assert np.max(np.abs(res.column("pitch_rate") - want[:, 1])) <= 1e-9 * THETA0 * WN
    assert np.max(np.abs(np.r_[res.column("roll"), res.column("yaw")])) <= 1e-12
    # the torque of each sample, held: -kp theta_k - kd theta'_k
    assert np.max(np.abs(run.torque[:, 0] - (-kp * want[:-1, 0] - kd * want[:-1, 1]))) <= 1e-9 * kp * THETA0


def _damped(t):
    wd = WN * math.sqrt(1 - ZETA ** 2)
    return THETA0 * np.exp(-ZETA * WN * t) * (np.cos(wd * t) + ZETA * WN / wd * np.sin(wd * t))


def test_sampled_pd_tends_to_the_damped_oscillator_at_first_order_in_the_sample_period():
    """Frequency sqrt(kp/J), damping kd / (2 sqrt(kp J)): the ZOH delays the torque by Ts/2 on
    average, so the error is O(Ts): below wn Ts theta0 and halved with Ts."""
    errs = []
    for ts in (0.1, 0.05):
        run, kp, kd = _pd_run(ts)
        assert math.sqrt(kp / J[0]) == pytest.approx(WN, rel=1e-15)
        assert kd / (2 * math.sqrt(kp * J[0])) == pytest.approx(ZETA, rel=1e-15)
        errs.append(np.max(np.abs(run.result.column("pitch") - _damped(run.result.t))))
        assert errs[-1] <= WN * ts * THETA0
    assert 1.8 <= errs[0] / errs[1] <= 2.2


# ------------------------------------------------------------------ sampling
def test_zero_order_hold_samples_at_the_instants_and_holds_exactly():
    calls = []
    hold = ZeroOrderHold(SampleClock(0.3), initial=-1.0)
    seen = []
    t = 0.0
    for i in range(31):                             # communication points every 0.1 s, accumulated
        seen.append(hold.update(t, lambda t=t: calls.append(t) or 10.0 * len(calls)))
        t += 0.1
    assert len(calls) == 11 and calls[3] == pytest.approx(0.9, abs=1e-12)       # k = 0 .. 10, 3.0 included
    assert seen == [10.0 * (1 + i // 3) for i in range(31)]
    every = ZeroOrderHold(SampleClock(0.0))
    assert [every.update(t, lambda t=t: t) for t in (0.0, 0.5, 0.7)] == [0.0, 0.5, 0.7]
    assert SampleClock(2.0).instants(5.0) == [0.0, 2.0, 4.0] and SampleClock(2.0).instants(6.0) == [0.0, 2.0, 4.0]


def test_the_closed_loop_holds_the_torque_between_samples():
    """Samples at k Ts only; between two, the angular acceleration J alpha = u is the held torque."""
    sc, m = rigid(gravity=False, pitch=THETA0)
    law = PDLaw((4.0, 1.0, 1.0), (40.0, 1.0, 1.0))
    run = simulate_controlled(m, sc.orbit.to_orbit(), 10.0, Controller.of(m, law), SampleClock(2.5),
                              output_interval=0.5)
    assert np.array_equal(run.sample_t, [0.0, 2.5, 5.0, 7.5])
    alpha = run.result.column("alpha_x")
    k = np.minimum((run.result.t // 2.5).astype(int), 3)       # the sample each output lies after
    assert np.allclose(alpha * J[0], run.torque[k, 0], rtol=1e-9, atol=0)


# ------------------------------------------------------------------ [control] and the CLI
def test_control_table_is_read_with_defaults_from_the_model():
    sc, m = rigid(extra='[control]\nkind = "pd"\nsample_period = 0.5\nkd = [1.0, 2.0, 3.0]\n'
                        'torque_max = 0.2\npitch_ref = 0.01\n')
    assert sc.control == ControlSpec("pd", 0.5, 0.2, kd=(1.0, 2.0, 3.0), pitch_ref=0.01)
    law = law_of(sc.control, m)
    assert law == PDLaw(pd_defaults(m).kp, (1.0, 2.0, 3.0), 0.2) and sc.control.ref == (0.01, 0.0, 0.0)
    sc, m = rigid(extra='[control]\nkind = "lqr"\nsample_period = 2\nq_rate = 7.0\n')
    assert law_of(sc.control, m) == LQRLaw(q_rate=7.0)
    assert rigid()[0].control is None


def test_command_line_control_options():
    spec = ControlSpec("pd", 1.0)
    assert control_for_run(None) is None and control_for_run(spec, "off") is None
    assert control_for_run(spec, None, 0.25) == ControlSpec("pd", 0.25)
    assert control_for_run(None, "lqr", 2.0) == ControlSpec("lqr", 2.0)
    assert control_for_run(spec, "pd") is spec


def _simulate(tmp_path, toml: str, *args) -> tuple[int, dict]:
    p = tmp_path / "sc.toml"
    p.write_text(toml)
    out = tmp_path / "out"
    rc = main(["simulate", str(p), "--stop-time", "20", "--interval", "1", "--out", str(out), "--no-plots",
               "--overwrite", *args])
    return rc, out


RIGID = """name = "rigid"
[central]
mass = 1000.0
inertia = [100.0, 80.0, 60.0, 0.0, 0.0, 0.0]
[initial]
pitch = 0.05
"""


def test_simulate_with_a_control_table_is_the_closed_loop(tmp_path):
    rc, out = _simulate(tmp_path, RIGID + '[control]\nkind = "pd"\nsample_period = 1.0\n')
    assert rc == 0
    summary = json.loads((out / "simulate.json").read_text())
    assert summary["control"]["kind"] == "pd" and summary["control"]["sample_period"] == 1.0
    assert "control.csv" in summary["files"]
    ctl = np.loadtxt(out / "control.csv", delimiter=",", skiprows=1)
    res = np.genfromtxt(out / "results.csv", delimiter=",", names=True)
    sc, m = rigid(pitch=0.05)
    kp, kd = pd_defaults(m).kp[0], pd_defaults(m).kd[0]
    assert np.array_equal(ctl[:, 0], np.arange(20.0))
    assert np.allclose(ctl[:, 1], -kp * res["pitch"][:-1] - kd * res["pitch_rate"][:-1], rtol=1e-12, atol=0)
    direct = simulate_controlled(m, sc.orbit.to_orbit(), 20.0, Controller.of(m, pd_defaults(m)), SampleClock(1.0),
                                 output_interval=1.0)
    assert np.array_equal(direct.result.column("pitch"), res["pitch"])
    rc, out = _simulate(tmp_path, RIGID + '[control]\nkind = "pd"\nsample_period = 1.0\n', "--control", "off")
    assert rc == 0 and "control" not in json.loads((out / "simulate.json").read_text())
    assert not (out / "control.csv").exists()
    free = np.genfromtxt(out / "results.csv", delimiter=",", names=True)
    assert abs(free["pitch"][-1] - 0.05) < 1e-4             # open loop: the slow gravity-gradient drift only
    # closed: the damped oscillator of the default gains (wn 0.1 rad/s, zeta 0.7), within the ZOH's wn Ts theta0
    wd = 0.1 * math.sqrt(1 - 0.49)
    damped = 0.05 * math.exp(-0.07 * 20) * (math.cos(wd * 20) + 0.07 / wd * math.sin(wd * 20))
    assert abs(res["pitch"][-1] - damped) <= 0.1 * 1.0 * 0.05


def test_simulate_with_the_control_option_and_no_table(tmp_path):
    rc, out = _simulate(tmp_path, RIGID, "--control", "lqr", "--sample-period", "2")
    assert rc == 0
    summary = json.loads((out / "simulate.json").read_text())
    assert summary["control"]["kind"] == "lqr" and summary["control"]["q_angle"] == 1e4
    assert summary["control"]["rigid_only"] is False
    ctl = np.loadtxt(out / "control.csv", delimiter=",", skiprows=1)
    assert np.array_equal(ctl[:, 0], np.arange(0.0, 20.0, 2.0))


# ------------------------------------------------------------------ every [control] key is read
FLEX = RIGID + """[[members]]
name = "B1"
parent = "Bc"
type = "beam"
length = 5.0
mass_per_length = 2.0
position = [0.0, 1.0, 0.0]
axis = [0.0, 1.0, 0.0]
normal = [0.0, 0.0, 1.0]
EI_y = 2000.0
EI_z = 1000.0
modes = { y = 1, z = 1 }
"""
PD_BASE = {"kind": "pd", "sample_period": 1.0, "kp": [1.0, 1.0, 1.0], "kd": [10.0, 10.0, 10.0]}
LQR_BASE = {"kind": "lqr", "sample_period": 1.0, "q_rate": 1e3, "q_modal": 1.0}
WALK = [("kind", LQR_BASE, "pd"), ("sample_period", PD_BASE, 2.0), ("torque_max", PD_BASE, 0.01),
        ("kp", PD_BASE, [2.0, 1.0, 1.0]), ("kd", PD_BASE, [11.0, 10.0, 10.0]), ("pitch_ref", PD_BASE, 0.01),
        ("roll_ref", PD_BASE, 0.01), ("yaw_ref", PD_BASE, 0.01), ("q_angle", LQR_BASE, 2e4),
        ("q_rate", LQR_BASE, 2e3), ("q_modal", LQR_BASE, 1e3), ("q_modal_rate", LQR_BASE, 1e3),
        ("r_torque", LQR_BASE, 3.0)]


def _torques(table: dict) -> bytes:
    from flexfmu.config.control import control_from_mapping

    sc = loads_spacecraft(FLEX)
    m = build(sc)
    spec = control_from_mapping(table)
    run = simulate_controlled(m, sc.orbit.to_orbit(), 6.0, Controller.of(m, law_of(spec, m)), SampleClock(spec.sample_period),
                              ref=spec.ref, output_interval=1.0)
    assert run.result.status == 0
    return run.sample_t.tobytes() + run.torque.tobytes()


def test_every_control_key_has_a_walk_case():
    from flexfmu.config.control import CONTROL_KEYS

    assert sorted(k for k, _, _ in WALK) == sorted(CONTROL_KEYS)


@pytest.mark.parametrize("key, base, value", WALK, ids=[w[0] for w in WALK])
def test_every_control_key_changes_the_closed_loop(key, base, value):
    """Nothing in [control] is accepted and ignored: each key changes the torques of a run."""
    changed = {k: v for k, v in base.items() if not (key == "kind" and k.startswith("q_"))}
    changed[key] = value
    if key == "kind":
        assert lqr_design(build(loads_spacecraft(FLEX)), LQRLaw(q_rate=1e3, q_modal=1.0)).rigid_only is False
    assert _torques(changed) != _torques(base)


def test_loads_are_added_to_the_held_torque_and_the_pd_steady_state_is_the_closed_form():
    """A step (at 0.5 s, between two samples) and a ramp of torque about x: the sampled PD settles at
    pitch = tau / (kp + 3 n^2 (J_z - J_y)), the controller plus gravity-gradient stiffness."""
    from flexfmu.loads.table import from_mapping

    sc, m = rigid()
    loads = (from_mapping({"torque": "x", "shape": "step", "time": 0.5, "value": 0.01}, "loads[0]"),
             from_mapping({"torque": "x", "times": [0.0, 100.0], "values": [0.0, 0.005]}, "loads[1]"))
    kp, kd = 1.0, 20.0                                           # wn 0.1 rad/s, critically damped
    run = simulate_controlled(m, sc.orbit.to_orbit(), 400.0, Controller.of(m, PDLaw((kp, 1, 1), (kd, 1, 1))),
                              SampleClock(1.0), output_interval=10.0, loads=loads)
    assert run.result.status == 0 and np.array_equal(run.sample_t, np.arange(400.0))
    n = 2 * math.pi / 5400.0
    want = 0.015 / (kp + 3 * n * n * (J[2] - J[1]))
    assert abs(run.result.column("pitch")[-1] - want) <= 1e-6 * want
    assert run.torque[-1, 0] == pytest.approx(-kp * want, rel=1e-6)
