"""FMI 2.0 co-simulation slave of a sampled attitude controller (pythonfmu ``Fmi2Slave``).

Built for one spacecraft (``resources/spacecraft.toml``, like the spacecraft FMU).  Inputs:
the spacecraft's Euler-form state under the spacecraft FMU's output names and the set points
``pitch_ref``, ``roll_ref``, ``yaw_ref`` [rad]; outputs ``torque_x/y/z`` [N.m] (connect to the
spacecraft's ``torque_ctrl_x/y/z``); parameters: ``law`` 0 off, 1 PD, 2 LQR, the gains and
weights, ``torque_max``, ``sample_period`` (start values from the ``[control]`` table).  A thin adapter of
:class:`flexfmu.fmi.controller_law.ControllerModel` over :mod:`flexfmu.control` (the laws, the
LQR design, the sample clock: the torque computed at the first communication point at or after
each sample instant t0 + k Ts and held; 0: at every point).  The outputs depend directly on the
inputs (declared in ``<ModelStructure>``); the spacecraft FMU has no feed-through, so a master
evaluates spacecraft -> controller -> spacecraft without a loop.
"""
from __future__ import annotations

import os

_HERE = os.path.dirname(os.path.abspath(__file__))


# BOOTSTRAP: the build inlines flexfmu/fmi/bootstrap.py here (an FMU runs this before flexfmu is importable)
from flexfmu.fmi.bootstrap import _bootstrap_flexfmu  # noqa: E402
# END BOOTSTRAP
_FLEXFMU_NOTE = _bootstrap_flexfmu(_HERE)

from pythonfmu.enums import Fmi2Status  # noqa: E402

from flexfmu.fmi.controller_law import ControllerModel  # noqa: E402
from flexfmu.fmi.slavebase import Fmi2Slave  # noqa: E402


class ControllerSlave(Fmi2Slave):
    """Sampled PD / LQR attitude controller with saturation, FMI 2.0 co-simulation."""

    author = "flexfmu"
    description = "Attitude controller (PD or LQR from the linear model, set points, saturation, sample period)"
    _STATE_KEYS = ("_t", "_t0", "_k", "_u_in", "_p", "_torque", "_initialized", "_error")
    _STATE_ERROR = "_error"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        with open(os.path.join(self.resources or _HERE, "spacecraft.toml"), encoding="utf-8") as f:
            ctl = self._ctl = ControllerModel(f.read(), warn=lambda msg: self.log(msg, Fmi2Status.warning))
        self._model, self._xnames = ctl.model, list(ctl.names)
        self.description = (f"flexfmu attitude controller for spacecraft '{ctl.spacecraft.name}' (PD / LQR, "
                            "saturation, sampling)")
        self._u_in = {i.name: i.start for i in ctl.inputs}
        self._params = {p.name: p for p in ctl.parameters}
        self._p = {n: p.start for n, p in self._params.items()}
        self._t0 = self._t = 0.0
        self._k = 0                               # the next sample's index
        self._torque = [0.0, 0.0, 0.0]            # held between samples [N.m]
        self._initialized = False
        self._error = ""
        self._variables: list[dict] = []
        self._register_inputs(ctl.inputs, "_u_in")
        self._register_parameters()
        for i, a in enumerate("xyz"):
            self._register_var(f"torque_{a}", "Real", "output", "discrete", unit="N.m",
                               description=f"control torque about body {a} (connect to the spacecraft's "
                               f"torque_ctrl_{a})", getter=lambda i=i: self._output(i))
        self._check_model_description(_HERE, _FLEXFMU_NOTE)

    def initial_dependencies(self) -> dict:
        return self._ctl.initial_dependencies()

    def output_dependencies(self) -> dict:
        return self._ctl.output_dependencies()

    # ---------------------------------------------------------------- law (controller_law, flexfmu.control)
    def _lqr(self):
        """(K, x_op, u_op) of the LQR design with the weights (the native FMU's build-time gain)."""
        g = self._ctl.design(self._p)
        return g.K, g.x_op, g.u_op

    def _law(self):
        """The torque [N.m] of the current inputs and parameters (ValueError naming a bad one)."""
        return self._ctl.torque(self._p, self._u_in)

    def _output(self, i):
        self._update()
        return self._torque[i]

    def _update(self):
        """The sample at the current time when due (zero-order hold between samples).  Never
        raises (called from getReal): a failure is logged, the torque held, the next doStep fails."""
        if not self._initialized or self._error:
            return
        try:
            sample = self._ctl.sample(self._t, self._k, self._p, self._u_in)
            if sample is not None:
                self._torque, self._k = sample
        except Exception as e:  # noqa: BLE001
            self._error = f"{self.instance_name}: control law failed at t = {self._t:.9g} s: {e}"
            self.log(self._error, Fmi2Status.error)

    # ------------------------------------------------------------- FMI calls
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._t0 = self._t = float(start_time)

    def exit_initialization_mode(self):
        self._flush_notes()
        self._error = ""
        try:
            self._ctl.initialize(self._p, self._t0)      # checks the values; the LQR gain for law 2
            self._k = 0
            self._initialized = True
            self._update()
        except Exception as e:  # noqa: BLE001 - logged, never raised (see spacecraft_slave)
            self._error = f"{self.instance_name}: initialization failed at t = {self._t0:.9g} s: {e}"
            self.log(self._error, Fmi2Status.error)

    def do_step(self, current_time, step_size):
        try:
            # a sampled law: a step from another time than the FMU's would sample the wrong instant
            why = self._step_refusal(float(current_time), float(step_size), self._t)
            if why:
                return self._fail(why)
            self._update()                       # the sample at current_time, if due
            if self._error:
                raise ValueError(f"refused: {self._error}")
            self._t = float(current_time) + float(step_size)
            return True
        except Exception as e:  # noqa: BLE001 - the host must not crash
            return self._fail(f"doStep at t = {current_time!r} s failed: {e}")

    # ------------------------------------------------------------- FMU state
    def _get_fmu_state(self):
        return dict(self._snapshot(), _gain=self._ctl.state())

    def _set_fmu_state_unsafe(self, state):
        self._restore(state)
        self._ctl.restore(state.get("_gain"), self._p, self._t0, self._initialized)
