"""Native FMUs as the default of `flexfmu build` and `flexfmu run` (issue 11): where each kind
is kept (``--fmus DIR``: native in DIR/native/, pythonfmu in DIR), the currency check of the
small native FMUs, the controller built for the spacecraft it measures, and the fallback to
pythonfmu without a C compiler."""
from __future__ import annotations

import json
import math
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from flexfmu.cli import main
from flexfmu.config import builtin_path
from flexfmu.cosim.run import controlled_spacecraft, fmu_folder, resolve_fmu, scenario_fmus
from flexfmu.cosim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]
B1 = ROOT / "scenarios" / "B1-sfu-deploy-in-plane.toml"
ORBIT_ONLY = """name = "orbit-only"
[experiment]
stop_time = 20.0
step = 10.0
[[fmus]]
name = "orbit"
fmu = "orbit"
[record]
variables = ["orbit.theta"]
"""
CONTROL = ["pitch", "roll", "yaw", "pitch_rate", "roll_rate", "yaw_rate"]


def _controlled(tmp_path, crafts: dict, links: dict) -> Path:
    """A scenario of spacecraft ``crafts`` (instance -> fmu) and a controller ``ctrl`` whose six
    attitude inputs come from ``links[instance]`` (a list of attitude names) per instance."""
    text = 'name = "controlled"\n[experiment]\nstop_time = 2.0\nstep = 1.0\n'
    for inst, fmu in crafts.items():
        text += f'[[fmus]]\nname = "{inst}"\nfmu = "{fmu}"\n'
    text += '[[fmus]]\nname = "ctrl"\nfmu = "controller"\n'
    for inst, names in links.items():
        for n in names:
            text += f'[[connections]]\nfrom = "{inst}.{n}"\nto = "ctrl.{n}"\n'
    p = tmp_path / "controlled.toml"
    p.write_text(text)
    return p


def _tool(path) -> str:
    return read_model_description(str(path)).generationTool


def test_run_builds_native_fmus_into_native_by_default(tmp_path, capsys):
    fmus = tmp_path / "fmus"
    rc = main(["run", str(B1), "--fmus", str(fmus), "--out", str(tmp_path / "o"), "--stop-time", "5", "--no-plots"])
    assert rc == 0
    captured = capsys.readouterr()
    assert f"building orbit.fmu, sfu.fmu into {fmus / 'native'}/ (missing" in captured.err
    assert sorted(p.name for p in (fmus / "native").glob("*.fmu")) == ["orbit.fmu", "sfu.fmu"]
    assert not list(fmus.glob("*.fmu"))                         # nothing of the pythonfmu kind
    for p in (fmus / "native").glob("*.fmu"):
        assert "(native, C" in _tool(p), p
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["verdict"] == "completed" and summary["time_reached"] == 5.0
    assert f"built orbit.fmu, sfu.fmu into {fmus / 'native'}" in captured.out
    # a second run reuses them: nothing built, nothing said
    rc = main(["run", str(B1), "--native", "--fmus", str(fmus), "--out", str(tmp_path / "o2"), "--stop-time", "2",
               "--no-plots"])
    captured = capsys.readouterr()
    assert rc == 0 and "building" not in captured.err and "rebuilding" not in captured.err
    assert "built" not in captured.out


def test_run_python_keeps_the_pythonfmu_fmus_in_the_folder_itself(tmp_path, capsys):
    p = tmp_path / "orbit_only.toml"
    p.write_text(ORBIT_ONLY)
    fmus = tmp_path / "fmus"
    assert main(["run", str(p), "--python", "--fmus", str(fmus), "--out", str(tmp_path / "py"), "--no-plots"]) == 0
    assert [x.name for x in fmus.glob("*.fmu")] == ["orbit.fmu"] and not (fmus / "native").exists()
    assert "PythonFMU" in _tool(fmus / "orbit.fmu")
    assert main(["run", str(p), "--fmus", str(fmus), "--out", str(tmp_path / "na"), "--no-plots"]) == 0
    assert "(native, C" in _tool(fmus / "native" / "orbit.fmu")
    assert "PythonFMU" in _tool(fmus / "orbit.fmu")             # the other kind's file untouched
    a = (tmp_path / "py" / "results.csv").read_text().splitlines()
    b = (tmp_path / "na" / "results.csv").read_text().splitlines()
    assert a[0] == b[0] == "time,orbit.theta" and len(a) == len(b) == 4           # t = 0, 10, 20 s
    for ra, rb in zip(a[1:], b[1:]):        # the default circular 5400 s orbit: theta = 2 pi t / 5400, both kinds
        t, theta_py, theta_native = float(ra.split(",")[0]), float(ra.split(",")[1]), float(rb.split(",")[1])
        assert theta_py == pytest.approx(2 * math.pi * t / 5400.0, rel=1e-13, abs=1e-15)
        assert theta_native == pytest.approx(theta_py, rel=1e-13, abs=1e-15)
    capsys.readouterr()


def test_run_refuses_native_and_python_together(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["run", str(B1), "--native", "--python", "--out", str(tmp_path / "o")])
    assert e.value.code == 2 and "not allowed with argument" in capsys.readouterr().err


def test_build_is_native_by_default(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["build", "sfu", "--no-orbit", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.glob("*.fmu")) == ["controller.fmu", "sfu.fmu"]
    md = read_model_description(str(out / "sfu.fmu"))
    assert md.modelExchange is not None and "(native, C" in md.generationTool
    assert "(native, C" in _tool(out / "controller.fmu")
    assert "all valid" in capsys.readouterr().out


def _with_build_info(src: Path, dest: Path, **changes) -> Path:
    """A copy of the FMU ``src`` whose resources/flexfmu_build.json has ``changes``."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dest, "w") as zout:
        for name in zin.namelist():
            data = zin.read(name)
            if name == "resources/flexfmu_build.json":
                data = json.dumps({**json.loads(data), **changes}).encode()
            zout.writestr(name, data)
    return dest


def test_small_native_fmus_are_checked_for_currency(native_small_fmus, tmp_path):
    from flexfmu.fmi.native_small import native_small_is_current

    sfu = builtin_path("sfu").read_text(encoding="utf-8")
    pmc = builtin_path("pmc").read_text(encoding="utf-8")
    orbit, ctrl = native_small_fmus["orbit"], native_small_fmus["controller"]
    assert native_small_is_current(orbit, "orbit") and native_small_is_current(ctrl, "controller", sfu)
    assert not native_small_is_current(ctrl, "controller", pmc)                 # another spacecraft
    assert not native_small_is_current(ctrl, "controller", sfu, {"q_angle": 2e4})   # other LQR weights
    assert not native_small_is_current(orbit, "controller") and not native_small_is_current(ctrl, "orbit")
    stale = _with_build_info(orbit, tmp_path / "stale.fmu", fingerprint="0" * 64)
    assert not native_small_is_current(stale, "orbit")
    assert not native_small_is_current(tmp_path / "missing.fmu", "orbit")


def test_a_stale_native_orbit_fmu_is_rebuilt_with_a_message(native_small_fmus, tmp_path, capsys):
    folder = fmu_folder(tmp_path, "native")
    folder.mkdir()
    _with_build_info(native_small_fmus["orbit"], folder / "orbit.fmu", fingerprint="0" * 64)
    p = resolve_fmu("orbit", tmp_path, tmp_path, kind="native")
    assert p == folder / "orbit.fmu"
    assert f"rebuilding {folder / 'orbit.fmu'} (built from other flexfmu sources" in capsys.readouterr().err
    from flexfmu.fmi.native_small import native_small_is_current

    assert native_small_is_current(p, "orbit")


def test_the_controller_is_built_for_the_spacecraft_it_measures(tmp_path):
    p = _controlled(tmp_path, {"craft": "pmc"}, {"craft": CONTROL})
    sc = load_scenario(p)
    assert controlled_spacecraft(sc, 1) == ("pmc", {})
    paths = scenario_fmus(sc, tmp_path / "fmus", kind="native")
    assert paths["ctrl"] == tmp_path / "fmus" / "native" / "pmc_controller.fmu"
    with zipfile.ZipFile(paths["ctrl"]) as z:
        assert z.read("resources/spacecraft.toml").decode() == builtin_path("pmc").read_text(encoding="utf-8")
    ins = {v.name for v in read_model_description(str(paths["ctrl"])).modelVariables if v.causality == "input"}
    assert "Bc.y1" in ins and "B1.z1" in ins            # pmc's modal coordinates for its LQR, not sfu's


def test_a_controller_of_a_spacecraft_variant_is_built_for_the_variant(tmp_path):
    p = _controlled(tmp_path, {"sc": "sfu"}, {"sc": CONTROL})
    p.write_text(p.read_text().replace('fmu = "sfu"\n', 'fmu = "sfu"\n[fmus.overrides]\n"B1.deploy.to" = 5.0\n'))
    sc = load_scenario(p)
    source, overrides = controlled_spacecraft(sc, 1)
    assert source == "sfu" and overrides == {"B1.deploy.to": 5.0}
    paths = scenario_fmus(sc, tmp_path / "fmus", kind="native")
    variant = paths["sc"].stem
    assert variant.startswith("sfu_") and paths["ctrl"].name == f"{variant}_controller.fmu"
    with zipfile.ZipFile(paths["ctrl"]) as z, zipfile.ZipFile(paths["sc"]) as zs:
        assert z.read("resources/spacecraft.toml") == zs.read("resources/spacecraft.toml")


def test_without_a_c_compiler_the_default_is_pythonfmu_with_a_warning(monkeypatch, capsys):
    from flexfmu.fmi import build as fb
    from flexfmu.native import build as core_build

    monkeypatch.setattr(core_build, "find_compiler", lambda: None)
    monkeypatch.setattr(fb, "_warned_no_compiler", False)
    assert fb.default_fmu_kind() == "python" and fb.default_fmu_kind() == "python"
    err = capsys.readouterr().err
    assert err.count("no C compiler found") == 1 and "using the pythonfmu FMUs" in err      # said once
    assert fb.fmu_kind_of("native") == "native"                # asked for: the build says what is missing


def test_a_cc_naming_no_compiler_is_said(monkeypatch):
    from flexfmu.fmi import build as fb

    monkeypatch.setenv("CC", "no-such-cc-h3")
    with pytest.raises(ValueError, match="native FMUs need a C compiler: CC='no-such-cc-h3': no such compiler"):
        fb.default_fmu_kind()


def test_a_batch_member_with_a_spacecraft_variant_gets_that_variants_controller(tmp_path):
    from flexfmu.batch.runner import _member_fmus
    from flexfmu.cosim.scenario import with_overrides

    base = load_scenario(_controlled(tmp_path, {"sc": "sfu"}, {"sc": CONTROL}))
    fmus = tmp_path / "fmus"
    base_paths = scenario_fmus(base, fmus, kind="native")
    assert base_paths["ctrl"].name == "controller.fmu"
    member = with_overrides(base, [("sc.overrides.B1.deploy.to", 5.0)])
    paths = _member_fmus(member, base, base_paths, fmus, {})
    assert paths["sc"].stem.startswith("sfu_") and paths["ctrl"].name == f"{paths['sc'].stem}_controller.fmu"
    same = _member_fmus(with_overrides(base, [("ctrl.law", 2)]), base, base_paths, fmus, {})
    assert same == base_paths                                       # a parameter only: the base's FMUs


def test_run_native_without_a_compiler_says_what_is_missing(monkeypatch, tmp_path, capsys):
    from flexfmu.native import build as core_build

    monkeypatch.setattr(core_build, "find_compiler", lambda: None)
    p = tmp_path / "orbit_only.toml"
    p.write_text(ORBIT_ONLY)
    assert main(["run", str(p), "--native", "--fmus", str(tmp_path / "fmus"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "fmus[0] (orbit)" in err and "orbit: the native FMU cannot be built: no C compiler found" in err
    assert "flexfmu run --python runs the pythonfmu FMUs" in err and "Traceback" not in err
