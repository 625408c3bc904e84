"""Optional compiled kernel for the deploying points (numba).

The deploying members' points need per-point length-dependent kinematics
(docs/model.md eqs. 9-11) whose vectorized numpy form costs ~40 small numpy
calls; compiled loops do the same arithmetic in a few microseconds.  Used
when numba is importable and ``FLEXFMU_NUMBA`` is not ``0``; the numpy path
(:func:`flexfmu.dynamics.fast._add_deploying`) stays the fallback, so the FMUs
run in an environment with only numpy and scipy.  ``tests/test_fast_kernel.py``
keeps both equal to round-off.
"""
from __future__ import annotations

import functools
import os

try:  # pragma: no cover - depends on the environment
    if os.environ.get("FLEXFMU_NUMBA", "1") == "0":
        raise ImportError("disabled by FLEXFMU_NUMBA=0")
    import numba
    import numpy as np

    AVAILABLE = True
except ImportError:  # pragma: no cover
    AVAILABLE = False


@functools.lru_cache(maxsize=None)        # asked twice per compiled function
def _fmu_cache_dir(py_file: str):
    """Where compiled kernels of an FMU's embedded flexfmu copy are cached: a user
    cache directory named by the content of the package (``flexfmu_manifest.json``
    beside it), not by the extraction directory.  None outside an FMU."""
    import hashlib

    pkg = os.path.dirname(os.path.dirname(os.path.abspath(py_file)))        # .../resources/flexfmu
    manifest = os.path.join(os.path.dirname(pkg), "flexfmu_manifest.json")
    if not os.path.isfile(manifest):
        return None
    with open(manifest, "rb") as f:
        digest = hashlib.sha256(f.read()).hexdigest()[:20]
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "flexfmu", "numba", digest)


def _install_fmu_cache_locator() -> None:
    """numba caches next to the source by default; an FMU is extracted into a new
    directory by every importer run, so its kernels would be compiled again (~10 s)
    each time.  This locator keys the cache by content instead.  numba's source
    stamp is already a content hash, so a stale entry is never used.  Any failure
    leaves numba's own locators in charge."""
    try:
        from numba.core import caching

        class FMUCacheLocator(caching.InTreeCacheLocator):
            def __init__(self, py_func, py_file):
                super().__init__(py_func, py_file)
                self._cache_path = _fmu_cache_dir(py_file)

            @classmethod
            def from_function(cls, py_func, py_file):
                if not os.path.exists(py_file) or _fmu_cache_dir(py_file) is None:
                    return None
                return super().from_function(py_func, py_file)

        impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl     # private; renamed in numba 0.6x
        classes = impl._locator_classes
        if not any(c.__name__ == "FMUCacheLocator" for c in classes):
            classes.insert(0, FMUCacheLocator)
    except Exception:  # noqa: BLE001 - private numba API: fall back to its own caching
        pass


if AVAILABLE:
    if _fmu_cache_dir(__file__) is not None:
        _install_fmu_cache_locator()

    @numba.njit(cache=True)
    def _zero_sums(n):
        """Zeroed accumulators (S, P, Se, Te, Sp, Twp, Mpp, Rp) of fast._group_sums."""
        return (np.zeros(3), np.zeros((3, 3)), np.zeros(3), np.zeros((3, 3)), np.zeros((3, n)),
                np.zeros((3, 3 * n)), np.zeros((n, n)), np.zeros(n))

    @numba.njit(cache=True)
    def _accumulate(mj, rho, v, b, Psi, loc, WW, Wm2, Gm, has_grav, e, f, S, P, Se, Te, Sp, Twp, Mpp, Rp):
        """Add one point (mass mj, rho, v, b, partial velocities Psi on the
        global coordinates ``loc``, -1 = none) to the sums of fast._group_sums."""
        n = Rp.shape[0]
        kk = loc.shape[0]
        for c in range(3):
            e[c] = b[c] + rho[0] * WW[0, c] + rho[1] * WW[1, c] + rho[2] * WW[2, c] \
                + v[0] * Wm2[0, c] + v[1] * Wm2[1, c] + v[2] * Wm2[2, c]
            f[c] = e[c]
            if has_grav:
                f[c] -= rho[0] * Gm[0, c] + rho[1] * Gm[1, c] + rho[2] * Gm[2, c]
        for a in range(3):
            S[a] += mj * rho[a]
            Se[a] += mj * e[a]
            for c in range(3):
                P[a, c] += mj * rho[a] * rho[c]
                Te[a, c] += mj * rho[a] * e[c]
            for c in range(kk):
                gc = loc[c]
                if gc < 0:
                    continue
                mps = mj * Psi[a, c]
                Sp[a, gc] += mps
                Rp[gc] += mps * f[a]
                for bb in range(3):
                    Twp[bb, a * n + gc] += rho[bb] * mps
                for d in range(kk):
                    gd = loc[d]
                    if gd >= 0:
                        Mpp[gc, gd] += mps * Psi[a, d]

    @numba.njit(cache=True)
    def deploy_sums(idx, xi, mw, rho0, e1, Phi, dPhi, ddPhi, G, dG, ddG, has_G, l, ld, ldd, p, pd,
                    WW, Wm2, Gm, has_grav):
        """Sums over the deploying points (same outputs as fast._group_sums)."""
        N = xi.shape[0]
        n = p.shape[0]
        S, P, Se, Te, Sp, Twp, Mpp, Rp = _zero_sums(n)
        Psi = np.zeros((3, n))
        rho = np.zeros(3)
        v = np.zeros(3)
        b = np.zeros(3)
        e = np.zeros(3)
        f = np.zeros(3)
        Gp = np.zeros(n)
        ident = np.arange(n)
        for j in range(N):
            k = idx[j]
            lp = l[k]
            ldp = ld[k]
            lddp = ldd[k]
            inv = 1.0 / lp
            om = 1.0 - xi[j]
            xid = ldp * om * inv
            Dxid = (lddp - 2.0 * ldp * ldp * inv) * om * inv
            cr = xi[j] * lp
            cv = ldp
            cb = lddp
            if has_G:
                h = 0.0
                pGpd = 0.0
                pdGpd = 0.0
                hx = 0.0
                pdGpdx = 0.0
                hxx = 0.0
                for a in range(n):
                    ga = 0.0
                    for c in range(n):
                        ga += G[j, a, c] * p[c]
                        pdGpd += G[j, a, c] * pd[a] * pd[c]
                        hx += dG[j, a, c] * p[a] * p[c]
                        pdGpdx += dG[j, a, c] * p[a] * pd[c]
                        hxx += ddG[j, a, c] * p[a] * p[c]
                    Gp[a] = ga
                    h += ga * p[a]
                    pGpd += ga * pd[a]
                h *= -0.5
                hx *= -0.5
                hxx *= -0.5
                Dh = xid * hx - pGpd
                DDh = -pdGpd - 2.0 * xid * pdGpdx + Dxid * hx + xid * xid * hxx
                inv2 = inv * inv
                cr += h * inv
                cv += Dh * inv - h * ldp * inv2
                cb += DDh * inv - 2.0 * Dh * ldp * inv2 - h * lddp * inv2 + 2.0 * h * ldp * ldp * inv2 * inv
            m = mw[j] * lp
            for a in range(3):
                Pp = 0.0
                Ppd = 0.0
                dPp = 0.0
                dPpd = 0.0
                ddPp = 0.0
                for c in range(n):
                    Pp += Phi[j, a, c] * p[c]
                    Ppd += Phi[j, a, c] * pd[c]
                    dPp += dPhi[j, a, c] * p[c]
                    dPpd += dPhi[j, a, c] * pd[c]
                    ddPp += ddPhi[j, a, c] * p[c]
                    if has_G:
                        Psi[a, c] = Phi[j, a, c] - inv * e1[j, a] * Gp[c]
                    else:
                        Psi[a, c] = Phi[j, a, c]
                rho[a] = rho0[j, a] + Pp + cr * e1[j, a]
                v[a] = Ppd + xid * dPp + cv * e1[j, a]
                b[a] = 2.0 * xid * dPpd + Dxid * dPp + xid * xid * ddPp + cb * e1[j, a]
            _accumulate(m, rho, v, b, Psi, ident, WW, Wm2, Gm, has_grav, e, f, S, P, Se, Te, Sp, Twp, Mpp, Rp)
        return S, P, Se, Te, Sp, Twp, Mpp, Rp


if AVAILABLE:

    @numba.njit(cache=True)
    def _cross(a, b):
        return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])

    @numba.njit(cache=True)
    def core(x, torque, Q, wheel_u, theta_dot, n2, gravity,
             S0, P0, Se0, Te0, Sp0, Twp0, Mpp0, Rp0, static_done,
             S_rigid, P_rigid, I_c, M, K0, D0,
             has_dep, idx, xi, mw, rho0, e1, Phi, dPhi, ddPhi, G, dG, ddG, has_G, l, ld, ldd,
             mu, L, stow_c, stow_P, dm_e1, dm_root, K_hat, D_hat,
             wheel_axes, wheel_J, torque_mode):
        """The whole right-hand side after the (numpy) fixed-geometry points: same
        arithmetic as fast.derivative, compiled.  Returns (x_dot, omega_dot)."""
        n = Q.shape[0]
        p = x[7:7 + n]
        pd = x[7 + n:7 + 2 * n]
        q0, q1, q2, q3 = x[0], x[1], x[2], x[3]
        s = 2.0 / (q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
        xO0 = 1.0 - s * (q2 * q2 + q3 * q3)
        xO1 = s * (q1 * q2 - q0 * q3)
        xO2 = s * (q1 * q3 + q0 * q2)
        oB = np.array([s * (q1 * q2 + q0 * q3), 1.0 - s * (q1 * q1 + q3 * q3), s * (q2 * q3 - q0 * q1)])
        wx, wy, wz = x[4], x[5], x[6]
        w = np.array([wx, wy, wz])
        WW = np.outer(w, w) - (wx * wx + wy * wy + wz * wz) * np.eye(3)
        Wm2 = np.array([[0.0, 2 * wz, -2 * wy], [-2 * wz, 0.0, 2 * wx], [2 * wy, -2 * wx, 0.0]])
        Gm = np.zeros((3, 3))
        if gravity:
            Gm = n2 * (3.0 * np.outer(oB, oB) - np.eye(3))
        S = S0 + S_rigid
        P = P0 + P_rigid
        Se = Se0 + WW @ S_rigid
        Te = Te0 + P_rigid @ WW
        Sp = Sp0.copy()
        Twp = Twp0.copy()
        Mpp = Mpp0.copy()
        Rp = Rp0.copy()
        K = K0.copy()
        D = D0.copy()
        if has_dep:
            dS, dP, dSe, dTe, dSp, dTwp, dMpp, dRp = deploy_sums(
                idx, xi, mw, rho0, e1, Phi, dPhi, ddPhi, G, dG, ddG, has_G, l, ld, ldd, p, pd, WW, Wm2, Gm, gravity)
            S += dS
            P += dP
            Se += dSe
            Te += dTe
            Sp += dSp
            Twp += dTwp
            Mpp += dMpp
            Rp += dRp
            for k in range(l.shape[0]):
                ms = mu[k] * (L[k] - l[k])
                F = mu[k] * ld[k] * ld[k] * dm_e1[k]
                S += ms * stow_c[k]
                P += ms * stow_P[k]
                Se += ms * (WW @ stow_c[k]) + F
                Te += ms * (stow_P[k] @ WW) + np.outer(dm_root[k], F)
                K += K_hat[k] / (l[k] * l[k] * l[k])
                D += D_hat[k] / l[k]
        r_c = S / M
        Pc = P - M * np.outer(r_c, r_c)
        J = (Pc[0, 0] + Pc[1, 1] + Pc[2, 2]) * np.eye(3) - Pc + I_c
        A1 = np.array([Te[1, 2] - Te[2, 1], Te[2, 0] - Te[0, 2], Te[0, 1] - Te[1, 0]])
        rhs = np.empty(3 + n)
        rw = torque - A1 + _cross(r_c, Se) - _cross(w, I_c @ w)
        rp = Q - K @ p - D @ pd - Rp + Sp.T @ (Se / M)
        if gravity:
            rw += 3.0 * n2 * _cross(oB, J @ oB)
            rp -= Sp.T @ (Gm @ r_c)
        Jw = J.copy()
        nw = wheel_J.shape[0]
        if nw > 0:
            Om = x[7 + 2 * n:]
            hw = np.zeros(3)
            for i in range(nw):
                hw += wheel_J[i] * Om[i] * wheel_axes[i]
                if torque_mode[i]:
                    rw -= wheel_u[i] * wheel_axes[i]
                    Jw -= wheel_J[i] * np.outer(wheel_axes[i], wheel_axes[i])
            rw -= _cross(w, hw)
        rhs[:3] = rw
        rhs[3:] = rp
        Mf = np.empty((3 + n, 3 + n))
        Mf[:3, :3] = Jw
        for c in range(n):
            col = np.array([Twp[1, 2 * n + c] - Twp[2, n + c], Twp[2, c] - Twp[0, 2 * n + c],
                            Twp[0, n + c] - Twp[1, c]]) - _cross(r_c, Sp[:, c])
            Mf[:3, 3 + c] = col
            Mf[3 + c, :3] = col
        Mf[3:, 3:] = Mpp - Sp.T @ Sp / M
        sol = np.linalg.solve(Mf, rhs)
        xdot = np.empty_like(x)
        bx, by, bz = wx - theta_dot * xO0, wy - theta_dot * xO1, wz - theta_dot * xO2
        xdot[0] = 0.5 * (-q1 * bx - q2 * by - q3 * bz)
        xdot[1] = 0.5 * (q0 * bx + q2 * bz - q3 * by)
        xdot[2] = 0.5 * (q0 * by + q3 * bx - q1 * bz)
        xdot[3] = 0.5 * (q0 * bz + q1 * by - q2 * bx)
        xdot[4:7] = sol[:3]
        xdot[7:7 + n] = pd
        xdot[7 + n:7 + 2 * n] = sol[3:]
        for i in range(nw):
            if torque_mode[i]:
                xdot[7 + 2 * n + i] = wheel_u[i] / wheel_J[i] - wheel_axes[i] @ sol[:3]
            else:
                xdot[7 + 2 * n + i] = 0.0
        return xdot, sol[:3]


if AVAILABLE:

    @numba.njit(cache=True)
    def static_sums(loc, m, rho0, Phi, H, has_H, p, pd, WW, Wm2, Gm, has_grav, n):
        """Sums over the fixed-geometry points, each with its local coordinates
        ``loc`` (N, k; -1 pads) and local shapes Phi (N, 3, k), H (N, 3, k, k)."""
        N = m.shape[0]
        kk = loc.shape[1]
        S, P, Se, Te, Sp, Twp, Mpp, Rp = _zero_sums(n)
        pl = np.zeros(kk)
        pdl = np.zeros(kk)
        Psi = np.zeros((3, kk))
        rho = np.zeros(3)
        v = np.zeros(3)
        b = np.zeros(3)
        e = np.zeros(3)
        f = np.zeros(3)
        for j in range(N):
            for a in range(kk):
                c = loc[j, a]
                if c >= 0:
                    pl[a] = p[c]
                    pdl[a] = pd[c]
                else:
                    pl[a] = 0.0
                    pdl[a] = 0.0
            for a in range(3):
                r = rho0[j, a]
                vv = 0.0
                bb = 0.0
                for c in range(kk):
                    ps = Phi[j, a, c]
                    if has_H:
                        hp = 0.0
                        hpd = 0.0
                        for d in range(kk):
                            hp += H[j, a, c, d] * pl[d]
                            hpd += H[j, a, c, d] * pdl[d]
                        r += (Phi[j, a, c] + 0.5 * hp) * pl[c]
                        bb += hpd * pdl[c]
                        ps += hp
                    else:
                        r += Phi[j, a, c] * pl[c]
                    Psi[a, c] = ps
                    vv += ps * pdl[c]
                rho[a] = r
                v[a] = vv
                b[a] = bb
            _accumulate(m[j], rho, v, b, Psi, loc[j], WW, Wm2, Gm, has_grav, e, f, S, P, Se, Te, Sp, Twp, Mpp, Rp)
        return S, P, Se, Te, Sp, Twp, Mpp, Rp
