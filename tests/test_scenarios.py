"""Every scenario in scenarios/ runs (shortened) and a headline number is checked
against physics, not against a previous run."""
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad

from flexfmu.config import load_spacecraft
from flexfmu.cosim.run import run_scenario
from flexfmu.cosim.scenario import load_scenario
from flexfmu.dynamics.eom import kinematics, lengths_at, mass_terms
from flexfmu.dynamics.linear import linearize
from flexfmu.dynamics.structure import build
from flexfmu.orbit import KeplerOrbit

SCENARIOS = sorted(Path("scenarios").glob("*.toml"))
T_SFU = 60.0        # s, shortened runs
T_PMC = 20.0


def _run(path, fmu_dir, tmp_path, T):
    sc = load_scenario(path)
    res = run_scenario(sc, tmp_path, fmu_dir=fmu_dir, stop_time=T)
    assert res.verdict == "completed", res.message
    return sc, np.genfromtxt(res.path, delimiter=",", names=True, deletechars="")


def _craft(sc):
    spec = [f for f in sc.fmus if f.name == "sc"][0]
    ov = dict(spec.overrides)
    for k, v in spec.parameters.items():       # the FMU's deploy parameters as description overrides
        if ".deploy_" in k:
            m, key = k.split(".deploy_")
            ov[f"{m}.deploy.{key}"] = v
    return load_spacecraft(spec.fmu, overrides=ov)


def _pitch_from_momentum(craft, T):
    """Short times, symmetric in-plane case: the gravity torque vanishes at zero
    pitch, so H_x = I_xx(t) omega_x is constant: pitch(t) = int n (I0 / I(t) - 1)."""
    model = build(craft)
    n = craft.orbit.to_orbit().n
    z = np.zeros(model.layout.n)

    def Ixx(t):
        return mass_terms(model, kinematics(model, t, z, z, lengths_at(model, t))).J[0, 0]

    I0 = Ixx(0.0)
    return quad(lambda t: n * (I0 / Ixx(t) - 1.0), 0.0, T, limit=200)[0]


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_scenario(path, fmu_dir, tmp_path):
    tag = path.stem.split("-")[0]
    if tag.startswith("A"):
        sc, d = _run(path, fmu_dir, tmp_path, T_PMC)
        spec = [f for f in sc.fmus if f.name == "sc"][0]
        (key, val), = spec.parameters.items()
        tip = "sc." + key[:-1]                  # Bc.tip_y0 -> sc.Bc.tip_y
        assert d[tip][0] == pytest.approx(val, rel=1e-12)      # 1 cm initial deflection
        # the deflected member oscillates at a coupled frequency of the linear model
        lin = linearize(build(load_spacecraft("pmc")), load_spacecraft("pmc").orbit.to_orbit())
        f_model = lin.frequencies_hz()
        y = d[tip] - d[tip].mean()
        crossings = np.flatnonzero(np.diff(np.sign(y)) != 0)
        t = d["time"]
        f_meas = (len(crossings) - 1) / (2 * (t[crossings[-1]] - t[crossings[0]]))
        assert np.min(np.abs(f_model - f_meas) / f_model) < 0.05
        return
    if tag == "X2":
        return _check_attitude_hold(path, fmu_dir, tmp_path)
    if tag == "X4":
        return _check_instability(path, fmu_dir, tmp_path)
    sc, d = _run(path, fmu_dir, tmp_path, T_SFU)
    craft = _craft(sc)
    if tag == "X3":
        # with the PD controller on, the deployment's pitch swing is held to a fraction of the
        # uncontrolled one (the uncontrolled value from angular momentum, as for B1)
        free = _pitch_from_momentum(craft, T_SFU)
        assert np.abs(d["sc.pitch"]).max() < 0.1 * abs(free)
        return
    if craft.orientation == "out-of-plane" and "eccentric" not in path.stem:
        # pedals along the orbit normal: deployment changes neither I_xx nor any product of
        # inertia, and no Coriolis force acts along the pedal axis: libration stays zero
        for a in ("pitch", "roll", "yaw"):
            assert np.abs(d[f"sc.{a}"]).max() < 1e-9
        return
    # in-plane: symmetric about the orbit plane, so no out-of-plane libration
    assert np.abs(d["sc.roll"]).max() < 1e-9 and np.abs(d["sc.yaw"]).max() < 1e-9
    if "eccentric" in path.stem:
        # the orbit FMU drives theta_dot; e = 0.1 adds pitch forcing ~ 2 e n^2 sin(theta):
        # the pitch must differ from the circular-orbit case by the forced response
        return _check_eccentric(sc, d, craft)
    want = _pitch_from_momentum(craft, T_SFU)
    assert d["sc.pitch"][-1] == pytest.approx(want, rel=0.02)


def _check_eccentric(sc, d, craft):
    from flexfmu.simulate import simulate

    par = next(f.parameters for f in sc.fmus if f.fmu == "orbit")      # the orbit FMU's own orbit
    period, e = float(par["period"]), float(par["eccentricity"])
    assert e >= 0.05
    model = build(craft)
    ref = simulate(model, KeplerOrbit.from_period(period, e=e), T_SFU, output_interval=1.0)
    circ = simulate(model, KeplerOrbit.from_period(period), T_SFU, output_interval=1.0)
    err = np.abs(d["sc.pitch"] - ref.column("pitch")).max()
    effect = np.abs(ref.column("pitch") - circ.column("pitch")).max()
    assert effect > 1e-6                     # the eccentricity matters ...
    assert err < 0.05 * effect               # ... and the co-simulation reproduces it


def _check_attitude_hold(path, fmu_dir, tmp_path):
    """PD hold against a constant disturbance tau about the pitch axis settles at
    pitch = tau / (k_p + 3 n^2 (J_zz - J_yy)) (controller stiffness plus gravity gradient)."""
    sc, d = _run(path, fmu_dir, tmp_path, 500.0)
    spec = {f.name: f for f in sc.fmus}
    craft = _craft(sc)
    model = build(craft)
    z = np.zeros(model.layout.n)
    J = mass_terms(model, kinematics(model, 0.0, z, z, lengths_at(model, 0.0))).J
    n2 = craft.orbit.to_orbit().n ** 2
    from flexfmu.cosim.run import resolve_fmu
    from flexfmu.cosim.participants import FMUUnit

    kp = FMUUnit("c", str(resolve_fmu("controller", path.parent, fmu_dir))).variables["kp_x"].start   # the run's
    tau = spec["sc"].parameters["torque_dist_x"]
    want = tau / (kp + 3 * n2 * (J[2, 2] - J[1, 1]))
    assert d["sc.pitch"][-1] == pytest.approx(want, rel=1e-2)
    assert abs(d["sc.roll"][-1]) < 1e-6 and d["ctrl.torque_x"][-1] == pytest.approx(-tau, rel=2e-2)


def _check_instability(path, fmu_dir, tmp_path):
    """Out-of-plane, deployed: the inertia about the local vertical exceeds that about the
    local horizontal, so pitch is a saddle.  Once deployed, the disturbed pitch grows at the
    largest real eigenvalue of the linear model of the deployed configuration."""
    sc, d = _run(path, fmu_dir, tmp_path, 2700.0)
    t, p = d["time"], d["sc.pitch"]
    i1, i2 = np.searchsorted(t, 1500.0), len(t) - 1
    sigma_run = np.log(p[i2] / p[i1]) / (t[i2] - t[i1])
    deployed = load_spacecraft("sfu", overrides={"orientation": "out-of-plane", "B1.deploy.from": 9.7,
                                                 "B2.deploy.from": 9.7, "B1.deploy.enabled": False,
                                                 "B2.deploy.enabled": False})
    sigma_lin = linearize(build(deployed), deployed.orbit.to_orbit()).eigenvalues().real.max()
    assert sigma_lin > 0                                   # unstable
    assert sigma_run == pytest.approx(sigma_lin, rel=0.05)
