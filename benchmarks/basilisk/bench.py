"""Accuracy and whole-process wall of flexfmu and Basilisk on hub_two_panels.toml.

    /tmp/venv/bin/python bench.py --case orbit --repeat 5 --json orbit.json
    /tmp/venv/bin/python bench.py --case free --repeat 5 --json free.json

Every run is a fresh process (``nice -n 10 python script.py ...``, the same
for both codes) timed from spawn to exit, as ``time`` does: wall [s] and CPU
(user + sys of the child) [s], and the integration alone as each script
reports it (flexfmu: SimulationResult.wall_time; Basilisk: ExecuteSimulation),
medians over ``--repeat`` runs after ``--warmup`` untimed ones (the C core
compiles on first use after its sources change, Python writes the modules'
bytecode cache: children run without PYTHONDONTWRITEBYTECODE, see ../_procenv.py).  The error of a run is the
largest |theta - theta_ref| over both hinge angles and all samples (every
``--interval`` s), against the same code's own converged run:

* flexfmu (both paths): native DOP853, rtol 1e-13, atol 1e-15;
* Basilisk: RKF78, relTol 1e-13, absTol 1e-15, 0.1 s task.

Configurations: flexfmu_hub_panels.py ``--path native`` (engine c: the C core)
and ``--path scipy`` (engine python: scipy's DOP853) over rtol, and with ``--cli``
the ``flexfmu simulate`` command itself (``--engine c`` and ``python``); Basilisk
RKF78 over relTol (absTol = relTol x 1e-2) at task periods 0.1 s and 0.5 s
(``--tasks``), RKF45 over relTol at 0.1 s, and RK4 over the step.  Prints a markdown table of every run and the
equal-accuracy pairs (and writes all figures to ``--json``; ``--from-json``
prints the tables of such a file again).
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
from _procenv import user_env  # noqa: E402  (children run as a user's: bytecode cached)

TOML = HERE / "hub_two_panels.toml"
SLACK = 1.1                # "equal accuracy": Basilisk's error at most this factor above flexfmu's
CASES = {"orbit": dict(stop=540.0, flex=[], cli=[], bsk=[]),
         "free": dict(stop=200.0, flex=["--free-flight"], cli=["--set", "options.gravity=false"],
                      bsk=["--free-flight"])}


INNER = re.compile(r"([0-9.]+) s (?:in ExecuteSimulation|integrating)")


def timed(cmd: list[str]) -> tuple[float, float, float]:
    """(wall, cpu, inner) [s] of one child process from spawn to exit; inner is the
    integration alone as the script reports it (NaN when it does not); raises on failure."""
    r0 = os.times()
    t0 = time.perf_counter()
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=user_env())
    wall = time.perf_counter() - t0
    r1 = os.times()
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {r.returncode}:\n{r.stderr[-2000:]}")
    m = INNER.search(r.stdout)
    inner = float(m.group(1)) if m else float("nan")
    return wall, (r1.children_user - r0.children_user) + (r1.children_system - r0.children_system), inner


def hinge_angles(path: Path) -> np.ndarray:
    """(t, theta_1, theta_2) columns of a results CSV (either code's or flexfmu simulate's)."""
    with open(path) as f:
        names = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    cols = [names.index("time")] + [i for i, n in enumerate(names) if n.endswith(".hinge")]
    return data[:, cols]


def configs(case: str, args) -> list[dict]:
    c = CASES[case]
    stop, dt_out = str(c["stop"]), str(args.interval)
    common = ["--toml", str(TOML), "--stop-time", stop, "--interval", dt_out]
    nice = ["nice", "-n", "10"]
    out = []

    def flex(rtol, atol="1e-12", ref=False):
        extra = f" atol {atol}" if atol != "1e-12" else ""
        out.append(dict(code="flexfmu", family="flexfmu", ref=ref,
                        label=f"flexfmu C engine (DOP853 in C) rtol {rtol}{extra}",
                        cmd=nice + [args.flexfmu_python, str(HERE / "flexfmu_hub_panels.py"), *common, *c["flex"],
                                    "--path", "native", "--rtol", rtol, "--atol", atol, "--out", "{out}"]))

    def scipy_path(rtol):
        out.append(dict(code="flexfmu", family="flexfmu", ref=False,
                        label=f"flexfmu python engine (scipy DOP853) rtol {rtol}",
                        cmd=nice + [args.flexfmu_python, str(HERE / "flexfmu_hub_panels.py"), *common, *c["flex"],
                                    "--path", "scipy", "--rtol", rtol, "--out", "{out}"]))

    def cli(rtol, engine):
        # --no-plots: like the Basilisk script, results only (the plots cost ~1.5 s of matplotlib)
        out.append(dict(code="flexfmu simulate", family="flexfmu", ref=False, cli=True,
                        label=f"flexfmu simulate --engine {engine} --rtol {rtol} --no-plots",
                        cmd=nice + [args.flexfmu_cli, "simulate", str(TOML), "--stop-time", stop,
                                    "--interval", dt_out, *c["cli"], "--rtol", rtol, "--engine", engine,
                                    "--no-plots", "--out", "{outdir}", "--overwrite"]))

    def bsk(integ, dt, rtol=None, atol=None, ref=False):
        tol = [] if rtol is None else ["--rtol", rtol, "--atol", atol]
        what = f"RK4 h {dt} s" if rtol is None else f"{integ.upper()} relTol {rtol} absTol {atol}, task {dt} s"
        out.append(dict(code="Basilisk", family="basilisk", ref=ref, label=f"Basilisk {what}",
                        cmd=nice + [args.bsk_python, str(HERE / "basilisk_hub_panels.py"), *common, *c["bsk"],
                                    "--integrator", integ, "--dt", dt, *tol, "--out", "{out}"]))

    if "flexfmu" in args.families:
        flex("1e-13", "1e-15", ref=True)
        for r in args.flex_rtols:
            flex(r)
        for r in args.scipy_rtols:
            scipy_path(r)
        if args.cli:
            for r in args.cli_rtols:
                cli(r, "c")
            for r in args.cli_python_rtols:
                cli(r, "python")
    if "basilisk" not in args.families:
        return out
    bsk("rkf78", "0.1", "1e-13", "1e-15", ref=True)
    for dt in args.tasks:
        for r in args.rkf78_rtols:
            bsk("rkf78", dt, r, f"{float(r) * 1e-2:g}")
    for r in args.rkf45_rtols:
        bsk("rkf45", "0.1", r, f"{float(r) * 1e-2:g}")
    for h in args.rk4_steps:
        bsk("rk4", h)
    return out


def print_tables(case: str, stop: float, interval: float, repeat: int, rows: list[dict]) -> None:
    """The markdown table of every run, then the equal-accuracy pairs."""
    print(f"\n{case}: {stop:g} s, samples every {interval:g} s, medians of {repeat} runs\n")
    print("| configuration | max hinge error [rad] | process wall [s] | process CPU [s] | integration [s] |")
    print("|---|---|---|---|---|")
    for r in rows:
        if r.get("failed"):
            print(f"| {r['label']} | failed: {r['failed']} | | | |")
            continue
        e = "reference" if r["ref"] else f"{r['error']:.2e}"
        inner = "" if r["inner"] != r["inner"] else f"{r['inner']:.3f}"
        print(f"| {r['label']} | {e} | {r['wall']:.2f} | {r['cpu']:.2f} | {inner} |")
    print(f"\nEqual accuracy: for each flexfmu C-engine run (the script, and the `flexfmu simulate` command), "
          f"the Basilisk run of least process wall among those whose error is at most {SLACK:g} x flexfmu's; "
          f"ratios of medians (Basilisk / flexfmu).\n")
    print("| flexfmu run | error | Basilisk run | error | wall ratio | CPU ratio | integration ratio |")
    print("|---|---|---|---|---|---|---|")
    for f in rows:
        if f["ref"] or f.get("failed") or not f["label"].startswith(("flexfmu C engine",
                                                                      "flexfmu simulate --engine c")):
            continue
        ok = [b for b in rows if b["code"] == "Basilisk" and not b["ref"] and not b.get("failed")
              and b["error"] <= SLACK * f["error"]]
        if not ok:
            print(f"| {f['label']} | {f['error']:.2e} | none as accurate | | | | |")
            continue
        b = min(ok, key=lambda r: r["wall"])
        inner = b["inner"] / f["inner"]                   # the command reports no integration figure: nan
        print(f"| {f['label']} | {f['error']:.2e} | {b['label']} | {b['error']:.2e} | {b['wall'] / f['wall']:.1f} "
              f"| {b['cpu'] / f['cpu']:.1f} | {'' if inner != inner else f'{inner:.0f}'} |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", choices=sorted(CASES), default="orbit", help="orbit: 540 s with gravity gradient; "
                    "free: 200 s, no gravity")
    ap.add_argument("--repeat", type=int, default=5, help="runs per configuration (median)")
    ap.add_argument("--warmup", type=int, default=1, help="untimed runs before the timed ones")
    ap.add_argument("--interval", type=float, default=0.5, help="sample interval [s] of every run")
    ap.add_argument("--bsk-python", default="/tmp/venv-bsk/bin/python")
    ap.add_argument("--flexfmu-python", default=sys.executable)
    ap.add_argument("--flexfmu-cli", default=shutil.which("flexfmu") or str(Path(sys.executable).with_name("flexfmu")))
    ap.add_argument("--flex-rtols", nargs="*", default=["1e-7", "1e-8", "1e-9", "1e-10", "1e-11"])
    ap.add_argument("--scipy-rtols", nargs="*", default=["1e-9"], help="engine python (slow: the Python equations)")
    ap.add_argument("--cli", action="store_true", help="also time the flexfmu simulate command")
    ap.add_argument("--cli-rtols", nargs="*", default=["1e-8", "1e-9", "1e-10"], help="flexfmu simulate --engine c")
    ap.add_argument("--cli-python-rtols", nargs="*", default=[], help="flexfmu simulate --engine python")
    ap.add_argument("--families", nargs="+", choices=("flexfmu", "basilisk"), default=["flexfmu", "basilisk"])
    ap.add_argument("--tasks", nargs="*", default=["0.1", "0.5"],
                    help="Basilisk task periods [s] of the RKF78 runs (each must divide --interval)")
    ap.add_argument("--rkf78-rtols", nargs="*", default=["1e-8", "1e-9", "1e-10", "1e-11", "1e-12"])
    ap.add_argument("--rkf45-rtols", nargs="*", default=["1e-10", "1e-11", "1e-12"])
    ap.add_argument("--rk4-steps", nargs="*", default=["0.02", "0.01", "0.005"])
    ap.add_argument("--json", type=Path, default=None, help="write every figure here")
    ap.add_argument("--from-json", type=Path, default=None, help="print the tables of an earlier --json, run nothing")
    args = ap.parse_args(argv)
    if args.from_json is not None:
        d = json.loads(args.from_json.read_text())
        print_tables(d["case"], d["stop"], d["interval"], d["repeat"], d["rows"])
        return 0
    if args.repeat < 1:
        ap.error("--repeat must be >= 1")

    rows, refs = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        for i, cfg in enumerate(configs(args.case, args)):
            out = Path(tmp) / f"run{i}.csv"
            outdir = Path(tmp) / f"run{i}"
            cmd = [a.replace("{outdir}", str(outdir)).replace("{out}", str(out)) for a in cfg["cmd"]]
            walls, cpus, inners = [], [], []
            try:
                for _ in range(0 if cfg["ref"] else args.warmup):
                    timed(cmd)      # untimed: page cache, and a first-use compile of the C core
                for _ in range(1 if cfg["ref"] else args.repeat):
                    w, c, x = timed(cmd)
                    walls.append(w)
                    cpus.append(c)
                    inners.append(x)
            except RuntimeError as e:
                if cfg["ref"]:
                    raise
                last = str(e).strip().splitlines()[-1]
                rows.append(dict(label=cfg["label"], code=cfg["code"], ref=False, error=None, wall=None,
                                 cpu=None, failed=last, command=" ".join(cmd).replace(tmp, "OUT")))
                print(f"{cfg['label']:62s} FAILED: {last}", file=sys.stderr, flush=True)
                continue
            th = hinge_angles(outdir / "results.csv" if cfg.get("cli") else out)
            if cfg["ref"]:
                refs[cfg["family"]] = th
            ref = refs[cfg["family"]]
            if th.shape != ref.shape or not np.allclose(th[:, 0], ref[:, 0], rtol=0, atol=1e-9):
                raise RuntimeError(f"{cfg['label']}: sample times differ from the reference's")
            err = float(np.abs(th[:, 1:] - ref[:, 1:]).max())
            row = dict(label=cfg["label"], code=cfg["code"], ref=cfg["ref"], error=err,
                       wall=statistics.median(walls), cpu=statistics.median(cpus), walls=walls, cpus=cpus,
                       inner=statistics.median(inners), inners=inners,
                       command=" ".join(cmd).replace(tmp, "OUT"))
            rows.append(row)
            print(f"{row['label']:62s} err {err:9.2e}  wall {row['wall']:6.2f} s  cpu {row['cpu']:6.2f} s  "
                  f"integration {row['inner']:7.3f} s",
                  file=sys.stderr, flush=True)
    print_tables(args.case, CASES[args.case]["stop"], args.interval, args.repeat, rows)
    if args.json is not None:
        args.json.write_text(json.dumps(dict(case=args.case, stop=CASES[args.case]["stop"],
                                             interval=args.interval, repeat=args.repeat, rows=rows), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
