"""Batch throughput: local pool with 1 and 2 workers, Dask overhead per member, members per minute.

    python benchmarks/bench_batch.py [--repeat 2] [--fmus DIR] [--skip-full]

1. 8 members of B1 shortened to 600 s (deployment durations 300..1000 s), 1 worker vs 2
   workers: batch wall time (FMUs built beforehand; the pool's start is included) and
   the speed-up of the throughput.
2. Dask overhead per member: batches of 8 and 24 members of B1 at 20 s on one worker,
   a LocalCluster's (started and warmed up first) and the local pool's; the cost of a
   member is the slope (wall(24) - wall(8)) / 16, so neither start counts, and the
   overhead is the difference of the two slopes.
3. Members per minute of the example sweep scenarios/batches/b1-deploy-retrieve.toml
   (8 members of 0.5 orbit) on 2 workers (skipped with --skip-full).

The fastest of ``--repeat`` runs is reported, the configurations interleaved (a shared
machine: the load of other work drifts, the slower runs are its noise).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from flexfmu.batch.runner import run_batch  # noqa: E402
from flexfmu.batch.spec import batch_from_dict, load_batch  # noqa: E402

B1 = str(ROOT / "scenarios" / "B1-sfu-deploy-in-plane.toml")


def b1_spec(stop_time: float, durations) -> object:
    return batch_from_dict({"name": f"bench-b1-{stop_time:g}", "scenario": B1,
                            "set": {"experiment.stop_time": stop_time},
                            "parameters": {"grid": {"sc.B1.deploy_duration": list(durations)}},
                            "metrics": {"pitch_peak": {"variable": "sc.pitch", "stat": "peak"}}})


def timed(spec, fmus: Path, repeat: int, **kw) -> float:
    best = float("inf")
    for _ in range(repeat):
        with tempfile.TemporaryDirectory(prefix="bench-batch-") as d:
            t0 = time.perf_counter()
            res = run_batch(spec, d, fmus=fmus, plots=False, progress=False, **kw)
            wall = time.perf_counter() - t0
        bad = {v for v in res.table["verdict"]} - {"completed"}
        if bad:
            raise SystemExit(f"benchmark batch did not complete: {bad}")
        best = min(best, wall)
    return best


def _spin(_):
    s = 0
    for i in range(4_000_000):
        s += i
    return s


def cpu_speedup(repeat: int) -> float:
    """What this machine gives two processes now: the speed-up of a pure CPU loop on 2
    processes over 1 (2.0 on an idle 2-core machine; less when other work takes a core)."""
    import multiprocessing as mp

    best = {1: float("inf"), 2: float("inf")}
    for _ in range(repeat):
        for n in (1, 2):
            with mp.get_context("fork").Pool(n) as p:
                t0 = time.perf_counter()
                p.map(_spin, range(4))
                best[n] = min(best[n], time.perf_counter() - t0)
    return best[1] / best[2]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--fmus", default=None, help="FMU folder (default: a temporary one, built first)")
    ap.add_argument("--skip-full", action="store_true", help="skip the 0.5-orbit example sweep")
    args = ap.parse_args()
    tmp = tempfile.TemporaryDirectory(prefix="bench-fmus-")
    fmus = Path(args.fmus or tmp.name).resolve()

    from flexfmu.cosim.run import run as run_one

    run_one(B1, {"experiment.stop_time": 5.0}, fmus=fmus)      # builds the FMUs and warms this process
    import os

    print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores (a shared machine)")

    spec = b1_spec(600.0, [300.0 + 100.0 * k for k in range(8)])
    w1 = w2 = float("inf")
    for _ in range(args.repeat):                    # interleaved: the machine's load drifts
        w1 = min(w1, timed(spec, fmus, 1, workers=1))
        w2 = min(w2, timed(spec, fmus, 1, workers=2))
    cpu = cpu_speedup(args.repeat)
    print(f"8 members of B1 at 600 s: 1 worker {w1:.2f} s ({60 * 8 / w1:.1f} members/min), "
          f"2 workers {w2:.2f} s ({60 * 8 / w2:.1f} members/min): throughput x{w1 / w2:.2f} (budget >= 1.7); "
          f"a pure CPU loop gets x{cpu:.2f} from 2 processes on this machine now")

    try:
        from distributed import Client, LocalCluster
    except ImportError:
        print("dask.distributed not installed: no Dask figure")
    else:
        few, many = (b1_spec(20.0, [300.0 + 10.0 * k for k in range(n)]) for n in (8, 24))
        best = {k: float("inf") for k in ("p8", "p24", "d8", "d24")}
        with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                          dashboard_address=None, silence_logs=40) as cluster, Client(cluster):
            address = cluster.scheduler_address
            timed(b1_spec(5.0, [300.0, 310.0]), fmus, 1, dask=address)       # warm the worker
            for _ in range(args.repeat):            # interleaved: the machine's load drifts
                for key, spec_, kw in (("p8", few, dict(workers=1)), ("d8", few, dict(dask=address)),
                                       ("p24", many, dict(workers=1)), ("d24", many, dict(dask=address))):
                    best[key] = min(best[key], timed(spec_, fmus, 1, **kw))
        sp, sd = (best["p24"] - best["p8"]) / 16, (best["d24"] - best["d8"]) / 16
        print(f"B1 at 20 s, one worker, 8 / 24 members: pool {best['p8']:.2f} / {best['p24']:.2f} s, "
              f"Dask {best['d8']:.2f} / {best['d24']:.2f} s; per member: pool {1000 * sp:.0f} ms, Dask "
              f"{1000 * sd:.0f} ms: Dask overhead {1000 * (sd - sp):+.0f} ms per member (budget <= 50 ms)")

    if not args.skip_full:
        full = load_batch(ROOT / "scenarios" / "batches" / "b1-deploy-retrieve.toml")
        wf = timed(full, fmus, 1, workers=2)
        print(f"{full.name} (8 members of 0.5 orbit) on 2 workers: {wf:.1f} s, {60 * 8 / wf:.1f} members/min")
    tmp.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
