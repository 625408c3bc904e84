"""tools/reproduction_report.py: its formulas against closed forms, the parser of the study's
results, and the generator itself in --fast mode (shortened runs, the same code path)."""
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

TOOLS = Path(__file__).resolve().parents[1] / "tools"
sys.path.insert(0, str(TOOLS))

from reproduction import formulas as F  # noqa: E402
from reproduction.study_results import StudyResultsError, numbers, parse, uncovered  # noqa: E402

SHARED = Path(__file__).resolve().parents[2] / "shared" / "reference" / "study-results.md"
VENDORED = Path(__file__).resolve().parents[1] / "tools" / "reproduction" / "study-results.md"
STUDY = SHARED if SHARED.is_file() else VENDORED      # a clone without ../shared uses the tool's copy


@pytest.mark.skipif(not SHARED.is_file(), reason=f"no {SHARED} to compare the tool's copy with")
def test_the_tools_copy_of_the_study_results_is_the_shared_file():
    assert VENDORED.read_bytes() == SHARED.read_bytes(), f"{VENDORED} is stale: copy {SHARED} over it"
N = 2 * math.pi / 5400.0


# ------------------------------------------------------------------ momentum bound
def test_momentum_bound_matches_the_closed_form_of_a_linear_inertia_history():
    # I(t) = I0 (1 + a t): integral_0^T n (1 / (1 + a t) - 1) dt = n (ln(1 + a T) / a - T)
    I0, a, T = 8000.0, 1e-3, 600.0
    t = np.linspace(0.0, T, 6001)
    b = F.momentum_bound(t, I0 * (1 + a * t), N)
    exact = N * (math.log(1 + a * T) / a - T)
    assert b[0] == 0.0
    assert b[-1] == pytest.approx(exact, rel=1e-6)
    assert np.all(np.diff(b) < 0)                  # a growing inertia only ever lags the orbit


def test_momentum_bound_is_zero_for_a_constant_inertia_and_rejects_bad_samples():
    t = np.linspace(0, 10, 11)
    assert np.all(F.momentum_bound(t, np.full(11, 5.0), N) == 0.0)
    with pytest.raises(ValueError, match="increase"):
        F.momentum_bound(t[::-1], np.full(11, 5.0), N)
    with pytest.raises(ValueError, match="one length"):
        F.momentum_bound(t, np.full(5, 5.0), N)


def test_rigid_pitch_without_gravity_gradient_follows_the_momentum_bound():
    # with dI = 0 the pitch equation is d/dt(I (n + psi')) = 0: psi(t) is the momentum bound itself
    t = np.linspace(0.0, 600.0, 601)
    I_fn = lambda s: 8000.0 * (1 + 1e-3 * s)
    psi, _ = F.rigid_pitch(t, I_fn, lambda s: 0.0, N, inertia_rate_fn=lambda s: 8.0)
    assert psi[-1] == pytest.approx(F.momentum_bound(t, I_fn(t), N)[-1], rel=1e-6)


def test_rigid_pitch_of_a_constant_inertia_librates_at_the_gravity_gradient_frequency():
    # small pitch: psi'' = -3 n^2 dI / I psi, period 2 pi / (n sqrt(3 dI / I))
    I, dI = 10000.0, 6000.0
    w = N * math.sqrt(3 * dI / I)
    t = np.linspace(0.0, 2 * math.pi / w, 2001)
    psi, rate = F.rigid_pitch(t, lambda s: I, lambda s: dI, N, psi0=1e-4)
    assert psi[-1] == pytest.approx(1e-4, rel=1e-4)
    assert psi[1000] == pytest.approx(-1e-4, rel=1e-3)     # half a period


def test_swing_after_is_the_pendulum_amplitude_and_inf_past_the_barrier():
    I, dI = 10000.0, 6000.0
    # released at 0 with rate r: sin^2 psi_max = I r^2 / (3 n^2 dI)
    r = 0.5 * N
    assert F.swing_after(0.0, r, I, dI, N) == pytest.approx(math.asin(math.sqrt(I * r * r / (3 * N * N * dI))))
    assert F.swing_after(0.3, 0.0, I, dI, N) == pytest.approx(0.3)
    assert math.isinf(F.swing_after(0.0, 2 * N, I, dI, N))
    # the barrier is the energy that reaches 90 deg exactly
    assert F.libration_energy(I, dI, N, math.pi / 2, 0.0) == pytest.approx(F.tumble_barrier(dI, N))


# ------------------------------------------------------------------ alpha / omega
def test_alpha_over_omega_of_a_pure_sinusoid_is_its_angular_frequency():
    W, f = 3e-5, 0.193
    Om = 2 * math.pi * f
    t = np.arange(0.0, 200.0, 0.05)
    omega = W * np.sin(Om * t)
    alpha = W * Om * np.cos(Om * t)
    assert F.alpha_over_omega(np.max(np.abs(alpha)), np.max(np.abs(omega))) == pytest.approx(Om, rel=1e-3)
    assert F.rms_ratio(omega, alpha) == pytest.approx(Om, rel=1e-2)
    assert F.dominant_frequency(t, omega) == pytest.approx(Om, rel=2e-3)


def test_rms_ratio_of_two_harmonics_lies_between_their_frequencies():
    t = np.arange(0.0, 400.0, 0.02)
    w1, w2 = 0.6, 3.2
    x = np.sin(w1 * t) + 0.5 * np.sin(w2 * t)
    dx = w1 * np.cos(w1 * t) + 0.5 * w2 * np.cos(w2 * t)
    assert w1 < F.rms_ratio(x, dx) < w2
    assert F.rms_ratio(x, dx) == pytest.approx(math.sqrt((w1 ** 2 + 0.25 * w2 ** 2) / 1.25), rel=1e-2)


def test_unit_conversions():
    assert F.ugpm_to_rad_s2(1e6) == pytest.approx(9.80665)
    assert F.deg_s_to_rad_s(180.0) == pytest.approx(math.pi)


# ------------------------------------------------------------------ cantilever and inertia
def test_tip_normalised_cantilever_mode_has_a_quarter_of_the_mass():
    xi = np.linspace(0.0, 1.0, 20001)
    phi = F.cantilever_shape(xi)
    assert phi[0] == pytest.approx(0.0, abs=1e-12) and phi[-1] == pytest.approx(1.0)
    y = phi ** 2
    assert np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(xi)) == pytest.approx(0.25, rel=1e-6)
    k = F.cantilever_tip_stiffness(57.0, 0.185)
    assert F.deflection_cap(0.5 * k * 0.02 ** 2, 57.0, 0.185) == pytest.approx(0.02)


def test_table2_inertia_reproduces_table2_at_both_lengths():
    t2 = F.SfuInertia("table2")
    I = t2.body(3.0, 3.0)
    # flexfmu's sfu geometry: roots at l_c / 2 = 2.45 m, stowed stacks at s = 2.0 m; the channels
    # between them are part of B_c's tabulated "after" inertia at both lengths
    mu, r, s = 57.0 / 9.7, 2.45, 2.0
    assert (t2.r_root, t2.r_stow) == (r, s)
    # B_c + stowed stack at 3 m is Table 2's "before" body (7839.2, 4410, 6079.2) to its 78.74/78.8 kg
    stowed = 7524.0 + 2 * mu * 6.7 * s * s
    assert stowed == pytest.approx(7839.2, rel=1e-4)
    pedal3 = 68.7 * (mu * 3 / 17.6) + 2 * r * mu * 9 / 2 + r * r * mu * 3
    assert I[0] == pytest.approx(stowed + 2 * pedal3, rel=1e-9)
    I9 = t2.body(9.7, 9.7)
    assert I9[0] == pytest.approx(7524.0 + 2 * (2321.0 + 2 * r * 57.0 * 9.7 / 2 + r * r * 57.0), rel=1e-9)
    assert I9[1] == pytest.approx(4410.0 + 2 * 20.0)
    # symmetric: no centre-of-mass shift; one pedal out shifts it and lowers I_xx about it
    one = t2.body(3.0, 9.7)
    assert one[0] < 0.5 * (I[0] + I9[0])


def test_uniform_inertia_is_flexfmus_sfu_and_swaps_the_channels():
    """The "uniform" body equals flexfmu's model of sfu (J at p = 0 before and after the
    deployment); another stowage radius swaps the default channels for its own rod."""
    import numpy as np

    from flexfmu.config import load_spacecraft
    from flexfmu.dynamics.eom import kinematics, mass_terms
    from flexfmu.dynamics.structure import build

    model = build(load_spacecraft("sfu"))
    z = np.zeros(2)
    u = F.SfuInertia("uniform")
    for t, l in ((0.0, 3.0), (601.0, 9.7)):
        J = mass_terms(model, kinematics(model, t, z, z)).J
        np.testing.assert_allclose(u.body(l, l), np.diag(J), rtol=1e-12)
    mu = 57.0 / 9.7
    a = F.SfuInertia("table2", r_root=2.45, r_stow=1.0).body(9.7, 9.7)
    b = F.SfuInertia("table2").body(9.7, 9.7)
    rod = lambda lo: mu * (2.45 - lo) * (lo * lo + lo * 2.45 + 2.45 ** 2) / 3
    assert a[0] - b[0] == pytest.approx(2 * (rod(1.0) - rod(2.0)), rel=1e-12)


def test_pitch_axes_out_of_plane_leaves_the_pitch_inertia_unchanged_by_a_deployment():
    for model in ("table2", "uniform"):
        s = F.SfuInertia(model)
        p3, d3 = F.pitch_axes(s.body(3.0, 3.0), "out-of-plane")
        p9, d9 = F.pitch_axes(s.body(9.7, 9.7), "out-of-plane")
        assert p9 == pytest.approx(p3, rel=1e-12)
        assert d3 < 0 and d9 < 0                       # the out-of-plane attitude is a pitch saddle
    with pytest.raises(ValueError, match="orientation"):
        F.pitch_axes((1, 2, 3), "sideways")
    with pytest.raises(ValueError, match="pedal"):
        F.SfuInertia("wooden")


# ------------------------------------------------------------------ the study's results file
def test_numbers_skip_names_and_keep_signed_and_exponent_forms():
    assert numbers("B2 ε4x peak 2.5 cm; Roll −12.9° MB-1 0.3e-6 deg/s; 1–10 ug") == ["2.5", "-12.9", "0.3e-6", "1", "10"]


def test_parse_reports_a_malformed_row_with_file_and_line(tmp_path):
    p = tmp_path / "r.md"
    p.write_text("## Case B\n\n| case | reported |\n|---|---|\n| B1 x | 1 cm | extra |\n")
    with pytest.raises(StudyResultsError, match=r"r\.md:5: .*2 cells"):
        parse(p)
    p.write_text("## nothing\n")
    with pytest.raises(StudyResultsError, match="no case rows"):
        parse(p)


def test_uncovered_names_the_numbers_no_quote_has(tmp_path):
    p = tmp_path / "r.md"
    p.write_text("## Case B\n\n| case | reported |\n|---|---|\n| B1 deploy | Pitch −63°. Tip 0.0025 cm. |\n")
    (cell,) = parse(p)
    assert uncovered(cell, ["Pitch −63°"]) == ["0.0025"]
    assert uncovered(cell, ["Pitch −63°", "Tip 0.0025 cm"]) == []
    with pytest.raises(StudyResultsError, match="not in the reported text"):
        uncovered(cell, ["Pitch −64°"])


def test_report_refuses_a_missing_or_uncovered_results_file(tmp_path, capsys):
    import reproduction_report as R

    assert R.main(["--study-results", str(tmp_path / "none.md"), "--out", str(tmp_path)]) == 2
    assert "none.md: cannot read it" in capsys.readouterr().err
    p = tmp_path / "r.md"
    p.write_text("## Case B\n\n| case | reported |\n|---|---|\n| B1 deploy | Pitch minimum −63°. Tip 7.5 cm. |\n")
    assert R.main(["--study-results", str(p), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "r.md:5: B1: numbers with no row: ['7.5']" in err
    assert not (tmp_path / "reproduction.md").exists()


needs_study = pytest.mark.skipif(not STUDY.is_file(), reason=f"the study's results are not at {STUDY}")


@needs_study
def test_every_number_of_the_study_has_a_row():
    import reproduction_report as R

    problems, summary = R.coverage(R.rows_spec(), STUDY)
    assert problems == []
    assert len(summary) == 5
    cases = {c.case for c in parse(STUDY) if c.kind == "case"}
    assert cases == {f"A{i}" for i in range(1, 5)} | {f"B{i}" for i in range(1, 9)}


# ------------------------------------------------------------------ the generator, fast mode
@pytest.fixture(scope="module")
def fast_report(tmp_path_factory, fmu_dir):
    import reproduction_report as R

    out = tmp_path_factory.mktemp("reproduction")
    rc = R.main(["--fast", "--out", str(out), "--fmus", str(fmu_dir), "--study-results", str(STUDY)])
    return rc, out


@needs_study
def test_fast_report_has_a_row_per_number_a_verdict_and_an_explanation(fast_report):
    import reproduction_report as R

    rc, out = fast_report
    assert rc == 0
    page = (out / "reproduction.md").read_text()
    data = json.loads((out / "reproduction" / "rows.json").read_text())
    assert data["fast"] is True
    rows = data["rows"]
    assert len(rows) == len(R.rows_spec())
    for r in rows:
        assert r["verdict"] in R.VERDICTS
        assert r["quote"] in page
        if r["verdict"] in ("same conclusion", "contradicted"):
            assert r["explanation"], r
            assert f"### {r['explanation'].replace('_', '-')}" in page
    assert [c["claim"] for c in data["conclusions"]] == [c.text for c in parse(STUDY) if c.kind == "summary"]
    for key in R.SCEN.values():
        assert (out / "reproduction" / f"{key}.png").is_file()
    assert "## Extra runs: initial libration errors" in page
    # every table line of the rows has its 8 cells (a literal | in a cell would split it)
    rows_md = page.split("## Rows")[1].split("## The study's conclusions")[0]
    for line in rows_md.splitlines():
        if line.startswith("| "):
            assert len(line.replace("\\|", "").split("|")) == 10, line


@needs_study
def test_fast_report_momentum_bound_matches_flexfmu_with_gravity_off(fast_report):
    rc, out = fast_report
    page = (out / "reproduction.md").read_text()
    # the bound of flexfmu's own inertia equals its gravity-off pitch (to the pedals' elastic share)
    line = next(x for x in page.splitlines() if "with gravity off" in x)
    rel = float(line.split("relative difference ")[1].split(",")[0])
    assert rel < 1e-3


# ------------------------------------------------------------------ the formulas against flexfmu itself
def test_out_of_plane_saddle_rate_is_the_gravity_gradient_formula_of_the_model_inertia():
    from flexfmu.config import load_spacecraft
    from flexfmu.dynamics.linear import linearize
    from flexfmu.dynamics.structure import build

    Ip, dI = F.pitch_axes(F.SfuInertia("uniform").body(9.7, 9.7), "out-of-plane")
    lam = N * math.sqrt(3 * -dI / Ip)                # psi'' = 3 n^2 |dI| / I psi
    sc = load_spacecraft("sfu", overrides={"orientation": "out-of-plane"})
    ev = linearize(build(sc), sc.orbit.to_orbit()).eigenvalues()
    assert np.max(ev.real) == pytest.approx(lam, rel=1e-3)


def test_rigid_pitch_with_the_model_inertia_gives_flexfmus_b1_swing():
    import reproduction_report as R
    from flexfmu.config import load_spacecraft
    from flexfmu.dynamics.structure import build
    from flexfmu.simulate import simulate

    h = R.sfu_history(R.Settings(), "uniform")
    psi, _ = h.rigid()
    sc = load_spacecraft("sfu")
    res = simulate(build(sc), sc.orbit.to_orbit(), stop_time=2700.0, output_interval=5.0)
    # the elastic pedals change the swing by ~1e-5 of it (measured 6e-6)
    assert psi.min() == pytest.approx(res.column("pitch").min(), rel=1e-4)


def test_the_stowage_verdict_follows_the_runs():
    import reproduction_report as R

    deg = math.radians
    runs = [dict(r=2.45, r_stow=rs, b1_min=-deg(18), b7_max=deg(p), verdicts=("completed", "completed"), peak=deg(p))
            for rs, p in ((1.0, 61.9), (2.0, 53.0), (2.45, 48.6))]
    text = R.stowage_verdict(runs)
    assert "survive every geometry" in text and "all 6 runs completed" in text
    assert "61.9° (roots at 2.45 m, stacks at 1 m), 28.1° short" in text
    assert "falls as the stack moves outward" in text
    runs[1]["b7_max"] = deg(70.0)                           # not monotonic any more
    assert "does not change monotonically" in R.stowage_verdict(runs)
    runs[0]["verdicts"] = ("completed", "tumbled")
    text = R.stowage_verdict(runs)
    assert "do not survive every geometry" in text and "roots 2.45 m / stacks 1 m (completed/tumbled)" in text
