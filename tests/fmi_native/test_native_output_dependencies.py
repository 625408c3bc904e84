"""ModelStructure/Outputs of the spacecraft FMUs (issue 11): each output lists the continuous
states and inputs it depends on (model exchange: outputs are functions of t, the states and
the inputs), ``dependenciesKind`` "dependent" for each; the pythonfmu FMU (co-simulation only,
no state variables) lists the same inputs.

The truth is measured on an instantiated native ME FMU, independently of the builder's own
probe (other states, other inputs, other times): at a fixed (t, x, u) each input and each
state is perturbed and the outputs read through fmi2GetReal.  An output declared independent
of a known must not change bit for bit; each declared (output, known) pair must change for at
least one of the probe points.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from flexfmu.cosim.connections import Connection, Port, algebraic_loops, feedthrough
from flexfmu.cosim.participants import Unit, Variable
from flexfmu.cosim.scenario import load_scenario

SCENARIOS = sorted((Path(__file__).resolve().parents[2] / "scenarios").glob("*.toml"))
PROBE_TIMES = (0.5, 250.0, 700.0)   # s: sfu's B1/B2 stowed-start, deploying (0 -> 600 s), deployed


def _declared(md) -> dict:
    """output -> set of the names it is declared to depend on."""
    return {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}


def _changed(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return ~((a == b) | (np.isnan(a) & np.isnan(b)))


def _measured(make, md) -> dict:
    """output -> set of the inputs and states whose perturbation changed it at some probe point."""
    i = make(kind="me").init()
    i.new_discrete_states()
    i.fmu.enterContinuousTimeMode()
    outs = i.outputs()
    ins = [v.name for v in md.modelVariables if v.causality == "input"]
    states = [u.variable.derivative.name for u in md.derivatives]
    rng = np.random.default_rng(2024)
    seen = {o: set() for o in outs}
    for t in PROBE_TIMES:
        i.fmu.setTime(t)
        x = i.states() + 0.03 * rng.standard_normal(i.nx)
        x[:4] = np.array([1.0, -0.01, 0.02, 0.03]) + 0.01 * rng.standard_normal(4)
        x[:4] /= np.linalg.norm(x[:4])
        x[4:7] *= 0.01
        u = {n: (i.get(n)[0] or 0.2) * (1.0 + 0.2 * rng.standard_normal()) for n in ins}
        i.set_states(x)
        i.set(**u)
        y0 = i.get(*outs)
        for n in ins:
            i.set(**{n: u[n] * 1.02})
            for o, c in zip(outs, _changed(y0, i.get(*outs))):
                if c:
                    seen[o].add(n)
            i.set(**{n: u[n]})
        for j, s in enumerate(states):
            xp = x.copy()
            xp[j] += 1e-4 * max(1.0, abs(x[j]))
            i.set_states(xp)
            for o, c in zip(outs, _changed(y0, i.get(*outs))):
                if c:
                    seen[o].add(s)
            i.set_states(x)
        assert not _changed(y0, i.get(*outs)).any()       # back at the probe point: the same outputs
    return seen


def test_declared_output_dependencies_are_the_measured_ones(make, native_extracted):
    md, _ = native_extracted["sfu"]
    declared, measured = _declared(md), _measured(make, md)
    assert declared == measured
    # the rule, by group: state-only outputs on states (rates also on theta_dot), accelerations on the
    # torques and generalized forces too, the lengths on time alone
    assert declared["pitch"] == {"state.q0", "state.q1", "state.q2", "state.q3"}
    assert "theta_dot" in declared["pitch_rate"] and not declared["pitch_rate"] & {"torque_ctrl_y", "mu_over_R3"}
    assert {"torque_ctrl_y", "torque_dist_y", "mu_over_R3", "state.B1.z1"} <= declared["alpha_y"]
    assert {"torque_ctrl_x", "B1.z1.Q", "B2.z1.Q"} <= declared["alpha_x"]
    assert declared["B1.tip"] == {"state.B1.z1"} and declared["B1.length"] == set()
    assert not declared["H"] & {"torque_ctrl_x", "torque_ctrl_y", "torque_ctrl_z", "theta_dot"}
    assert "mu_over_R3" in declared["gravity_energy"]


@pytest.mark.parametrize("fmu", ["sfu", "pmc"])
def test_the_two_kinds_declare_the_same_output_structure(native_fmus, fmu_dir, fmu):
    nat = read_model_description(str(native_fmus[fmu]))
    py = read_model_description(str(fmu_dir / f"{fmu}.fmu"))
    ins = {v.name for v in py.modelVariables if v.causality == "input"}
    dn, dp = _declared(nat), _declared(py)
    assert {o: d & ins for o, d in dn.items()} == dp
    assert all(d - ins <= {v.name for v in nat.modelVariables if v.name.startswith("state.")} for d in dn.values())
    assert any(dp.values()) and all(dn[o] for o in dn if o != "B1.length" and not o.endswith(".length"))
    for md in (nat, py):
        for u in md.outputs:
            assert (u.dependenciesKind or []) == ["dependent"] * len(u.dependencies), u.variable.name
    init = lambda md: {u.variable.name: {d.name for d in u.dependencies} for u in md.initialUnknowns  # noqa: E731
                       if u.variable.causality == "output"}
    assert init(nat) == init(py)


def test_fmpy_validates_each_kind_without_problems(native_fmus, native3_fmus, fmu_dir):
    for path in (native_fmus["sfu"], native3_fmus["sfu"], fmu_dir / "sfu.fmu"):
        assert validate_fmu(str(path)) == [], path


class _Stub(Unit):
    """The interface of an FMU as the master sees it (variables and declared dependencies only)."""

    def __init__(self, name, md):
        self.name = name
        deps = {u.variable.name: None if u.dependencies is None else tuple(d.name for d in u.dependencies)
                for u in md.outputs}
        self.variables = {v.name: Variable(v.name, v.valueReference, v.causality, v.type, "", None,
                                           deps.get(v.name, ())) for v in md.modelVariables}


def test_no_builtin_scenario_closes_an_algebraic_loop(native_fmus, native_small_fmus):
    """The spacecraft's connected outputs (angles, rates) depend on theta_dot (the orbit's), never on
    the controller's torques: with the true dependencies every scenario still has no algebraic loop,
    and where the controller closes the loop the spacecraft is feed-through on theta_dot only."""
    mds = {k: read_model_description(str(p)) for k, p in {**native_fmus, **native_small_fmus}.items()}
    closed = 0
    for path in SCENARIOS:
        sc = load_scenario(path)
        units = {f.name: _Stub(f.name, mds[f.fmu]) for f in sc.fmus}
        conns = [Connection(Port.parse(a), Port.parse(b)) for a, b in sc.connections]
        assert algebraic_loops(units, conns) == [], path.stem
        if "ctrl" in units:
            closed += 1
            fed = {c.dst.variable for c in conns if c.dst.instance == "sc"}
            used = {c.src.variable for c in conns if c.src.instance == "sc"}
            direct = {i for o, ins in feedthrough(units["sc"]).items() if o in used for i in ins if i in fed}
            assert direct == {"theta_dot"}, path.stem
    assert closed >= 2      # X2, X3


def test_an_acceleration_fed_back_through_the_controller_is_an_algebraic_loop(native_fmus, native_small_fmus):
    """alpha_y depends on torque_ctrl_y in the same instant: alpha_y -> controller -> torque_ctrl_y is
    a true algebraic loop, reported (the master refuses it unless allow_algebraic_loops); the same
    loop through pitch_rate (a state output) is not."""
    units = {"sc": _Stub("sc", read_model_description(str(native_fmus["sfu"]))),
             "ctrl": _Stub("ctrl", read_model_description(str(native_small_fmus["controller"])))}
    back = Connection.parse("ctrl.torque_y", "sc.torque_ctrl_y")
    loops = algebraic_loops(units, [Connection.parse("sc.alpha_y", "ctrl.pitch_rate"), back])
    assert loops == [sorted(["sc.alpha_y", "ctrl.pitch_rate", "ctrl.torque_y", "sc.torque_ctrl_y"])]
    assert algebraic_loops(units, [Connection.parse("sc.pitch_rate", "ctrl.pitch_rate"), back]) == []
