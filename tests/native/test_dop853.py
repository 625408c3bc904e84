"""The compiled DOP853 integrator (src/flexfmu/native/c/dop853.c) against closed forms and
against scipy's DOP853, through ctypes.

The fixture compiles dop853.c with the test problems (tests/native/c/test_problems.c) into
a temporary shared library with the system C compiler. Times are in seconds of the test
problems (dimensionless).

Two comparisons with scipy:
- *bitwise*, against scipy's own DOP853 class (its controller, clipping, minimum step and
  initial step run unchanged) with only the dot products replaced by sums in a fixed order
  (ascending stage index, left to right, zero coefficients skipped), the order of the C
  code. This holds on any CPU and BLAS: it involves only elementwise IEEE operations.
- *to round-off*, against unmodified scipy. The error estimate is a difference of nearly
  equal stage sums, so its round-off depends on the summation order of the BLAS dot
  products: relative ~eps / rtol per step. The step proposals, hence the step times, agree
  to that level, the solutions to ~1e-14 (a perturbed step sequence changes the global
  error only in proportion to itself).
"""
from __future__ import annotations

import ctypes as C
import math
import os
import shutil
import subprocess
import weakref
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.integrate._ivp import common as ivp_common
from scipy.integrate._ivp import rk as ivp_rk
from scipy.integrate._ivp.rk import DOP853

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src" / "flexfmu" / "native" / "c"
PROBLEMS = Path(__file__).resolve().parent / "c" / "test_problems.c"
CFLAGS = ["-std=c99", "-O2", "-ffp-contract=off", "-fPIC", "-Wall", "-Wextra", "-pedantic",
          # e.g. "-O3 -march=native": the results must not change (no FMA contraction)
          *os.environ.get("FLEXFMU_TEST_EXTRA_CFLAGS", "").split()]

OK, EVENT, STOPPED = 0, 1, 2
ERR_RHS, ERR_EVENT_FN, ERR_STEP_TOO_SMALL, ERR_MAX_STEPS, ERR_BAD_INPUT = -1, -2, -3, -4, -5

DP = C.POINTER(C.c_double)


def _cc() -> str:
    cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if cc is None:
        pytest.skip("no C compiler on this machine: the compiled integrator cannot be tested")
    return cc


class Samples(C.Structure):
    """fc_dop853_samples."""
    _fields_ = [("times", DP), ("count", C.c_size_t), ("next", C.c_size_t),
                ("x_out", DP), ("fn", C.c_void_p), ("ctx", C.c_void_p)]


class Recorder(C.Structure):
    """tp_recorder of test_problems.c."""
    _fields_ = [("t", DP), ("x", DP), ("n", C.c_size_t), ("cap", C.c_size_t), ("len", C.c_size_t),
                ("s", C.c_void_p), ("rejected", C.POINTER(C.c_long))]


def _declare(lib: C.CDLL) -> C.CDLL:
    vp, sz, d, i, l = C.c_void_p, C.c_size_t, C.c_double, C.c_int, C.c_long
    sig = {
        "fc_dop853_sizeof": (sz, []),
        "fc_dop853_init": (i, [vp, sz, vp, vp, d, DP, sz, d, DP]),
        "fc_dop853_free": (None, [vp]),
        "fc_dop853_advance": (i, [vp, d, vp]),
        "fc_dop853_dense": (i, [vp, d, DP]),
        "fc_dop853_reset": (i, [vp, d, DP, i]),
        "fc_dop853_set_step": (i, [vp, d]),
        "fc_dop853_snapshot_size": (sz, [sz]),
        "fc_dop853_snapshot": (None, [vp, DP]),
        "fc_dop853_restore": (i, [vp, DP]),
        "fc_dop853_status_string": (C.c_char_p, [i]),
        "fc_dop853_message": (C.c_char_p, [vp]),
        "fc_dop853_get_t": (d, [vp]),
        "fc_dop853_get_x": (None, [vp, DP]),
        "fc_dop853_get_h": (d, [vp]),
        "fc_dop853_get_event_t": (d, [vp]),
        "fc_dop853_get_counters": (None, [vp, C.POINTER(l)]),
        "fc_dop853_set_limits": (i, [vp, d, d, l]),
        "fc_dop853_set_fixed_step": (i, [vp, d]),
        "fc_dop853_set_keep_unclipped_h": (None, [vp, i]),
        "fc_dop853_set_event": (i, [vp, vp, vp, i]),
        "fc_dop853_set_on_step": (None, [vp, vp, vp]),
        "tp_bench_ns_per_step": (d, [sz, d, i, C.POINTER(l)]),
    }
    for name, (res, args) in sig.items():
        fn = getattr(lib, name)
        fn.restype, fn.argtypes = res, args
    return lib


@pytest.fixture(scope="module")
def lib(tmp_path_factory) -> C.CDLL:
    """dop853.c + test_problems.c as a shared library, compiled with the system cc."""
    out = tmp_path_factory.mktemp("dop853") / "libdop853_test.so"
    cmd = [_cc(), *CFLAGS, "-shared", f"-I{SRC}", str(SRC / "dop853.c"), str(PROBLEMS), "-o", str(out), "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode == 0, f"compiling the integrator failed:\n{' '.join(cmd)}\n{res.stderr}"
    return _declare(C.CDLL(str(out)))


def fn_ptr(lib: C.CDLL, name: str) -> C.c_void_p:
    return C.cast(getattr(lib, name), C.c_void_p)


def arr(x) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=float)


def _free(lib, buf):
    lib.fc_dop853_free(C.cast(buf, C.c_void_p))


class Dop:
    """An fc_dop853 state in a ctypes buffer; keeps every object C points to alive."""

    def __init__(self, lib, rhs: str, x0, *, rtol, atol, t0=0.0, ctx=None, init=True):
        self.lib = lib
        self.n = len(x0)
        self.buf = C.create_string_buffer(lib.fc_dop853_sizeof())
        self.ptr = C.cast(self.buf, C.c_void_p)
        self.ctx = C.c_double(ctx) if ctx is not None else None
        self.keep = []
        atol_v = arr(np.broadcast_to(atol, (self.n,)) if np.ndim(atol) == 0 else atol)
        x0 = arr(x0)
        self.rc_init = lib.fc_dop853_init(self.ptr, self.n, fn_ptr(lib, rhs),
                                          C.byref(self.ctx) if self.ctx is not None else None,
                                          rtol, atol_v.ctypes.data_as(DP), atol_v.size, t0, x0.ctypes.data_as(DP))
        if init:
            assert self.rc_init == OK, self.message
        weakref.finalize(self, _free, lib, self.buf)

    # -- calls
    def advance(self, t_end, samples: Samples | None = None) -> int:
        return self.lib.fc_dop853_advance(self.ptr, t_end, C.byref(samples) if samples is not None else None)

    def record(self, cap=100000) -> Recorder:
        """Record every accepted step (t, x) from now on."""
        T, X, R = np.zeros(cap), np.zeros(cap * self.n), np.zeros(cap, dtype=C.c_long)
        rec = Recorder(T.ctypes.data_as(DP), X.ctypes.data_as(DP), self.n, cap, 0,
                       self.ptr, R.ctypes.data_as(C.POINTER(C.c_long)))
        self.keep += [T, X, R, rec]
        rec.arrays = (T, X, R)
        rec.base = self.counters[2]
        self.lib.fc_dop853_set_on_step(self.ptr, fn_ptr(self.lib, "tp_record_step"), C.addressof(rec))
        return rec

    def dense(self, t) -> tuple[int, np.ndarray]:
        out = np.zeros(self.n)
        return self.lib.fc_dop853_dense(self.ptr, t, out.ctypes.data_as(DP)), out

    def set_fixed_step(self, h: float) -> int:
        return self.lib.fc_dop853_set_fixed_step(self.ptr, h)

    def set_limits(self, h_max=math.inf, h_min=0.0, max_steps=0) -> int:
        return self.lib.fc_dop853_set_limits(self.ptr, h_max, h_min, max_steps)

    def reset(self, t, x, keep_h: bool) -> int:
        return self.lib.fc_dop853_reset(self.ptr, t, arr(x).ctypes.data_as(DP), int(keep_h))

    def snapshot(self) -> np.ndarray:
        buf = np.zeros(self.lib.fc_dop853_snapshot_size(self.n))
        self.lib.fc_dop853_snapshot(self.ptr, buf.ctypes.data_as(DP))
        return buf

    def restore(self, buf) -> int:
        return self.lib.fc_dop853_restore(self.ptr, arr(buf).ctypes.data_as(DP))

    def set_event(self, name: str, level: float, direction: int) -> int:
        self.level = C.c_double(level)
        return self.lib.fc_dop853_set_event(self.ptr, fn_ptr(self.lib, name), C.addressof(self.level), direction)

    # -- state
    @property
    def t(self) -> float:
        return self.lib.fc_dop853_get_t(self.ptr)

    @property
    def x(self) -> np.ndarray:
        out = np.zeros(self.n)
        self.lib.fc_dop853_get_x(self.ptr, out.ctypes.data_as(DP))
        return out

    @property
    def h(self) -> float:
        return self.lib.fc_dop853_get_h(self.ptr)

    @property
    def counters(self) -> tuple[int, int, int]:
        """(nfev, accepted steps, rejected steps)."""
        out = (C.c_long * 3)()
        self.lib.fc_dop853_get_counters(self.ptr, out)
        return tuple(out)

    @property
    def message(self) -> str:
        return self.lib.fc_dop853_message(self.ptr).decode()


def recorded(rec: Recorder) -> tuple[np.ndarray, np.ndarray]:
    """(t, x) of the recorded steps."""
    T, X, _ = rec.arrays
    return T[:rec.len].copy(), X[:rec.len * rec.n].reshape(-1, rec.n).copy()


def recorded_rejections(rec: Recorder) -> np.ndarray:
    """Rejected attempts within each recorded step."""
    R = rec.arrays[2][:rec.len]
    return np.diff(np.r_[rec.base, R])


def make_samples(times, n, *, out=True) -> Samples:
    times = arr(times)
    x_out = np.full(times.size * n, np.nan) if out else None
    sm = Samples(times.ctypes.data_as(DP), times.size, 0,
                 x_out.ctypes.data_as(DP) if out else None, None, None)
    sm.arrays = (times, x_out)
    return sm


def sampled(sm: Samples, n) -> np.ndarray:
    return sm.arrays[1].reshape(-1, n)


# ---------------------------------------------------------------- test problems
# Python twins of the C right-hand sides, same operation order, so the same bits.

W = 2.0           # oscillator angular frequency [rad/s]
MU = 1.0          # Kepler gravitational parameter
A_KEP, E_KEP = 1.0, 0.5
T_KEP = 2 * math.pi * math.sqrt(A_KEP ** 3 / MU)   # one period


def osc_py(t, x):
    return np.array([x[1], -(W * W) * x[0]])


def kepler_py(t, x):
    r2 = x[0] * x[0] + x[1] * x[1]
    r3 = r2 * math.sqrt(r2)
    return np.array([x[2], x[3], -MU * x[0] / r3, -MU * x[1] / r3])


def osc_exact(t, phase=0.0):
    return np.array([np.cos(W * t + phase), -W * np.sin(W * t + phase)])


def kepler_state(nu: float) -> list[float]:
    """Planar Kepler state at true anomaly nu (a = 1, e = 0.5, mu = 1)."""
    p = A_KEP * (1 - E_KEP ** 2)
    r = p / (1 + E_KEP * math.cos(nu))
    hh = math.sqrt(MU * p)
    return [r * math.cos(nu), r * math.sin(nu), -MU / hh * math.sin(nu), MU / hh * (E_KEP + math.cos(nu))]


def kepler_exact(t, nu0: float) -> np.ndarray:
    """Closed form at time t after true anomaly nu0 (Kepler's equation by Newton)."""
    e, n_mean = E_KEP, math.sqrt(MU / A_KEP ** 3)
    E0 = 2 * math.atan(math.sqrt((1 - e) / (1 + e)) * math.tan(nu0 / 2))
    M = E0 - e * math.sin(E0) + n_mean * t
    E = M
    for _ in range(50):
        E -= (E - e * math.sin(E) - M) / (1 - e * math.cos(E))
    nu = 2 * math.atan2(math.sqrt(1 + e) * math.sin(E / 2), math.sqrt(1 - e) * math.cos(E / 2))
    return np.array(kepler_state(nu))


PHASE = 0.7       # oscillator start off the zero crossings (see the scipy comparison)
NU0 = 1.0         # Kepler start off periapsis
PROBLEMS_SCIPY = {
    # id: (C rhs, ctx, Python rhs, x0, t_end)
    "oscillator": ("tp_oscillator", W, osc_py, list(osc_exact(0.0, PHASE)), 10.0),
    "oscillator-x0-axis": ("tp_oscillator", W, osc_py, [1.0, 0.0], 10.0),
    "kepler": ("tp_kepler", MU, kepler_py, kepler_state(NU0), T_KEP),
    "kepler-periapsis": ("tp_kepler", MU, kepler_py, kepler_state(0.0), T_KEP),
}


# ---------------------------------------------------------------- scipy with ordered sums

def _ordered(K, coef, upto):
    """sum_j coef[j] K[j] for j < upto, ascending, zero coefficients skipped (the C order)."""
    acc = None
    for j in range(upto):
        if coef[j] != 0.0:
            term = coef[j] * K[j]
            acc = term if acc is None else acc + term
    return acc


def _sumsq(v):
    ss = 0.0
    for q in v:
        ss += q * q
    return ss


def _ordered_rk_step(fun, t, y, f, h, A, B, Cc, K):
    """scipy.integrate._ivp.rk.rk_step with the dot products in the fixed order."""
    K[0] = f
    for s, (a, c) in enumerate(zip(A[1:], Cc[1:]), start=1):
        dy = _ordered(K, a, s) * h
        K[s] = fun(t + c * h, y + dy)
    y_new = y + h * _ordered(K, B, len(B))
    f_new = fun(t + h, y_new)
    K[-1] = f_new
    return y_new, f_new


def _ordered_norm(x):
    return math.sqrt(_sumsq(x)) / x.size ** 0.5


class OrderedDOP853(DOP853):
    """scipy's DOP853 with its dot products summed in the fixed order (use with
    the ``ordered_scipy`` fixture, which patches rk_step and the RMS norm)."""

    def _estimate_error_norm(self, K, h, scale):
        err5 = _ordered(K, self.E5, len(self.E5)) / scale
        err3 = _ordered(K, self.E3, len(self.E3)) / scale
        err5_norm_2 = np.float64(math.sqrt(_sumsq(err5))) ** 2
        err3_norm_2 = np.float64(math.sqrt(_sumsq(err3))) ** 2
        if err5_norm_2 == 0 and err3_norm_2 == 0:
            return 0.0
        denom = err5_norm_2 + 0.01 * err3_norm_2
        return np.abs(h) * err5_norm_2 / np.sqrt(denom * len(scale))

    def _dense_output_impl(self):
        K = self.K_extended
        h = self.h_previous
        for s, (a, c) in enumerate(zip(self.A_EXTRA, self.C_EXTRA), start=self.n_stages + 1):
            dy = _ordered(K, a, s) * h
            K[s] = self.fun(self.t_old + c * h, self.y_old + dy)
        F = np.empty((7, self.n))
        f_old = K[0]
        delta_y = self.y - self.y_old
        F[0] = delta_y
        F[1] = h * f_old - delta_y
        F[2] = 2 * delta_y - h * (self.f + f_old)
        for r in range(4):
            F[3 + r] = h * _ordered(K, self.D[r], K.shape[0])
        return ivp_rk.Dop853DenseOutput(self.t_old, self.t, self.y_old, F)


@pytest.fixture
def ordered_scipy(monkeypatch):
    monkeypatch.setattr(ivp_rk, "rk_step", _ordered_rk_step)
    monkeypatch.setattr(ivp_common, "norm", _ordered_norm)
    return OrderedDOP853


def scipy_steps(cls, f, x0, t_end, rtol, atol, dense_at=None):
    """Run a scipy solver class step by step: (t, x) of each step, nfev, rejections, and
    the dense output at the times dense_at (each within its step)."""
    s = cls(f, 0.0, arr(x0), t_end, rtol=rtol, atol=atol)
    ts, xs, dense = [], [], {}
    n_dense = 0
    pending = sorted(dense_at) if dense_at is not None else []
    while s.status == "running":
        msg = s.step()
        assert s.status != "failed", msg
        ts.append(s.t)
        xs.append(s.y.copy())
        if pending:
            sol = s.dense_output()
            n_dense += 1
            while pending and pending[0] <= s.t:
                tq = pending.pop(0)
                dense[tq] = sol(tq)
    # nfev of scipy's solver: 1 (f0) + 1 (initial step) + 12 per attempt + 3 per dense output
    attempts, rest = divmod(s.nfev - 2 - 3 * n_dense, 12)
    assert rest == 0
    return np.array(ts), np.array(xs), s.nfev - 3 * n_dense, attempts - len(ts), dense


# ---------------------------------------------------------------- build

def test_compiles_cleanly_as_c99_pedantic(tmp_path):
    """dop853.c is plain C99 with no warning under -Wall -Wextra -pedantic."""
    res = subprocess.run([_cc(), *CFLAGS, "-c", str(SRC / "dop853.c"), "-o", str(tmp_path / "d.o")],
                         capture_output=True, text=True)
    assert res.returncode == 0 and res.stderr.strip() == "", res.stderr


def test_no_python_header_and_only_libc_libm():
    src = (SRC / "dop853.c").read_text() + (SRC / "dop853.h").read_text()
    includes = sorted(set(line.split()[1] for line in src.splitlines() if line.startswith("#include")))
    assert includes == ['"dop853.h"', "<float.h>", "<math.h>", "<stdarg.h>", "<stddef.h>",
                        "<stdio.h>", "<stdlib.h>", "<string.h>"]


def test_status_strings_are_distinct_and_scipy_worded(lib):
    codes = [OK, EVENT, STOPPED, ERR_RHS, ERR_EVENT_FN, ERR_STEP_TOO_SMALL, ERR_MAX_STEPS, ERR_BAD_INPUT, -6]
    texts = [lib.fc_dop853_status_string(c).decode() for c in codes]
    assert len(set(texts)) == len(texts)
    assert texts[0] == "The solver successfully reached the end of the integration interval."
    assert texts[5] == ivp_rk.OdeSolver.TOO_SMALL_STEP
    assert lib.fc_dop853_status_string(99).decode() == "Unknown status."


# ---------------------------------------------------------------- agreement with scipy

SCIPY_TOLS = [(1e-6, 1e-9), (1e-9, 1e-12), (1e-12, 1e-14)]


@pytest.mark.parametrize("tol", SCIPY_TOLS, ids=lambda t: f"rtol{t[0]:g}")
@pytest.mark.parametrize("pid", list(PROBLEMS_SCIPY))
def test_bitwise_equal_to_scipy_dop853_with_ordered_sums(lib, ordered_scipy, pid, tol):
    """Same accepted steps, rejections, evaluations, step times and states, bit for bit,
    as scipy's DOP853 (controller, clipping, initial step unchanged) when only its dot
    products are summed in the C order."""
    rhs, ctx, f, x0, t_end = PROBLEMS_SCIPY[pid]
    rtol, atol = tol
    d = Dop(lib, rhs, x0, rtol=rtol, atol=atol, ctx=ctx)
    rec = d.record()
    assert d.advance(t_end) == OK
    tc, xc = recorded(rec)
    tp, xp, nfev, rejected, _ = scipy_steps(ordered_scipy, f, x0, t_end, rtol, atol)
    assert d.counters == (nfev, len(tp), rejected)
    assert np.array_equal(tc, tp)
    assert np.array_equal(xc, xp)
    assert d.t == t_end


@pytest.mark.parametrize("tol", [(1e-6, 1e-9), (1e-8, 1e-10), (1e-10, 1e-10)], ids=lambda t: f"rtol{t[0]:g}")
@pytest.mark.parametrize("pid", ["oscillator", "kepler"])
def test_agrees_with_scipy_dop853(lib, pid, tol):
    """Unmodified scipy: same step count, rejections and evaluations; solution at the end
    to 1e-13 relative; step times to 1e-5 relative (the round-off of the error estimate,
    ~eps / rtol per step, depends on the BLAS summation order; observed <= 1e-6 here).
    The starts are off the zero crossings: at a zero of a component with a tiny atol the
    first error estimate is pure round-off (the true local error of the tiny first step is
    ~1e-29) and the step times drift apart by up to 1e-2, with the same step count; the
    ordered-sum comparison above covers those starts bit for bit."""
    rhs, ctx, f, x0, t_end = PROBLEMS_SCIPY[pid]
    rtol, atol = tol
    d = Dop(lib, rhs, x0, rtol=rtol, atol=atol, ctx=ctx)
    rec = d.record()
    assert d.advance(t_end) == OK
    tc, xc = recorded(rec)
    tp, xp, nfev, rejected, _ = scipy_steps(DOP853, f, x0, t_end, rtol, atol)
    assert d.counters == (nfev, len(tp), rejected)
    peak = np.max(np.abs(xp))
    assert np.max(np.abs(xc[-1] - xp[-1])) <= 1e-13 * peak
    assert np.max(np.abs(tc - tp) / tp) <= 1e-5
    sol = solve_ivp(f, (0.0, t_end), x0, method="DOP853", rtol=rtol, atol=atol)
    assert sol.status == 0 and sol.t.size - 1 == len(tc)
    assert np.max(np.abs(sol.y[:, -1] - d.x)) <= 1e-13 * peak



# ---------------------------------------------------------------- convergence on closed forms

def fitted_slope(x, y) -> float:
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def run_closed_form(lib, pid, rtol, atol, fixed_h=None):
    """(C integrator after the run, max error over the accepted steps vs the closed form)."""
    if pid == "oscillator":
        x0, t_end, exact = osc_exact(0.0), 20.0, osc_exact
        d = Dop(lib, "tp_oscillator", x0, rtol=rtol, atol=atol, ctx=W)
    else:
        x0, t_end = kepler_state(0.0), T_KEP
        exact = lambda t: kepler_exact(t, 0.0)   # noqa: E731
        d = Dop(lib, "tp_kepler", x0, rtol=rtol, atol=atol, ctx=MU)
    if fixed_h is not None:
        assert d.set_fixed_step(fixed_h) == OK
    rec = d.record()
    assert d.advance(t_end) == OK, d.message
    ts, xs = recorded(rec)
    assert ts[-1] == t_end
    err = max(float(np.max(np.abs(x - exact(t)))) for t, x in zip(ts, xs))
    return d, err


@pytest.mark.parametrize("pid", ["oscillator", "kepler"])
def test_error_and_steps_scale_with_tolerance(lib, pid):
    """Adaptive DOP853 keeps the local error of its 8th-order solution ~ tol^(9/8) on
    steps h ~ tol^(1/8): the global error falls like tol^1 and the step count grows like
    tol^(-1/8) (Kepler: e = 0.5, one period; oscillator: 20 s, w = 2 rad/s)."""
    tols = 10.0 ** -np.arange(6, 14)
    runs = [run_closed_form(lib, pid, tol, tol) for tol in tols]
    errs = [e for _, e in runs]
    steps = [d.counters[1] for d, _ in runs]
    assert all(e < 200 * tol for e, tol in zip(errs, tols))
    assert 0.75 <= fitted_slope(tols, errs) <= 1.2       # observed 1.00 and 0.82
    assert -0.15 <= fitted_slope(tols, steps) <= -0.095   # observed -0.123 and -0.107 (start-up steps)


@pytest.mark.parametrize("pid, counts, band", [
    ("oscillator", [10, 14, 20, 28, 40, 56], (7.5, 9.0)),
    ("kepler", [90, 128, 181, 256], (7.0, 9.0)),    # e = 0.5 on uniform steps: asymptotic late
])
def test_fixed_step_global_error_is_order_8(lib, pid, counts, band):
    t_end = 20.0 if pid == "oscillator" else T_KEP
    errs = []
    for N in counts:
        d, err = run_closed_form(lib, pid, 1e-6, 1e-6, fixed_h=t_end / N)
        assert d.counters[1:] == (N, 0)          # exactly N steps, never rejected
        assert d.counters[0] == 1 + 12 * N       # f0, 12 per step, no initial-step selection
        errs.append(err)
    assert band[0] <= fitted_slope(t_end / np.array(counts), errs) <= band[1]


def test_dense_output_is_order_7(lib):
    """Between the steps of a fixed-step run of the oscillator, the interpolant departs
    from the exact solution through the step's start state by O(h^8) (a 7th-order
    continuous extension); the rotation exp(A tau) gives that local solution exactly."""
    fr = np.array([0.1, 0.25, 0.5, 0.75, 0.9])
    counts = np.array([8, 11, 16, 23, 32, 45])
    t_end, errs = 4.0, []
    for N in counts:
        h = t_end / N
        d = Dop(lib, "tp_oscillator", osc_exact(0.0), rtol=1e-6, atol=1e-6, ctx=W)
        assert d.set_fixed_step(h) == OK
        rec = d.record()
        ts = ((np.arange(N)[:, None] + fr[None, :]) * h).ravel()
        sm = make_samples(ts, 2)
        assert d.advance(t_end, sm) == OK and sm.next == ts.size
        X = sampled(sm, 2)
        tt, xx = recorded(rec)
        starts_t, starts_x = np.r_[0.0, tt[:-1]], np.vstack([osc_exact(0.0), xx[:-1]])
        worst = 0.0
        for k, tq in enumerate(ts):
            j = k // fr.size
            tau = tq - starts_t[j]
            c, s_ = math.cos(W * tau), math.sin(W * tau)
            local = np.array([[c, s_ / W], [-W * s_, c]]) @ starts_x[j]
            worst = max(worst, float(np.max(np.abs(X[k] - local))))
        errs.append(worst)
    assert 7.5 <= fitted_slope(t_end / counts, errs) <= 8.5


def test_dense_output_accuracy_in_an_adaptive_run(lib):
    """Samples between the steps of an adaptive run are as accurate as the steps."""
    ts = np.linspace(0.0, 20.0, 1001)
    for tol in (1e-7, 1e-10):
        d = Dop(lib, "tp_oscillator", osc_exact(0.0), rtol=tol, atol=tol, ctx=W)
        sm = make_samples(ts, 2)
        assert d.advance(20.0, sm) == OK
        err = np.max(np.abs(sampled(sm, 2) - np.array([osc_exact(t) for t in ts])))
        assert err < 100 * tol


@pytest.mark.parametrize("pid", ["oscillator", "kepler-periapsis"])
def test_dense_output_bitwise_equal_to_scipy_with_ordered_sums(lib, ordered_scipy, pid):
    rhs, ctx, f, x0, t_end = PROBLEMS_SCIPY[pid]
    ts = np.linspace(0.0, t_end, 97)[1:-1]
    d = Dop(lib, rhs, x0, rtol=1e-9, atol=1e-12, ctx=ctx)
    sm = make_samples(ts, len(x0))
    assert d.advance(t_end, sm) == OK
    _, _, _, _, dense = scipy_steps(ordered_scipy, f, x0, t_end, 1e-9, 1e-12, dense_at=ts)
    assert np.array_equal(sampled(sm, len(x0)), np.array([dense[t] for t in ts]))


# ---------------------------------------------------------------- continuation, state, reset

def one_shot(lib, rhs, x0, t_end, ctx=None, rtol=1e-9, atol=1e-12):
    """(integrator, step times, states, rejections within each step) of one advance."""
    d = Dop(lib, rhs, x0, rtol=rtol, atol=atol, ctx=ctx)
    rec = d.record()
    assert d.advance(t_end) == OK
    return d, *recorded(rec), recorded_rejections(rec)


@pytest.mark.parametrize("rhs, ctx, x0, t_end", [
    ("tp_kepler", MU, kepler_state(0.0), T_KEP),
    ("tp_forced", None, [1.0, 0.0], 12.0),
], ids=["kepler", "forced-oscillator"])
def test_advance_in_pieces_at_step_ends_is_bitwise_one_advance(lib, rhs, ctx, x0, t_end):
    """Pieces ending where the single run has the end of a step taken at the first attempt
    (no rejected attempt overshot it) are not clipped, so the step size carries over and
    the pieces reproduce the single run bit for bit."""
    d1, t1, x1, rej = one_shot(lib, rhs, x0, t_end, ctx)
    clean = [k for k in range(1, len(t1) - 1) if rej[k] == 0]
    ends = [t1[clean[len(clean) // 3]], t1[clean[2 * len(clean) // 3]], t_end]
    d2 = Dop(lib, rhs, x0, rtol=1e-9, atol=1e-12, ctx=ctx)
    rec = d2.record()
    for te in ends:
        assert d2.advance(te) == OK and d2.t == te
    t2, x2 = recorded(rec)
    assert np.array_equal(t1, t2) and np.array_equal(x1, x2)
    assert d2.counters == d1.counters and d2.h == d1.h


def test_piece_ending_inside_a_step_carries_scipys_step_size(lib, ordered_scipy):
    """An end inside a step clips that step, and the next piece starts with scipy's
    proposal after the clipped step, the h_abs of scipy's solver at t_bound."""
    x0, t_mid = kepler_state(0.0), 0.5 * T_KEP + 0.0123
    d = Dop(lib, "tp_kepler", x0, rtol=1e-9, atol=1e-12, ctx=MU)
    assert d.advance(t_mid) == OK
    s = ordered_scipy(kepler_py, 0.0, arr(x0), t_mid, rtol=1e-9, atol=1e-12)
    while s.status == "running":
        s.step()
    assert d.h == s.h_abs and np.array_equal(d.x, s.y)
    rec = d.record()
    assert d.advance(T_KEP) == OK
    t2, _ = recorded(rec)
    assert recorded_rejections(rec)[0] == 0 and t2[0] == t_mid + s.h_abs


def test_keep_unclipped_h_restores_the_step_after_a_tiny_piece(lib):
    """A piece that ends 1e-6 of a step after a step end: scipy's rule leaves a step of
    ~10 x the clipped sliver; keep_unclipped_h carries the proposal in force before."""
    _, t1, _, _ = one_shot(lib, "tp_kepler", kepler_state(0.0), T_KEP, MU)
    k = len(t1) // 2
    probe = Dop(lib, "tp_kepler", kepler_state(0.0), rtol=1e-9, atol=1e-12, ctx=MU)
    assert probe.advance(t1[k]) == OK
    h_before = probe.h
    t_end = t1[k] + 1e-6 * h_before
    for keep, check in [(0, lambda h: h < 1e-4 * h_before), (1, lambda h: h == h_before)]:
        d = Dop(lib, "tp_kepler", kepler_state(0.0), rtol=1e-9, atol=1e-12, ctx=MU)
        lib.fc_dop853_set_keep_unclipped_h(d.ptr, keep)
        assert d.advance(t_end) == OK and d.t == t_end
        assert check(d.h), (keep, d.h, h_before)


def test_snapshot_restore_reproduces_the_continuation_bitwise(lib):
    """FMU get/set state: the snapshot holds t, h, x and f(t, x); a time-dependent rhs
    (forced oscillator) shows that f is restored, not recomputed at another time."""
    d = Dop(lib, "tp_forced", [1.0, 0.0], rtol=1e-10, atol=1e-12)
    assert d.advance(3.3) == OK
    snap = d.snapshot()
    assert snap.size == 5 + 2 * 2 and snap[0] == 3.3
    n0 = d.counters
    assert d.advance(7.7) == OK
    x_a, n_a = d.x, d.counters
    assert d.restore(snap) == OK and d.t == 3.3
    assert d.advance(7.7) == OK
    assert np.array_equal(d.x, x_a)
    assert d.counters[1] - n_a[1] == n_a[1] - n0[1]    # the same number of steps again


def test_reset_after_a_velocity_jump_starts_like_a_fresh_scipy_run(lib, ordered_scipy):
    """A deployment breakpoint: at t_b the velocity jumps; reset(keep_h = 0) selects a new
    initial step, exactly as scipy's solve_ivp restarted from (t_b, x_jumped)."""
    t_b, t_end = 1.3, 4.0
    d = Dop(lib, "tp_oscillator", osc_exact(0.0), rtol=1e-9, atol=1e-12, ctx=W)
    assert d.advance(t_b) == OK
    xj = d.x + np.array([0.0, 0.5])
    assert d.reset(t_b, xj, keep_h=False) == OK and d.h == 0.0
    rec = d.record()
    assert d.advance(t_end) == OK
    tc, xc = recorded(rec)

    s = ordered_scipy(osc_py, t_b, xj, t_end, rtol=1e-9, atol=1e-12)
    ts, xs = [], []
    while s.status == "running":
        s.step()
        ts.append(s.t)
        xs.append(s.y.copy())
    assert np.array_equal(tc, ts) and np.array_equal(xc, np.array(xs))
    # and against the closed form through the jumped state
    c, s_ = math.cos(W * (t_end - t_b)), math.sin(W * (t_end - t_b))
    exact = np.array([[c, s_ / W], [-W * s_, c]]) @ xj
    assert np.max(np.abs(d.x - exact)) < 1e-8


def test_reset_keep_h_continues_with_the_last_step_size(lib):
    d = Dop(lib, "tp_oscillator", osc_exact(0.0), rtol=1e-9, atol=1e-12, ctx=W)
    assert d.advance(1.0) == OK
    h = d.h
    assert d.reset(1.0, d.x, keep_h=True) == OK and d.h == h
    rec = d.record(cap=1)
    assert d.advance(5.0) == STOPPED      # the recorder stops after one step
    t2, _ = recorded(rec)
    assert t2[0] == 1.0 + h


def test_backward_integration(lib):
    d = Dop(lib, "tp_oscillator", osc_exact(0.0), rtol=1e-10, atol=1e-12, ctx=W)
    sm = make_samples([-0.5, -1.25, -3.0], 2)
    assert d.advance(-3.0, sm) == OK and d.t == -3.0
    assert np.max(np.abs(sampled(sm, 2) - np.array([osc_exact(t) for t in (-0.5, -1.25, -3.0)]))) < 1e-8


# ---------------------------------------------------------------- events

@pytest.mark.parametrize("direction, t_event, x_dot_sign", [
    (-1, math.pi / 3, -1),        # cos t falls through 0.5 at pi/3
    (+1, 5 * math.pi / 3, +1),    # and rises through it at 5 pi/3
    (0, math.pi / 3, -1),
])
def test_event_locates_the_threshold_crossing(lib, direction, t_event, x_dot_sign):
    """Oscillator x = cos t (w = 1): the terminal event g = x - 0.5 stops the integration at
    the crossing time to 1e-10, with the state there."""
    d = Dop(lib, "tp_oscillator", [1.0, 0.0], rtol=1e-12, atol=1e-12, ctx=1.0)
    assert d.set_event("tp_level", 0.5, direction) == OK
    assert d.advance(10.0) == EVENT
    assert abs(d.t - t_event) < 1e-10
    assert lib.fc_dop853_get_event_t(d.ptr) == d.t
    assert abs(d.x[0] - 0.5) < 1e-10 and np.sign(d.x[1]) == x_dot_sign
    assert d.message == f"A termination event occurred at t = {d.t:.17g}." 


def test_event_resumes_without_firing_again(lib):
    """After the event at pi/3 the next advance finds the next falling crossing, 7 pi/3,
    and samples after an event are left for the next call."""
    d = Dop(lib, "tp_oscillator", [1.0, 0.0], rtol=1e-12, atol=1e-12, ctx=1.0)
    assert d.set_event("tp_level", 0.5, -1) == OK
    sm = make_samples([0.5, 1.0, 1.1, 2.0, 9.0], 2)
    assert d.advance(10.0, sm) == EVENT and sm.next == 2          # 0.5 and 1.0 < pi/3
    assert d.advance(10.0, sm) == EVENT and abs(d.t - 7 * math.pi / 3) < 1e-10 and sm.next == 4
    assert d.advance(10.0, sm) == OK and d.t == 10.0 and sm.next == 5
    X = sampled(sm, 2)
    assert np.max(np.abs(X[:, 0] - np.cos([0.5, 1.0, 1.1, 2.0, 9.0]))) < 1e-10


def test_event_function_failure_is_a_status(lib):
    d = Dop(lib, "tp_oscillator", [1.0, 0.0], rtol=1e-9, atol=1e-12, ctx=1.0)
    assert d.set_event("tp_event_fail", 0.0, 0) == OK
    assert d.advance(1.0) == ERR_EVENT_FN
    assert "event function returned 5 at t = 0" in d.message


# ---------------------------------------------------------------- failures are data

def test_rhs_failure_aborts_with_a_status_and_keeps_the_last_step(lib):
    d = Dop(lib, "tp_failing", [1.0, 0.0], rtol=1e-9, atol=1e-12, ctx=1.5)
    assert d.advance(5.0) == ERR_RHS
    prefix = "the right-hand side returned 7 at t = "
    assert d.message.startswith(prefix) and float(d.message[len(prefix):]) > 1.5   # a stage time
    assert 0 < d.t <= 1.5
    assert np.max(np.abs(d.x - np.array([math.cos(d.t), -math.sin(d.t)]))) < 1e-8


def test_finite_time_blow_up_fails_like_scipy(lib):
    """x' = x^2, x(0) = 1 blows up at t = 1: the step size underflows; scipy fails with the
    same message at the same time after the same number of steps."""
    d = Dop(lib, "tp_blowup", [1.0], rtol=1e-9, atol=1e-12)
    assert d.advance(2.0) == ERR_STEP_TOO_SMALL
    assert d.message.startswith("Required step size is less than spacing between numbers.")
    sol = solve_ivp(lambda t, x: x * x, (0.0, 2.0), [1.0], method="DOP853", rtol=1e-9, atol=1e-12)
    assert sol.status == -1 and sol.message == lib.fc_dop853_status_string(ERR_STEP_TOO_SMALL).decode()
    assert abs(d.t - 1.0) < 1e-9 and d.t == pytest.approx(sol.t[-1], rel=1e-12)
    assert d.counters[0] == sol.nfev and d.counters[1] == sol.t.size - 1


def test_nan_derivative_shrinks_the_step_until_it_underflows(lib):
    """A NaN error estimate rejects the step (scipy's rule), down to the minimum step."""
    d = Dop(lib, "tp_nan_after", [1.0, 0.0], rtol=1e-9, atol=1e-12, ctx=1.0)
    assert d.advance(2.0) == ERR_STEP_TOO_SMALL
    assert 1.0 - 1e-12 < d.t <= 1.0 and np.all(np.isfinite(d.x))


def test_max_steps_stops_and_the_run_continues_bitwise(lib):
    d1, t1, x1, rej = one_shot(lib, "tp_oscillator", osc_exact(0.0), 20.0, W)
    assert rej.sum() == 0
    d = Dop(lib, "tp_oscillator", osc_exact(0.0), rtol=1e-9, atol=1e-12, ctx=W)
    assert d.set_limits(max_steps=5) == OK
    assert d.advance(20.0) == ERR_MAX_STEPS
    assert "max_steps = 5 step attempts reached" in d.message
    assert d.counters[1] + d.counters[2] == 5 and d.t == t1[4]
    assert d.set_limits(max_steps=0) == OK
    assert d.advance(20.0) == OK
    assert np.array_equal(d.x, x1[-1]) and d.counters == d1.counters


def test_h_min_guard(lib):
    d = Dop(lib, "tp_blowup", [1.0], rtol=1e-9, atol=1e-12)
    assert d.set_limits(h_min=1e-6) == OK
    assert d.advance(2.0) == ERR_STEP_TOO_SMALL
    assert "below the minimum 1e-06" in d.message and d.t < 1.0


def test_h_max_bounds_every_step(lib):
    d = Dop(lib, "tp_oscillator", osc_exact(0.0), rtol=1e-6, atol=1e-9, ctx=W)
    assert d.set_limits(h_max=0.05) == OK
    rec = d.record()
    assert d.advance(3.0) == OK
    t, _ = recorded(rec)
    assert np.max(np.diff(np.r_[0.0, t])) <= 0.05 * (1 + 1e-12) and t.size >= 60   # t + h rounds


# ---------------------------------------------------------------- samples

def test_samples_at_start_and_step_ends_are_the_states(lib):
    _, t1, x1, _ = one_shot(lib, "tp_kepler", kepler_state(0.0), T_KEP, MU)
    times = np.r_[0.0, t1[3], t1[10]]
    d = Dop(lib, "tp_kepler", kepler_state(0.0), rtol=1e-9, atol=1e-12, ctx=MU)
    sm = make_samples(times, 4)
    assert d.advance(T_KEP, sm) == OK and sm.next == 3
    X = sampled(sm, 4)
    assert np.array_equal(X[0], kepler_state(0.0))
    assert np.array_equal(X[1], x1[3]) and np.array_equal(X[2], x1[10])


def test_samples_split_over_calls_are_produced_once_each(lib):
    times = np.linspace(0.0, 6.0, 61)
    d = Dop(lib, "tp_oscillator", osc_exact(0.0), rtol=1e-10, atol=1e-12, ctx=W)
    sm = make_samples(times, 2)
    for te, nxt in [(1.0, 11), (1.05, 11), (3.0, 31), (6.0, 61)]:
        assert d.advance(te, sm) == OK and sm.next == nxt
    assert np.max(np.abs(sampled(sm, 2) - np.array([osc_exact(t) for t in times]))) < 1e-9


def test_dense_query_of_the_last_step(lib, ordered_scipy):
    d = Dop(lib, "tp_kepler", kepler_state(0.0), rtol=1e-9, atol=1e-12, ctx=MU)
    rc, _ = d.dense(0.0)
    assert rc == ERR_BAD_INPUT and "no accepted step" in d.message
    d.record(cap=3)
    assert d.advance(T_KEP) == STOPPED          # three steps
    s = ordered_scipy(kepler_py, 0.0, arr(kepler_state(0.0)), T_KEP, rtol=1e-9, atol=1e-12)
    for _ in range(3):
        s.step()
    sol = s.dense_output()
    for tq in np.linspace(s.t_old, s.t, 5):
        rc, x = d.dense(tq)
        assert rc == OK and np.array_equal(x, sol(tq))
    assert d.counters[0] == 2 + 12 * 3 + 3        # the extra stages once, on first use


def test_sample_callback_can_stop(lib):
    d = Dop(lib, "tp_oscillator", osc_exact(0.0), rtol=1e-9, atol=1e-12, ctx=W)
    sm = make_samples(np.linspace(0.0, 5.0, 11), 2)
    stop_at = C.c_size_t(4)
    sm.fn = fn_ptr(lib, "tp_stop_at_sample")
    sm.ctx = C.addressof(stop_at)
    assert d.advance(5.0, sm) == STOPPED
    assert sm.next == 5 and "sample callback returned 3 at t = 2" in d.message
    assert 2.0 <= d.t < 5.0
    sm.fn = None
    assert d.advance(5.0, sm) == OK and sm.next == 11


# ---------------------------------------------------------------- bad input

def _init(lib, **kw):
    args = dict(rhs="tp_oscillator", x0=[1.0, 0.0], rtol=1e-9, atol=1e-12, ctx=W, t0=0.0)
    args.update(kw)
    d = Dop(lib, args.pop("rhs"), args.pop("x0"), init=False, **args)
    return d.rc_init, d


def _after_init(call):
    def case(lib):
        rc, d = _init(lib)
        assert rc == OK
        return call(d), d
    return case


BAD_INPUT = [
    ("rtol-below-100-eps", lambda lib: _init(lib, rtol=1e-20), "rtol = 1e-20 must be finite and >= 100 eps"),
    ("rtol-nan", lambda lib: _init(lib, rtol=math.nan), "rtol = nan must be finite"),
    ("atol-negative", lambda lib: _init(lib, atol=[1e-9, -1.0]), "atol[1] = -1 must be finite and >= 0"),
    ("atol-wrong-length", lambda lib: _init(lib, atol=[1e-9] * 3), "atol must have 1 or n = 2 entries, got 3"),
    ("x0-nan", lambda lib: _init(lib, x0=[1.0, math.nan]), "fc_dop853_init: x[1] = nan is not finite"),
    ("t0-inf", lambda lib: _init(lib, t0=math.inf), "fc_dop853_init: t = inf is not finite"),
    ("no-states", lambda lib: _init(lib, x0=[], atol=[1e-9]), "n = 0 states"),
    ("t_end-nan", _after_init(lambda d: d.advance(math.nan)), "t_end = nan is not finite"),
    ("sample-behind", _after_init(lambda d: d.advance(1.0, make_samples([-0.5], 2))),
     "samples.times[0] = -0.5 is behind t = 0"),
    ("samples-not-monotone", _after_init(lambda d: d.advance(5.0, make_samples([3.0, 1.0], 2))),
     "samples.times[1] = 1 is behind t = "),
    ("event-direction", _after_init(lambda d: d.set_event("tp_level", 0.0, 2)), "direction = 2 must be -1, 0 or +1"),
    ("h_max-zero", _after_init(lambda d: d.set_limits(h_max=0.0)), "h_max = 0 must be > 0"),
    ("h_min-above-h_max", _after_init(lambda d: d.set_limits(h_max=1.0, h_min=2.0)), "h_min = 2 must be finite"),
    ("max_steps-negative", _after_init(lambda d: d.set_limits(max_steps=-1)), "max_steps = -1 must be >= 0"),
    ("fixed-step-negative", _after_init(lambda d: d.set_fixed_step(-0.1)), "fixed_h = -0.1 must be finite and >= 0"),
    ("step-nan", _after_init(lambda d: d.lib.fc_dop853_set_step(d.ptr, math.nan)), "h = nan must be finite"),
    ("reset-nan-state", _after_init(lambda d: d.reset(0.0, [math.nan, 0.0], True)),
     "fc_dop853_reset: x[0] = nan is not finite"),
    ("restore-other-size", _after_init(lambda d: d.restore(np.r_[0.0, 0.0, 0.0, 0.0, 3.0, np.zeros(6)])),
     "snapshot of n = 3 states, integrator has n = 2"),
]


@pytest.mark.parametrize("call, fragment", [c[1:] for c in BAD_INPUT], ids=[c[0] for c in BAD_INPUT])
def test_bad_input_is_a_status_with_a_message(lib, call, fragment):
    rc, d = call(lib)
    assert rc == ERR_BAD_INPUT
    assert fragment in d.message, d.message
