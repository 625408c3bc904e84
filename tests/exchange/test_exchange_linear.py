"""Issue 13, linear models: `flexfmu linearize --format npz|mat|json` writes A, B, C, D with
names, units and the operating point; each reads back bit for bit; python-control takes it;
the operating point is an equilibrium (the accelerations vanish there)."""
import json

import numpy as np
import pytest
from scipy.io import loadmat

from flexfmu.cli import main
from flexfmu.config import load_spacecraft
from flexfmu.dynamics.linear import EulerForm, linearize
from flexfmu.dynamics.structure import build
from flexfmu.exchange.linear_export import MATRICES, as_control, linear_units, model_dict, read, write


@pytest.fixture(scope="module")
def sfu():
    sc = load_spacecraft("sfu")
    model = build(sc)
    orbit = sc.orbit.to_orbit()
    return sc, model, orbit, linearize(model, orbit)


def test_every_format_round_trips(tmp_path, sfu):
    sc, model, _, lin = sfu
    d = model_dict(lin, model, {"spacecraft": sc.name, "t": 0.0})
    for fmt in ("npz", "mat", "json"):
        back = read(write(d, tmp_path, fmt))
        for k in MATRICES + ("x_op", "u_op"):
            assert np.array_equal(back[k], getattr(lin, k)), (fmt, k)
        assert back["state_names"] == lin.state_names and back["input_names"] == lin.input_names
        assert back["output_names"] == lin.output_names
        assert back["state_units"][:3] == ["rad"] * 3 and back["info"] == {"spacecraft": "sfu", "t": 0.0}


def test_units_follow_the_coordinates(sfu):
    _, model, _, lin = sfu
    su, iu = linear_units(model)
    assert len(su) == len(lin.state_names) and len(iu) == len(lin.input_names)
    by = dict(zip(lin.state_names, su))
    assert by["pitch_rate"] == "rad/s" and by["B1.z1"] == "m" and by["B1.z1_rate"] == "m/s"
    assert dict(zip(lin.input_names, iu))["Q[B1.z1]"] == "N" and iu[0] == "N.m"


def test_cli_writes_mat_for_matlab(tmp_path, sfu, capsys):
    _, _, orbit, lin = sfu
    assert main(["linearize", "sfu", "--out", str(tmp_path), "--format", "mat"]) == 0
    assert "linear.mat" in capsys.readouterr().out
    m = loadmat(str(tmp_path / "linear.mat"))
    assert np.array_equal(m["A"], lin.A) and m["B"].shape == lin.B.shape
    assert [str(c[0][0]) for c in m["state_names"]] == lin.state_names
    info = m["info"][0, 0]
    assert float(info["theta_dot"][0, 0]) == orbit.state_scalar(0.0)[1]
    assert str(info["operating_point"][0]).startswith("gravity-gradient equilibrium")


def test_cli_json_is_plain_json(tmp_path, sfu):
    _, _, _, lin = sfu
    assert main(["linearize", "sfu", "--out", str(tmp_path), "--format", "json"]) == 0
    j = json.loads((tmp_path / "linear.json").read_text())
    assert np.array_equal(np.array(j["C"]), lin.C) and j["input_names"] == lin.input_names


def test_operating_point_is_an_equilibrium(tmp_path, sfu):
    _, model, orbit, lin = sfu
    d = read(write(model_dict(lin, model, {}), tmp_path, "npz"))
    _, thd, thdd, _, n2 = orbit.state_scalar(0.0)
    xdot = EulerForm(model, thd, thdd, n2)(d["x_op"], d["u_op"])
    assert np.abs(xdot).max() < 1e-12          # rates zero, accelerations vanish: a true equilibrium


def test_python_control_takes_it(tmp_path, sfu):
    pytest.importorskip("control")
    _, model, _, lin = sfu
    d = read(write(model_dict(lin, model, {}), tmp_path, "json"))
    s = as_control(d)
    assert s.nstates == len(lin.state_names) and s.ninputs == len(lin.input_names)
    assert s.state_labels[3] == "B1_z1" and s.input_labels[3] == "Q_B1_z1_"
    assert np.allclose(np.sort_complex(s.poles()), np.sort_complex(np.linalg.eigvals(lin.A)), rtol=0, atol=1e-15)
    assert np.array_equal(s.A, lin.A)


def test_bad_format_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["linearize", "sfu", "--out", str(tmp_path), "--format", "xlsx"])
    assert e.value.code == 2 and "invalid choice: 'xlsx'" in capsys.readouterr().err


def test_size_mismatch_is_named():
    d = {"A": np.zeros((2, 2)), "B": np.zeros((2, 1)), "C": np.zeros((2, 2)), "D": np.zeros((2, 2)),
         "x_op": np.zeros(2), "u_op": np.zeros(1), "state_names": ["a", "b"], "input_names": ["u"],
         "output_names": ["a", "b"], "state_units": ["", ""], "input_units": [""], "output_units": ["", ""],
         "info": {}}
    from flexfmu.exchange.linear_export import _check

    with pytest.raises(ValueError, match=r"D has shape \(2, 2\), expected \(2, 1\)"):
        _check(d)
