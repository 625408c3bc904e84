"""Where the compiled core comes from: the prebuilt library if its source hash is
current, else a compile into the user cache; with no compiler a warning, and the
Python reference path still works.  Each case runs in a fresh interpreter
(the loaded library is cached per process)."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap

import pytest

from flexfmu.native import build as native_build

PROBE = textwrap.dedent("""
    import json, sys, warnings
    import flexfmu.native.build as nb
    nb.PREBUILT_DIR = sys.argv[1]
    import flexfmu.native as native
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ok = native.available()
    lib = native._STATE.get("lib")
    out = {"available": ok, "path": lib._name if lib else None, "reason": native.unavailable_reason(),
           "warnings": [str(w.message) for w in caught], "hash": nb.source_hash()}
    from flexfmu.config import load_spacecraft
    from flexfmu.dynamics.eom import Inputs, evaluate
    from flexfmu.dynamics.structure import build
    from flexfmu.propagate import initial_state
    sc = load_spacecraft("sfu")
    model = build(sc)
    x = initial_state(model, sc.orbit.to_orbit())
    xdot = evaluate(model, 10.0, x, Inputs.zero(model), 1e-3, 1e-6)[0]
    out["reference_ok"] = bool(abs(xdot).max() > 0)
    print(json.dumps(out))
""")


def _probe(tmp_path, prebuilt, **env):
    e = dict(os.environ, XDG_CACHE_HOME=str(tmp_path / "cache"))
    e.pop("FLEXFMU_NATIVE", None)
    e.update(env)
    res = subprocess.run([sys.executable, "-c", PROBE, str(prebuilt)], capture_output=True, text=True, env=e,
                         timeout=120)
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def compiler():
    if native_build.find_compiler() is None:
        pytest.skip("no C compiler on this machine")


@pytest.fixture(scope="module")
def stale_run(tmp_path_factory, compiler):
    """A process started with a stale prebuilt library (its recorded hash is not the
    sources'): (tmp dir, prebuilt dir, the probe's report)."""
    tmp = tmp_path_factory.mktemp("stale")
    pre = tmp / "prebuilt"
    pre.mkdir()
    src = os.path.join(native_build.SRC_DIR, "flexcore.c")
    subprocess.run([native_build.find_compiler(), "-O0", "-fPIC", "-shared", '-DFC_SOURCE_HASH="stale"', "-I",
                    native_build.SRC_DIR, src, "-o", str(pre / native_build.library_filename()), "-lm"], check=True)
    return tmp, pre, _probe(tmp, pre)


def test_stale_prebuilt_library_is_replaced_by_a_cache_build(stale_run):
    """The stale library is ignored: the core is compiled into
    $XDG_CACHE_HOME/flexfmu/native/<hash>/ and that one is loaded."""
    tmp, pre, out = stale_run
    assert out["available"] is True
    expected = tmp / "cache" / "flexfmu" / "native" / out["hash"] / native_build.library_filename()
    assert out["path"] == str(expected)
    assert expected.is_file()
    assert not [f for f in os.listdir(expected.parent) if f.endswith(".tmp")]      # no partial file left
    # a second process finds the cached library and compiles nothing
    mtime = expected.stat().st_mtime_ns
    again = _probe(tmp, pre)
    assert again["path"] == str(expected) and expected.stat().st_mtime_ns == mtime


def test_current_prebuilt_library_is_used(stale_run, tmp_path):
    """A prebuilt library built from the current sources (here: the cache build above,
    copied) is loaded from where it is, and nothing is compiled."""
    tmp, _, out = stale_run
    built = tmp / "cache" / "flexfmu" / "native" / out["hash"] / native_build.library_filename()
    pre = tmp_path / "prebuilt"
    pre.mkdir()
    shutil.copy2(built, pre / built.name)
    again = _probe(tmp_path, pre)
    assert again["path"] == str(pre / built.name)
    assert not (tmp_path / "cache").exists()


def test_no_compiler_warns_and_the_reference_path_works(tmp_path):
    out = _probe(tmp_path, tmp_path / "empty", CC="flexfmu-no-such-compiler")
    assert out["available"] is False
    assert "could not be compiled" in out["reason"] and "flexfmu-no-such-compiler" in out["reason"]
    assert len(out["warnings"]) == 1 and "the Python path (flexfmu.dynamics) is used instead" in out["warnings"][0]
    assert out["reference_ok"] is True


def test_disabled_by_environment(tmp_path):
    out = _probe(tmp_path, tmp_path / "empty", FLEXFMU_NATIVE="0")
    assert out["available"] is False and "FLEXFMU_NATIVE=0" in out["reason"]
    assert out["reference_ok"] is True
