"""The propagator: the whole integration of a chunk in C, one foreign call per chunk.

:class:`Propagator` owns a model's compiled core (:class:`flexfmu.native.Core`),
its per-component tolerances (the rule of :func:`absolute_tolerances`),
the deployment breakpoints and velocity jumps (computed in C from the data
block, equal to :func:`deployment_breakpoints`), an optional
tumble limit and the integrator's step size, which carries over from one
:meth:`Propagator.advance` to the next (FMU doStep continuity).  One call
integrates [t, t_end] with the inputs held, samples every output at the
requested times from the dense output and returns the final state
(``c/propagate.h`` documents the loop).

This module also owns what every driver of the equations starts from: the initial
state (:func:`initial_state`), the absolute tolerances (:func:`absolute_tolerances`),
the deployment breakpoints (:func:`deployment_breakpoints`) and the solvers' rtol floor
(``MIN_RTOL``).  :func:`flexfmu.simulate.simulate_native` (a whole run over chunks),
:mod:`flexfmu.closed_loop` and the spacecraft FMUs build on it; it imports neither.

Statuses are data: ``AdvanceResult.status`` is ``"ok"``, ``"tumbled"`` or
``"failed"`` (with a message); invalid arguments raise ValueError naming
the argument.  Units: SI, times in s.
"""
from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from . import native
from .dynamics import outputs as _outputs
from .dynamics.attitude import dcm_to_quat, euler_rate_matrix, euler_to_dcm
from .dynamics.deployment import breakpoints
from .dynamics.eom import Inputs, derivative, kinematics, lengths_at, mass_terms, stiffness_damping
from .dynamics.invariants import velocity_jump
from .dynamics.structure import SystemModel
from .orbit import KeplerOrbit

__all__ = ["Propagator", "PythonPropagator", "start_state", "AdvanceResult", "AdvanceStats", "initial_state",
           "absolute_tolerances", "deployment_breakpoints", "MIN_RTOL"]

MIN_RTOL = 100 * np.finfo(float).eps   # scipy's floor: below it the solvers clamp silently
STATUS = {native.FP_OK: "ok", native.FP_TUMBLED: "tumbled", native.FP_FAILED: "failed"}


# --------------------------------------------------------------------------- what every run starts from
def initial_state(model: SystemModel, orbit: KeplerOrbit) -> np.ndarray:
    """State vector at t = 0 from the spacecraft's initial libration (Euler
    angles and their rates relative to O), modal and wheel initial values."""
    sc = model.spacecraft
    ini = sc.initial
    lay = model.layout
    C_OB = euler_to_dcm(ini.pitch, ini.roll, ini.yaw)
    x = np.zeros(lay.size)
    x[lay.quaternion] = dcm_to_quat(C_OB)
    theta_dot = orbit.state_scalar(0.0)[1]
    w_BO = euler_rate_matrix(ini.roll, ini.yaw) @ np.array([ini.pitch_rate, ini.roll_rate, ini.yaw_rate])
    x[lay.omega] = w_BO + theta_dot * C_OB[0, :]
    x[lay.p] = model.p0
    x[lay.p_dot] = model.pdot0
    x[lay.wheels] = [w.speed for w in sc.wheels]
    if lay.n_aux:                       # the loads' states (thermal lag, thruster delta-v): flexfmu.loads
        from .loads.registry import aux_initial  # lazy: the loads' physics, only for a craft with load states

        x[lay.aux] = aux_initial(model, orbit, x)
    return x


OMEGA_REF = 1e-3     # rad/s: the rate scale of the attitude (its rates' tolerance is atol x OMEGA_REF)
RESOLUTION = 1e-3    # the floor of a coordinate's tolerance, x atol [m or rad]: 1e-15 at the default atol


def absolute_tolerances(model: SystemModel, atol: float = 1e-12) -> np.ndarray:
    """Per-component absolute tolerances, each scaled with its coordinate's physical size
    (docs/model.md "Integration"): ``atol`` [rad] on the quaternion, and every other
    component's bound carries the same energy as the attitude rate's,
    eps^2 = J_mean (atol OMEGA_REF)^2, in the mass and stiffness of the initial state:

        omega_a: eps / sqrt(J_aa) [rad/s];  p_k: eps / sqrt(K_kk) [m or rad], at least
        atol x RESOLUTION;  p_dot_k: p_k omega_k (= eps / sqrt(M_kk) above the floor), with
        omega_k = sqrt(K_kk / M_kk) (OMEGA_REF for a coordinate without stiffness);
        wheel speeds: eps / sqrt(J_w).

    So a bending coordinate (tip metres) of a light, stiff member gets a tight bound and
    one of a heavy, soft member a loose one, instead of one figure for all of them."""
    lay = model.layout
    n = lay.n
    a = np.full(lay.size, float(atol))
    lengths = lengths_at(model, 0.0) if model.deploying else None
    p0 = model.p0 if model.p0 is not None else np.zeros(n)
    mt = mass_terms(model, kinematics(model, 0.0, p0, np.zeros(n), lengths))
    J_aa = np.clip(np.diag(mt.J), 1e-300, None)
    eps = float(atol) * OMEGA_REF * math.sqrt(float(J_aa.mean()))
    a[lay.omega] = eps / np.sqrt(J_aa)
    if n:
        M_kk = np.clip(np.diag(mt.M_pp), 1e-300, None)
        K, _ = stiffness_damping(model, lengths[0] if lengths is not None else None)
        w_k = np.sqrt(np.clip(np.diag(K), 0.0, None) / M_kk)
        w_k = np.where(w_k > 0.0, w_k, OMEGA_REF)
        # a stiff coordinate's bound eps / sqrt(K_kk) falls below the round-off of its quasi-static
        # value (a 3 kHz mode: 2e-17 m), where no step passes the error test: floored at RESOLUTION,
        # and its rate's bound is that of an oscillation of that size, p_k x omega_k
        a[lay.p] = np.maximum(eps / np.sqrt(M_kk) / w_k, float(atol) * RESOLUTION)
        a[lay.p_dot] = a[lay.p] * w_k
    if lay.n_wheels:
        a[lay.wheels] = eps / np.sqrt(np.clip(np.asarray(model.wheel_J, float), 1e-300, None))
    if lay.n_aux:                       # a load's state: atol x its declared size (flexfmu.dynamics.layout.AuxState)
        a[lay.aux] = float(atol) * np.array([s.scale for s in lay.aux_states])
    return a


def breakpoint_eps(t: float) -> float:
    """Half-width [s] of a breakpoint: 1e-9 max(1, |t|) (propagate.c's bp_eps): a time within
    it of a breakpoint is taken to be on it, and the one-sided rates are taken that far off."""
    return 1e-9 * max(1.0, abs(t))


def lengths_one_sided(model: SystemModel, tb: float, side: float):
    """(l, l_dot, l_ddot) arrays of the deploying members at breakpoint tb [s]: l(tb) with the
    rates of the right (``side`` +1) or left (-1) limit, those at tb + side x breakpoint_eps(tb)
    (propagate.c's one_sided, operation for operation)."""
    l, _, _ = lengths_at(model, tb)
    _, ld, ldd = lengths_at(model, tb + side * breakpoint_eps(tb))
    return l, ld, ldd


def check_convention(convention) -> str:
    """``convention`` if it is one of native.FP_CONVENTIONS, else ValueError naming the argument."""
    if convention not in native.FP_CONVENTIONS:
        raise ValueError(f"convention must be one of {', '.join(map(repr, native.FP_CONVENTIONS))}, "
                         f"got {convention!r}")
    return convention


def jump_lengths(model: SystemModel, tb: float, convention: str) -> tuple:
    """(before, after) lengths of the velocity jump at breakpoint tb [s]: the one-sided limits
    ("exact") or the profile at tb -+ breakpoint_eps(tb) ("simulate")."""
    if convention == "exact":
        return lengths_one_sided(model, tb, -1.0), lengths_one_sided(model, tb, 1.0)
    e = breakpoint_eps(tb)
    return lengths_at(model, tb - e), lengths_at(model, tb + e)


class PieceLengths:
    """The lengths a right-hand side of one solver run over [a, b] [s] sees ("exact"
    convention): the profiles' right limit at a and left limit at b where they are deployment
    breakpoints (``breakpoints``: (time, jumps) pairs), within breakpoint_eps of them (a solver's
    last stage at a + (b - a) may miss b by an ulp); None elsewhere (the profile at t).  The
    "simulate" convention: None everywhere."""

    def __init__(self, model: SystemModel, breakpoints: Sequence[tuple[float, bool]], convention: str):
        self.model, self.exact = model, check_convention(convention) == "exact"
        self.times = [tb for tb, _ in breakpoints]
        self.ends: list = []                # (t, half-width, lengths) of the current run

    def start(self, a: float, b: float) -> None:
        """The next solver run integrates [a, b] [s]."""
        self.ends = []
        if not self.exact:
            return
        for t, side in ((a, 1.0), (b, -1.0)):      # a zero-length run: its start wins
            tb = next((tb for tb in self.times if abs(tb - t) <= breakpoint_eps(tb)), None)
            if tb is not None:
                self.ends.append((t, breakpoint_eps(tb), lengths_one_sided(self.model, tb, side)))

    def at(self, t: float):
        """(l, l_dot, l_ddot) to use at t [s], or None: the profile at t."""
        for te, e, lengths in self.ends:
            if abs(t - te) <= e:
                return lengths
        return None


def deployment_breakpoints(model: SystemModel, stop_time: float) -> list[tuple[float, bool]]:
    """(time, jumps) breakpoints in [0, stop_time): ``jumps`` when the velocity is discontinuous."""
    out: dict[float, bool] = {}
    for dm in model.deploying:
        pr = dm.profile
        if pr is None:
            continue
        bps = breakpoints(pr.start, pr.duration, pr.from_length, pr.to_length, pr.acceleration)
        for i, tb in enumerate(bps):
            if 0.0 <= tb < stop_time:
                jump = pr.acceleration is None          # constant velocity: jumps at start and end
                out[tb] = out.get(tb, False) or jump
    return sorted(out.items())


@dataclass(frozen=True)
class AdvanceStats:
    """Work of one :meth:`Propagator.advance`: right-hand sides of the integrator (steps,
    dense output, restarts), accepted and rejected steps, output evaluations (one
    right-hand side each), right-hand sides with a singular mass matrix, velocity jumps
    applied, and the step size carried to the next call [s] (0: to be selected)."""

    nfev: int
    steps: int
    rejected: int
    output_evals: int
    rhs_failures: int
    jumps: int
    h_next: float


# eq=False: array fields have no value equality (a generated == would raise), so compare by identity
@dataclass(frozen=True, eq=False)
class AdvanceResult:
    """Result of one :meth:`Propagator.advance`.

    ``status`` "ok" (t_end reached), "tumbled" (``t`` is the crossing of the tumble
    limit) or "failed" (``t``, ``x`` the last accepted step; ``message`` says why);
    ``x`` the state at ``t`` after every event there; ``samples`` (k, n_outputs) the
    outputs at the first k requested sample times (k = all of them unless tumbled or
    failed), ``states`` (k, state size) the states there; ``stats`` the work done."""

    status: str
    message: str
    t: float
    x: np.ndarray
    samples: np.ndarray
    states: np.ndarray
    stats: AdvanceStats

    @property
    def ok(self) -> bool:
        return self.status == "ok"


def _axes_mask(axes: Sequence[str]) -> int:
    mask = 0
    for a in axes:
        if a not in native.FP_AXES:
            raise ValueError(f"tumble_axes: {a!r} is not one of {', '.join(native.FP_AXES)}")
        mask |= native.FP_AXES[a]
    return mask


def _f64(name: str, value, size: int) -> np.ndarray:
    """``value`` as a contiguous float64 vector of ``size`` entries, or ValueError naming it."""
    try:
        a = np.ascontiguousarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of {size} numbers, got {value!r}") from None
    if a.size != size:
        raise ValueError(f"{name} must have {size} elements, got {a.size}")
    return a


class Propagator:
    """Integrates a model in C, chunk by chunk (see the module docstring).

    ``rtol`` relative tolerance (>= 100 eps), ``atol`` the absolute tolerance of the
    quaternion, scaled per component as :func:`absolute_tolerances`;
    ``orbit`` the Keplerian orbit used by :meth:`advance` calls that give no
    ``theta_dot``/``n2``; ``tumble_limit`` [rad] (None: no limit) on ``tumble_axes``;
    ``h_max`` [s] and ``max_steps`` (step attempts per call, 0: no limit) bound the
    integrator.  ``convention`` at the deployment breakpoints: "exact" (the default: the
    velocity jump at l(tb) with the one-sided rates, the momenta conserved to round-off; the
    step leaving a breakpoint sees the profiles' right limit there, the step ending on one
    their left limit), or "simulate" (the earlier convention, kept to reproduce results
    made with it: the lengths of the jump at tb -+ 1e-9 max(1, |tb|) and the profile at t in
    every right-hand side; the momenta are conserved across a jump to ~l_dot eps / l, 1e-10).
    :class:`PythonPropagator` and :func:`flexfmu.simulate.simulate` take the same conventions.
    In both, a sample at a breakpoint is the state after its jump with the outputs of the
    profiles' right limit (:func:`lengths_one_sided`).
    Raises ValueError on bad arguments, NativeUnavailable without the core.
    Not thread-safe: one per thread.
    """

    def __init__(self, model: SystemModel, rtol: float = 1e-9, atol: float = 1e-12, *,
                 orbit: Optional[KeplerOrbit] = None, tumble_limit: Optional[float] = None,
                 tumble_axes: Sequence[str] = ("pitch", "roll"), h_max: float = math.inf, max_steps: int = 0,
                 convention: str = "exact", core: Optional[native.Core] = None):
        rtol, atol = _tolerances(rtol, atol)
        self.model = model
        self.core = core if core is not None else native.Core(model)
        self._lib = native.library()
        self.rtol = float(rtol)
        self.atol = absolute_tolerances(model, float(atol))
        self.size = self.core.size
        specs = _outputs.core_output_specs(model)        # the core computes the built-in groups
        self.names = [s.name for s in specs]
        self.units = [s.unit for s in specs]
        self.n_outputs = self.core.n_outputs
        if len(self.names) != self.n_outputs:
            raise ValueError(f"Propagator: the core has {self.n_outputs} outputs, core_output_specs {len(self.names)}")
        err = ctypes.create_string_buffer(512)
        handle = self._lib.fp_create(ctypes.addressof(self.core._m), self.rtol, self.atol.ctypes.data,
                                     self.atol.size, err, 512)
        if not handle:
            raise ValueError(f"Propagator: {err.value.decode()}")
        self._p = handle
        self.orbit = None
        self.loads = None
        if orbit is not None:
            self.set_orbit(orbit)
        check_convention(convention)
        self._lib.fp_set_convention(self._p, native.FP_CONVENTIONS[convention])
        self.convention = convention
        self.set_tumble(tumble_limit, tumble_axes)
        self.set_limits(h_max=h_max, max_steps=max_steps)
        self._call = native.Advance()
        self._zeros_Q = np.zeros(max(1, self.core.n))
        self._zeros_w = np.zeros(max(1, self.core.n_wheels))

    def __del__(self):
        p, lib = getattr(self, "_p", None), getattr(self, "_lib", None)
        if p and lib is not None:
            lib.fp_free(p)
            self._p = None

    # ------------------------------------------------------------------ configuration
    def _fail(self, what: str) -> None:
        raise ValueError(f"Propagator.{what}: {self._lib.fp_message(self._p).decode()}")

    def set_orbit(self, orbit: KeplerOrbit) -> None:
        """The orbit whose theta_dot(t) and mu / R(t)^3 the calls without held values use."""
        if not isinstance(orbit, KeplerOrbit):
            raise ValueError(f"orbit must be a flexfmu.orbit.KeplerOrbit, got {type(orbit).__name__}")
        self._orbit_c = native.Orbit.of(orbit)
        if self._lib.fp_set_orbit(self._p, ctypes.addressof(self._orbit_c)) != native.FP_OK:
            self._fail("set_orbit")
        self.orbit = orbit

    def orbit_state(self, t: float) -> tuple[float, float, float, float]:
        """(theta [rad], theta_dot [rad/s], R [m], mu / R^3 [1/s^2]) of the orbit at t [s], from C."""
        if self.orbit is None:
            raise ValueError("Propagator.orbit_state: no orbit (give orbit= or call set_orbit)")
        out = np.zeros(4)
        self._lib.fp_orbit_state(ctypes.addressof(self._orbit_c), float(t), out.ctypes.data)
        return tuple(float(v) for v in out)

    def set_loads(self, loads) -> None:
        """Evaluate the environment and actuator loads ``loads`` (a :class:`flexfmu.loads.native.NativeLoads`,
        kept alive here; None: none) in every right-hand side and output; the C loop sets their orbit
        state at each time of calls on the orbit."""
        from .loads.native import _lib  # lazy: the loads' compiled library, only where loads are set

        if loads is not None and self.orbit is not None:
            loads.set_orbit(self.orbit)
        if _lib().fp_set_loads(self._p, loads.address if loads is not None else None) != native.FP_OK:
            self._fail("set_loads")
        self.loads = loads

    def set_tumble(self, limit: Optional[float], axes: Sequence[str] = ("pitch", "roll")) -> None:
        """Tumble limit [rad] on ``axes`` (of "pitch", "roll", "yaw"); None: no limit."""
        if limit is None:
            lim, mask = 0.0, 0
        else:
            try:
                lim = float(limit)
            except (TypeError, ValueError):
                raise ValueError(f"tumble_limit must be a number of radians, got {limit!r}") from None
            if not (math.isfinite(lim) and lim > 0):
                raise ValueError(f"tumble_limit must be finite and > 0 rad, got {limit!r}")
            mask = _axes_mask(axes)
            if not mask:
                raise ValueError("tumble_axes is empty: name at least one of pitch, roll, yaw")
        if self._lib.fp_set_tumble(self._p, lim, mask) != native.FP_OK:
            self._fail("set_tumble")
        self.tumble_limit = None if limit is None else lim
        self.tumble_axes = tuple(axes) if limit is not None else ()

    def set_input_rates(self, t0: float, torque_rate=None, Q_rate=None) -> None:
        """Inputs affine in time over the next calls: each call's held torque and Q plus
        ``torque_rate`` (3, N m/s) and ``Q_rate`` (n, N/s or N m/s) times (t - ``t0``) [s]
        (piecewise-linear loads, the calls cut at their corners).  Both None: held again."""
        if torque_rate is None and Q_rate is None:
            rc = self._lib.fp_set_input_rates(self._p, 0.0, None, None)
        else:
            tr = _f64("torque_rate", np.zeros(3) if torque_rate is None else torque_rate, 3)
            qr = _f64("Q_rate", np.zeros(self.core.n) if Q_rate is None else Q_rate, self.core.n)
            rc = self._lib.fp_set_input_rates(self._p, _scalar("t0", t0), tr.ctypes.data,
                                              qr.ctypes.data if self.core.n else None)
        if rc != native.FP_OK:
            self._fail("set_input_rates")

    def set_limits(self, h_max: float = math.inf, h_min: float = 0.0, max_steps: int = 0) -> None:
        """Largest and smallest step [s], step attempts per call (0: no limit)."""
        if self._lib.fp_set_limits(self._p, float(h_max), float(h_min), int(max_steps)) != native.FP_OK:
            self._fail("set_limits")

    @property
    def step(self) -> float:
        """The step size the next call tries first [s] (0: selected as scipy does)."""
        return float(self._lib.fp_get_step(self._p))

    @step.setter
    def step(self, h: float) -> None:
        if self._lib.fp_set_step(self._p, float(h)) != native.FP_OK:
            self._fail("step")

    def reset_step(self) -> None:
        """Forget the carried step size: the next call selects its initial step."""
        self.step = 0.0

    @property
    def breakpoints(self) -> list[tuple[float, bool]]:
        """(time [s], jumps) of the deployment breakpoints, ascending; the steps end on them."""
        cap = max(1, 4 * self.core.n_dep)
        ts, js = np.zeros(cap), np.zeros(cap, np.int32)
        count = self._lib.fp_breakpoints(self._p, ts.ctypes.data, js.ctypes.data, cap)
        return [(float(ts[i]), bool(js[i])) for i in range(count)]

    # ------------------------------------------------------------------ states
    def jump(self, t: float, x: np.ndarray) -> np.ndarray:
        """``x`` after the velocity jump of a constant-velocity deployment starting or stopping
        at t [s] (a copy of x when t is no such breakpoint)."""
        xa = _f64("x", x, self.size)
        y = np.empty(self.size)
        if self._lib.fp_jump(self._p, float(t), xa.ctypes.data, y.ctypes.data) != native.FP_OK:
            raise np.linalg.LinAlgError(self._lib.fp_message(self._p).decode())
        return y

    def initial_state(self, orbit: Optional[KeplerOrbit] = None, t0: float = 0.0) -> np.ndarray:
        """The spacecraft's initial state (:func:`initial_state`) after any
        velocity jump at ``t0`` [s]: the state :meth:`advance` expects at t0."""
        orbit = orbit if orbit is not None else self.orbit
        if orbit is None:
            raise ValueError("Propagator.initial_state: no orbit (give orbit= here or to the Propagator)")
        return self.jump(t0, initial_state(self.model, orbit))

    # ------------------------------------------------------------------ one chunk
    def advance(self, x: np.ndarray, t: float, t_end: float, inputs: Optional[Inputs] = None,
                theta_dot: Optional[float] = None, n2: Optional[float] = None,
                sample_times: Optional[np.ndarray] = None, *, end_jump: bool = True,
                out: Optional[np.ndarray] = None, states_out: Optional[np.ndarray] = None) -> AdvanceResult:
        """Integrate from (t, x) to t_end [s] in one C call.

        ``x`` the state at t after every event at t (e.g. :meth:`initial_state`, or the
        ``x`` of the previous result); ``inputs`` held over the call (default zero);
        ``theta_dot`` [rad/s] and ``n2`` = mu / R^3 [1/s^2] held (both given) or from the
        orbit (neither given); ``sample_times`` [s] non-decreasing in [t, t_end], where
        every output is evaluated (a sample at a breakpoint is after its jump);
        ``end_jump`` False leaves a velocity jump at t_end out of the returned state.
        ``out`` / ``states_out`` optional (len(sample_times), n_outputs) / (.., size)
        float64 C-contiguous arrays receiving the samples (no copy).
        Raises ValueError on bad arguments (sizes, non-finite values, t_end < t)."""
        xa = np.array(_f64("x", x, self.size))         # a copy: C writes the final state into it
        if inputs is None:
            torque, Q, wheel = np.zeros(3), self._zeros_Q, self._zeros_w
        else:
            torque = _f64("inputs.torque", inputs.torque, 3)
            Q = _f64("inputs.Q", inputs.Q, self.core.n) if self.core.n else self._zeros_Q
            wheel = _f64("inputs.wheel", inputs.wheel, self.core.n_wheels) if self.core.n_wheels else self._zeros_w
        c = self._call
        if (theta_dot is None) != (n2 is None):
            raise ValueError("Propagator.advance: give both theta_dot and n2 (held), or neither (from the orbit)")
        if theta_dot is None:
            if self.orbit is None:
                raise ValueError("Propagator.advance: no theta_dot/n2 and no orbit (give orbit= to the Propagator)")
            c.orbit, c.theta_dot, c.n2 = native.FP_ORBIT_KEPLER, 0.0, 0.0
        else:
            c.orbit, c.theta_dot, c.n2 = native.FP_ORBIT_HELD, _scalar("theta_dot", theta_dot), _scalar("n2", n2)
        ts = np.zeros(0) if sample_times is None else np.ascontiguousarray(sample_times, dtype=np.float64)
        if ts.ndim != 1:
            raise ValueError(f"sample_times must be a 1-D array of times [s], got shape {ts.shape}")
        k = ts.size
        Y = _out_array("out", out, (k, self.n_outputs))
        X = _out_array("states_out", states_out, (k, self.size))
        c.t, c.t_end = _scalar("t", t), _scalar("t_end", t_end)
        c.x = xa.ctypes.data
        c.torque, c.Q, c.wheel = torque.ctypes.data, Q.ctypes.data, wheel.ctypes.data
        c.flags = 0 if end_jump else native.FP_NO_END_JUMP
        c.sample_t, c.n_samples = (ts.ctypes.data if k else None), k
        c.sample_y = Y.ctypes.data if k else None
        c.sample_x = X.ctypes.data if k else None
        status = self._lib.fp_advance_call(self._p, ctypes.addressof(c))
        message = c.message.decode(errors="replace")
        if status == native.FP_BAD_INPUT:
            raise ValueError(f"Propagator.advance: {message}")
        done = int(c.samples_done)
        stats = AdvanceStats(int(c.nfev), int(c.steps), int(c.rejected), int(c.output_evals),
                             int(c.rhs_failures), int(c.jumps), float(c.h_next))
        return AdvanceResult(STATUS.get(status, "failed"), message or "ok", float(c.t_out), xa, Y[:done],
                             X[:done], stats)


def _tolerances(rtol, atol) -> tuple[float, float]:
    """(rtol, atol) checked: 100 eps <= rtol < 1 (no silent clamping here), finite atol >= 0."""
    try:
        r, a = float(rtol), float(atol)
    except (TypeError, ValueError):
        raise ValueError(f"rtol and atol must be numbers, got {rtol!r}, {atol!r}") from None
    if not (math.isfinite(r) and MIN_RTOL <= r < 1):
        raise ValueError(f"rtol must be a number in [100 eps = {MIN_RTOL:.3g}, 1), got {rtol!r}")
    if not (math.isfinite(a) and a >= 0):
        raise ValueError(f"atol must be a finite number >= 0, got {atol!r}")
    return r, a


def _scalar(name: str, v) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {v!r}") from None
    return f


def _out_array(name: str, a: Optional[np.ndarray], shape: tuple) -> np.ndarray:
    if a is None:
        return np.empty(shape)
    if (not isinstance(a, np.ndarray) or a.dtype != np.float64 or a.shape != shape
            or not a.flags.c_contiguous or not a.flags.writeable):
        raise ValueError(f"{name} must be a writeable C-contiguous float64 array of shape {shape}, got "
                         f"{getattr(a, 'dtype', type(a).__name__)} {getattr(a, 'shape', '')}")
    return a


def _environment(prop: Propagator, orbit: KeplerOrbit):
    """The spacecraft's environment and actuator loads (flexfmu.loads.registry), compiled and set on
    ``prop``; None without any."""
    sc = prop.model.spacecraft
    if not (getattr(sc, "environment", ()) or getattr(sc, "actuators", ())):
        return None                      # as registry.resolve, without importing the loads' physics
    from .loads import registry  # lazy: the loads' physics, only for a craft with loads

    env = registry.resolve(prop.model)
    if env is None:
        return None
    from .loads.native import NativeLoads  # lazy: the loads' compiled library, only for a craft with loads

    loads = NativeLoads(env, orbit)
    prop.set_loads(loads)
    return loads


def _load_schedule(model: SystemModel, loads, u: Inputs):
    """The Schedule of ``loads`` over ``u`` (None without loads)."""
    if not loads:
        return None
    from .loads import schedule  # lazy: the time-table loads, only when a run has some

    return schedule(model, loads, u)


def _rhs_cost(core: native.Core, x: np.ndarray) -> float:
    """Wall time [s] of one compiled right-hand side here (the stiffness estimate's unit)."""
    return core.rhs_seconds(0.0, x, Inputs.zero(core.model), 1e-3, 1e-6)


# --------------------------------------------------------------------------- the Python twin
def start_state(model: SystemModel, orbit, t0: float = 0.0) -> np.ndarray:
    """The spacecraft's initial state at ``t0`` [s] after any velocity jump there: the state
    :meth:`Propagator.advance` / :meth:`PythonPropagator.advance` expect at t0 (``orbit``: any
    object with ``state_scalar(t)``, e.g. the rates an FMU holds)."""
    return PythonPropagator(model).jump(t0, initial_state(model, orbit))


class PythonPropagator:
    """:class:`Propagator`'s interface over the reference equations, for where the compiled
    core is not available (an FMU without its library): scipy's DOP853 over
    :func:`flexfmu.dynamics.eom.derivative`, restarted at every deployment breakpoint, with
    the velocity jumps and one-sided limits of ``convention`` (as :class:`Propagator`:
    "exact", the default, or "simulate"), the step size carried from one :meth:`advance` to
    the next (``step``).  The same results as :class:`Propagator` to the tolerance.  No
    environment loads and no tumble limit (they need the core).  Units: SI."""

    def __init__(self, model: SystemModel, rtol: float = 1e-9, atol: float = 1e-12, *,
                 orbit: Optional[KeplerOrbit] = None, convention: str = "exact"):
        self.rtol, atol = _tolerances(rtol, atol)
        self.convention = check_convention(convention)
        self.model, self.orbit = model, orbit
        self.atol = absolute_tolerances(model, atol)
        self.size = model.layout.size
        self.breakpoints = deployment_breakpoints(model, math.inf)
        self.step = 0.0                     # the step size the next call tries first [s] (0: selected)
        self._rates = None                  # (t0, torque rate, Q rate) of set_input_rates

    _eps = staticmethod(breakpoint_eps)

    def reset_step(self) -> None:
        self.step = 0.0

    def set_input_rates(self, t0: float, torque_rate=None, Q_rate=None) -> None:
        """As :meth:`Propagator.set_input_rates`: the held inputs plus rate x (t - t0); both None: held."""
        if torque_rate is None and Q_rate is None:
            self._rates = None
            return
        n = self.model.layout.n
        self._rates = (_scalar("t0", t0), _f64("torque_rate", np.zeros(3) if torque_rate is None else torque_rate, 3),
                       _f64("Q_rate", np.zeros(n) if Q_rate is None else Q_rate, n))

    def jump(self, t: float, x: np.ndarray) -> np.ndarray:
        """``x`` after the velocity jump at a breakpoint within 1e-9 max(1, |t|) of t [s] (a copy otherwise)."""
        x = np.array(_f64("x", x, self.size))
        for tb, jumps in self.breakpoints:
            if jumps and abs(tb - t) <= self._eps(tb):
                x = velocity_jump(self.model, tb, x, *jump_lengths(self.model, tb, self.convention))
        return x

    def _rhs(self, inputs: Inputs, theta_dot, n2, counter: list):
        model, rates, orbit = self.model, self._rates, self.orbit
        piece = PieceLengths(model, self.breakpoints, self.convention)

        def rhs(t, y):
            counter[0] += 1
            u = inputs
            if rates is not None:           # a linear load: the inputs move along its slope
                u = Inputs(u.torque + rates[1] * (t - rates[0]), u.Q + rates[2] * (t - rates[0]), u.wheel)
            lengths = piece.at(t)
            if theta_dot is None:
                _, thd, _, _, nn = orbit.state_scalar(t)
                return derivative(model, t, y, u, thd, nn, lengths)[0]
            return derivative(model, t, y, u, theta_dot, n2, lengths)[0]
        rhs.piece = piece
        return rhs

    def advance(self, x: np.ndarray, t: float, t_end: float, inputs: Optional[Inputs] = None,
                theta_dot: Optional[float] = None, n2: Optional[float] = None, *,
                end_jump: bool = True) -> AdvanceResult:
        """As :meth:`Propagator.advance` without samples: (t, x) to t_end [s], the inputs held,
        ``theta_dot`` [rad/s] and ``n2`` [1/s^2] held (both) or from ``orbit`` (neither); status
        "ok" or "failed" (``t``, ``x`` where the solver stopped, ``message`` why)."""
        from scipy.integrate import solve_ivp  # lazy: heavy, only where the core is missing

        t, t_end = _scalar("t", t), _scalar("t_end", t_end)
        if not t_end >= t:
            raise ValueError(f"PythonPropagator.advance: t_end = {t_end!r} s is before t = {t!r} s")
        if (theta_dot is None) != (n2 is None):
            raise ValueError("PythonPropagator.advance: give both theta_dot and n2 (held), or neither (from the orbit)")
        if theta_dot is None and self.orbit is None:
            raise ValueError("PythonPropagator.advance: no theta_dot/n2 and no orbit (give orbit=)")
        x = np.array(_f64("x", x, self.size))
        counter, steps, jumps = [0], 0, 0
        rhs = self._rhs(inputs if inputs is not None else Inputs.zero(self.model), theta_dot, n2, counter)
        inner = [(tb, j) for tb, j in self.breakpoints if t + self._eps(t) < tb < t_end - self._eps(t_end)]
        edges = [t] + [tb for tb, _ in inner] + [t_end]
        status, message, t_out = "ok", "ok", t_end
        for a, b in zip(edges[:-1], edges[1:]):
            if a != t and any(j for tb, j in inner if tb == a):
                x, jumps = self.jump(a, x), jumps + 1
            first = min(self.step, b - a) if self.step > 0 else None
            rhs.piece.start(a, b)
            sol = solve_ivp(rhs, (a, b), x, method="DOP853", rtol=self.rtol, atol=self.atol, first_step=first)
            steps += max(sol.t.size - 1, 0)
            if sol.t.size > 2:              # the last step is cut at b: keep the one before as well
                self.step = float(max(sol.t[-1] - sol.t[-2], sol.t[-2] - sol.t[-3]))
            if sol.status < 0 or not np.all(np.isfinite(sol.y[:, -1])):
                t_out = float(sol.t[-1]) if sol.t.size else a
                why = sol.message if sol.status < 0 else "the state is not finite"
                status, message = "failed", f"integration failed at t = {t_out:.9g} s: {why}"
                break
            x = sol.y[:, -1].copy()
        if status == "ok" and end_jump and any(j and abs(tb - t_end) <= self._eps(t_end) for tb, j in self.breakpoints):
            x, jumps = self.jump(t_end, x), jumps + 1
        stats = AdvanceStats(counter[0], steps, 0, 0, 0, jumps, self.step)
        return AdvanceResult(status, message, t_out, x, np.zeros((0, 0)), np.zeros((0, self.size)), stats)
