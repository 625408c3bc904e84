"""Concurrent runs resolving FMUs in one empty --fmus folder: 4 processes, 5 trials.

tests/catalogue/test_fmu_files.py builds concurrently with the builder itself; here each
process takes the path of `flexfmu run` and of two batches sharing a folder
(`resolve_fmu`: the reuse check, which reads a zip another process may be replacing, then
the build) and opens the result, in 5 fresh folders in turn (before the atomic write: a
zipfile.BadZipFile in 2 of 6 trials of three `flexfmu run`)."""
import os
import subprocess
import sys
import textwrap

RUNNER = textwrap.dedent("""
    import os, sys, time, zipfile
    from pathlib import Path
    from flexfmu.cosim.run import resolve_fmu
    from flexfmu.fmi.fmufile import read_description

    root, trials = Path(sys.argv[1]), int(sys.argv[2])
    bad = []
    for trial in range(trials):
        fmus, barrier = root / f"fmus{trial}", root / f"barrier{trial}"
        (barrier / str(os.getpid())).touch()       # the four start each trial together
        t0 = time.time()
        while len(os.listdir(barrier)) < 4 and time.time() - t0 < 60:
            time.sleep(0.002)
        try:
            p = resolve_fmu("orbit", fmus, fmus)
            with zipfile.ZipFile(p) as z:
                if z.testzip() is not None:
                    bad.append(f"trial {trial}: corrupt member in {p}")
            read_description(str(p), need_co_simulation=True)
        except Exception as e:
            bad.append(f"trial {trial}: {type(e).__name__}: {e}")
    print("BAD" if bad else "OK", bad)
""")


def test_four_processes_resolve_one_fmu_folder_five_times(tmp_path):
    trials = 5
    for t in range(trials):
        (tmp_path / f"barrier{t}").mkdir()
    procs = [subprocess.Popen([sys.executable, "-c", RUNNER, str(tmp_path), str(trials)], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(4)]
    results = [p.communicate(timeout=300) + (p.returncode,) for p in procs]
    for so, se, rc in results:
        assert rc == 0 and so.startswith("OK"), (rc, so[-2000:], se[-2000:])
    for t in range(trials):      # the native orbit FMU (the default kind) in fmus/native/, no temporary left
        assert sorted(os.listdir(tmp_path / f"fmus{t}")) == ["native"]
        assert sorted(os.listdir(tmp_path / f"fmus{t}" / "native")) == [".orbit.fmu.lock", "orbit.fmu"]
