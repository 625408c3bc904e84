"""The compiled core (C99, ``c/flexcore.c``) and its Python binding.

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
import warnings
from typing import Optional

import numpy as np

from . import build as _build
from .block import Block, layout_fields, pack

__all__ = ["Core", "available", "unavailable_reason", "library", "pack", "Block", "NativeUnavailable"]

FC_OK, FC_ERR_BLOCK, FC_ERR_SINGULAR, FC_ERR_WORK = 0, 1, 2, 3


class NativeUnavailable(RuntimeError):
    """The compiled core cannot be loaded (no compiler, or disabled)."""


class _Inputs(ctypes.Structure):
    _fields_ = [("torque", ctypes.c_void_p), ("Q", ctypes.c_void_p), ("wheel", ctypes.c_void_p),
                ("lengths", ctypes.c_void_p)]


class _Work(ctypes.Structure):
    _fields_ = [("buf", ctypes.c_void_p), ("size", ctypes.c_int64)]


class _Call(ctypes.Structure):
    _fields_ = [("m", ctypes.c_void_p), ("w", ctypes.c_void_p), ("u", ctypes.c_void_p), ("x", ctypes.c_void_p),
                ("xdot", ctypes.c_void_p), ("t", ctypes.c_double), ("theta_dot", ctypes.c_double),
                ("n2", ctypes.c_double)]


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
        self.size = 7 + 2 * self.n + self.n_wheels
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

    def outputs(self, t: float, x: np.ndarray, inputs, theta_dot: float, n2: float) -> np.ndarray:
        """Every output, as :func:`flexfmu.dynamics.outputs.evaluate_outputs` (output_names order)."""
        self._load("outputs", t, x, inputs, theta_dot, n2, None)
        self._check(self._out_fn(self._call_addr, 1, self._y_addr), t, "fc_outputs")
        return self._y[:self.n_outputs].copy()

    def state_outputs(self, t: float, x: np.ndarray, theta_dot: float) -> np.ndarray:
        """The outputs the state alone gives, NaN elsewhere, as
        :func:`flexfmu.dynamics.outputs.evaluate_state_outputs`."""
        self._load("state_outputs", t, x, None, theta_dot, 0.0, None)
        self._check(self._out_fn(self._call_addr, 0, self._y_addr), t, "fc_outputs")
        return self._y[:self.n_outputs].copy()
