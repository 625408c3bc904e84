"""Basilisk 2.12.1 model of hub_two_panels.toml: a rigid hub with two hinged rigid panels.

Runs in its own virtual environment (Basilisk is not a flexfmu dependency):

    python3 -m venv /tmp/venv-bsk && /tmp/venv-bsk/bin/pip install bsk==2.12.1 numpy
    /tmp/venv-bsk/bin/python basilisk_hub_panels.py --integrator rkf78 --rtol 1e-10 --out bsk.csv

The spacecraft is read from the flexfmu description (``--toml``, default
hub_two_panels.toml next to this file) with the standard library's tomllib,
so both codes simulate the same numbers.  What it maps, and how:

* hub: ``central.mass``, ``central.inertia`` (about ``central.cm``, in B) and
  ``central.cm`` -> ``hub.mHub``, ``hub.IHubPntBc_B``, ``hub.r_BcB_B``.
* each ``[[members]]`` entry (type "rigid", parent Bc, hinge joint): a thin rod
  of mass m and length L, root (hinge point H) at ``position``, along
  ``axis``.  Basilisk places the panel CM at r_H - d s1 and turns it by theta
  about h2, so h1 = -axis, h2 = the hinge axis in B (the joint ``axis`` is in
  the member frame M: x = axis, z = normal, y = z x x), h3 = h1 x h2;
  d = L / 2; IPntS_S = diag(0, m L^2/12, m L^2/12) (a line mass, as flexfmu's
  rigid member); k, c, thetaInit, thetaDotInit from the joint.
* orbit: circular, ``orbit.altitude`` above 6378137 m (or ``a``), mu =
  3.986004418e14 m^3/s^2 (flexfmu's value; Basilisk's createEarth default
  is 3.98600436e14).  Equatorial, starting on the N x axis; the hub
  starts in the local-vertical frame flexfmu uses: b1 = orbit normal, b2 =
  radial (up), b3 = along-track, with omega_BN = n b1 (zero libration).
* gravity: a point-mass Earth (the orbit is integrated, uniform field over the
  craft) plus GravityGradientEffector, which puts the tidal torque
  3 mu/r^3 r x (I_C r) of the whole craft (panels included) on the hub.
  ``--free-flight``: neither, the craft drifts with the same initial spin.

Writes a CSV (time [s], then theta and thetaDot of each panel in member
order, [rad] and [rad/s]) sampled every ``--interval`` s, and prints one
summary line.  Exit status 0 on success, 2 on a bad argument or description.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

MU_EARTH = 3.986004418e14        # m^3/s^2, flexfmu's value (flexfmu.orbit)
R_EARTH = 6378137.0              # m
HERE = Path(__file__).resolve().parent


class DescriptionError(ValueError):
    """A key of the TOML description that this script cannot map to Basilisk."""


def _unit(v, where: str) -> np.ndarray:
    a = np.asarray(v, float)
    n = np.linalg.norm(a)
    if a.shape != (3,) or not np.isfinite(n) or n == 0.0:
        raise DescriptionError(f"{where}: must be a non-zero 3-vector, got {v!r}")
    return a / n


def read_description(path: Path) -> dict:
    """The hub, panels and orbit of a flexfmu TOML, in the units Basilisk takes (SI).
    Raises DescriptionError naming the file and key of what cannot be mapped."""
    with open(path, "rb") as f:
        d = tomllib.load(f)
    try:
        return _map_description(path, d)
    except KeyError as e:
        raise DescriptionError(f"{path.name}: missing key {e.args[0]!r} (flexfmu may default it; this "
                               f"script needs it to build the Basilisk model)") from None
    except (TypeError, ValueError) as e:
        if isinstance(e, DescriptionError):
            raise
        raise DescriptionError(f"{path.name}: a value of the wrong type or shape: {e}") from None


def _map_description(path: Path, d: dict) -> dict:
    c = d["central"]
    Ixx, Iyy, Izz, Ixy, Ixz, Iyz = (float(v) for v in c["inertia"])
    hub = dict(mass=float(c["mass"]), cm=[float(v) for v in c.get("cm", [0, 0, 0])],
               inertia=[[Ixx, -Ixy, -Ixz], [-Ixy, Iyy, -Iyz], [-Ixz, -Iyz, Izz]])
    panels = []
    for i, m in enumerate(d.get("members", [])):
        where = f"{path.name}: members[{i}] ({m.get('name', '?')})"
        if m.get("type") != "rigid" or m.get("parent", "Bc") != "Bc":
            raise DescriptionError(f"{where}: only rigid members on Bc map to a hingedRigidBody")
        j = m.get("joint", {})
        if j.get("type") != "hinge":
            raise DescriptionError(f"{where}.joint.type: must be 'hinge', got {j.get('type')!r}")
        if "mass" not in m:
            raise DescriptionError(f"{where}.mass: needed (a uniform rod)")
        x_M = _unit(m.get("axis", [1, 0, 0]), f"{where}.axis")
        z_M = _unit(m.get("normal", [0, 0, 1]), f"{where}.normal")
        y_M = np.cross(z_M, x_M)
        h2 = np.column_stack([x_M, y_M, z_M]) @ _unit(j.get("axis", [0, 0, 1]), f"{where}.joint.axis")
        h1 = -x_M                                   # Basilisk: CM at r_H - d s1
        if abs(h1 @ h2) > 1e-12:
            raise DescriptionError(f"{where}.joint.axis: must be perpendicular to the member axis "
                                   f"(a hinged rod turning about its own axis has no Basilisk equivalent)")
        mass, L = float(m["mass"]), float(m["length"])
        panels.append(dict(
            name=m["name"], mass=mass, d=L / 2.0, IPntS_S=[[0.0, 0, 0], [0, mass * L * L / 12.0, 0],
                                                         [0, 0, mass * L * L / 12.0]],
            k=float(j.get("stiffness", 0.0)), c=float(j.get("damping", 0.0)),
            r_HB_B=[[float(v)] for v in m.get("position", [0, 0, 0])],
            dcm_HB=np.vstack([h1, h2, np.cross(h1, h2)]).tolist(),
            theta0=float(j.get("initial", 0.0)), thetadot0=float(j.get("initial_rate", 0.0))))
    o = d.get("orbit", {})
    if float(o.get("eccentricity", 0.0)) != 0.0:
        raise DescriptionError(f"{path.name}: orbit.eccentricity: only circular orbits are mapped")
    if "altitude" in o:
        a = R_EARTH + float(o["altitude"])
    elif "a" in o:
        a = float(o["a"])
    else:
        a = (MU_EARTH * (float(o.get("period", 5400.0)) / (2 * math.pi)) ** 2) ** (1 / 3)
    ini = d.get("initial", {})
    if any(float(v) != 0.0 for v in ini.values()):
        raise DescriptionError(f"{path.name}: initial: only zero initial libration is mapped, got {ini}")
    return dict(hub=hub, panels=panels, a=a, gravity=bool(d.get("options", {}).get("gravity", True)))


def build_and_run(desc: dict, integrator: str, dt: float, rtol: float, atol: float, stop_time: float,
                  interval: float, gravity: bool, orbit_check: bool = False):
    """Set up the Basilisk simulation, run it; returns (t, theta (N, p), thetaDot (N, p), wall [s],
    orbit deviation [m] or None).  With ``orbit_check`` the hub state is recorded too and the
    deviation is the largest |r_BN - r_Kepler| (B is the CM while the panels move symmetrically)."""
    from Basilisk.simulation import (GravityGradientEffector, hingedRigidBodyStateEffector, spacecraft,
                                     svIntegrators)
    from Basilisk.utilities import RigidBodyKinematics, SimulationBaseClass, macros, simIncludeGravBody

    sim = SimulationBaseClass.SimBaseClass()
    proc = sim.CreateNewProcess("dyn")
    proc.addTask(sim.CreateNewTask("dynTask", macros.sec2nano(dt)))

    sc = spacecraft.Spacecraft()
    sc.ModelTag = "hubPanels"
    hub = desc["hub"]
    sc.hub.mHub = hub["mass"]
    sc.hub.r_BcB_B = [[v] for v in hub["cm"]]
    sc.hub.IHubPntBc_B = hub["inertia"]
    sim.AddModelToTask("dynTask", sc)

    effectors = []
    for p in desc["panels"]:
        e = hingedRigidBodyStateEffector.HingedRigidBodyStateEffector()
        e.ModelTag = p["name"]
        e.mass, e.IPntS_S, e.d, e.k, e.c = p["mass"], p["IPntS_S"], p["d"], p["k"], p["c"]
        e.r_HB_B, e.dcm_HB = p["r_HB_B"], p["dcm_HB"]
        e.thetaInit, e.thetaDotInit = p["theta0"], p["thetadot0"]
        sc.addStateEffector(e)
        sim.AddModelToTask("dynTask", e)
        effectors.append(e)

    a = desc["a"]
    n = math.sqrt(MU_EARTH / a ** 3)
    if gravity:
        grav = simIncludeGravBody.gravBodyFactory()
        earth = grav.createEarth()
        earth.isCentralBody = True
        earth.mu = MU_EARTH
        grav.addBodiesTo(sc)
        gg = GravityGradientEffector.GravityGradientEffector()
        gg.ModelTag = "gg"
        gg.addPlanetName(earth.planetName)
        sc.addDynamicEffector(gg)
        sim.AddModelToTask("dynTask", gg)
    # equatorial circular orbit from the N x axis; B = (orbit normal, radial, along-track)
    sc.hub.r_CN_NInit = [[a], [0.0], [0.0]]
    sc.hub.v_CN_NInit = [[0.0], [math.sqrt(MU_EARTH / a) if gravity else 0.0], [0.0]]
    C_BN = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    sc.hub.sigma_BNInit = [[v] for v in RigidBodyKinematics.C2MRP(C_BN)]
    sc.hub.omega_BN_BInit = [[n], [0.0], [0.0]]

    if integrator == "rk4":
        integ = svIntegrators.svIntegratorRK4(sc)
    elif integrator in ("rkf45", "rkf78"):
        integ = (svIntegrators.svIntegratorRKF45 if integrator == "rkf45" else svIntegrators.svIntegratorRKF78)(sc)
        integ.relTol = rtol
        integ.absTol = atol
    else:
        raise ValueError(f"--integrator: {integrator!r} is not rk4, rkf45 or rkf78")
    sc.setIntegrator(integ)

    logs = [e.hingedRigidBodyOutMsg.recorder(macros.sec2nano(interval)) for e in effectors]
    for lg in logs:
        sim.AddModelToTask("dynTask", lg)

    sc_log = None
    if orbit_check:
        sc_log = sc.scStateOutMsg.recorder(macros.sec2nano(interval))
        sim.AddModelToTask("dynTask", sc_log)

    wall0 = time.perf_counter()
    sim.InitializeSimulation()
    sim.ConfigureStopTime(macros.sec2nano(stop_time))
    sim.ExecuteSimulation()
    wall = time.perf_counter() - wall0
    t = np.asarray(logs[0].times(), float) * macros.NANO2SEC
    theta = np.column_stack([np.asarray(lg.theta, float) for lg in logs])
    thetadot = np.column_stack([np.asarray(lg.thetaDot, float) for lg in logs])
    deviation = None
    if sc_log is not None:
        r = np.asarray(sc_log.r_BN_N, float)
        nt = n * t if gravity else 0.0 * t
        kepler = np.column_stack([a * np.cos(nt), a * np.sin(nt), 0.0 * t])
        deviation = float(np.linalg.norm(r - kepler, axis=1).max())
    return t, theta, thetadot, wall, deviation


def _grid_step(name: str, value: float, stop_time: float) -> float:
    """A step that divides stop_time (Basilisk counts time in ns)."""
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name}: must be finite and > 0, got {value!r}")
    k = stop_time / value
    if abs(k - round(k)) > 1e-9 * k:
        raise ValueError(f"{name}: {value} s must divide --stop-time {stop_time} s")
    return value


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--toml", type=Path, default=HERE / "hub_two_panels.toml", help="flexfmu description")
    ap.add_argument("--integrator", default="rkf78", choices=("rk4", "rkf45", "rkf78"),
                    help="rk4 (fixed step --dt), rkf45 or rkf78 (variable step, at most --dt)")
    ap.add_argument("--dt", type=float, default=None,
                    help="task period [s]: the RK4 step, the adaptive integrators' largest step "
                         "(default: --interval)")
    ap.add_argument("--rtol", type=float, default=1e-10, help="relTol of rkf45/rkf78")
    ap.add_argument("--atol", type=float, default=None, help="absTol of rkf45/rkf78 (default rtol x 1e-2)")
    ap.add_argument("--stop-time", type=float, default=540.0, help="[s]")
    ap.add_argument("--interval", type=float, default=0.5, help="sample interval [s], a multiple of --dt")
    ap.add_argument("--free-flight", action="store_true", help="no gravity (point mass nor gradient)")
    ap.add_argument("--theta0", type=float, nargs="+", default=None,
                    help="initial hinge angles [rad], one per panel (default: the description's joint.initial)")
    ap.add_argument("--out", type=Path, default=None, help="CSV of the hinge angles (default: none)")
    ap.add_argument("--orbit-check", action="store_true",
                    help="also record the hub and print the largest distance [m] of its integrated orbit "
                         "from the Kepler orbit flexfmu uses")
    args = ap.parse_args(argv)
    try:
        desc = read_description(args.toml)
        stop = float(args.stop_time)
        if not (math.isfinite(stop) and stop > 0):
            raise ValueError(f"--stop-time: must be finite and > 0, got {stop!r}")
        interval = _grid_step("--interval", args.interval, stop)
        dt = _grid_step("--dt", args.dt if args.dt is not None else interval, stop)
        k = interval / dt
        if abs(k - round(k)) > 1e-9 * k:
            raise ValueError(f"--interval: {interval} s must be a multiple of --dt {dt} s")
        if args.theta0 is not None:
            if len(args.theta0) != len(desc["panels"]):
                raise ValueError(f"--theta0: {len(args.theta0)} values for {len(desc['panels'])} panels")
            for p, th in zip(desc["panels"], args.theta0):
                p["theta0"] = th
        atol = args.atol if args.atol is not None else args.rtol * 1e-2
        gravity = desc["gravity"] and not args.free_flight
    except (OSError, KeyError, tomllib.TOMLDecodeError, ValueError) as e:
        print(f"basilisk_hub_panels: {type(e).__name__}: {e}", file=sys.stderr)
        return 2
    t, theta, thetadot, wall, deviation = build_and_run(desc, args.integrator, dt, args.rtol, atol, stop, interval,
                                                        gravity, args.orbit_check)
    if args.out is not None:
        names = [p["name"] for p in desc["panels"]]
        header = ",".join(["time"] + [f"{n}.hinge" for n in names] + [f"{n}.hinge_rate" for n in names])
        np.savetxt(args.out, np.column_stack([t, theta, thetadot]), delimiter=",", header=header,
                   comments="", fmt="%.17g")
    tol = "" if args.integrator == "rk4" else f" rtol={args.rtol:g} atol={atol:g}"
    print(f"basilisk {args.integrator} dt={dt:g}{tol} "
          f"{'free flight' if not gravity else 'orbit+gg'}: {t.size} samples to t = {t[-1]:g} s, "
          f"theta_end = {theta[-1, 0]:.12g} rad, {wall:.3f} s in ExecuteSimulation"
          + (f", orbit off Kepler by {deviation:.3e} m at most" if deviation is not None else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
