"""The native spacecraft FMU at a communication point on a deployment breakpoint (co-simulation).

The state there is the one after the velocity jump (doStep applies it at its end), so the outputs
take the profiles' right limit: at the start t0 of sfu's shortened constant-velocity deployment
the material moves (l' = v), which the kinetic energy and the angular acceleration show.  They
equal flexfmu.simulate's samples there (the same convention, tests/test_breakpoint_samples.py)
to 1e-8 of each output's peak (both at rtol 1e-12; the FMU carries its step size over the
communication points, simulate restarts at its chunks: 1.6e-9 of the small alpha_x peak); with
the left limit (l' = 0) the kinetic energy at t0 was off by 0.8 of its peak.
"""
from __future__ import annotations

import numpy as np
from native_fmu_helpers import SHORT, reference, short_deploy_overrides, short_deploy_values

NAMES = ("H", "kinetic_energy", "alpha_x", "pitch", "B1.length")


def test_outputs_at_a_breakpoint_communication_point_are_after_the_jump(make):
    t0, t1 = SHORT["start"], SHORT["start"] + SHORT["duration"]
    i = make().init(**short_deploy_values(), pitch0=0.01, rtol=1e-12)
    rows = {0.0: i.get(*NAMES)}
    while i.t < t1 + 1.0 - 1e-9:
        i.step(1.0)
        rows[round(i.t, 9)] = i.get(*NAMES)
    ref = reference("sfu", {**short_deploy_overrides(), "pitch": 0.01}, t1 + 1.0, 1.0)
    for t in (t0 - 1.0, t0, t0 + 1.0, t1, t1 + 1.0):
        k = int(np.flatnonzero(ref.t == t)[0])
        for name, value in zip(NAMES, rows[t]):
            col = ref.column(name)
            err = abs(value - col[k]) / np.abs(col).max()
            assert err <= 1e-8, f"{name} at t = {t:g} s differs by {err:.3g} of its peak"
    k0 = int(np.flatnonzero(ref.t == t0)[0])
    T = ref.column("kinetic_energy")
    assert abs(T[k0] - T[k0 - 1]) > 0.1 * np.abs(T).max()      # the jump shows in the sample at t0
