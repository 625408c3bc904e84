"""FMI 2.0 co-simulation slave of a Keplerian orbit (pythonfmu ``Fmi2Slave``).

Parameters: ``period`` [s] or ``semi_major_axis`` [m] (> 0 takes precedence
over ``period``), ``eccentricity``, ``true_anomaly0`` [rad], ``mu`` [m3/s2].
Outputs (exact, evaluated at the communication points from
:class:`flexfmu.orbit.KeplerOrbit`): ``theta``, ``theta_dot``, ``theta_ddot``,
``R``, ``mu_over_R3`` and the perifocal inertial position ``r_x/y/z`` and
velocity ``v_x/y/z``.  Connect ``theta_dot`` and ``mu_over_R3`` to the
spacecraft FMU's inputs of the same names.
"""
from __future__ import annotations

import math
import os

_HERE = os.path.dirname(os.path.abspath(__file__))


# BOOTSTRAP: the build inlines flexfmu/fmi/bootstrap.py here (an FMU runs this before flexfmu is importable)
from flexfmu.fmi.bootstrap import _bootstrap_flexfmu  # noqa: E402
# END BOOTSTRAP
_FLEXFMU_NOTE = _bootstrap_flexfmu(_HERE)

from pythonfmu.enums import Fmi2Status  # noqa: E402

from flexfmu.fmi.slavebase import Fmi2Slave  # noqa: E402

from flexfmu.orbit import MU_EARTH, KeplerOrbit  # noqa: E402

_PARAMS = (
    ("period", 5400.0, "s", "orbital period (used when semi_major_axis <= 0)"),
    ("semi_major_axis", 0.0, "m", "semi-major axis; <= 0: derived from period"),
    ("eccentricity", 0.0, None, "eccentricity, 0 <= e < 1"),
    ("true_anomaly0", 0.0, "rad", "true anomaly at t = 0"),
    ("mu", MU_EARTH, "m3/s2", "gravitational parameter of the central body"),
)
_OUTPUTS = (
    ("theta", "rad", "true anomaly (unwrapped)"),
    ("theta_dot", "rad/s", "orbital rate d(theta)/dt"),
    ("theta_ddot", "rad/s2", "d2(theta)/dt2"),
    ("R", "m", "orbit radius"),
    ("mu_over_R3", "1/s2", "mu / R^3 (gravity-gradient n^2)"),
    ("r_x", "m", "position, perifocal x (to periapsis)"),
    ("r_y", "m", "position, perifocal y"),
    ("r_z", "m", "position, perifocal z (along the orbit normal)"),
    ("v_x", "m/s", "inertial velocity, perifocal x"),
    ("v_y", "m/s", "inertial velocity, perifocal y"),
    ("v_z", "m/s", "inertial velocity, perifocal z"),
)


class OrbitSlave(Fmi2Slave):
    """Keplerian orbit, FMI 2.0 co-simulation."""

    author = "flexfmu"
    description = "Keplerian orbit: true anomaly, rates, radius and mu/R^3 for the flexfmu spacecraft FMUs"
    _STATE_KEYS = ("_t", "_p", "_y", "_initialized", "_init_error")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._p = {n: float(v) for n, v, _, _ in _PARAMS}
        self._t = 0.0
        self._initialized = False
        self._init_error = ""
        self._orbit = None
        self._variables: list[dict] = []
        self._y = self._evaluate(self._make_orbit(), 0.0)
        for name, _, unit, text in _PARAMS:
            self._register_var(name, "Real", "parameter", "fixed", unit=unit, description=text, start=self._p[name],
                               getter=lambda n=name: self._p[n], setter=lambda v, n=name: self._set_par(n, v))
        for i, (name, unit, text) in enumerate(_OUTPUTS):
            self._register_var(name, "Real", "output", "continuous", unit=unit, description=text,
                               getter=lambda i=i: self._output(i))
        self._check_model_description(_HERE, _FLEXFMU_NOTE)

    def initial_dependencies(self) -> dict:
        return {name: [n for n, *_ in _PARAMS] for name, _, _ in _OUTPUTS}

    def _set_par(self, name, value):
        if self._initialized:
            self.log(f"parameter {name} is fixed: the value set after initialization is ignored", Fmi2Status.warning)
            return
        self._p[name] = float(value)

    def _make_orbit(self):
        p = self._p
        if p["semi_major_axis"] > 0:
            return KeplerOrbit(a=p["semi_major_axis"], e=p["eccentricity"], nu0=p["true_anomaly0"], mu=p["mu"])
        return KeplerOrbit.from_period(p["period"], e=p["eccentricity"], nu0=p["true_anomaly0"], mu=p["mu"])

    @staticmethod
    def _evaluate(orbit, t):
        theta, thd, thdd, R, n2 = orbit.state_scalar(t)
        c, s = math.cos(theta), math.sin(theta)
        vh = orbit.mu / orbit.h
        return [theta, thd, thdd, R, n2, R * c, R * s, 0.0, -vh * s, vh * (orbit.e + c), 0.0]

    def _output(self, i):
        """Output i; before the end of initialization from the current parameters."""
        if self._initialized or self._init_error:
            return self._y[i]
        try:
            return self._evaluate(self._make_orbit(), self._t)[i]
        except Exception:  # noqa: BLE001 - reported by exit_initialization_mode
            return math.nan

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._t = float(start_time)

    def exit_initialization_mode(self):
        self._flush_notes()
        self._init_error = ""
        try:
            self._orbit = self._make_orbit()
            self._y = self._evaluate(self._orbit, self._t)
            self._initialized = True
        except Exception as e:  # noqa: BLE001 - logged, never raised (see spacecraft_slave)
            self._init_error = f"{self.instance_name}: initialization failed: {e}"
            self.log(self._init_error, Fmi2Status.error)

    def do_step(self, current_time, step_size):
        try:
            if self._init_error:
                raise ValueError(f"refused: {self._init_error}")
            t_end = float(current_time) + float(step_size)
            if not (math.isfinite(t_end) and step_size > 0):
                raise ValueError(f"invalid communication step {step_size!r}")
            self._y = self._evaluate(self._orbit, t_end)
            self._t = t_end
            return True
        except Exception as e:  # noqa: BLE001 - the host must not crash
            return self._fail(f"doStep at t = {current_time!r} s failed: {e}")

    def _set_fmu_state_unsafe(self, state):
        self._restore(state)
        self._orbit = self._make_orbit() if self._initialized and not self._init_error else None
