"""Which participants the master treats as direct feedthrough (issue 11's ME output
dependencies): an output that depends on an input is feedthrough, one that depends on
states only is not, an unknown dependency list counts as all inputs.

A source S outputs s = t (exact at every communication point).  A receiver R has an input
u = s, a state x (x' = u, integrated exactly for the held input) and an output y whose
declared dependencies vary.  Its ``set`` recomputes y from u when y depends on u, so the
master's consistency pass at a communication point (inputs set again before outputs are
read) is visible both in the number of sets per step and in the recorded y."""
import pytest

from flexfmu.cosim import Connection, GaussSeidel, Jacobi, PythonUnit, Variable

H, STEPS = 0.5, 8


class Source(PythonUnit):
    def __init__(self):
        super().__init__("S", [Variable("s", 0, "output", unit="m")])

    def advance(self, t, h):
        self.values["s"] = t + h


class Receiver(PythonUnit):
    """y = x (state only) or y = u + x (input dependency), per ``feeds``."""

    def __init__(self, depends_on, feeds: bool):
        super().__init__("R", [Variable("u", 0, "input", unit="m"), Variable("x", 1, "local", unit="m s"),
                               Variable("y", 2, "output", unit="m s", depends_on=depends_on)])
        self.feeds, self.sets = feeds, 0

    def _output(self):
        self.values["y"] = self.values["x"] + (self.values["u"] if self.feeds else 0.0)

    def set(self, names, values):
        super().set(names, values)
        self.sets += 1
        self._output()

    def advance(self, t, h):
        u = self.values["u"]                    # held over the step: x += u h
        self.values["x"] += u * h
        self._output()


def _x(algo, t):
    """x at t = k h: the sum of the held inputs times h, h^2 (0 + 1 + ... + k-1) when R steps
    on the previous exchange (Jacobi), h^2 (1 + ... + k) when on S's newest output (GS).
    Multiples of h^2 / 2 = 1/8: exact in binary."""
    k = round(t / H)
    return H * H * k * (k + (1 if algo is GaussSeidel else -1)) / 2


def _run(algo, depends_on, feeds):
    units = {"S": Source(), "R": Receiver(depends_on, feeds)}
    m = algo(units, [Connection.parse("S.s", "R.u")], base_step=H, stop_time=H * STEPS, record=["R.y", "S.s"])
    m.initialize()
    sets0 = units["R"].sets
    m.run()
    assert m.status == "finished"
    return m, units["R"].sets - sets0


@pytest.mark.parametrize("algo", [GaussSeidel, Jacobi])
@pytest.mark.parametrize("depends_on", [("x",), ()], ids=["state-only", "none"])
def test_an_output_of_states_only_is_no_feedthrough(algo, depends_on):
    m, sets = _run(algo, depends_on, feeds=False)
    assert sets == STEPS                        # one exchange per step, no consistency pass
    t, Y = m.recording.arrays()
    assert list(Y[:, 0]) == [_x(algo, ti) for ti in t]


@pytest.mark.parametrize("algo", [GaussSeidel, Jacobi])
@pytest.mark.parametrize("depends_on", [("u",), ("x", "u"), None], ids=["input", "state-and-input", "unknown"])
def test_an_output_of_an_input_is_feedthrough(algo, depends_on):
    m, sets = _run(algo, depends_on, feeds=True)
    assert sets == 2 * STEPS                    # the exchange, then the inputs at the communication point
    t, Y = m.recording.arrays()
    # y read after R got u(t) = s(t) = t: consistent at every communication point
    assert list(Y[:, 0]) == [ti + _x(algo, ti) for ti in t]
    assert list(Y[:, 1]) == list(t)


def test_a_state_only_dependency_is_no_feedthrough_for_the_loop_check_either():
    """A feedback loop closed through an output of states only is no algebraic loop: accepted
    without allow_algebraic_loops; through an input dependency it is refused."""
    from flexfmu.cosim import ConnectionError_

    class Echo(PythonUnit):
        def __init__(self, name, depends_on):
            super().__init__(name, [Variable("u", 0, "input"), Variable("x", 1, "local"),
                                    Variable("y", 2, "output", depends_on=depends_on)])

        def advance(self, t, h):
            self.values["x"] = self.values["y"] = self.values["u"]

    conns = [Connection.parse("a.y", "b.u"), Connection.parse("b.y", "a.u")]
    m = GaussSeidel({"a": Echo("a", ("x",)), "b": Echo("b", ("u",))}, conns, base_step=1.0, stop_time=2.0)
    assert [n for n, f in m._has_feedthrough.items() if f] == ["b"]
    with pytest.raises(ConnectionError_, match=r"algebraic loop: .*a\.u.*b\.u|algebraic loop: .*b\.u.*a\.u"):
        GaussSeidel({"a": Echo("a", ("u",)), "b": Echo("b", ("u",))}, conns, base_step=1.0, stop_time=2.0)
