"""The pythonfmu spacecraft FMU at a communication point on a deployment breakpoint.

The state there is the one after the velocity jump (doStep applies it at its end), so the outputs
take the profiles' right limit (flexfmu.propagate.lengths_one_sided): at the start t0 of a
constant-velocity deployment the material moves (l' = v).  They equal flexfmu.simulate's samples
there to 1e-8 of each output's peak (the FMU carries its step size over the communication points,
simulate restarts at its chunks); with the left limit (l' = 0) the kinetic energy at t0 was off by
~0.8 of its peak.
"""
from __future__ import annotations

import numpy as np
from fmi_helpers import Runner

from flexfmu.config import load_spacecraft
from flexfmu.dynamics.structure import build
from flexfmu.simulate import simulate

T0, DURATION, TO = 2.0, 10.0, 3.5
NAMES = ("H", "kinetic_energy", "alpha_x", "pitch", "B1.length")


def test_outputs_at_a_breakpoint_communication_point_are_after_the_jump(fmus):
    deploy = {f"{m}.deploy_{k}": v for m in ("B1", "B2") for k, v in (("start", T0), ("duration", DURATION), ("to", TO))}
    sc = Runner(fmus["sfu"], "bp")
    sc.init(pitch0=0.01, rtol=1e-12, **deploy)
    t1 = T0 + DURATION
    rows = {0.0: sc.get(*NAMES)}
    while sc.t < t1 + 1.0 - 1e-9:
        sc.step(1.0)
        rows[round(sc.t, 9)] = sc.get(*NAMES)
    sc.close()
    craft = load_spacecraft("sfu", overrides={**{k.replace(".deploy_", ".deploy."): v for k, v in deploy.items()},
                                              "pitch": 0.01})
    ref = simulate(build(craft), craft.orbit.to_orbit(), t1 + 1.0, output_interval=1.0, rtol=1e-12)
    for t in (T0 - 1.0, T0, T0 + 1.0, t1, t1 + 1.0):
        k = int(np.flatnonzero(ref.t == t)[0])
        for name, value in zip(NAMES, rows[t]):
            col = ref.column(name)
            err = abs(value - col[k]) / np.abs(col).max()
            assert err <= 1e-8, f"{name} at t = {t:g} s differs by {err:.3g} of its peak"
    k0 = int(np.flatnonzero(ref.t == T0)[0])
    T = ref.column("kinetic_energy")
    assert abs(T[k0] - T[k0 - 1]) > 0.1 * np.abs(T).max()      # the jump shows in the sample at t0
