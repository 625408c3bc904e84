"""Issue 13, SSP: export (zip layout, SSD content, schema validation of every scenario's
export), import and run (round trip bit for bit against the scenario, overrides, the CLI),
and a hand-written OSP-style SSP with unit conversions and linear transformations
against the equivalent flexfmu scenario."""
import json
import zipfile

import numpy as np
import pytest
from lxml import etree

from exchange_helpers import SCENARIOS, controller_start
from flexfmu.cli import main
from flexfmu.cosim.run import run
from flexfmu.ssp.export import PARAMETER_SET, export_ssp
from flexfmu.ssp.run import run_ssp
from flexfmu.ssp.schema import NS, SchemaInvalid, check, errors

X1 = SCENARIOS / "X1-sfu-deploy-eccentric-orbit.toml"
X3 = SCENARIOS / "X3-sfu-deploy-with-control.toml"


def _ssd(path):
    with zipfile.ZipFile(path) as z:
        return etree.fromstring(z.read("SystemStructure.ssd")), z.namelist(), z


def test_export_x1_layout_and_content(tmp_path, fmu_dir):
    rep = export_ssp(X1, tmp_path / "x1.ssp", fmu_dir=fmu_dir)
    root, names, _ = _ssd(rep.path)
    assert names == ["SystemStructure.ssd", "resources/orbit.fmu", "resources/sfu.fmu", "resources/orbit.ssv"]
    assert rep.components == ("orbit", "sc") and rep.connections == 2 and rep.parameters == 2
    assert errors(root, "ssd") == []
    q = lambda p, t: f"{{{NS[p]}}}{t}"                              # noqa: E731
    comps = {c.get("name"): c for c in root.iter(q("ssd", "Component"))}
    assert comps["sc"].get("source") == "resources/sfu.fmu" and comps["sc"].get("implementation") == "CoSimulation"
    conn = {c.get("name"): c for c in comps["sc"].iter(q("ssd", "Connector"))}
    assert conn["theta_dot"].get("kind") == "input" and conn["theta_dot"][0].get("unit") == "rad/s"
    assert conn["B1.length"].get("kind") == "output" and conn["B1.length"][0].get("unit") == "m"
    units = {u.get("name"): u[0] for u in root.find(q("ssd", "Units"))}
    assert units["ug/m"].get("s") == "-2" and float(units["ug/m"].get("factor")) == 9.80665e-06
    exp = root.find(q("ssd", "DefaultExperiment"))
    assert float(exp.get("startTime")) == 0.0 and float(exp.get("stopTime")) == 0.5 * 6600.0   # stop_orbits 0.5
    master = exp.find(".//{urn:flexfmu:ssp:1}Master")
    assert master.get("step") == "1.0" and master.get("algorithm") == "gauss-seidel"
    assert [s.get("variable") for s in master.iter("{urn:flexfmu:ssp:1}Stop")] == ["sc.pitch", "sc.roll"]
    cs = [(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
          for c in root.iter(q("ssd", "Connection"))]
    assert cs == [("orbit", "theta_dot", "sc", "theta_dot"), ("orbit", "mu_over_R3", "sc", "mu_over_R3")]
    with zipfile.ZipFile(rep.path) as z:
        ssv = etree.fromstring(z.read("resources/orbit.ssv"))
    assert errors(ssv, "ssv") == [] and ssv.get("name") == PARAMETER_SET
    vals = {p.get("name"): p[0] for p in ssv.iter(q("ssv", "Parameter"))}
    assert float(vals["period"].get("value")) == 6600.0 and vals["period"].get("unit") == "s"
    assert float(vals["eccentricity"].get("value")) == 0.1


def test_export_inline_parameters_validate(tmp_path, ssp_fmus, fmu_dir):
    rep = export_ssp(X3, tmp_path / "x3.ssp", fmu_dir=fmu_dir, parameters="inline")
    root, names, _ = _ssd(rep.path)
    assert not [n for n in names if n.endswith(".ssv")]
    assert errors(root, "ssd") == []
    law = [p for p in root.iter(f"{{{NS['ssv']}}}Parameter") if p.get("name") == "law"]
    assert len(law) == 1 and law[0][0].tag == f"{{{NS['ssv']}}}Integer" and law[0][0].get("value") == "1"


@pytest.mark.parametrize("path", sorted(SCENARIOS.glob("*.toml")), ids=lambda p: p.stem)
def test_every_scenario_exports_valid_ssd(path, tmp_path, ssp_fmus, fmu_dir):
    rep = export_ssp(path, tmp_path / "s.ssp", fmu_dir=fmu_dir)
    root, names, z = _ssd(rep.path)
    check(root, "ssd", path.name)                           # raises SchemaInvalid with the lines
    with zipfile.ZipFile(rep.path) as z:
        for n in names:
            if n.endswith(".ssv"):
                check(z.read(n), "ssv", n)
    assert len([c for c in root.iter(f"{{{NS['ssd']}}}Component")]) == len(rep.components)


def test_schema_check_is_not_vacuous(tmp_path, fmu_dir):
    rep = export_ssp(X1, tmp_path / "x1.ssp", fmu_dir=fmu_dir)
    root, _, _ = _ssd(rep.path)
    conn = next(root.iter(f"{{{NS['ssd']}}}Connection"))
    del conn.attrib["endConnector"]                          # required by the SSP 1.0 schema
    text = etree.tostring(root)
    with pytest.raises(SchemaInvalid, match=r"line \d+: .*endConnector"):
        check(text, "ssd", "edited SSD")


def test_export_refuses_bad_input_before_writing(tmp_path, fmu_dir):
    from flexfmu.config import ConfigError

    with pytest.raises(ConfigError, match=r"--out: .*an SSP file name ends with \.ssp"):
        export_ssp(X1, tmp_path / "x1.zip", fmu_dir=fmu_dir)
    with pytest.raises(ConfigError, match=r"fmus\[0\] \(orbit\)\.parameters\.perid: orbit \(orbit\.fmu\) has no "
                       r"variable 'perid'; did you mean period\?"):
        export_ssp(X1, tmp_path / "x1.ssp", overrides=[("orbit.perid", "1")], fmu_dir=fmu_dir)
    assert list(tmp_path.iterdir()) == []


def test_round_trip_x1_bit_for_bit(tmp_path, fmu_dir):
    export_ssp(X1, tmp_path / "x1.ssp", fmu_dir=fmu_dir)
    a = run_ssp(tmp_path / "x1.ssp", stop_time=40.0)
    b = run(X1, stop_time=40.0, fmus=fmu_dir)
    assert a.verdict == b.verdict == "completed"
    assert a.data.dtype.names == b.data.dtype.names
    assert a.data.size == 41
    for n in a.data.dtype.names:
        assert np.array_equal(a.data[n], b.data[n]), n
    assert b.data["sc.B1.length"][-1] == pytest.approx(3.0 + 6.7 * 40 / 600, rel=1e-12)


def test_round_trip_with_override_and_cli(tmp_path, fmu_dir, capsys):
    export_ssp(X1, tmp_path / "x1.ssp", fmu_dir=fmu_dir)
    out = tmp_path / "out"
    rc = main(["run", str(tmp_path / "x1.ssp"), "--stop-time", "20", "--set", "orbit.eccentricity=0.05",
               "--out", str(out), "--format", "mat"])
    assert rc == 0
    from flexfmu.exchange.results import read

    got = read(out / "results.csv")
    ref = run(X1, {"orbit.eccentricity": 0.05}, stop_time=20.0, fmus=fmu_dir)
    base = run(X1, stop_time=20.0, fmus=fmu_dir)
    assert np.array_equal(got.column("sc.pitch"), ref.data["sc.pitch"])
    assert not np.array_equal(ref.data["sc.pitch"], base.data["sc.pitch"])      # the override did something
    assert np.array_equal(read(out / "results.mat").y, got.y)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"] == "X1-sfu-deploy-eccentric-orbit" and summary["verdict"] == "completed"
    assert "plot_error" not in summary and (out / "libration.png").is_file()      # plots of an SSP run too


def test_osp_style_ssp_applies_units_and_transformations(osp_style_ssp, tmp_path, ssp_fmus):
    from flexfmu.ssp.reader import open_ssp

    kp = controller_start(ssp_fmus, "kp_x")
    with open_ssp(osp_style_ssp) as system:
        a, b = system.transforms["ctrl.pitch"]                 # rad -> deg, x 2 in deg, deg -> rad
        assert a == pytest.approx(2.0, rel=4e-16) and b == 0.0
        assert system.transforms["sc.torque_ctrl_x"] == (1.0, 0.002)
        assert set(system.transforms) == {"ctrl.pitch", "sc.torque_ctrl_x"}
        params = {f.name: f.parameters for f in system.scenario.fmus}
        assert params["orbit"] == {"period": 5400.0, "eccentricity": 0.0}        # 90 min
        assert params["ctrl"]["kp_x"] == pytest.approx(kp, rel=4e-16) and params["ctrl"]["law"] == 1
        assert system.scenario.algorithm == "jacobi" and system.scenario.step == 1.0
    res = run_ssp(osp_style_ssp, stop_time=60.0)
    assert res.verdict == "completed"
    assert any("OSP FixedStepMaster: step 1.0 s" in w for w in res.summary["warnings"])
    # the same system written as a flexfmu scenario: period in s, kp_x doubled instead of pitch, the
    # torque offset as a constant disturbance torque, the OSP master's Jacobi exchange
    toml = tmp_path / "ref.toml"
    toml.write_text(f"""
name = "ref"
[experiment]
stop_time = 60.0
step = 1.0
algorithm = "jacobi"
[[fmus]]
name = "orbit"
fmu = "{ssp_fmus['orbit']}"
parameters = {{ period = 5400.0, eccentricity = 0.0 }}
[[fmus]]
name = "sc"
fmu = "{ssp_fmus['sfu']}"
parameters = {{ torque_dist_x = 0.002 }}
[[fmus]]
name = "ctrl"
fmu = "{ssp_fmus['controller']}"
parameters = {{ kp_x = {2 * kp!r}, law = 1 }}
""" + "".join(f'[[connections]]\nfrom = "{a}"\nto = "{b}"\n' for a, b in [
        ("orbit.theta_dot", "sc.theta_dot"), ("orbit.mu_over_R3", "sc.mu_over_R3")]
        + [(f"sc.{v}", f"ctrl.{v}") for v in ("pitch", "roll", "yaw", "pitch_rate", "roll_rate", "yaw_rate")]
        + [(f"ctrl.torque_{a}", f"sc.torque_ctrl_{a}") for a in "xyz"]))
    ref = run(toml, stop_time=60.0)
    assert res.data.dtype.names == ref.data.dtype.names
    for n in ("sc.pitch", "sc.pitch_rate", "ctrl.torque_x", "sc.B1.tip"):
        peak = np.abs(ref.data[n]).max()
        assert peak > 0, n
        assert np.abs(res.data[n] - ref.data[n]).max() <= 1e-12 * peak, n
    # a wrong conversion would be far off: with the controller's pitch in deg not converted back
    # the pitch torque would be 57x, with no transformation half
    t = ref.data["ctrl.torque_x"]
    assert abs(t[-1]) > 1e-4 and abs(ref.data["sc.pitch"][-1]) > 1e-6


MASTER = """
name = "master-settings"
description = "every master setting SSP has no element for"
[experiment]
stop_time = 12.0
step = 0.5
algorithm = "jacobi"
extrapolation = 1
orbit_period = 5400.0
#ADAPTIVE
[[fmus]]
name = "orbit"
fmu = "orbit"
rate = RATE
[fmus.parameters]
period = 5400.0
[[fmus]]
name = "sc"
fmu = "sfu"
[fmus.parameters]
pitch0 = 0.01
"B1.deploy_duration" = 300.0
[[connections]]
from = "orbit.theta_dot"
to = "sc.theta_dot"
[record]
variables = ["sc.pitch", "sc.B1.length"]
interval = 1.0
[[stop]]
variable = "sc.pitch"
limit = 0.5
verdict = "stopped"
"""


ADAPTIVE = "[experiment.adaptive]\nrtol = 1e-5\natol = 1e-9\nmin_ticks = 2\nmax_ticks = 64"


@pytest.mark.parametrize("adaptive,rate", [("", 2), (ADAPTIVE, 1)], ids=["multirate", "adaptive"])
def test_master_settings_survive_the_round_trip(tmp_path, fmu_dir, adaptive, rate):
    from flexfmu.cosim.scenario import load_scenario, scenario_to_dict
    from flexfmu.ssp.reader import open_ssp

    toml = tmp_path / "m.toml"
    toml.write_text(MASTER.replace("#ADAPTIVE", adaptive).replace("RATE", str(rate)))
    export_ssp(toml, tmp_path / "m.ssp", fmu_dir=fmu_dir)
    want = scenario_to_dict(load_scenario(toml))
    with open_ssp(tmp_path / "m.ssp") as s:
        got = scenario_to_dict(s.scenario)
    for d in (want, got):
        for f in d["fmus"]:
            f.pop("fmu")                                   # built-in name vs the extracted file
    assert got == want
    assert got["fmus"][1]["parameters"]["B1.deploy_duration"] == 300.0 and got["fmus"][0]["rate"] == rate


def test_cli_ssp_export(tmp_path, fmu_dir, capsys):
    out = tmp_path / "x1.ssp"
    assert main(["ssp", "export", str(X1), "--out", str(out), "--fmus", str(fmu_dir), "--parameters", "inline"]) == 0
    said = capsys.readouterr().out
    assert f"wrote {out}: 2 components (orbit, sc), 2 connections, 2 parameter values" in said
    root, names, _ = _ssd(out)
    assert errors(root, "ssd") == [] and names == ["SystemStructure.ssd", "resources/orbit.fmu", "resources/sfu.fmu"]
    assert main(["ssp", "export", str(X1), "--out", str(tmp_path / "x.zip"), "--fmus", str(fmu_dir)]) == 2
    assert "an SSP file name ends with .ssp" in capsys.readouterr().err


def test_python_api_runs_an_ssp_and_writes_a_format(tmp_path, fmu_dir):
    import flexfmu
    from flexfmu.exchange.results import read

    export_ssp(X1, tmp_path / "x1.ssp", fmu_dir=fmu_dir)
    res = flexfmu.run(tmp_path / "x1.ssp", {"orbit.eccentricity": 0.05}, stop_time=5.0, out=tmp_path / "o",
                      results_format="parquet")
    ref = flexfmu.run(X1, {"orbit.eccentricity": 0.05}, stop_time=5.0, fmus=fmu_dir)
    assert np.array_equal(res.data["sc.pitch"], ref.data["sc.pitch"])
    assert np.array_equal(read(tmp_path / "o" / "results.parquet").column("sc.pitch"), ref.data["sc.pitch"])
    with pytest.raises(ValueError, match="results_format 'xls' is not one of csv, parquet, mat, h5"):
        flexfmu.run(X1, stop_time=5.0, out=tmp_path / "p", fmus=fmu_dir, results_format="xls")
    assert not (tmp_path / "p").exists()
