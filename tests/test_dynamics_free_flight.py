"""Free flight: ``orbit = "none"`` / ``[orbit] type = "free"`` (issue 14).

No orbit and no gravity gradient; the reference frame O is inertial (the
orbital frame frozen at t = 0), so q_OB and the libration angles are the
attitude relative to inertial space.  Checks (closed forms and invariants):

* torque-free axisymmetric rigid body, I = diag(I_a, I_t, I_t) (symmetry axis
  x), from omega(0) = (w3, w_t, 0): Euler's equations give w_x = w3 constant
  and the transverse rate turning in B at Omega = (I_a - I_t) w3 / I_t:
      w_y = w_t cos(Omega t),  w_z = w_t sin(Omega t);
* the angular momentum in the inertial frame, H_N = C_OB H_B, is constant, and
  so is the kinetic energy, for that body and for a flexible one (a hub with a
  hinged plate and a bending beam), whose stiffening terms then see no field;
* a spin about a principal axis stays constant: the attitude turns about that
  inertial axis at the spin rate, nothing else moves.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from flexfmu.config import ConfigError, spacecraft_from_dict
from flexfmu.dynamics.attitude import quat_to_dcm
from flexfmu.orbit import FreeFlight
from flexfmu.simulate import run

I_A, I_T = 300.0, 200.0
W3, WT = 0.2, 0.05


def rigid(rates, orbit="none"):
    return spacecraft_from_dict({"name": "top", "central": {"mass": 100.0, "inertia": [I_A, I_T, I_T, 0, 0, 0]},
                                 "orbit": orbit, "initial": rates})


def inertial_H(res) -> np.ndarray:
    """H in the inertial frame at every sample: C_OB H_B with O inertial in free flight."""
    q = np.column_stack([res.column(f"q{i}") for i in range(4)])
    HB = np.column_stack([res.column(f"H_{a}") for a in "xyz"])
    return np.array([quat_to_dcm(qi / np.linalg.norm(qi)) @ h for qi, h in zip(q, HB)])


@pytest.mark.parametrize("orbit", ["none", {"type": "free"}], ids=["none", "type-free"])
def test_description_gives_free_flight(orbit):
    sc = rigid({}, orbit)
    assert sc.orbit.free
    o = sc.orbit.to_orbit()
    assert isinstance(o, FreeFlight)
    assert o.state_scalar(123.0)[1:3] == (0.0, 0.0) and o.state_scalar(123.0)[4] == 0.0


@pytest.mark.parametrize("orbit,key,fragment", [
    ({"type": "free", "period": 5400.0}, "orbit.period", "does not apply in free flight"),
    ({"type": "free", "eccentricity": 0.0}, "orbit.eccentricity", "does not apply in free flight"),
    ({"type": "kelper", "period": 5400.0}, "orbit.type", "must be 'kepler'"),
    ("free", "orbit", 'the string "none"'),
], ids=["period", "eccentricity-zero", "type-typo", "string"])
def test_free_flight_refuses_orbit_elements(orbit, key, fragment):
    with pytest.raises(ConfigError) as e:
        rigid({}, orbit)
    assert any(p.key == key and fragment in p.message for p in e.value.problems), str(e.value)


def test_axisymmetric_precession_matches_euler(tmp_path):
    # at zero angles the Euler rates (pitch', roll', yaw') are omega (x, z, y)
    sc = rigid({"pitch_rate": W3, "yaw_rate": WT})
    T = 60.0
    res = run(sc, T, output_interval=0.5, rtol=1e-12, atol=1e-14)
    assert res.status == 0, res.message
    t = res.t
    Om = (I_A - I_T) * W3 / I_T
    np.testing.assert_allclose(res.column("omega_x"), W3, rtol=0, atol=1e-13)
    np.testing.assert_allclose(res.column("omega_y"), WT * np.cos(Om * t), rtol=0, atol=1e-11)
    np.testing.assert_allclose(res.column("omega_z"), WT * np.sin(Om * t), rtol=0, atol=1e-11)
    # no orbit rate: relative and inertial rates are the same
    np.testing.assert_array_equal(res.column("omega_rel_y"), res.column("omega_y"))
    H = inertial_H(res)
    H0 = np.array([I_A * W3, I_T * WT, 0.0])
    assert np.abs(H - H0).max() < 1e-9 * np.linalg.norm(H0)
    E0 = 0.5 * (I_A * W3 ** 2 + I_T * WT ** 2)
    np.testing.assert_allclose(res.column("kinetic_energy"), E0, rtol=1e-11)
    np.testing.assert_array_equal(res.column("gravity_energy"), 0.0)


def test_principal_spin_stays_constant():
    """Spin about the symmetry axis x: omega stays (w, 0, 0) and the attitude is a rotation
    about x_N by w t, i.e. pitch = w t (mod 2 pi) with roll = yaw = 0."""
    sc = rigid({"pitch_rate": W3})
    res = run(sc, 20.0, output_interval=0.5, rtol=1e-12, atol=1e-14)
    assert res.status == 0, res.message
    np.testing.assert_allclose(res.column("omega_x"), W3, rtol=0, atol=1e-14)
    for c in ("omega_y", "omega_z", "roll", "yaw"):
        assert np.abs(res.column(c)).max() < 1e-13, c
    pitch = np.angle(np.exp(1j * W3 * res.t))
    np.testing.assert_allclose(np.angle(np.exp(1j * res.column("pitch"))), pitch, rtol=0, atol=1e-11)


def test_flexible_craft_conserves_momentum_and_energy():
    """A hub with a hinged plate and a bending beam, spinning and vibrating: H_N and
    T + U_el are constant (no field, no damping)."""
    sc = spacecraft_from_dict({
        "name": "flex", "orbit": "none",
        "central": {"mass": 400.0, "inertia": [200.0, 150.0, 180.0, 2.0, -1.0, 0.5], "cm": [0.05, 0.0, 0.02]},
        "members": [
            {"name": "B", "type": "beam", "length": 6.0, "mass_per_length": 3.0, "position": [0.5, 0.0, 0.0],
             "EI_y": 2e3, "EI_z": 3e3, "modes": {"y": 1, "z": 2}, "initial_tip": [0.05, 0.1]},
            {"name": "P", "type": "plate", "length": 3.0, "mass": 10.0, "width": 1.0, "position": [0.0, 0.8, 0.0],
             "axis": [0.0, 1.0, 0.0], "normal": [0.0, 0.0, 1.0], "EI_z": 500.0, "modes": {"z": 1},
             "initial_tip": [0.0, 0.05],
             "joint": {"type": "hinge", "axis": [1.0, 0.0, 0.0], "stiffness": 40.0, "initial": 0.08}}],
        "initial": {"pitch_rate": 0.05, "roll_rate": -0.02, "yaw_rate": 0.03},
    })
    res = run(sc, 40.0, output_interval=0.5, rtol=1e-12, atol=1e-14)
    assert res.status == 0, res.message
    H = inertial_H(res)
    assert np.abs(H - H[0]).max() < 1e-9 * np.linalg.norm(H[0])
    E = res.column("energy")
    assert np.abs(E - E[0]).max() < 1e-9 * E[0]
    # it does move: the hinge and the beam oscillate by much more than the tolerances
    assert np.ptp(res.column("P.hinge")) > 0.1 and np.ptp(res.column("B.z1")) > 0.1
    assert math.isinf(sc.orbit.to_orbit().period)
