"""FMUUnit's batched FMI access (cosim/participants.py): each list of names becomes ctypes
value-reference and value arrays once, read or written with one C call; the values, the
conversions and the failures are those of fmpy's own getters, setters and doStep."""
import numpy as np
import pytest

from flexfmu.cosim.participants import _PLANS, FMUUnit, UnitError

ORBIT_OUT = ("theta", "theta_dot", "R", "mu_over_R3", "r_x", "v_y")


def _ready(name, path, start=None):
    u = FMUUnit(name, str(path))
    u.instantiate()
    u.setup(0.0, 100.0)
    u.enter_initialization()
    if start:
        u.set(list(start), list(start.values()))
    u.exit_initialization()
    return u


@pytest.fixture
def orbit(native_small_fmus):
    u = _ready("orbit", native_small_fmus["orbit"], {"eccentricity": 0.1})
    u.do_step(0.0, 7.0)                         # off the start values
    yield u
    u.terminate()


def _fmpy_reals(u, names):
    return [u._fmu.getReal([u.variables[n].vr])[0] for n in names]


def test_a_batched_read_is_fmpys_value_by_value_read(orbit):
    want = _fmpy_reals(orbit, ORBIT_OUT)
    kept = len(orbit._plans)                                   # the start values' plan
    assert len(set(want)) == len(want) and all(isinstance(v, float) for v in want)
    assert orbit.get(ORBIT_OUT) == want
    assert orbit.get(list(ORBIT_OUT)) == want                  # a list of names: the same plan
    assert orbit.get(ORBIT_OUT[::-1]) == want[::-1]
    orbit.do_step(7.0, 3.0)
    assert orbit.get(ORBIT_OUT) == _fmpy_reals(orbit, ORBIT_OUT)  # arrays reused, values new
    assert len(orbit._plans) == kept + 2                       # ORBIT_OUT and its reverse


def test_a_batched_write_converts_as_fmpy(native_small_fmus):
    u = FMUUnit("orbit", str(native_small_fmus["orbit"]))
    u.instantiate()
    u.setup(0.0, 10.0)
    u.enter_initialization()
    names = ("period", "eccentricity", "true_anomaly0")
    u.set(names, [5400, np.float64(0.25), True])              # int, numpy float, bool -> fmi2Real
    assert u.get(names) == [5400.0, 0.25, 1.0]
    assert _fmpy_reals(u, names) == [5400.0, 0.25, 1.0]
    with pytest.raises(UnitError, match=r"fmi2SetReal failed: .*"):
        u.set(names, [1.0, "x", 2.0])                          # not a number: fmpy's TypeError, named
    u.close()


def test_mixed_types_are_read_per_fmi_type(native_fmus):
    u = _ready("sc", native_fmus["sfu"], {"pitch0": 0.125, "linear": False})
    names = ["pitch0", "linear", "roll0", "B1.deploy_enabled"]
    got = u.get(names)
    vr = {n: u.variables[n].vr for n in names}
    assert got == [u._fmu.getReal([vr["pitch0"]])[0], u._fmu.getBoolean([vr["linear"]])[0],
                   u._fmu.getReal([vr["roll0"]])[0], u._fmu.getBoolean([vr["B1.deploy_enabled"]])[0]]
    assert got[0] == 0.125 and not got[1]
    u.terminate()


def test_bad_names_and_counts_are_clear_errors(orbit):
    with pytest.raises(UnitError, match=r"orbit at t = 7 s: no variable named 'nope'"):
        orbit.get(["theta", "nope"])
    assert ("theta", "nope") not in orbit._plans
    with pytest.raises(UnitError, match=r"2 variable\(s\) \['theta', 'R'\] but 1 value\(s\) to set"):
        orbit.set(["theta", "R"], [1.0])


def test_the_plans_kept_are_bounded(orbit):
    names = [v for v in orbit.variables if orbit.variables[v].type == "Real"]
    lists = [tuple(names[i:i + k]) for k in (1, 2, 3, 4, 5) for i in range(len(names) - k + 1)]
    assert len(lists) > _PLANS
    for ns in lists:
        assert orbit.get(ns) == _fmpy_reals(orbit, ns)          # beyond the bound: still right
    assert len(orbit._plans) == _PLANS


def test_a_refused_do_step_fails_as_through_fmpy(native_small_fmus):
    """The direct fmi2DoStep call and fmpy's doStep give the same UnitError (its cause carries the
    status, which the master's tumble check reads)."""
    errors = []
    for direct in (True, False):
        u = _ready("orbit", native_small_fmus["orbit"])
        if not direct:
            u._raw_do_step = None                              # through fmpy's FMU2Slave.doStep
        u.do_step(0.0, 1.0)
        with pytest.raises(UnitError) as ei:
            u.do_step(5.0, 1.0)                                # the FMU is at t = 1 s
        errors.append((str(ei.value), ei.value.__cause__.status))
        u.terminate()
    assert errors[0] == errors[1]
    assert errors[0][1] == 3
    assert "fmi2DoStep failed with status 3 (error)" in errors[0][0]
    assert "refused: the FMU is at t = 1 s" in errors[0][0]
