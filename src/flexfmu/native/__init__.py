"""The compiled core (C99: ``c/flexcore.c`` equations and outputs, ``c/dop853.c`` the
integrator, ``c/propagate.c`` the integration loop of one chunk) and its Python binding.
:class:`Core` evaluates one model; :mod:`flexfmu.propagate` drives ``propagate.c``.

Binding: ``ctypes``.  The C sources include no ``Python.h``, so the very same
files compile into native FMUs (where no Python exists) and into this
package's shared library; ctypes is in the standard library, so the binding
adds no dependency (cffi would) and no per-Python-version build (a CPython
extension would).  Its per-call overhead is kept small by passing one
pointer to a preallocated argument record (``fc_call``).

The library is compiled by ``pip install`` (``setup.py``) into ``_lib/``.
If that library is missing or stale (its source hash differs from the
sources here), it is compiled on first use into
``$XDG_CACHE_HOME/flexfmu/native/<hash>/`` (default ``~/.cache``).  With no
compiler, :func:`available` is False after one warning, and the reference
Python path (:mod:`flexfmu.dynamics.eom`) still works.
``FLEXFMU_NATIVE=0`` disables the core.
"""
from __future__ import annotations

import ctypes
import os
import time
import warnings
from typing import Optional

import numpy as np

from . import build as _build
from .block import Block, layout_fields, pack

__all__ = ["Core", "available", "unavailable_reason", "library", "pack", "Block", "NativeUnavailable", "Advance",
           "Orbit"]

FC_OK, FC_ERR_BLOCK, FC_ERR_SINGULAR, FC_ERR_WORK = 0, 1, 2, 3


class NativeUnavailable(RuntimeError):
    """The compiled core cannot be loaded (no compiler, or disabled)."""


class _Inputs(ctypes.Structure):
    _fields_ = [("torque", ctypes.c_void_p), ("Q", ctypes.c_void_p), ("wheel", ctypes.c_void_p),
                ("lengths", ctypes.c_void_p), ("env", ctypes.c_void_p)]   # env: flexfmu.loads.native


class _Work(ctypes.Structure):
    _fields_ = [("buf", ctypes.c_void_p), ("size", ctypes.c_int64)]


class _Call(ctypes.Structure):
    _fields_ = [("m", ctypes.c_void_p), ("w", ctypes.c_void_p), ("u", ctypes.c_void_p), ("x", ctypes.c_void_p),
                ("xdot", ctypes.c_void_p), ("t", ctypes.c_double), ("theta_dot", ctypes.c_double),
                ("n2", ctypes.c_double)]


# c/propagate.h: statuses, orbit modes, tumble axes, call flags
FP_OK, FP_TUMBLED, FP_FAILED, FP_BAD_INPUT = 0, 1, -1, -2
FP_ORBIT_HELD, FP_ORBIT_KEPLER = 0, 1
FP_AXES = {"pitch": 1, "roll": 2, "yaw": 4}
FP_NO_END_JUMP = 1
FP_CONVENTIONS = {"simulate": 0, "exact": 1}
FP_MESSAGE_SIZE = 512


class Orbit(ctypes.Structure):
    """fp_orbit: the constants of a :class:`~flexfmu.orbit.KeplerOrbit`."""
    _fields_ = [(name, ctypes.c_double) for name in
                ("M0", "n", "e", "p", "h", "mu", "beta", "omb", "circular", "circ_theta_dot", "circ_n2")]

    @classmethod
    def of(cls, orbit) -> "Orbit":
        """The constants ``orbit`` (a KeplerOrbit) caches for ``state_scalar``, copied as they are
        (not recomputed: the C evaluation then equals the Python one to round-off)."""
        circ = orbit._circ
        beta, omb = orbit._beta
        return cls(orbit._M0, orbit._n, orbit.e, orbit._p, orbit._h, orbit.mu, beta, omb,
                   1.0 if circ is not None else 0.0, circ[0] if circ else 0.0, circ[2] if circ else 0.0)


class Advance(ctypes.Structure):
    """fp_advance: the arguments and results of one fp_advance_call."""
    _fields_ = [("t", ctypes.c_double), ("t_end", ctypes.c_double), ("x", ctypes.c_void_p),
                ("torque", ctypes.c_void_p), ("Q", ctypes.c_void_p), ("wheel", ctypes.c_void_p),
                ("theta_dot", ctypes.c_double), ("n2", ctypes.c_double),
                ("orbit", ctypes.c_int32), ("flags", ctypes.c_int32),
                ("sample_t", ctypes.c_void_p), ("n_samples", ctypes.c_int64),
                ("sample_y", ctypes.c_void_p), ("sample_x", ctypes.c_void_p),
                ("status", ctypes.c_int32), ("integrator_status", ctypes.c_int32),
                ("t_out", ctypes.c_double), ("samples_done", ctypes.c_int64),
                ("nfev", ctypes.c_int64), ("steps", ctypes.c_int64), ("rejected", ctypes.c_int64),
                ("output_evals", ctypes.c_int64), ("rhs_failures", ctypes.c_int64), ("jumps", ctypes.c_int64),
                ("h_next", ctypes.c_double), ("message", ctypes.c_char * FP_MESSAGE_SIZE)]


_STATE: dict = {}


def _declare(lib: ctypes.CDLL) -> ctypes.CDLL:
    P, I64 = ctypes.c_void_p, ctypes.c_int64
    lib.fc_source_hash.restype = ctypes.c_char_p
    lib.fc_layout_fields.restype = ctypes.c_char_p
    lib.fc_version.restype = ctypes.c_int
    lib.fc_sizeof_model.restype = ctypes.c_int
    lib.fc_model_init.argtypes = [P, P, I64, P, I64, ctypes.c_char_p, ctypes.c_int]
    lib.fc_model_init.restype = ctypes.c_int
    lib.fc_work_doubles.argtypes = [P]
    lib.fc_work_doubles.restype = I64
    lib.fc_lengths.argtypes = [P, ctypes.c_double, P]
    lib.fc_lengths.restype = None
    lib.fc_rhs_call.argtypes = [P]
    lib.fc_rhs_call.restype = ctypes.c_int
    lib.fc_outputs_call.argtypes = [P, ctypes.c_int, P]
    lib.fc_outputs_call.restype = ctypes.c_int
    lib.fc_rhs_repeat.argtypes = [P, I64]
    lib.fc_rhs_repeat.restype = ctypes.c_int
    lib.fc_outputs_repeat.argtypes = [P, P, I64]
    lib.fc_outputs_repeat.restype = ctypes.c_int
    lib.fc_momentum.argtypes = [P, ctypes.c_double, P, P, P, P, P]
    lib.fc_momentum.restype = ctypes.c_int
    lib.fc_velocity_jump.argtypes = [P, ctypes.c_double, P, P, P, P, P]
    lib.fc_velocity_jump.restype = ctypes.c_int
    lib.fc_breakpoints.argtypes = [P, P, P, ctypes.c_int]
    lib.fc_breakpoints.restype = ctypes.c_int
    # the integration loop (c/propagate.h)
    lib.fp_sizeof_advance.restype = ctypes.c_int
    lib.fp_create.argtypes = [P, ctypes.c_double, P, I64, ctypes.c_char_p, ctypes.c_int]
    lib.fp_create.restype = P
    lib.fp_free.argtypes = [P]
    lib.fp_free.restype = None
    lib.fp_advance_call.argtypes = [P, P]
    lib.fp_advance_call.restype = ctypes.c_int
    lib.fp_set_orbit.argtypes = [P, P]
    lib.fp_set_orbit.restype = ctypes.c_int
    lib.fp_orbit_state.argtypes = [P, ctypes.c_double, P]
    lib.fp_orbit_state.restype = None
    lib.fp_set_convention.argtypes = [P, ctypes.c_int]
    lib.fp_set_convention.restype = ctypes.c_int
    lib.fp_set_input_rates.argtypes = [P, ctypes.c_double, P, P]
    lib.fp_set_input_rates.restype = ctypes.c_int
    lib.fp_set_tumble.argtypes = [P, ctypes.c_double, ctypes.c_int]
    lib.fp_set_tumble.restype = ctypes.c_int
    lib.fp_set_step.argtypes = [P, ctypes.c_double]
    lib.fp_set_step.restype = ctypes.c_int
    lib.fp_get_step.argtypes = [P]
    lib.fp_get_step.restype = ctypes.c_double
    lib.fp_set_limits.argtypes = [P, ctypes.c_double, ctypes.c_double, ctypes.c_long]
    lib.fp_set_limits.restype = ctypes.c_int
    lib.fp_breakpoints.argtypes = [P, P, P, ctypes.c_int]
    lib.fp_breakpoints.restype = ctypes.c_int
    lib.fp_jump.argtypes = [P, ctypes.c_double, P, P]
    lib.fp_jump.restype = ctypes.c_int
    lib.fp_message.argtypes = [P]
    lib.fp_message.restype = ctypes.c_char_p
    lib.ft_format_double.argtypes = [ctypes.c_double, P]
    lib.ft_format_double.restype = ctypes.c_int
    lib.ft_csv_rows.argtypes = [P, I64, I64, P, I64]
    lib.ft_csv_rows.restype = I64
    lib.ft_csv_capacity.argtypes = [I64, I64]
    lib.ft_csv_capacity.restype = I64
    lib.ft_cached_power.argtypes = [ctypes.c_int, P, P]
    lib.ft_cached_power.restype = ctypes.c_int
    return lib


def _open(path: str, digest: str) -> Optional[ctypes.CDLL]:
    """The library at ``path`` if it exists and was built from these sources."""
    if not os.path.isfile(path):
        return None
    try:
        lib = _declare(ctypes.CDLL(path))
    except (OSError, AttributeError):          # not loadable, or an older library without these symbols
        return None
    return lib if lib.fc_source_hash().decode() == digest else None


def _load() -> ctypes.CDLL:
    if os.environ.get("FLEXFMU_NATIVE", "1") == "0":
        raise NativeUnavailable("disabled by FLEXFMU_NATIVE=0")
    digest = _build.source_hash()
    name = _build.library_filename()
    cached = os.path.join(_build.cache_dir(digest), name)
    lib = _open(os.path.join(_build.PREBUILT_DIR, name), digest) or _open(cached, digest)
    if lib is None:
        try:
            path = _build.compile_library(os.path.dirname(cached))
        except (_build.CompileError, OSError) as e:
            raise NativeUnavailable(f"the C core could not be compiled: {e}") from None
        lib = _open(path, digest)
        if lib is None:
            raise NativeUnavailable(f"{path}: compiled, but it does not load or reports another source hash")
    if lib.fp_sizeof_advance() != ctypes.sizeof(Advance):
        raise NativeUnavailable(f"c/propagate.h fp_advance has {lib.fp_sizeof_advance()} bytes, the binding's "
                                f"Advance {ctypes.sizeof(Advance)}: they disagree")
    got = lib.fc_layout_fields().decode()
    if got != layout_fields():
        raise NativeUnavailable(f"flexcore.h and flexfmu/native/block.py disagree on the block layout:\n"
                                f"  C:      {got}\n  Python: {layout_fields()}")
    return lib


def library() -> ctypes.CDLL:
    """The loaded library (compiled on first use if needed); NativeUnavailable if it cannot be had."""
    if "lib" not in _STATE and "error" not in _STATE:
        try:
            _STATE["lib"] = _load()
        except NativeUnavailable as e:
            _STATE["error"] = str(e)
            warnings.warn(f"flexfmu.native: {e}; the Python path (flexfmu.dynamics) is used instead",
                          RuntimeWarning, stacklevel=2)
    if "lib" in _STATE:
        return _STATE["lib"]
    raise NativeUnavailable(_STATE["error"])


def available() -> bool:
    """True when the compiled core loads (it is compiled on first call if needed)."""
    try:
        library()
        return True
    except NativeUnavailable:
        return False


def unavailable_reason() -> Optional[str]:
    """Why :func:`available` is False (None when it is True)."""
    return None if available() else _STATE.get("error")


def _ptr(a: np.ndarray) -> int:
    return a.ctypes.data if a.size else 0


class Core:
    """The compiled right-hand side of one model.

    ``Core(model)`` packs the :class:`~flexfmu.dynamics.structure.SystemModel`
    once (or takes a prepacked :class:`Block`), checks it in C and
    preallocates every buffer; :meth:`derivative` then costs one copy of the
    state and inputs and one foreign call.  An instance is not thread-safe
    (its buffers are shared by its calls): use one per thread.
    """

    def __init__(self, model, block: Optional[Block] = None):
        lib = library()
        self.model = model
        self.block = pack(model) if block is None else block
        b = self.block
        self._iv = np.array(b.iv, np.int32)          # private copies: C reads them on every call
        self._dv = np.array(b.dv, np.float64)
        self._m = ctypes.create_string_buffer(lib.fc_sizeof_model())
        err = ctypes.create_string_buffer(512)
        rc = lib.fc_model_init(self._m, _ptr(self._iv), self._iv.size, _ptr(self._dv), self._dv.size, err, 512)
        if rc != FC_OK:
            raise ValueError(err.value.decode())
        h = b.header()
        lay = model.layout
        if (h["n"], h["n_wheels"], h["n_dep"]) != (lay.n, lay.n_wheels, len(model.deploying)):
            raise ValueError(f"Core: the block describes n = {h['n']}, {h['n_wheels']} wheels, {h['n_dep']} deploying "
                             f"members; the model has {lay.n}, {lay.n_wheels}, {len(model.deploying)}")
        self.n, self.n_wheels, self.n_dep = h["n"], h["n_wheels"], h["n_dep"]
        self.n_aux = h["n_aux"]               # the loads' auxiliary states (layout.aux), last
        if self.n_aux != lay.n_aux:
            raise ValueError(f"Core: the block describes {self.n_aux} auxiliary states, the model has {lay.n_aux}")
        self.size = 7 + 2 * self.n + self.n_wheels + self.n_aux
        self._work_buf = np.zeros(max(1, lib.fc_work_doubles(self._m)))
        self._work = _Work(self._work_buf.ctypes.data, self._work_buf.size)
        self._x = np.zeros(self.size)
        self._xdot = np.zeros(self.size)
        self._torque = np.zeros(3)
        self._Q = np.zeros(max(1, self.n))
        self._wheel = np.zeros(max(1, self.n_wheels))
        self._len = np.zeros(max(1, 3 * self.n_dep))
        self._u = _Inputs(self._torque.ctypes.data, self._Q.ctypes.data, self._wheel.ctypes.data, None)
        self._call = _Call(ctypes.addressof(self._m), ctypes.addressof(self._work), ctypes.addressof(self._u),
                           self._x.ctypes.data, self._xdot.ctypes.data, 0.0, 0.0, 0.0)
        self._call_addr = ctypes.addressof(self._call)
        self._fn = lib.fc_rhs_call
        self._out_fn = lib.fc_outputs_call
        self.n_outputs = h["n_outputs"]
        self._y = np.zeros(max(1, self.n_outputs))
        self._y_addr = self._y.ctypes.data
        self._lib = lib

    def lengths(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(l, l_dot, l_ddot) [m, m/s, m/s^2] of the deploying members at t [s], as eom.lengths_at."""
        out = np.zeros(max(1, 3 * self.n_dep))
        self._lib.fc_lengths(self._m, float(t), out.ctypes.data)
        k = self.n_dep
        return out[:k].copy(), out[k:2 * k].copy(), out[2 * k:3 * k].copy()

    def _load(self, where: str, t, x, inputs, theta_dot, n2, lengths) -> None:
        """Copy the arguments into the preallocated call record."""
        if len(x) != self.size:
            raise ValueError(f"Core.{where}: x has {len(x)} elements, the model's state has {self.size}")
        self._x[:] = x
        if inputs is not None:
            self._torque[:] = inputs.torque
            if self.n:
                self._Q[:] = inputs.Q
            if self.n_wheels:
                self._wheel[:] = inputs.wheel
        if lengths is not None and self.n_dep:
            k = self.n_dep
            self._len[:k], self._len[k:2 * k], self._len[2 * k:] = lengths
            self._u.lengths = self._len.ctypes.data
        elif self._u.lengths:
            self._u.lengths = None
        c = self._call
        c.t = t
        c.theta_dot = theta_dot
        c.n2 = n2

    @staticmethod
    def _check(rc: int, t: float, what: str) -> None:
        if rc != FC_OK:
            if rc == FC_ERR_SINGULAR:      # as numpy's solve in the reference path
                raise np.linalg.LinAlgError(f"flexcore: the mass matrix is singular at t = {t} s")
            raise RuntimeError(f"flexcore {what} returned {rc}")

    def derivative(self, t: float, x: np.ndarray, inputs, theta_dot: float, n2: float,
                   lengths: Optional[tuple] = None) -> tuple[np.ndarray, np.ndarray]:
        """(dx/dt, omega_dot [rad/s^2]): the same as :func:`flexfmu.dynamics.fast.derivative`.

        ``inputs`` an :class:`~flexfmu.dynamics.eom.Inputs`; ``lengths``
        optional (l, l_dot, l_ddot) arrays overriding the profiles."""
        self._load("derivative", t, x, inputs, theta_dot, n2, lengths)
        self._check(self._fn(self._call_addr), t, "fc_rhs")
        xdot = self._xdot.copy()
        return xdot, xdot[4:7].copy()

    def outputs(self, t: float, x: np.ndarray, inputs, theta_dot: float, n2: float,
                lengths: Optional[tuple] = None) -> np.ndarray:
        """Every output, as :func:`flexfmu.dynamics.outputs.evaluate_outputs` (output_names order);
        ``lengths`` as in :meth:`derivative`."""
        self._load("outputs", t, x, inputs, theta_dot, n2, lengths)
        self._check(self._out_fn(self._call_addr, 1, self._y_addr), t, "fc_outputs")
        return self._y[:self.n_outputs].copy()

    def state_outputs(self, t: float, x: np.ndarray, theta_dot: float) -> np.ndarray:
        """The outputs the state alone gives, NaN elsewhere, as
        :func:`flexfmu.dynamics.outputs.evaluate_state_outputs`."""
        self._load("state_outputs", t, x, None, theta_dot, 0.0, None)
        self._check(self._out_fn(self._call_addr, 0, self._y_addr), t, "fc_outputs")
        return self._y[:self.n_outputs].copy()

    # ------------------------------------------------------------------ momenta, jumps, breakpoints
    def _lengths_arg(self, where: str, lengths) -> np.ndarray:
        k = self.n_dep
        arr = np.zeros(max(1, 3 * k))
        if k:
            parts = [np.asarray(v, float).reshape(-1) for v in lengths]
            if len(parts) != 3 or any(v.size != k for v in parts):
                raise ValueError(f"Core.{where}: lengths must be (l, l_dot, l_ddot) of {k} deploying members each")
            arr[:k], arr[k:2 * k], arr[2 * k:] = parts
        return arr

    def momentum(self, t: float, x: np.ndarray, lengths: Optional[tuple] = None) -> tuple[np.ndarray, np.ndarray]:
        """(pi, M): generalized momenta conjugate to (omega, p_dot) [N m s, ...] and the mass
        matrix, as :func:`flexfmu.dynamics.invariants.generalized_momentum` (``lengths`` optional
        (l, l_dot, l_ddot) arrays; the profiles at t [s] otherwise)."""
        self._load("momentum", t, x, None, 0.0, 0.0, None)
        nf = 3 + self.n
        pi, M = np.zeros(nf), np.zeros((nf, nf))
        lp = self._lengths_arg("momentum", lengths).ctypes.data if lengths is not None and self.n_dep else None
        self._check(self._lib.fc_momentum(self._m, float(t), self._x.ctypes.data, lp, pi.ctypes.data, M.ctypes.data,
                                          ctypes.addressof(self._work)), t, "fc_momentum")
        return pi, M

    def velocity_jump(self, t: float, x: np.ndarray, before: tuple, after: tuple) -> np.ndarray:
        """The state after the deploying velocities jump from ``before`` to ``after`` ((l, l_dot,
        l_ddot) arrays each), as :func:`flexfmu.dynamics.invariants.velocity_jump`."""
        self._load("velocity_jump", t, x, None, 0.0, 0.0, None)
        b = self._lengths_arg("velocity_jump", before)
        a = self._lengths_arg("velocity_jump", after)
        y = np.zeros(self.size)
        self._check(self._lib.fc_velocity_jump(self._m, float(t), self._x.ctypes.data, b.ctypes.data, a.ctypes.data,
                                               y.ctypes.data, ctypes.addressof(self._work)), t, "fc_velocity_jump")
        return y

    def breakpoints(self) -> list[tuple[float, bool]]:
        """(time [s], jumps) of every deployment breakpoint, ascending (fc_breakpoints)."""
        cap = max(1, 4 * self.n_dep)
        ts, js = np.zeros(cap), np.zeros(cap, np.int32)
        count = self._lib.fc_breakpoints(self._m, ts.ctypes.data, js.ctypes.data, cap)
        return [(float(ts[i]), bool(js[i])) for i in range(count)]

    def rhs_seconds(self, t: float, x: np.ndarray, inputs, theta_dot: float, n2: float, count: int = 200) -> float:
        """Wall time [s] of one right-hand side in C (``count`` evaluations in one foreign call,
        after one that warms the caches): the cost without the Python caller's."""
        self._load("rhs_seconds", t, x, inputs, theta_dot, n2, None)
        self._lib.fc_rhs_repeat(self._call_addr, 1)
        t0 = time.perf_counter()
        self._lib.fc_rhs_repeat(self._call_addr, int(count))
        return (time.perf_counter() - t0) / max(1, int(count))


# the dynamics run on this core without importing it (flexfmu.dynamics.compiled: the kernel
# imports the dynamics, not the reverse)
from ..dynamics import compiled as _compiled  # noqa: E402

_compiled.register(available, Core, unavailable_reason)
