"""The fixed-geometry Gram kernel of the compiled core (c/flexcore.c group_gram_fixed) has two
arithmetic paths: SSE2 two-lane arithmetic on x86-64, plain C elsewhere (or with -DFC_NO_SIMD).
They do the same products and sums in the same order, so a library built with -DFC_NO_SIMD
gives the very same bits as the one in use, for the derivative and for every output."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from flexfmu.native import build as native_build

from native_cases import core_available  # noqa: F401  (fixture)

HERE = os.path.dirname(os.path.abspath(__file__))

# argv: prebuilt library directory ("-": the usual one), this folder (for native_cases).
# Models: the built-in pmc (Gram groups with k = 2, 3, 4) and the configuration matrix's tree
# (native_cases.tree: a hinge, wheels, a central beam, stiffening and gravity).
EVAL = textwrap.dedent("""
    import json, sys
    import numpy as np
    import flexfmu.native.build as nb
    if sys.argv[1] != "-":
        nb.PREBUILT_DIR = sys.argv[1]
    import flexfmu.native as native
    from flexfmu.config import load_spacecraft
    from flexfmu.dynamics.eom import Inputs
    from flexfmu.dynamics.structure import build
    from flexfmu.propagate import initial_state
    sys.path.insert(0, sys.argv[2])
    from native_cases import tree

    def run(sc, t):
        model = build(sc)
        orbit = sc.orbit.to_orbit()
        x = initial_state(model, orbit)
        lay = model.layout
        rng = np.random.default_rng(3)
        x[lay.p] += 1e-2 * rng.standard_normal(lay.n)
        x[lay.p_dot] += 1e-3 * rng.standard_normal(lay.n)
        _, thd, _, _, n2 = orbit.state_scalar(t)
        core = native.Core(model)
        u = Inputs.zero(model)
        xdot, _ = core.derivative(t, x, u, thd, n2)
        y = core.outputs(t, x, u, thd, n2)
        return {"kinds": sorted({int(g[0]) for g in core.block.groups}), "path": native.library()._name,
                "xdot": [v.hex() for v in xdot.tolist()], "y": [v.hex() for v in y.tolist()]}

    print(json.dumps({"pmc": run(load_spacecraft("pmc"), 0.0), "tree": run(tree(True, True, False), 0.0)}))
""")


def _evaluate(prebuilt: str) -> dict:
    res = subprocess.run([sys.executable, "-c", EVAL, prebuilt, HERE], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def plain_c_library(tmp_path_factory, core_available):  # noqa: F811
    """The core compiled with -DFC_NO_SIMD (the plain-C lanes), in a directory of its own."""
    cc = native_build.find_compiler()
    if cc is None:
        pytest.skip("no C compiler on this machine")
    dest = tmp_path_factory.mktemp("plain_c")
    mp = pytest.MonkeyPatch()
    mp.setenv("CC", f"{cc} -DFC_NO_SIMD")
    try:
        return native_build.compile_library(str(dest))
    finally:
        mp.undo()


def test_plain_c_lanes_give_the_same_bits_as_the_library_in_use(plain_c_library):
    plain = _evaluate(os.path.dirname(plain_c_library))
    usual = _evaluate("-")
    for name in ("pmc", "tree"):
        assert plain[name]["path"] == plain_c_library
        assert usual[name]["path"] != plain_c_library
        assert 3 in usual[name]["kinds"], usual[name]["kinds"]      # fixed-geometry Gram groups: the kernel runs
        assert plain[name]["xdot"] == usual[name]["xdot"], name
        assert plain[name]["y"] == usual[name]["y"], name
        assert np.all(np.isfinite([float.fromhex(v) for v in usual[name]["xdot"]]))
