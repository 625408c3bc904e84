"""The co-simulation master on Python units with closed-form references.

Two masses: A (m1, k1) is driven by the coupling force F; B (m2, k2) is tied to
A by a spring-damper (kc, dc) and outputs F = kc (x2 - x1) + dc (v2 - v1),
which depends directly on B's inputs x1, v1 (feedthrough), while A's outputs
do not depend on F: a feedback path, no algebraic loop.  Each unit integrates
its own subsystem exactly for a constant input over the step (matrix
exponential), so every error left is the coupling error.
"""
import numpy as np
import pytest
from scipy.linalg import expm

from flexfmu.cosim import (Adaptive, Connection, ConnectionError_, GaussSeidel, Jacobi, Port, PythonUnit,
                           StopCondition, UnitError, Variable)

M1, K1, M2, K2, KC, DC = 1.0, 4.0, 2.0, 1.0, 3.0, 0.2
X0 = np.array([1.0, 0.0, -0.5, 0.0])              # x1, v1, x2, v2


def _exact(t):
    A = np.array([[0, 1, 0, 0],
                  [-(K1 + KC) / M1, -DC / M1, KC / M1, DC / M1],
                  [0, 0, 0, 1],
                  [KC / M2, DC / M2, -(K2 + KC) / M2, -DC / M2]])
    return expm(A * t) @ X0


def _zoh(A, b, x, h):
    """Exact step of x' = A x + b (b constant) over h."""
    n = len(x)
    E = np.zeros((n + 1, n + 1))
    E[:n, :n] = A * h
    E[:n, n] = b * h
    return (expm(E) @ np.append(x, 1.0))[:n]


class MassA(PythonUnit):
    def __init__(self, name="A"):
        super().__init__(name, [Variable("F", 0, "input", unit="N"), Variable("x1", 1, "output", unit="m"),
                                Variable("v1", 2, "output", unit="m/s")])
        self.values.update(x1=X0[0], v1=X0[1])

    def advance(self, t, h):
        A = np.array([[0, 1], [-K1 / M1, 0]])
        x = _zoh(A, np.array([0, self.values["F"] / M1]), np.array([self.values["x1"], self.values["v1"]]), h)
        self.values["x1"], self.values["v1"] = x


class MassB(PythonUnit):
    def __init__(self, name="B", fail_at=None):
        super().__init__(name, [Variable("x1", 0, "input", unit="m"), Variable("v1", 1, "input", unit="m/s"),
                                Variable("F", 2, "output", unit="N", depends_on=("x1", "v1")),
                                Variable("x2", 3, "output", unit="m")])
        self.memory.update(x2=X0[2], v2=X0[3])
        self.fail_at = fail_at

    def _force(self):
        return KC * (self.memory["x2"] - self.values["x1"]) + DC * (self.memory["v2"] - self.values["v1"])

    def initialize(self):
        self.values["x2"] = self.memory["x2"]
        self.values["F"] = self._force()

    def set(self, names, values):
        super().set(names, values)
        self.values["F"] = self._force()       # direct feedthrough

    def advance(self, t, h):
        if self.fail_at is not None and t >= self.fail_at:
            raise UnitError(self.name, t, "integrator failed (test)")
        x1, v1 = self.values["x1"], self.values["v1"]
        A = np.array([[0, 1], [-(K2 + KC) / M2, -DC / M2]])
        b = np.array([0, (KC * x1 + DC * v1) / M2])
        self.memory["x2"], self.memory["v2"] = _zoh(A, b, np.array([self.memory["x2"], self.memory["v2"]]), h)
        self.values["x2"] = self.memory["x2"]
        self.values["F"] = self._force()


CONNS = [Connection.parse("A.x1", "B.x1"), Connection.parse("A.v1", "B.v1"), Connection.parse("B.F", "A.F")]


def _run(algo, h, T=4.0, **kw):
    m = algo({"A": MassA(), "B": MassB()}, CONNS, base_step=h, stop_time=T, record=["A.x1", "B.x2"], **kw)
    m.run()
    return m


@pytest.mark.parametrize("algo", [GaussSeidel, Jacobi])
@pytest.mark.parametrize("order, expected", [(0, 1.0), (1, 2.0)])
def test_coupling_error_falls_at_the_predicted_order(algo, order, expected):
    errs = []
    hs = [0.02, 0.01, 0.005]
    for h in hs:
        m = _run(algo, h, extrapolation=order)
        assert m.status == "finished"
        t, Y = m.recording.arrays()
        ref = np.array([_exact(ti)[[0, 2]] for ti in t])
        errs.append(np.abs(Y - ref).max())
    rates = np.log(np.array(errs[:-1]) / errs[1:]) / np.log(2)
    assert rates == pytest.approx([expected] * 2, abs=0.25)
    assert errs[-1] < 0.05


def test_time_is_integer_ticks_without_drift():
    m = _run(GaussSeidel, 0.1, T=100.0)
    t, _ = m.recording.arrays()
    assert t[-1] == 100.0 and m.tick == 1000
    assert np.all(np.diff(t) > 0)


def test_initial_outputs_are_propagated_before_the_first_step():
    m = GaussSeidel({"A": MassA(), "B": MassB()}, CONNS, base_step=0.1, stop_time=1.0, record=["A.F", "B.F"])
    m.initialize()
    t, Y = m.recording.arrays()
    f0 = KC * (X0[2] - X0[0]) + DC * (X0[3] - X0[1])         # -4.5 N, not zero
    assert t[0] == 0.0 and Y[0] == pytest.approx([f0, f0])


def test_gauss_seidel_order_follows_the_data_flow():
    m = GaussSeidel({"B": MassB(), "A": MassA()}, CONNS, base_step=0.1, stop_time=1.0)
    assert m.order == ["A", "B"]          # A has no feedthrough: it steps first in the feedback group


def test_connection_problems_are_reported_together():
    bad = [Connection.parse("A.x1", "B.nope"), Connection.parse("Z.x1", "B.x1"), Connection.parse("B.x1", "A.F"),
           Connection.parse("A.v1", "B.x1"), Connection.parse("A.x1", "B.v1")]
    with pytest.raises(ConnectionError_) as ei:
        GaussSeidel({"A": MassA(), "B": MassB()}, bad, base_step=0.1, stop_time=1.0)
    msg = str(ei.value)
    for words in ("B has no variable 'nope'", "no instance named 'Z'", "B.x1 is a input, not an output",
                  "unit 'm/s' does not match 'm'", "unit 'm' does not match 'm/s'"):
        assert words in msg
    assert len(ei.value.problems) >= 5


def test_algebraic_loop_is_detected_and_named():
    class Gain(PythonUnit):
        def __init__(self, name):
            super().__init__(name, [Variable("u", 0, "input"), Variable("y", 1, "output", depends_on=("u",))])

        def advance(self, t, h):
            self.values["y"] = 0.5 * self.values["u"]

    conns = [Connection.parse("G1.y", "G2.u"), Connection.parse("G2.y", "G1.u")]
    with pytest.raises(ConnectionError_) as ei:
        Jacobi({"G1": Gain("G1"), "G2": Gain("G2")}, conns, base_step=0.1, stop_time=1.0)
    assert "algebraic loop" in str(ei.value) and "G1.u" in str(ei.value) and "G2.y" in str(ei.value)


def test_multirate_steps_each_unit_at_its_period():
    m = _run(GaussSeidel, 0.01, T=1.0, rates={"B": 4})
    assert m.stats.steps_per_unit == {"A": 100, "B": 25}
    t, Y = m.recording.arrays()
    assert np.abs(Y[-1] - _exact(1.0)[[0, 2]]).max() < 0.05


def test_failure_mid_run_keeps_results_and_names_instance_and_time():
    m = GaussSeidel({"A": MassA(), "B": MassB(fail_at=0.5)}, CONNS, base_step=0.1, stop_time=2.0, record=["A.x1"])
    m.run()
    assert m.status == "failed"
    assert "B at t = 0.5" in m.message and "integrator failed" in m.message
    t, _ = m.recording.arrays()
    assert t[-1] == pytest.approx(0.5) and len(t) == 6


def test_stop_condition_ends_the_run_with_its_verdict():
    m = GaussSeidel({"A": MassA(), "B": MassB()}, CONNS, base_step=0.01, stop_time=4.0, record=["A.x1"],
                    stop_conditions=[StopCondition(Port.parse("A.x1"), 0.9)])
    m.run()
    assert m.status == "tumbled" and "A.x1" in m.message
    t, Y = m.recording.arrays()
    x1 = np.array([_exact(ti)[0] for ti in np.arange(0, 4, 0.001)])
    t_first = np.arange(0, 4, 0.001)[np.argmax(np.abs(x1) > 0.9)]
    assert t[-1] == pytest.approx(t_first, abs=0.03)      # within a few steps of the exact crossing


def test_adaptive_step_meets_its_tolerance_with_rejections_and_rollbacks():
    ad = Adaptive(rtol=0.0, atol=1e-4, min_ticks=1, max_ticks=64)
    m = _run(GaussSeidel, 0.001, T=2.0, adaptive=ad, extrapolation=1)
    assert m.status == "finished"
    assert m.stats.accepted < 2000 / 4           # far fewer steps than the base grid
    t, Y = m.recording.arrays()
    ref = np.array([_exact(ti)[[0, 2]] for ti in t])
    assert np.abs(Y - ref).max() < 0.02
    assert m.stats.accepted + m.stats.rejected > 0 and m.stats.rejected >= 1


def test_ctrl_c_stops_cleanly_with_results_so_far():
    class Interrupting(MassB):
        def advance(self, t, h):
            if t >= 0.3:
                raise KeyboardInterrupt
            super().advance(t, h)

    m = GaussSeidel({"A": MassA(), "B": Interrupting()}, CONNS, base_step=0.1, stop_time=2.0, record=["A.x1"])
    m.run()
    assert m.status == "interrupted" and "interrupted at t = 0.3" in m.message
    t, Y = m.recording.arrays()
    assert t[-1] == pytest.approx(0.3) and Y.shape == (4, 1)


def test_sigint_is_deferred_to_the_end_of_the_step():
    """A Ctrl-C (SIGINT) arriving inside a unit's step does not raise there: the step
    completes, its state is recorded, and the run ends interrupted at its end time."""
    import os
    import signal

    class Signalling(MassB):
        def advance(self, t, h):
            if abs(t - 0.3) < 1e-9:
                os.kill(os.getpid(), signal.SIGINT)     # the handler runs here, inside the step
            super().advance(t, h)

    m = GaussSeidel({"A": MassA(), "B": Signalling()}, CONNS, base_step=0.1, stop_time=2.0, record=["A.x1"])
    m.run()
    assert m.status == "interrupted" and m.message == "interrupted at t = 0.4 s"
    t, Y = m.recording.arrays()
    assert t[-1] == pytest.approx(0.4) and Y.shape == (5, 1)
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler      # handler restored


def test_a_stop_time_between_ticks_ends_with_a_shorter_last_step():
    """1.05 s with 0.1 s steps: ten whole ticks, then one of 0.05 s ending exactly at 1.05 s
    (not rounded up to 1.1 s); the coupling error stays that of the 0.1 s grid."""
    m = _run(GaussSeidel, 0.1, T=1.05, extrapolation=1)
    assert m.status == "finished" and m.end_tick == 11 and m.tail == pytest.approx(0.05, rel=1e-12)
    t, Y = m.recording.arrays()
    assert t[-1] == 1.05 and t[-2] == pytest.approx(1.0) and len(t) == 12
    assert np.abs(Y[-1] - _exact(1.05)[[0, 2]]).max() < 0.02


def test_a_slow_units_last_step_is_cut_at_the_stop_time():
    m = _run(GaussSeidel, 0.1, T=1.0, rates={"B": 4})          # B at ticks 0, 4, 8; the last 2 ticks long
    assert m.stats.steps_per_unit == {"A": 10, "B": 3} and m.unit_tick["B"] == 10
    assert m.units["B"].t == pytest.approx(1.0)


def test_adaptive_steps_land_on_the_record_times():
    ad = Adaptive(rtol=0.0, atol=1e-4, min_ticks=1, max_ticks=64)
    m = _run(GaussSeidel, 0.001, T=2.0, adaptive=ad, extrapolation=1, record_every=250)
    assert m.status == "finished"
    t, Y = m.recording.arrays()
    assert t == pytest.approx(np.arange(0.0, 2.0001, 0.25), abs=1e-12)     # every 250 ticks, exactly
    assert m.stats.accepted < 2000 / 4 and m.stats.clipped >= 1
    ref = np.array([_exact(ti)[[0, 2]] for ti in t])
    assert np.abs(Y - ref).max() < 0.02


class _Discard(Exception):
    status = 2                      # fmi2Discard, as fmpy's FMICallException carries it


class TumblingA(MassA):
    """A that refuses (fmi2Discard, in the words of the flexfmu spacecraft FMU) a step that
    ends with |v1| beyond its limit; its state is then at the step's end."""

    def __init__(self, limit):
        super().__init__()
        self.limit = limit

    def advance(self, t, h):
        super().advance(t, h)
        if abs(self.values["v1"]) > self.limit:
            raise UnitError(self.name, t, "fmi2DoStep failed: status 2 (discard).; FMU log: A: tumbling: "
                            f"|v1| = {abs(self.values['v1']):.6g} rad exceeds tumble_limit = {self.limit} rad "
                            f"at t = {t + h:.9g} s") from _Discard()


@pytest.mark.parametrize("algo", [GaussSeidel, Jacobi])
def test_a_units_own_tumble_limit_gives_tumbled_at_the_true_time(algo):
    m = algo({"A": TumblingA(1.5), "B": MassB()}, CONNS, base_step=0.01, stop_time=4.0, record=["A.v1", "B.x2"])
    m.run()
    assert m.status == "tumbled" and "exceeds tumble_limit = 1.5" in m.message
    t, Y = m.recording.arrays()
    assert abs(Y[-1, 0]) > 1.5 and np.all(np.abs(Y[:-1, 0]) <= 1.5)     # the row holds the tumbled state ...
    assert t[-1] == pytest.approx(0.19, abs=0.03)                        # |v1| of the exact solution: 1.5 at 0.19 s
    assert f"tumbled at t = {t[-1]:.9g} s" in m.message                  # ... at its own time
    assert m.stats.steps_per_unit["A"] == m.stats.steps_per_unit["B"] == m.tick    # B finished the exchange


def test_a_stop_condition_and_a_unit_tumble_in_one_step_give_one_verdict():
    m = GaussSeidel({"A": TumblingA(1.5), "B": MassB()}, CONNS, base_step=0.01, stop_time=4.0, record=["A.v1"],
                    stop_conditions=[StopCondition(Port.parse("A.v1"), 1.4999999, verdict="stopped")])
    m.run()
    # the unit's tumble and the "stopped" condition fire in the same step: the tumble wins
    assert m.status == "tumbled" and m.message.startswith("tumbled at t = ") and "A: |v1| = " in m.message
