"""The linearization on the compiled right-hand side equals the one on the reference
equations (flexfmu.dynamics.eom): the Euler-angle form x_e -> x_e' at random states and
inputs, and the (A, B) of linearize, for the built-in fixed-length spacecraft."""
from __future__ import annotations

import numpy as np
import pytest

from flexfmu import native
from flexfmu.config import load_spacecraft
from flexfmu.dynamics.linear import EQUILIBRIUM_TOL, EulerForm, linearize
from flexfmu.dynamics.structure import build

FIXED = {"sfu": {"B1.deploy.enabled": False, "B2.deploy.enabled": False}, "pmc": None}


@pytest.fixture(scope="module", autouse=True)
def _core():
    if not native.available():
        pytest.skip(f"the compiled core is not available: {native.unavailable_reason()}")


def _model(name):
    sc = load_spacecraft(name, overrides=FIXED[name])
    return build(sc), sc.orbit.to_orbit()


@pytest.mark.parametrize("name", ["sfu", "pmc"])
def test_euler_form_on_the_core_equals_the_reference(name):
    """Every component of x_e' within 1e-12 of its scale (largest |reference| over the states)."""
    model, orbit = _model(name)
    _, thd, thdd, _, n2 = orbit.state_scalar(0.0)
    c, py = EulerForm(model, thd, thdd, n2, engine="c"), EulerForm(model, thd, thdd, n2, engine="python")
    assert (c.engine, py.engine) == ("c", "python")
    rng = np.random.default_rng(5)
    size = 6 + 2 * c.n + c.nw
    ref, got = [], []
    for _ in range(4):
        xe = 0.05 * rng.standard_normal(size)
        u = rng.standard_normal(3 + c.n + c.nw)
        ref.append(py(xe, u))
        got.append(c(xe, u))
    ref, got = np.array(ref), np.array(got)
    scale = np.abs(ref).max(axis=0)
    assert np.all(np.abs(got - ref) <= 1e-12 * scale + 1e-300), np.max(np.abs(got - ref) / np.maximum(scale, 1e-300))


@pytest.mark.parametrize("name", ["sfu", "pmc"])
def test_linearize_on_the_core_equals_the_reference(name):
    """The same equilibrium and Jacobians: central differences of equal maps (to 1e-12) differ
    by round-off over the step, far below 1e-6 of the largest entry."""
    model, orbit = _model(name)
    a = linearize(model, orbit, engine="c")
    b = linearize(model, orbit, engine="python")
    assert np.max(np.abs(a.x_op - b.x_op)) <= EQUILIBRIUM_TOL        # both accepted at this Newton correction
    assert np.max(np.abs(a.A - b.A)) <= 1e-6 * np.max(np.abs(b.A))
    assert np.max(np.abs(a.B - b.B)) <= 1e-6 * np.max(np.abs(b.B))
    np.testing.assert_allclose(a.frequencies_hz(), b.frequencies_hz(), rtol=1e-6)


def test_engine_is_checked():
    model, orbit = _model("sfu")
    with pytest.raises(ValueError, match="engine must be 'auto', 'c' or 'python', got 'numba'"):
        EulerForm(model, 1e-3, 0.0, 1e-6, engine="numba")
    assert EulerForm(model, 1e-3, 0.0, 1e-6).engine == "c"          # auto takes the core when available
