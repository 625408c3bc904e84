"""Spacecraft FMU parameters `linear` (the linear equations) and `<member>.damping_ratio`."""
import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException

DEPLOYED = {"B1.deploy_enabled": False, "B2.deploy_enabled": False, "B1.deploy_from": 9.7,
            "B2.deploy_from": 9.7, "B1.deploy_to": 9.7, "B2.deploy_to": 9.7}


def _run(path, **start):
    return simulate_fmu(str(path), stop_time=200.0, step_size=2.0, output_interval=2.0, start_values=start,
                        output=["pitch", "roll", "B1.tip"])


def test_linear_equations_match_the_nonlinear_ones_at_small_amplitude(fmu_dir):
    path = fmu_dir / "sfu.fmu"
    small = dict(DEPLOYED, pitch0=1e-4, roll0=5e-5, **{"B1.tip0": 1e-4})
    nl = _run(path, **small)
    li = _run(path, linear=True, **small)
    for k in ("pitch", "roll", "B1.tip"):
        amp = np.abs(nl[k]).max()
        assert np.abs(li[k] - nl[k]).max() < 1e-2 * amp, k       # linearization error ~ amplitude
    big = dict(DEPLOYED, pitch0=1e-2, roll0=5e-3, **{"B1.tip0": 1e-2})
    nl_b, li_b = _run(path, **big), _run(path, linear=True, **big)
    rel_small = np.abs(li["pitch"] - nl["pitch"]).max() / np.abs(nl["pitch"]).max()
    rel_big = np.abs(li_b["pitch"] - nl_b["pitch"]).max() / np.abs(nl_b["pitch"]).max()
    assert rel_big > 10 * rel_small          # the difference is nonlinearity: it grows with amplitude


def test_linear_needs_fixed_lengths(fmu_dir):
    logged = []
    with pytest.raises(FMICallException) as e:          # fmi2Error from exitInitialization
        simulate_fmu(str(fmu_dir / "sfu.fmu"), stop_time=5.0, step_size=1.0, start_values={"linear": True},
                     output=["pitch"], logger=lambda c, i, s, cat, m: logged.append((s, m.decode())))
    assert e.value.status == 3
    assert any(s == 3 and "linear = true needs fixed lengths" in m for s, m in logged)


def test_damping_ratio_parameter_damps_the_pedals(fmu_dir):
    """Both pedals deflected alike and damped with zeta: the free decay's logarithmic
    decrement gives zeta back (the mode moves both pedals, no libration)."""
    start = dict(DEPLOYED, **{"B1.tip0": 0.01, "B2.tip0": 0.01, "B1.damping_ratio": 0.02,
                              "B2.damping_ratio": 0.02})
    r = simulate_fmu(str(fmu_dir / "sfu.fmu"), stop_time=60.0, step_size=0.1, output_interval=0.1,
                     start_values=start, output=["B1.tip"])
    y, t = r["B1.tip"], r["time"]
    peaks = [i for i in range(1, len(y) - 1) if y[i] > y[i - 1] and y[i] >= y[i + 1] and y[i] > 0]
    zeta = np.log(y[peaks][:-1] / y[peaks][1:]).mean() / (2 * np.pi)
    assert zeta == pytest.approx(0.02, rel=0.05)
    assert 1 / np.diff(t[peaks]).mean() == pytest.approx(0.185, rel=0.03)    # Table 2, after deployment
