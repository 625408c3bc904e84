"""Do Basilisk and flexfmu simulate the same hub + two hinged panels?  (step 1 of README.md)

    /tmp/venv/bin/python check_physics.py --bsk-python /tmp/venv-bsk/bin/python

Runs both codes tightly (flexfmu native DOP853 rtol 1e-12; Basilisk RKF78 relTol
1e-12, 0.1 s task) on five cases and prints, per case and code, the hinge
frequency of a fitted sinusoid, its relative difference from the code's own
closed form (below) and from the other code, and the largest difference of the
two codes' hinge-angle histories with the value the closed forms predict.

Closed forms (planar, free flight; closed_form adds the orbit's terms; hub
inertia I about the hinge-axis line through its CM, hub mass M, identical rods
of mass m and length L hinged at a from the hub CM, d = L/2, J_p = m L^2/12,
spring k):

* equal angles ("propeller", couples with the hub rotation): with the hub angle
  cyclic,  omega^2 = 2 k / (M_bb - M_tb^2 / M_tt),
      M_tt = I + 2 (J_p + m (a + d)^2),  M_tb = 2 (J_p + m d (a + d)),
      M_bb = 2 (J_p + m d^2);
* opposite angles ("flap", couples with the hub translation, the CM fixed):
      omega^2 = 2 k / (2 J_p + mu_r d^2),  mu_r = M 2m / (M + 2m).

The orbit adds terms of order n^2 / omega^2 ~ 1e-7 to 1e-6 (n = 1.1e-3 rad/s).

Both codes rotate a hinged panel exactly (flexfmu since issue 14's exact hinge;
it used to keep the rotation to second order, a softening -A^2/4 in frequency).
The small-amplitude closed forms above are linear: the measured frequencies also
carry the true amplitude shift of the pendulum on a spring, the same in both
codes (about -8.2e-6 relative at A = 0.01, -8.2e-8 at 0.001; docs/model.md,
"Joints: the exact hinge").  In orbit the codes differ by their tidal models
(flexfmu's field on every point, Basilisk's torque on the hub), so they drift
apart in phase by (omega_f - omega_b) t, i.e. by A |omega_f - omega_b| t in angle.
"""
from __future__ import annotations

import argparse
import math
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def parameters(toml: Path) -> dict:
    """Hub and (identical) panel parameters of the description, and the orbit rate squared n^2 [1/s^2]."""
    with open(toml, "rb") as f:
        d = tomllib.load(f)
    c, p = d["central"], d["members"][0]
    I = [float(v) for v in c["inertia"]]
    a_orbit = 6378137.0 + float(d["orbit"]["altitude"])
    return dict(M=float(c["mass"]), Ixx=I[0], Iyy=I[1], Izz=I[2], m=float(p["mass"]), L=float(p["length"]),
                k=float(p["joint"]["stiffness"]), a=float(np.linalg.norm(p["position"])),
                n2=3.986004418e14 / a_orbit ** 3)


def closed_form(q: dict, mode: str, gravity: str) -> float:
    """Linearized hinge frequency [rad/s] of the planar hub + 2 rods (panels along +-y_B,
    hinges about x_B = orbit normal).  ``mode``: "propeller" (equal angles) or "flap"
    (opposite angles).  ``gravity``: "none" (free flight: no orbit rate, no field),
    "points" (flexfmu: the tidal field n^2 (3 o o^T - 1) acts on every mass point) or
    "hub" (Basilisk: a uniform field over the craft, and the tidal torque of the whole
    craft, 3 n^2 o x I_C o, on the hub; no tidal force reaches the hinges).

    Coordinates: hub pitch psi relative to the orbital frame and the hinge angle b;
    J_H = m L^2/3 (rod about its hinge), J_p = m L^2/12, d = L/2.  Kinetic energy
    (inertial, the frame turning at n about x) gives the mass matrix and, through
    n^2 m a d cos b per panel, a centrifugal stiffness 2 n^2 m a d on b.  The tidal
    potential -(n^2/2) sum m (3 (o.r)^2 - r^2) gives, for two panels and the hub,
    K_pp += 2 n^2 (3 m a^2 + 6 m a d + 3 J_H) + 3 n^2 (Izz - Iyy),
    K_pb += 6 n^2 (m a d + J_H),  K_bb += 2 n^2 (2 m a d + 3 J_H) (propeller), and
    K_bb += 6 n^2 (m a d + J_H) - 2 n^2 (m a d + 2 m^2 d^2 / (M + 2 m)) (flap, the hub
    translating so that the CM stays put).  With the torque on the hub only, the
    b row of the tidal stiffness is zero (a hub torque does no work on b)."""
    M, m, L, k, a = q["M"], q["m"], q["L"], q["k"], q["a"]
    n2 = 0.0 if gravity == "none" else q["n2"]
    d, Jp, JH = L / 2, m * L * L / 12, m * L * L / 3
    if mode == "flap":
        mu_r = M * 2 * m / (M + 2 * m)
        cf = 2 * n2 * (m * a * d + 2 * m * m * d * d / (M + 2 * m))
        tidal = 6 * n2 * (m * a * d + JH) - cf if gravity == "points" else 0.0
        return math.sqrt((2 * k + cf + tidal) / (2 * Jp + mu_r * d * d))
    Mm = np.array([[q["Ixx"] + 2 * m * a * a + 2 * JH + 4 * m * a * d, 2 * (JH + m * a * d)],
                   [2 * (JH + m * a * d), 2 * JH]])
    K = np.array([[0.0, 0.0], [0.0, 2 * k + 2 * n2 * m * a * d]])              # spring + centrifugal
    tid_psi = [2 * n2 * (3 * m * a * a + 6 * m * a * d + 3 * JH) + 3 * n2 * (q["Izz"] - q["Iyy"]),
               6 * n2 * (m * a * d + JH)]
    if gravity in ("points", "hub"):
        K[0] += tid_psi                                                           # total tidal torque
    if gravity == "points":
        K[1] += [6 * n2 * (m * a * d + JH), 2 * n2 * (2 * m * a * d + 3 * JH)]
    w2 = np.linalg.eigvals(np.linalg.solve(Mm, K)).real
    return math.sqrt(w2.max())


def fitted_frequency(t: np.ndarray, y: np.ndarray) -> float:
    """Angular frequency [rad/s] of the dominant oscillation: the omega whose least-squares
    fit c0 + c1 t + a cos(omega t) + b sin(omega t) leaves the smallest residual, searched
    around the zero-crossing estimate."""
    from scipy.optimize import minimize_scalar

    s = np.signbit(y - y.mean())
    tc = t[np.nonzero(s[1:] != s[:-1])[0]]
    w0 = math.pi / np.polyfit(np.arange(tc.size), tc, 1)[0]

    def residual(w):
        A = np.column_stack([np.ones_like(t), t, np.cos(w * t), np.sin(w * t)])
        c, *_ = np.linalg.lstsq(A, y, rcond=None)
        return float(np.sum((A @ c - y) ** 2))

    span = 2 * math.pi / (t[-1] - t[0])             # the fit's resolution is a fraction of this
    r = minimize_scalar(residual, bounds=(w0 - span, w0 + span), method="bounded",
                        options={"xatol": 1e-12 * w0})
    return float(r.x)


def run(cmd: list[str]) -> None:
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stderr}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bsk-python", default="/tmp/venv-bsk/bin/python", help="interpreter with bsk installed")
    ap.add_argument("--flexfmu-python", default=sys.executable, help="interpreter with flexfmu installed")
    ap.add_argument("--toml", type=Path, default=HERE / "hub_two_panels.toml")
    args = ap.parse_args(argv)
    q = parameters(args.toml)
    for mode in ("propeller", "flap"):
        w = {g: closed_form(q, mode, g) for g in ("none", "points", "hub")}
        print(f"closed form, {mode}: free flight {w['none']:.9f} rad/s ({w['none'] / 2 / math.pi:.7f} Hz); "
              f"in orbit, tidal field on every point (flexfmu) {w['points'] / w['none'] - 1:+.3e}, "
              f"tidal torque on the hub (Basilisk) {w['hub'] / w['none'] - 1:+.3e} relative")
    cases = [("orbit, propeller, A = 0.01", 540, ["0.01", "0.01"], [], "propeller"),
             ("orbit, propeller, A = 0.001", 540, ["0.001", "0.001"], [], "propeller"),
             ("free flight, propeller, A = 0.01", 200, ["0.01", "0.01"], ["--free-flight"], "propeller"),
             ("free flight, propeller, A = 0.001", 200, ["0.001", "0.001"], ["--free-flight"], "propeller"),
             ("orbit, flap, A = 0.001", 540, ["0.001", "-0.001"], [], "flap")]
    print("vs closed: the measured frequency against the code's own closed form (Basilisk: 'hub', flexfmu: "
          "'points', free flight: 'none'); it includes the amplitude shift, common to both")
    print(f"{'case':36s} {'code':9s} {'omega [rad/s]':>14s} {'vs closed':>10s} {'vs other':>10s} "
          f"{'max |dtheta|':>12s} {'predicted':>10s}")
    with tempfile.TemporaryDirectory() as tmp:
        for label, stop, th, extra, mode in cases:
            common = ["--stop-time", str(stop), "--interval", "0.1", "--theta0", *th, *extra]
            fb, ff = Path(tmp) / "b.csv", Path(tmp) / "f.csv"
            run([args.bsk_python, str(HERE / "basilisk_hub_panels.py"), "--toml", str(args.toml),
                 "--integrator", "rkf78", "--rtol", "1e-12", "--atol", "1e-14", "--dt", "0.1", "--out", str(fb),
                 *common])
            run([args.flexfmu_python, str(HERE / "flexfmu_hub_panels.py"), "--toml", str(args.toml),
                 "--path", "native", "--rtol", "1e-12", "--out", str(ff), *common])
            B = np.loadtxt(fb, delimiter=",", skiprows=1)
            F = np.loadtxt(ff, delimiter=",", skiprows=1)
            assert B.shape == F.shape and np.allclose(B[:, 0], F[:, 0]), (B.shape, F.shape)
            wb, wf = fitted_frequency(B[:, 0], B[:, 1]), fitted_frequency(F[:, 0], F[:, 1])
            dth = np.abs(B[:, 1:3] - F[:, 1:3]).max()
            A = abs(float(th[0]))
            free = "--free-flight" in extra
            w_b = closed_form(q, mode, "none" if free else "hub")
            w_f = closed_form(q, mode, "none" if free else "points")
            # the codes drift apart in phase by (omega_f - omega_b) t: their tidal models
            pred = A * abs(w_f - w_b) * stop
            for code, wc, wcl in (("basilisk", wb, w_b), ("flexfmu", wf, w_f)):
                other = wf if code == "basilisk" else wb
                print(f"{label:36s} {code:9s} {wc:14.9f} {wc / wcl - 1:10.2e} {wc / other - 1:10.2e} "
                      f"{dth:12.3e} {pred:10.3e}")
            sym = np.abs(B[:, 1] - B[:, 2] * (1 if th[0] == th[1] else -1)).max()
            print(f"{'':36s} panel symmetry |theta1 -+ theta2|: basilisk {sym:.1e}, flexfmu "
                  f"{np.abs(F[:, 1] - F[:, 2] * (1 if th[0] == th[1] else -1)).max():.1e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
