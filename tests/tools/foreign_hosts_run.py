"""Run a spacecraft FMU connected to an orbit FMU in a foreign FMI importer.

    python foreign_hosts_run.py HOST SC_FMU ORBIT_FMU ECCENTRICITY STEPS
        HOST: libcosim (OSP libcosim, in process), ecos (in process) or
              ecos-proxy (ecos's out-of-process mode: each FMU in its own proxyfmu process)
    -> one line "RESULT [[t, pitch, B1.length], ...]" after each of STEPS steps of 1 s

Run in a subprocess by the tests, so that a crash in a foreign importer cannot take the
test process down.  The orbit period is 5400 s.
"""
from __future__ import annotations

import json
import sys

PERIOD = 5400.0
OUT = ("pitch", "B1.length")


def libcosim(sc_fmu: str, orbit_fmu: str, ecc: float, steps: int) -> list:
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    ex = CosimExecution.from_step_size(step_size=int(1e9))          # nanoseconds
    orb = ex.add_local_slave(CosimLocalSlave(fmu_path=orbit_fmu, instance_name="orbit"))
    sc = ex.add_local_slave(CosimLocalSlave(fmu_path=sc_fmu, instance_name="sc"))

    def vr(idx, name):
        for v in ex.slave_variables(idx):
            if v.name.decode() == name:
                return v.reference
        raise KeyError(name)

    ex.real_initial_value(orb, vr(orb, "eccentricity"), ecc)
    ex.real_initial_value(orb, vr(orb, "period"), PERIOD)
    for a in ("theta_dot", "mu_over_R3"):
        ex.connect_real_variables(orb, vr(orb, a), sc, vr(sc, a))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    refs = [vr(sc, n) for n in OUT]
    rows = []
    for k in range(steps):
        if not ex.step():
            raise SystemExit(f"libcosim: step {k + 1} failed")
        rows.append([float(k + 1)] + list(obs.last_real_values(sc, refs)))
    return rows


def ecos(sc_fmu: str, orbit_fmu: str, ecc: float, steps: int, proxy: bool) -> list:
    from ecospy import EcosSimulation, EcosSimulationStructure

    uri = (lambda p: f"proxyfmu://localhost?file={p}") if proxy else (lambda p: p)
    ss = EcosSimulationStructure()
    ss.add_model("orbit", uri(orbit_fmu))
    ss.add_model("sc", uri(sc_fmu))
    for a in ("theta_dot", "mu_over_R3"):
        ss.make_real_connection(f"orbit::{a}", f"sc::{a}")
    ss.add_parameter_set("init", {"orbit::eccentricity": ecc, "orbit::period": PERIOD})
    sim = EcosSimulation(structure=ss, step_size=1.0)
    sim.init(parameter_set="init")
    rows = []
    for _ in range(steps):
        t = sim.step()
        rows.append([t] + [sim.get_real(f"sc::{n}") for n in OUT])
    sim.terminate()
    return rows


def main(argv: list[str]) -> int:
    host, sc_fmu, orbit_fmu, ecc, steps = argv[0], argv[1], argv[2], float(argv[3]), int(argv[4])
    if host == "libcosim":
        rows = libcosim(sc_fmu, orbit_fmu, ecc, steps)
    elif host in ("ecos", "ecos-proxy"):
        rows = ecos(sc_fmu, orbit_fmu, ecc, steps, proxy=host == "ecos-proxy")
    else:
        raise SystemExit(f"unknown host {host!r}: libcosim, ecos or ecos-proxy")
    print("RESULT " + json.dumps(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
