"""Run every scenario and write docs/experiments.md with the headline numbers and plots.

    python tools/experiments_report.py [--fmus DIR] [--runs DIR] [--reuse]

--reuse reads existing DIR/<scenario>/summary.json instead of running again.
"""
from __future__ import annotations

import argparse
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PLOTS = DOCS / "experiments"

DRIFT = 0.872e-4          # rad/s: drift rate apart from the orbital rate (study section 5)
ALPHA = 1.0               # ug/m: angular acceleration limit (workspace ~10 m from O_c)


def peak(o, k):
    v = o.get(k)
    if not v or v["min"] is None:
        return math.nan
    return max(abs(v["min"]), abs(v["max"]))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--fmus", default=str(ROOT / "fmus"))
    ap.add_argument("--runs", default=str(ROOT / "out" / "experiments"))
    ap.add_argument("--reuse", action="store_true")
    a = ap.parse_args()
    runs = Path(a.runs)
    PLOTS.mkdir(parents=True, exist_ok=True)
    lines = ["# Experiments", "",
             "Every experiment of the study (`../shared/reference/study.md`, sections 5 and 6) as a scenario in",
             "`scenarios/`, run with `flexfmu run` (spacecraft FMU + orbit FMU through the Gauss-Seidel master).",
             "Regenerate this page with `python tools/experiments_report.py`. Numbers are peaks of |value| over",
             "the run; angles in degrees, tip deflections in millimetres.",
             "The study's own numbers beside these, with verdicts and explanations: [reproduction.md](reproduction.md).", ""]
    sfu_rows, pmc_rows = [], []
    for scen in sorted((ROOT / "scenarios").glob("*.toml")):
        name = scen.stem
        out = runs / name
        if not (a.reuse and (out / "summary.json").is_file()):
            subprocess.run([sys.executable, "-m", "flexfmu.cli", "run", str(scen), "--fmus", a.fmus, "--out", str(out)],
                           check=False, stdout=subprocess.DEVNULL)
        s = json.loads((out / "summary.json").read_text())
        o = s["outputs"]
        for png in ("libration.png", "tips.png"):
            if (out / png).is_file():
                shutil.copy(out / png, PLOTS / f"{name}-{png}")
        deg = 180 / math.pi
        cmd = f"`flexfmu run scenarios/{scen.name}`"
        if name.startswith("A"):
            drift = max(peak(o, f"sc.omega_rel_{x}") for x in "xyz")
            alpha = max(peak(o, f"sc.alpha_{x}_ugpm") for x in "xyz")
            pmc_rows.append(f"| {name} | {s['verdict']} | {peak(o, 'sc.pitch') * deg:.3g} | {peak(o, 'sc.roll') * deg:.2g} "
                            f"| {peak(o, 'sc.yaw') * deg:.2g} | {peak(o, 'sc.Bc.tip_y') * 1e3:.3g} / {peak(o, 'sc.Bc.tip_z') * 1e3:.3g} "
                            f"| {peak(o, 'sc.B1.tip_y') * 1e3:.3g} / {peak(o, 'sc.B1.tip_z') * 1e3:.3g} "
                            f"| {drift:.3g} {'ok' if drift < DRIFT else 'EXCEEDS'} | {alpha:.3g} {'ok' if alpha < ALPHA else 'EXCEEDS'} "
                            f"| {peak(o, 'sc.lab.acc'):.3g} | {peak(o, 'sc.boom_tip.acc_y'):.3g} / {peak(o, 'sc.boom_tip.acc_z'):.3g} |")
        else:
            sfu_rows.append(f"| {name} | {s['verdict']} {s['message'] if s['verdict'] != 'completed' else ''} "
                            f"| {peak(o, 'sc.pitch') * deg:.3g} | {peak(o, 'sc.roll') * deg:.2g} | {peak(o, 'sc.yaw') * deg:.2g} "
                            f"| {peak(o, 'sc.B1.tip') * 1e3:.3g} | {peak(o, 'sc.B2.tip') * 1e3:.3g} | {s['wall_time_s']:.1f} |")
    lines += ["## Case A: Space Station PMC (0.02 orbit)", "",
              f"Requirements (study section 5): drift rate apart from the orbital rate below {DRIFT:.3g} rad/s; angular",
              f"acceleration below {ALPHA} ug/m; 1-10 ug in part of the laboratory module.", "",
              "| scenario | verdict | pitch | roll | yaw | boom tip y / z [mm] | stinger tip y / z [mm] | drift [rad/s] | alpha [ug/m] | lab [ug] | boom tip acc y / z [ug] |",
              "|---|---|---|---|---|---|---|---|---|---|---|", *pmc_rows, "",
              "## Case B: Space Flyer Unit (0.5 orbit)", "",
              "| scenario | verdict | pitch | roll | yaw | B1 tip [mm] | B2 tip [mm] | wall [s] |",
              "|---|---|---|---|---|---|---|---|", *sfu_rows, ""]
    lines += ["## Reading the numbers", "",
              "* PMC: the drift rate stays within the requirement in every case. The angular acceleration "
              "exceeds 1 ug/m when the power boom or the stinger vibrates in the local vertical or horizontal "
              "(A1-A3), and the laboratory point (10 m from O_c) feels tens of micro-g: a 1 cm tip "
              "deflection is far too large for the microgravity requirement. The stinger vibrating along "
              "the orbit normal (A4) stays within 1 ug/m. The monolithic `flexfmu simulate pmc --set "
              "Bc.tip_y=0.01` gives the same peaks (0.00394 deg pitch, 3.50 ug/m, 28.1 ug for A1).",
              "* SFU in-plane: deploying the pedals raises the inertia about the orbit normal; angular "
              "momentum exchange swings pitch to about -19 deg (about -13 deg with one pedal), retrieval "
              "to +43 to +53 deg (faster retrieval, larger swing). Within 0.5 orbit none tumbles. The "
              "Coriolis force of the moving pedal bends it by tens of micrometres. The tip histories are "
              "sampled every 1 s: the deployed pedals' 0.19 Hz vibration is resolved, the stowed (3 m) "
              "pedals' 1.93 Hz is not: after a retrieval it aliases into the slow beat of the tip plots, "
              "whose envelope (and the tip peaks, lower bounds) still holds; for the vibration itself "
              "record at `step = 0.1` or use `flexfmu simulate sfu --interval 0.05`.",
              "* SFU out-of-plane (pedals along the orbit normal): with zero initial libration the "
              "libration stays at round-off. This is exact symmetry: the deployment changes neither the "
              "inertia about the orbit normal nor any product of inertia, and the Coriolis force along "
              "the pedal axis vanishes. A disturbed start is needed to see the (in)stability of this "
              "orientation. X4 gives it: started 0.01 rad off, the deployed out-of-plane SFU's pitch grows "
              "at 1.25e-3 1/s, the largest real eigenvalue of its linear model (pitch is a saddle: the "
              "inertia about the local vertical exceeds that about the local horizontal); roll and yaw "
              "grow too (an unstable complex pair).",
              "* With the PD attitude controller on (X3) the deployment's pitch swing is 0.016 deg instead "
              "of 19 deg; X2 holds attitude against a 0.01 N m disturbance.", ""]
    lines += ["## Plots", ""]
    for scen in sorted((ROOT / "scenarios").glob("*.toml")):
        lines.append(f"### {scen.stem}")
        lines.append(f"`flexfmu run scenarios/{scen.name}`")
        lines.append("")
        for png in ("libration", "tips"):
            if (PLOTS / f"{scen.stem}-{png}.png").is_file():
                lines.append(f"![{scen.stem} {png}](experiments/{scen.stem}-{png}.png)")
        lines.append("")
    (DOCS / "experiments.md").write_text("\n".join(lines))
    print(f"wrote {DOCS / 'experiments.md'}")


if __name__ == "__main__":
    main()
