"""The compiled twin of a spacecraft's environment and actuator loads (``native/c/loads/``).

:class:`NativeLoads` packs an :class:`~flexfmu.loads.registry.Environment` into the loads data
of ``fl_loads.h``, checks it in C (``fl_init``) and owns the ``fl_env`` record that the
right-hand side reads: the data, the inputs ``u`` (the Sun direction, the density, the
throttles, the dipoles: ``Environment.input_names``) and the orbit state of the CM.  Attach it
to a :class:`flexfmu.native.Core` (:meth:`attach`, the orbit state then set by
:meth:`set_orbit_state`) or to a :class:`flexfmu.propagate.Propagator` (``set_loads``: the C
loop sets the orbit state at every time).
"""
from __future__ import annotations

import ctypes

import numpy as np

from .. import native
from .envbase import mu_over_h
from .registry import BUILTIN, Environment


class _Env(ctypes.Structure):
    _fields_ = [("iv", ctypes.c_void_p), ("dv", ctypes.c_void_p), ("h", ctypes.c_void_p), ("rows", ctypes.c_void_p),
                ("u", ctypes.c_void_p), ("mu_over_h", ctypes.c_double), ("e", ctypes.c_double),
                ("theta", ctypes.c_double), ("R", ctypes.c_double)]


_DECLARED: dict = {}


def _lib():
    lib = native.library()
    if id(lib) not in _DECLARED:
        P, I64 = ctypes.c_void_p, ctypes.c_int64
        lib.fl_init.argtypes = [P, P, I64, P, I64, P, ctypes.c_char_p, ctypes.c_int]
        lib.fl_init.restype = ctypes.c_int
        lib.fl_kind_index.argtypes = [ctypes.c_char_p]
        lib.fl_kind_index.restype = ctypes.c_int
        lib.fl_sizeof_env.restype = ctypes.c_int
        lib.fp_set_loads.argtypes = [P, P]
        lib.fp_set_loads.restype = ctypes.c_int
        if lib.fl_sizeof_env() != ctypes.sizeof(_Env):
            raise native.NativeUnavailable(f"fl_env is {lib.fl_sizeof_env()} bytes in C, {ctypes.sizeof(_Env)} here")
        for k in BUILTIN:                       # every built-in kind has its C twin in the registry
            if lib.fl_kind_index(k.encode()) < 0:
                raise native.NativeUnavailable(f"the compiled core has no load kind {k!r} "
                                               "(c/loads/fl_loads.c FL_KINDS)")
        _DECLARED[id(lib)] = lib
    return lib


class NativeLoads:
    """``env`` packed for C; ``orbit`` (a KeplerOrbit) gives the constants of the CM velocity."""

    def __init__(self, env: Environment, orbit=None):
        lib = _lib()
        self.environment = env
        twinless = sorted({ld.kind for ld in env.loads if lib.fl_kind_index(ld.kind.encode()) < 0})
        if twinless:
            raise ValueError(f"load kind {', '.join(map(repr, twinless))} has no compiled twin (c/loads/fl_loads.c "
                             "FL_KINDS): run it on simulate's Python engine (engine 'python', --engine python)")
        iv, dv = env.packed(lambda k: lib.fl_kind_index(k.encode()))
        n_dv = int(dv.size)
        self.iv = np.ascontiguousarray(iv, np.int32)
        self.dv = np.ascontiguousarray(dv if n_dv else np.zeros(1), np.float64)   # never a NULL pointer
        self.u = np.array(env.defaults if env.n_inputs else np.zeros(1), float)
        self._env = _Env()
        err = ctypes.create_string_buffer(512)
        if lib.fl_init(ctypes.addressof(self._env), self.iv.ctypes.data, self.iv.size, self.dv.ctypes.data, n_dv,
                       self.u.ctypes.data, err, 512) != 0:
            raise ValueError(f"NativeLoads: {err.value.decode()}")
        if orbit is not None:
            self.set_orbit(orbit)

    @property
    def address(self) -> int:
        """The address of the fl_env record (for fc_inputs.env, fp_set_loads)."""
        return ctypes.addressof(self._env)

    def set_orbit(self, orbit) -> None:
        """The orbit constants of the CM velocity v_N = mu / h (-sin theta, e + cos theta, 0)."""
        self._env.mu_over_h = mu_over_h(orbit)
        self._env.e = orbit.e

    def set_orbit_state(self, theta: float, R: float) -> None:
        """The CM's true anomaly [rad] and radius [m] for the next evaluations (a Core's; a
        Propagator sets them itself)."""
        self._env.theta, self._env.R = float(theta), float(R)

    def set_inputs(self, u) -> None:
        """The inputs (Environment.input_names order), copied into the array C reads."""
        u = np.asarray(u, float).reshape(-1)
        if u.size != self.environment.n_inputs:
            raise ValueError(f"NativeLoads.set_inputs: {u.size} values, the loads have {self.environment.n_inputs} "
                             f"inputs ({', '.join(self.environment.input_names)})")
        self.u[:u.size] = u

    def attach(self, core: native.Core) -> None:
        """Evaluate these loads in ``core``'s right-hand sides and outputs (the record must outlive it)."""
        if core.model.layout.n_aux != self.environment.n_aux or core.model is not self.environment.model and \
                core.model.layout.aux_states != self.environment.model.layout.aux_states:
            raise ValueError(f"NativeLoads.attach: the loads have the auxiliary states "
                             f"{[a.name for a in self.environment.model.layout.aux_states]}, the core's model "
                             f"{[a.name for a in core.model.layout.aux_states]}")
        core._u.env = self.address
        core._loads = self                  # keeps the record alive as long as the core

    def evaluate(self, core: native.Core, t: float, x: np.ndarray, orbit, inputs=None):
        """(dx/dt, omega_dot) of ``core`` with these loads at (t, x), the orbit state of ``orbit`` at t."""
        theta, theta_dot, _, R, n2 = orbit.state_scalar(t)
        self.set_orbit(orbit)
        self.set_orbit_state(theta, R)
        self.attach(core)
        return core.derivative(t, x, inputs, theta_dot, n2 if core.model.gravity else 0.0)
