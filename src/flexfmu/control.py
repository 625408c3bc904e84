"""Attitude control: PD and LQR laws, the LQR design from the linear model, a zero-order hold.

The laws act on the spacecraft's Euler-form state x_e (the order of
:func:`flexfmu.dynamics.linear.state_names`: pitch, roll, yaw [rad], each generalized
coordinate [m or rad], their rates, wheel speeds [rad/s]) and the set points
(pitch_ref, roll_ref, yaw_ref) [rad]; they return the control torque on the central
body, body axes x, y, z [N.m].  Axes: pitch is about body x (the orbit normal), yaw about
body y (the local vertical), roll about body z (the local horizontal).

* :class:`PDLaw`: per body axis u = -kp (angle - ref) - kd (angle rate).
* :class:`LQRLaw`: the weights of u = u_op - K (x_e - x_op - x_ref), K from
  :func:`lqr_design` (the continuous algebraic Riccati equation of
  :func:`flexfmu.dynamics.linear.linearize` about the gravity-gradient equilibrium at t = 0).
* :class:`Controller`: a law bound to a model (the gain designed once), evaluating the torque.
* :class:`SampleClock` and :class:`ZeroOrderHold`: the torque computed at the first call at or
  after each sample instant t0 + k Ts and held until the next one.
* :func:`law_of`: the law of a ``[control]`` table (:class:`flexfmu.config.control.ControlSpec`,
  the description, docs/spacecraft-toml.md) on a model.

Used by ``flexfmu simulate`` (:mod:`flexfmu.closed_loop`) and wrapped by the controller FMU
(``fmi/controller_slave.py``; the native controller's gain is computed here at build time).
No FMU import: importable without pythonfmu.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar, Optional, Sequence

import numpy as np

from .config.control import LQR_WEIGHTS, REFS, ControlSpec, finite_number, three_numbers
from .dynamics.linear import LinearModel, linearize, state_names
from .dynamics.structure import SystemModel
from .problems import Collector

__all__ = ["PDLaw", "LQRLaw", "LQRGain", "Controller", "SampleClock", "ZeroOrderHold", "law_of",
           "lqr_design", "pd_defaults", "PD_NATURAL_FREQUENCY", "PD_DAMPING"]

PD_NATURAL_FREQUENCY = 0.1      # rad/s: the default PD gains' closed-loop natural frequency per axis
PD_DAMPING = 0.7                # the default PD gains' damping ratio
AXES = "xyz"
ANGLES = ("pitch", "roll", "yaw")
# body axis (x, y, z) -> index of its angle in (pitch, roll, yaw): pitch x, yaw y, roll z
AXIS_ANGLE = (0, 2, 1)


def _saturate(u: np.ndarray, torque_max: float) -> np.ndarray:
    return np.clip(u, -torque_max, torque_max) if torque_max > 0 else u


# --------------------------------------------------------------------------- laws
@dataclass(frozen=True)
class PDLaw:
    """Per body axis a, u_a = -kp_a (angle_a - ref_a) - kd_a rate_a [N.m], with the angle
    and rate of that axis (pitch for x, yaw for y, roll for z; rates d(angle)/dt [rad/s]).

    ``kp`` [N.m/rad] and ``kd`` [N.m.s/rad] about body x, y, z, finite (any sign here, as the
    controller FMU's tunable parameters; the ``[control]`` table asks for >= 0);
    ``torque_max`` [N.m] > 0 saturates each component, 0 none."""

    kp: tuple
    kd: tuple
    torque_max: float = 0.0
    kind: ClassVar[str] = "pd"
    measured: ClassVar[tuple] = ANGLES + ("pitch_rate", "roll_rate", "yaw_rate")

    def __post_init__(self):
        c = Collector(self)
        for k in ("kp", "kd"):
            v = getattr(self, k)
            v = list(v) if isinstance(v, np.ndarray) else v
            if three_numbers(c, k, v, "N.m/rad" if k == "kp" else "N.m.s/rad", low=None):
                object.__setattr__(self, k, tuple(float(x) for x in v))
        finite_number(c, "torque_max", self.torque_max, 0.0)
        c.raise_if_any()

    def torque(self, angles: np.ndarray, rates: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """u [N.m] (body x, y, z) from (pitch, roll, yaw) ``angles`` [rad], their ``rates``
        [rad/s] and the set points ``ref`` [rad]."""
        i = list(AXIS_ANGLE)
        u = -np.asarray(self.kp) * (angles[i] - ref[i]) - np.asarray(self.kd) * rates[i]
        return _saturate(u, self.torque_max)


def pd_defaults(model: SystemModel, wn: float = PD_NATURAL_FREQUENCY, zeta: float = PD_DAMPING,
                torque_max: float = 0.0) -> PDLaw:
    """PD gains for the central body alone: kp = J wn^2, kd = 2 zeta wn J per body axis (J the
    diagonal of the central body inertia [kg m^2], at least 1e-9), for a rigid single axis the
    damped oscillator of natural frequency ``wn`` [rad/s] and damping ratio ``zeta``."""
    J = np.maximum(np.diag(np.asarray(model.I_c, float)), 1e-9)
    return PDLaw(tuple(float(j * wn * wn) for j in J), tuple(float(2 * zeta * wn * j) for j in J), torque_max)


@dataclass(frozen=True)
class LQRLaw:
    """The weights of the LQR design (:func:`lqr_design`): the state weight Q is diagonal,
    ``q_angle`` [1/rad^2] on pitch, roll, yaw, ``q_modal`` [1/m^2 or 1/rad^2] on the
    generalized coordinates, ``q_rate`` [s^2/rad^2] and ``q_modal_rate`` on their rates
    (each >= 0; wheels unweighted); R = ``r_torque`` I [1/(N.m)^2], > 0.
    ``torque_max`` [N.m] > 0 saturates each component, 0 none."""

    q_angle: float = 1e4
    q_rate: float = 0.0
    q_modal: float = 0.0
    q_modal_rate: float = 0.0
    r_torque: float = 1.0
    torque_max: float = 0.0
    kind: ClassVar[str] = "lqr"
    weights: ClassVar[tuple] = LQR_WEIGHTS

    def __post_init__(self):
        c = Collector(self)
        for k in self.weights:
            finite_number(c, k, getattr(self, k), 0.0, strict=(k == "r_torque"))
        finite_number(c, "torque_max", self.torque_max, 0.0)
        c.raise_if_any()


@dataclass(frozen=True)
class LQRGain:
    """u = u_op - K (x_e - x_op - x_ref): ``K`` (3, nx) [N.m per state unit], ``x_op`` (nx) the
    operating point (gravity-gradient equilibrium), ``u_op`` (3) [N.m] its torque;
    ``rigid_only`` True when the full model was not stabilizable by the torques and the gain
    was designed on the rigid libration (angles and rates) alone, ``note`` then says why."""

    K: np.ndarray
    x_op: np.ndarray
    u_op: np.ndarray
    rigid_only: bool = False
    note: str = ""


def _weights(law: LQRLaw, n: int, nx: int) -> np.ndarray:
    q = np.zeros(nx)
    q[0:3] = law.q_angle
    q[3:3 + n] = law.q_modal
    q[3 + n:6 + n] = law.q_rate
    q[6 + n:6 + 2 * n] = law.q_modal_rate
    return q


def _care_gain(A: np.ndarray, B: np.ndarray, q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """K = R^-1 B' P with P the stabilizing solution of A'P + PA - PBR^-1B'P + Q = 0."""
    from scipy.linalg import solve_continuous_are      # here: scipy.linalg is a heavy import

    P = solve_continuous_are(A, B, np.diag(q), R)
    return np.linalg.solve(R, B.T @ P)


def lqr_design(model: SystemModel, law: LQRLaw = LQRLaw(), orbit=None,
               linear: Optional[LinearModel] = None) -> LQRGain:
    """The LQR gain of ``law``'s weights for the torque inputs of ``linear`` (default
    :func:`flexfmu.dynamics.linear.linearize` of ``model`` on ``orbit``, default the
    spacecraft's, about the gravity-gradient equilibrium at t = 0).  When the full model is
    not stabilizable by the torques (e.g. a symmetric bending mode) the gain is designed on
    the rigid libration alone (``rigid_only``, ``note``); ValueError when that fails too."""
    lin = linear if linear is not None else linearize(model, orbit if orbit is not None
                                                      else model.spacecraft.orbit.to_orbit())
    n = model.layout.n
    nx = lin.A.shape[0]
    B = lin.B[:, :3]
    q = _weights(law, n, nx)
    R = law.r_torque * np.eye(3)
    try:
        K = _care_gain(lin.A, B, q, R)
        if not np.all(np.linalg.eigvals(lin.A - B @ K).real < 0):
            raise np.linalg.LinAlgError("closed loop not stable")
        return LQRGain(K, lin.x_op.copy(), lin.u_op[:3].copy())
    except (np.linalg.LinAlgError, ValueError) as e:
        full = e
    idx = np.r_[0:3, 3 + n:6 + n]
    try:
        Kr = _care_gain(lin.A[np.ix_(idx, idx)], B[idx], q[idx], R)
    except (np.linalg.LinAlgError, ValueError) as e:
        raise ValueError(f"LQR design failed on the full model ({full}) and on the rigid libration ({e})") from None
    K = np.zeros((3, nx))
    K[:, idx] = Kr
    return LQRGain(K, lin.x_op.copy(), lin.u_op[:3].copy(), True,
                   f"LQR on the full model failed ({full}); gain designed on the rigid libration")


# --------------------------------------------------------------------------- a law on a model
@dataclass(frozen=True)
class Controller:
    """``law`` (:class:`PDLaw` or :class:`LQRLaw`) on ``model``: ``gain`` the LQR design
    (None for PD), ``names`` the Euler-form state names it reads (state_names(model))."""

    model: SystemModel
    law: object
    gain: Optional[LQRGain] = None
    names: tuple = field(default=())

    @staticmethod
    def of(model: SystemModel, law, orbit=None) -> "Controller":
        """The controller of ``law`` on ``model`` (the LQR gain designed here)."""
        if not isinstance(law, (PDLaw, LQRLaw)):
            raise ValueError(f"law must be a PDLaw or an LQRLaw, got {type(law).__name__}")
        gain = lqr_design(model, law, orbit) if isinstance(law, LQRLaw) else None
        return Controller(model, law, gain, tuple(state_names(model)))

    def torque(self, x_e: Sequence[float], ref: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
        """The control torque [N.m] (body x, y, z) of the Euler-form state ``x_e`` (``names``
        order) and the set points ``ref`` (pitch, roll, yaw) [rad]; ValueError naming every
        non-finite input."""
        x = np.asarray(x_e, float)
        r = np.asarray(ref, float)
        if x.shape != (len(self.names),) or r.shape != (3,):
            raise ValueError(f"x_e must have {len(self.names)} values ({', '.join(self.names)}) and ref 3, got "
                             f"{x.shape} and {r.shape}")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(r))):
            bad = [n for n, v in zip(self.names + REFS, np.r_[x, r]) if not math.isfinite(v)]
            raise ValueError("non-finite input " + ", ".join(bad))
        if self.gain is None:
            n = self.model.layout.n
            return self.law.torque(x[0:3], x[3 + n:6 + n], r)
        dx = x - self.gain.x_op
        dx[0:3] -= r
        return _saturate(self.gain.u_op - self.gain.K @ dx, self.law.torque_max)


# --------------------------------------------------------------------------- sampling
@dataclass(frozen=True)
class SampleClock:
    """Sample instants t0 + k ``period`` [s] (period > 0), or every call (period 0).  A sample
    is due at the first time at or after its instant (within 1e-9 max(1, |t|) s, so that
    times accumulated by repeated additions do not miss it)."""

    period: float
    t0: float = 0.0

    def __post_init__(self):
        c = Collector(self)
        finite_number(c, "sample_period", self.period, 0.0)
        finite_number(c, "t0", self.t0)
        c.raise_if_any()

    def due(self, t: float, k: int) -> bool:
        """Whether sample ``k`` (the next one) is due at ``t`` [s]."""
        if self.period <= 0:
            return True
        return t >= self.t0 + k * self.period - 1e-9 * max(1.0, abs(t))

    def next_index(self, t: float) -> int:
        """The index of the first sample after one taken at ``t`` [s]."""
        return int(math.floor((t - self.t0) / self.period + 1e-9)) + 1 if self.period > 0 else 0

    def instants(self, t_end: float) -> list:
        """The sample instants in [t0, t_end) [s] (period > 0)."""
        if self.period <= 0:
            raise ValueError("sample instants need a sample period > 0")
        k = max(0, int(math.ceil((t_end - self.t0) / self.period - 1e-9)))
        return [self.t0 + i * self.period for i in range(k)]


class ZeroOrderHold:
    """Holds the value of ``compute()`` taken at the sample instants of ``clock``
    (the value before the first sample: ``initial``).  Mutable: ``k`` the next sample."""

    def __init__(self, clock: SampleClock, initial=None):
        self.clock, self.value, self.k = clock, initial, 0

    def update(self, t: float, compute):
        """The held value at ``t`` [s]: ``compute()`` when a sample is due, else the last one."""
        if self.clock.due(t, self.k):
            self.value = compute()
            self.k = self.clock.next_index(t)
        return self.value


# --------------------------------------------------------------------------- the [control] table's law
def law_of(spec: ControlSpec, model: SystemModel):
    """The :class:`PDLaw` or :class:`LQRLaw` of the ``[control]`` table ``spec`` on ``model``
    (defaults filled: :func:`pd_defaults`, :class:`LQRLaw`'s weights)."""
    if spec.kind == "pd":
        d = pd_defaults(model, torque_max=spec.torque_max)
        return PDLaw(spec.kp if spec.kp is not None else d.kp, spec.kd if spec.kd is not None else d.kd,
                     spec.torque_max)
    given = {k: getattr(spec, k) for k in LQRLaw.weights if getattr(spec, k) is not None}
    return LQRLaw(**given, torque_max=spec.torque_max)
