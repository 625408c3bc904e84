"""Write scenarios/*.toml: one file per experiment of the study (A1-A4, B1-B8)
and the extra cases.  Run: python tools/make_scenarios.py  (the files are
committed; this script documents how they were made and keeps them uniform)."""
from pathlib import Path

OUT = Path(__file__).resolve().parents[1] / "scenarios"

HEAD = '''name = "{name}"
description = "{desc}"

[experiment]
stop_orbits = {orbits}
step = {step}                      # s, communication step
algorithm = "gauss-seidel"

[[fmus]]
name = "orbit"
fmu = "orbit"
[fmus.parameters]
period = {period}
eccentricity = {ecc}

[[fmus]]
name = "sc"
fmu = "{craft}"
'''

CONN = '''
[[connections]]
from = "orbit.theta_dot"
to = "sc.theta_dot"

[[connections]]
from = "orbit.mu_over_R3"
to = "sc.mu_over_R3"
'''

STOP = '''
[[stop]]
variable = "sc.pitch"
limit = 1.5707963               # rad: past 90 deg the spacecraft has tumbled

[[stop]]
variable = "sc.roll"
limit = 1.5707963
'''

SFU_REC = '''
[record]
variables = ["sc.pitch", "sc.roll", "sc.yaw", "sc.B1.tip", "sc.B2.tip", "sc.B1.length", "sc.B2.length"]
interval = 1.0                  # s: the pedals' 0.1-0.5 Hz modes need it (10 s samples alias them)
'''

PMC_REC = '''
[record]
variables = ["sc.pitch", "sc.roll", "sc.yaw", "sc.omega_rel_x", "sc.omega_rel_y", "sc.omega_rel_z",
             "sc.alpha_x_ugpm", "sc.alpha_y_ugpm", "sc.alpha_z_ugpm",
             "sc.Bc.tip_y", "sc.Bc.tip_z", "sc.B1.tip_y", "sc.B1.tip_z", "sc.B2.tip", "sc.B3.tip", "sc.B4.tip",
             "sc.B5.tip", "sc.B6.tip", "sc.B7.tip", "sc.B8.tip", "sc.B9.tip",
             "sc.boom_tip.acc_y", "sc.boom_tip.acc_z", "sc.lab.acc", "sc.H"]
interval = 0.5
'''


def params(d):
    if not d:
        return ""
    lines = ["[fmus.parameters]"] + [f'"{k}" = {str(v).lower() if isinstance(v, bool) else v}' for k, v in d.items()]
    return "\n".join(lines) + "\n"


def overrides(d):
    if not d:
        return ""
    return "[fmus.overrides]\n" + "\n".join(f'{k} = "{v}"' for k, v in d.items()) + "\n"


def write(name, desc, craft, rec, p=None, o=None, orbits=0.5, step=1.0, period=5400.0, ecc=0.0):
    text = HEAD.format(name=name, desc=desc, orbits=orbits, step=step, period=period, ecc=ecc, craft=craft)
    text += overrides(o or {}) + params(p or {}) + CONN + rec + STOP
    (OUT / f"{name}.toml").write_text(text)


def retract(*names, minutes):
    d = {}
    for n in names:
        d.update({f"{n}.deploy_from": 9.7, f"{n}.deploy_to": 3.0, f"{n}.deploy_duration": 60.0 * minutes})
    return d


def main():
    OUT.mkdir(exist_ok=True)
    pmc_T = 5562.8       # s: the PMC's orbit (docs/configurations.md)
    for tag, key, what in (("A1", "Bc.tip_y0", "power boom tip 1 cm in the local vertical (first mode)"),
                           ("A2", "Bc.tip_z0", "power boom tip 1 cm in the local horizontal (first mode)"),
                           ("A3", "B1.tip_y0", "stinger tip 1 cm in the local vertical"),
                           ("A4", "B1.tip_z0", "stinger tip 1 cm along the orbit normal")):
        slug = {"A1": "boom-vertical", "A2": "boom-horizontal", "A3": "stinger-vertical", "A4": "stinger-normal"}[tag]
        write(f"{tag}-pmc-{slug}", f"Space Station PMC, {what}; 0.02 orbit (study {tag})", "pmc", PMC_REC,
              {key: 0.01}, orbits=0.02, step=0.5, period=pmc_T)
    oop = {"orientation": "out-of-plane"}
    write("B1-sfu-deploy-in-plane", "SFU: both pedals deploy 3 -> 9.7 m in 10 min, in-plane; 0.5 orbit (study B1)",
          "sfu", SFU_REC)
    write("B2-sfu-deploy-out-of-plane", "SFU: both pedals deploy 3 -> 9.7 m in 10 min, out-of-plane (rolled 90 deg); "
          "0.5 orbit (study B2)", "sfu", SFU_REC, o=oop)
    write("B3-sfu-deploy-B2-only-in-plane", "SFU: only B2 (towards the Earth) deploys, B1 fails at 3 m; in-plane; "
          "0.5 orbit (study B3)", "sfu", SFU_REC, {"B1.deploy_enabled": False})
    write("B4-sfu-deploy-B2-only-out-of-plane", "SFU: only B2 deploys, B1 fails at 3 m; out-of-plane; 0.5 orbit "
          "(study B4)", "sfu", SFU_REC, {"B1.deploy_enabled": False}, o=oop)
    write("B5-sfu-retrieve-out-of-plane-5min", "SFU: symmetric retrieval 9.7 -> 3 m in 5 min, out-of-plane; "
          "0.5 orbit (study B5)", "sfu", SFU_REC, retract("B1", "B2", minutes=5), o=oop)
    write("B6-sfu-retrieve-out-of-plane-10min", "SFU: symmetric retrieval 9.7 -> 3 m in 10 min, out-of-plane; "
          "0.5 orbit (study B6)", "sfu", SFU_REC, retract("B1", "B2", minutes=10), o=oop)
    for m in (5, 10, 20):
        write(f"B7-sfu-retrieve-in-plane-{m}min", f"SFU: symmetric retrieval 9.7 -> 3 m in {m} min, in-plane; "
              f"0.5 orbit (study B7)", "sfu", SFU_REC, retract("B1", "B2", minutes=m))
    hold = {"B1.deploy_from": 9.7, "B1.deploy_to": 9.7, "B1.deploy_enabled": False}
    for orient, o in (("in-plane", None), ("out-of-plane", oop)):
        write(f"B8-sfu-retrieve-B2-only-{orient}", f"SFU: asymmetric retrieval, B2 9.7 -> 3 m in 10 min while B1 "
              f"stays deployed; {orient}; 0.5 orbit (study B8)", "sfu", SFU_REC,
              {**hold, **retract("B2", minutes=10)}, o=o)
    # e = 0.1 needs a = 7.6e6 m (period 6600 s) for a perigee above the Earth (466 km altitude);
    # at the SFU's own 5400 s the perigee would be 391 km below the surface
    write("X1-sfu-deploy-eccentric-orbit", "SFU: B1 deployment on an eccentric orbit (e = 0.1, period 6600 s, "
          "perigee altitude 466 km) driven by the orbit FMU; 0.5 orbit", "sfu", SFU_REC, period=6600.0, ecc=0.1)
    closed_loop()
    write("X4-sfu-deploy-out-of-plane-disturbed", "SFU: B2 (out-of-plane symmetric deployment) started from 0.01 rad "
          "in pitch, roll and yaw: the out-of-plane orientation is unstable and the libration grows; 0.5 orbit",
          "sfu", SFU_REC, {"pitch0": 0.01, "roll0": 0.01, "yaw0": 0.01}, o=oop)


CTRL = '''
[[fmus]]
name = "ctrl"
fmu = "controller"
[fmus.parameters]
law = {law}                         # 1 PD, 2 LQR (gains from the core's linear model)
'''
FEEDBACK = "".join(f'''
[[connections]]
from = "sc.{v}"
to = "ctrl.{v}"
''' for v in ("pitch", "roll", "yaw", "pitch_rate", "roll_rate", "yaw_rate")) + "".join(f'''
[[connections]]
from = "ctrl.torque_{a}"
to = "sc.torque_ctrl_{a}"
''' for a in "xyz")
CTRL_REC = '''
[record]
variables = ["sc.pitch", "sc.roll", "sc.yaw", "sc.B1.tip", "sc.B2.tip", "sc.B1.length", "ctrl.torque_x", "ctrl.torque_y", "ctrl.torque_z"]
interval = 1.0
'''


def write_closed_loop(name, desc, p, law, orbits):
    text = HEAD.format(name=name, desc=desc, orbits=orbits, step=1.0, period=5400.0, ecc=0.0, craft="sfu")
    text += params(p) + CTRL.format(law=law) + CONN + FEEDBACK + CTRL_REC + STOP
    (OUT / f"{name}.toml").write_text(text)


def closed_loop():
    deployed = {"B1.deploy_from": 9.7, "B1.deploy_to": 9.7, "B1.deploy_enabled": False,
                "B2.deploy_from": 9.7, "B2.deploy_to": 9.7, "B2.deploy_enabled": False}
    write_closed_loop("X2-sfu-attitude-hold-disturbance", "SFU, pedals deployed: PD attitude hold from pitch 0.05 "
                      "and roll 0.02 rad against a constant 0.01 N m disturbance about the pitch axis",
                      {**deployed, "pitch0": 0.05, "roll0": 0.02, "torque_dist_x": 0.01}, 1, 0.12)
    write_closed_loop("X3-sfu-deploy-with-control", "SFU: symmetric in-plane deployment (as B1) with the PD "
                      "attitude controller on; 0.5 orbit", {}, 1, 0.5)


if __name__ == "__main__":
    main()
