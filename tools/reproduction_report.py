"""Set every number the study reports beside flexfmu's, with the reason for each difference.

    python tools/reproduction_report.py [--fast] [--out DIR] [--fmus DIR] [--study-results FILE]

Writes DIR/reproduction.md (default docs/) and its plots under DIR/reproduction/, plus
DIR/reproduction/rows.json (the rows as data).  Every value comes from a run made here:
scenarios through ``flexfmu.run`` (the FMUs and the master), ``flexfmu modes`` (through
``flexfmu.fem.analysis.analyse``), ``flexfmu linearize`` (``flexfmu.dynamics.linear``) and, for
the sensitivity sweeps that change the spacecraft's geometry, the monolithic
``flexfmu.simulate`` (the same compiled core; a geometry change would otherwise build one FMU
per point).  The formulas are in tools/reproduction/formulas.py (unit-tested).

``--fast`` shortens every run (B cases 40 s, A cases 5 s) and keeps the same code path: the CI
test (tests/test_reproduction_report.py) runs it.  The study's numbers are read from
../shared/reference/study-results.md; every number there must be quoted by a row (else exit 2).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from reproduction import formulas as F  # noqa: E402
from reproduction.study_results import parse, uncovered  # noqa: E402

SHARED_STUDY_RESULTS = ROOT.parent / "shared" / "reference" / "study-results.md"
#: a byte-identical copy kept with the tool, for clones without ../shared (tests hold them equal)
VENDORED_STUDY_RESULTS = Path(__file__).resolve().parent / "reproduction" / "study-results.md"
STUDY_RESULTS = SHARED_STUDY_RESULTS if SHARED_STUDY_RESULTS.is_file() else VENDORED_STUDY_RESULTS
DEG = 180.0 / math.pi
N_SFU = 2 * math.pi / 5400.0            # rad/s: the SFU's 90-minute circular orbit
PERIOD_SFU = 5400.0
DRIFT_LIMIT = 0.872e-4                   # rad/s (study section 5)
ALPHA_LIMIT = 1.0                        # ug/m
TOL = 0.10                               # "reproduced": within 10 %
FACTOR = 3.0                             # "same conclusion" for a magnitude: within a factor 3
VERDICTS = ("reproduced", "same conclusion", "contradicted", "not evaluated")

SCEN = {
    "A1": "A1-pmc-boom-vertical", "A2": "A2-pmc-boom-horizontal", "A3": "A3-pmc-stinger-vertical",
    "A4": "A4-pmc-stinger-normal",
    "B1": "B1-sfu-deploy-in-plane", "B2": "B2-sfu-deploy-out-of-plane", "B3": "B3-sfu-deploy-B2-only-in-plane",
    "B4": "B4-sfu-deploy-B2-only-out-of-plane", "B5": "B5-sfu-retrieve-out-of-plane-5min",
    "B6": "B6-sfu-retrieve-out-of-plane-10min", "B7-5": "B7-sfu-retrieve-in-plane-5min",
    "B7-10": "B7-sfu-retrieve-in-plane-10min", "B7-20": "B7-sfu-retrieve-in-plane-20min",
    "B8-in": "B8-sfu-retrieve-B2-only-in-plane", "B8-out": "B8-sfu-retrieve-B2-only-out-of-plane",
}
B_RUNS = [k for k in SCEN if k.startswith("B")]
OUT_OF_PLANE = {"B2", "B4", "B5", "B6", "B8-out"}


# ============================================================================ settings
@dataclass(frozen=True)
class Settings:
    """What to run: ``fast`` shortens every run (the same code path); stop times in s (None: the
    scenario's own); ``errors_deg`` the extra runs' initial libration errors [deg]."""

    fast: bool = False
    fmus: Optional[Path] = None
    roots_m: tuple = (1.0, 2.0, 2.45)
    stowage_m: tuple = (1.0, 2.0)        # stack radii swept with the roots at B_c's faces (2.45 m)

    @property
    def errors_deg(self):
        return (1.0,) if self.fast else (0.1, 1.0)

    @property
    def dpi(self):
        return 50 if self.fast else 90

    @property
    def b_stop(self):
        return 40.0 if self.fast else None

    @property
    def a_stop(self):
        return 5.0 if self.fast else None

    @property
    def long_stop(self):
        return 60.0 if self.fast else 1.5 * PERIOD_SFU

    @property
    def deploy_stop(self):
        return 40.0 if self.fast else 600.0


# ============================================================================ runs
@dataclass
class Run:
    """One run's recording: ``t`` [s], ``v`` variable -> samples (spacecraft variables without the
    ``sc.`` prefix), its verdict and message, and the wall time [s]."""

    name: str
    verdict: str
    message: str
    t: np.ndarray
    v: dict
    wall: float

    def col(self, name):
        if name not in self.v:
            raise KeyError(f"run {self.name}: no recorded variable {name!r}; recorded: {sorted(self.v)}")
        return self.v[name]

    def window(self, after=None):
        return self.t >= after if after is not None else np.ones(self.t.size, bool)

    def peak(self, name, after=None):
        x = self.col(name)[self.window(after)]
        return float(np.max(np.abs(x))) if x.size else math.nan

    def min(self, name, after=None):
        x = self.col(name)[self.window(after)]
        return float(np.min(x)) if x.size else math.nan

    def max(self, name, after=None):
        x = self.col(name)[self.window(after)]
        return float(np.max(x)) if x.size else math.nan

    def pp(self, name, after=None):
        x = self.col(name)[self.window(after)]
        return float(np.max(x) - np.min(x)) if x.size > 1 else math.nan

    def end(self, name):
        return float(self.col(name)[-1])

    def transition_end(self):
        """Time [s] the last pedal length change ends (deployment or retrieval), from the recording."""
        moving = np.zeros(self.t.size - 1, bool)
        for k in ("B1.length", "B2.length"):
            if k in self.v:
                moving |= np.abs(np.diff(self.v[k])) > 1e-9
        idx = np.nonzero(moving)[0]
        return float(self.t[idx[-1] + 1]) if idx.size else 0.0

    def after_transition(self):
        """Start [s] of the window after the deployment or retrieval (NaN when the run ends first)."""
        te = self.transition_end()
        return te + 1.0 if te + 1.0 < self.t[-1] and self.transition_complete() else math.nan

    def transition_complete(self):
        for k in ("B1.length", "B2.length"):
            if k in self.v and abs(self.v[k][-1] - self.v[k][-2]) > 1e-9:
                return False
        return True

    def tumble_time(self, limit=math.pi / 2):
        """First time [s] |pitch| or |roll| reaches ``limit`` [rad]; inf when never."""
        hit = np.abs(self.col("pitch")) >= limit
        if "roll" in self.v:
            hit |= np.abs(self.col("roll")) >= limit
        return float(self.t[np.argmax(hit)]) if hit.any() else math.inf


class Runner:
    """Runs scenarios through ``flexfmu.run`` (in memory) and keeps each result once."""

    def __init__(self, settings: Settings):
        self.s = settings
        self.cache: dict = {}
        self.log: list = []

    def scenario(self, key, overrides=(), stop_time=None, label=None):
        stem = SCEN[key]
        if stop_time is None:
            stop_time = self.s.a_stop if key.startswith("A") else self.s.b_stop
        ck = (stem, tuple(overrides), stop_time)
        if ck in self.cache:
            return self.cache[ck]
        import flexfmu

        t0 = time.perf_counter()
        res = flexfmu.run(str(ROOT / "scenarios" / f"{stem}.toml"), list(overrides), stop_time=stop_time,
                          fmus=self.s.fmus)
        wall = time.perf_counter() - t0
        d = res.data
        v = {n[3:] if n.startswith("sc.") else n: np.asarray(d[n], float) for n in d.dtype.names if n != "time"}
        run = Run(label or stem, res.verdict, res.message, np.asarray(d["time"], float), v, wall)
        self.cache[ck] = run
        self.log.append((run.name, " ".join(f"{k}={v_}" for k, v_ in overrides), stop_time, run.verdict, wall))
        return run

    def monolithic(self, spacecraft, overrides, stop_time, interval=1.0, label=""):
        """A ``flexfmu.simulate`` run (the geometry sweeps); returns a Run."""
        from flexfmu.config import load_spacecraft
        from flexfmu.dynamics.structure import build
        from flexfmu.simulate import simulate

        ck = ("mono", spacecraft, tuple(sorted((k, str(v_)) for k, v_ in overrides.items())), stop_time)
        if ck in self.cache:
            return self.cache[ck]
        t0 = time.perf_counter()
        sc = load_spacecraft(spacecraft, overrides=overrides)
        r = simulate(build(sc), sc.orbit.to_orbit(), stop_time=stop_time, output_interval=interval)
        run = Run(label or f"simulate {spacecraft}", r.verdict, r.message, np.asarray(r.t, float),
                  {n: np.asarray(r.y[:, i], float) for i, n in enumerate(r.names)}, time.perf_counter() - t0)
        self.cache[ck] = run
        self.log.append((run.name, " ".join(f"{k}={v_}" for k, v_ in overrides.items()), stop_time, run.verdict,
                         run.wall))
        return run


def errors_overrides(eps_deg):
    e = math.radians(eps_deg)
    return (("sc.pitch0", e), ("sc.roll0", e), ("sc.yaw0", e))


# ============================================================================ rows
@dataclass(frozen=True)
class Row:
    """One reported number (or claim) of the study beside flexfmu's.

    ``quote`` is the study's text (a part of its cell in study-results.md); ``quantity`` flexfmu's
    definition (variable, window, sampling); ``study`` the study's value in ``unit`` (None for a
    claim); ``kind`` "value", "over" (the study says "over X") or "under" ("under X"/"small");
    ``same`` the criterion for "same conclusion": ("factor", f) same magnitude within f,
    ("limit", L) the same side of the requirement L, ("below", x) flexfmu's value below x;
    ``claim`` for a claim row: ctx -> (holds, flexfmu's text); ``explain`` the explanation id."""

    case: str
    quote: str
    quantity: str
    unit: str
    study: Optional[float]
    value: Optional[Callable] = None
    kind: str = "value"
    same: tuple = ("factor", FACTOR)
    claim: Optional[Callable] = None
    explain: str = ""


def _deg(x):
    return x * DEG


def rows_spec() -> list[Row]:
    """Every reported result of study-results.md as a row (the quotes are checked against it)."""
    R = []
    a = R.append
    # ---------------------------------------------------------------- finite elements
    a(Row("FE", 'MB-1: "24 modes (besides the rigid body modes) below 5 Hz"',
          "elastic modes below 5 Hz, `flexfmu modes mb1` (consistent mass, h = 2.5 m)", "modes", 24.0,
          lambda c: c.fe["count"], same=("factor", 1.1), explain="fe"))
    a(Row("FE", "The first elastic mode is the arrays' fundamental symmetric bending",
          "dominant component of MB-1's first elastic mode (modal kinetic energy)", "", None,
          claim=lambda c: (c.fe["first"]["dominant"] in ("B6", "B7"),
                           f"{c.fe['first']['dominant']} ({c.fe['first']['frequency_hz']:.4f} Hz, "
                           f"{100 * c.fe['first']['dominant_share']:.0f} % of the energy); first array mode "
                           f"{c.fe['first_array_hz']:.4f} Hz"), explain="fe_first"))
    a(Row("FE", "Appendage modes are little affected by the assembly stage",
          "spread of the first PV-array-dominated frequency over MB-1, MB-2, MB-3, PMC", "", None,
          claim=lambda c: (c.fe_stages["array_spread"] < TOL,
                           f"spread {100 * c.fe_stages['array_spread']:.1f} %"), explain="fe_stages"))
    a(Row("FE", "Truss bending frequencies change with the truss growth and the module cluster",
          "spread of the first truss-dominated frequency over the four stages", "", None,
          claim=lambda c: (c.fe_stages["truss_spread"] > TOL,
                           f"spread {100 * c.fe_stages['truss_spread']:.0f} %"), explain="fe_stages"))
    # ---------------------------------------------------------------- requirements
    a(Row("requirements", "a drift rate apart from the orbital rate below 0.005 deg/s (0.872e-4 rad/s)",
          "the limit applied to flexfmu's |omega_rel| (rows A1-A4)", "rad/s", 0.872e-4,
          lambda c: math.radians(0.005), explain=""))
    a(Row("requirements", "angular accelerations below 1 ug/m for a 1–10 ug environment at about 10 m from O_c",
          "the limit applied to |alpha| (rows A1-A4); the lab point `lab` is 10 m from O_c", "ug/m", 1.0,
          lambda c: 1.0, explain=""))
    # ---------------------------------------------------------------- case A
    def pk(k, var, scale=1.0):
        return lambda c: c.runs[k].peak(var) * scale
    def pkmax(k, vars_, scale=1.0):
        return lambda c: max(c.runs[k].peak(v) for v in vars_) * scale
    dps = DEG
    a(Row("A1", "Pitch excited with high-frequency harmonics", "dominant frequency of pitch rate omega_rel_x", "",
          None, claim=lambda c: (c.aw["A1"]["f_dom_hz"] > 0.05,
                                 f"dominant {c.aw['A1']['f_dom_hz']:.3f} Hz (the orbital rate is "
                                 f"{1 / 5562.8:.2e} Hz)"), explain="alpha_omega"))
    a(Row("A1", "Stinger δ1y about 0.6 cm peak-to-peak", "max - min of `B1.tip_y` over the run, 0.5 s samples",
          "cm", 0.6, lambda c: c.runs["A1"].pp("B1.tip_y") * 100, explain="energy_cap"))
    a(Row("A1", "PV array radiators ε4x peak 2.5 cm", "peak |`B4.tip`|, |`B5.tip`|", "cm", 2.5,
          pkmax("A1", ("B4.tip", "B5.tip"), 100), explain="energy_cap"))
    a(Row("A1", "Max ω_x 0.004 deg/s", "peak |`omega_rel_x`| (rate apart from the orbital rate)", "deg/s", 0.004,
          pk("A1", "omega_rel_x", dps), same=("limit", 0.005), explain="alpha_omega"))
    a(Row("A1", "max α_x 500 ug/m", "peak |`alpha_x_ugpm`|", "ug/m", 500.0, pk("A1", "alpha_x_ugpm"),
          same=("limit", ALPHA_LIMIT), explain="alpha_omega"))
    a(Row("A1", "Microgravity near the power-boom centre over 1000 ug", "peak |`lab.acc`| (10 m from O_c)", "ug",
          1000.0, pk("A1", "lab.acc"), kind="over", same=("limit", 10.0), explain="acc"))
    a(Row("A2", "Pitch negligible", "excess peak |pitch| over the rest run, A2 / A1", "", None,
          claim=lambda c: (c.excess["A2"]["pitch"] < 0.1 * c.excess["A1"]["pitch"],
                           f"A2/A1 = {c.excess['A2']['pitch'] / c.excess['A1']['pitch']:.2f}"),
          explain="baseline"))
    a(Row("A2", "Stinger δ1y 0.01 cm", "peak |`B1.tip_y`|", "cm", 0.01, pk("A2", "B1.tip_y", 100),
          explain="energy_cap"))
    a(Row("A2", "PV array radiator ε4x 0.1 cm", "peak |`B4.tip`|, |`B5.tip`|", "cm", 0.1,
          pkmax("A2", ("B4.tip", "B5.tip"), 100), explain="energy_cap"))
    a(Row("A2", "Station radiators ε2x 1 cm", "peak |`B2.tip`|, |`B3.tip`|", "cm", 1.0,
          pkmax("A2", ("B2.tip", "B3.tip"), 100), explain="energy_cap"))
    a(Row("A2", "PV arrays ε6x 2.5 cm", "peak |`B6.tip`| .. |`B9.tip`|", "cm", 2.5,
          pkmax("A2", ("B6.tip", "B7.tip", "B8.tip", "B9.tip"), 100), explain="energy_cap"))
    a(Row("A2", "ω_x 2e-4 deg/s", "peak |`omega_rel_x`|", "deg/s", 2e-4, pk("A2", "omega_rel_x", dps),
          same=("limit", 0.005), explain="alpha_omega"))
    a(Row("A2", "α_x 10 ug/m", "peak |`alpha_x_ugpm`|", "ug/m", 10.0, pk("A2", "alpha_x_ugpm"),
          same=("limit", ALPHA_LIMIT), explain="alpha_omega"))
    a(Row("A2", "Velocities and accelerations about an order of magnitude below A1",
          "peak |alpha_x| of A2 / A1 (the study's own pair: 10/500)", "", 10.0 / 500.0,
          lambda c: c.runs["A2"].peak("alpha_x_ugpm") / c.runs["A1"].peak("alpha_x_ugpm"),
          same=("below", 0.3), explain="alpha_omega"))
    a(Row("A2", "Boom acceleration over 1000 ug in the local horizontal", "peak |`boom_tip.acc_z`|", "ug", 1000.0,
          pk("A2", "boom_tip.acc_z"), kind="over", explain="acc"))
    a(Row("A3", "Low-amplitude, high-frequency pitch", "peak |pitch| of A3 below A1's; dominant frequency", "",
          None, claim=lambda c: (c.runs["A3"].peak("pitch") < c.runs["A1"].peak("pitch") and
                                 c.aw["A3"]["f_dom_hz"] > 0.05,
                                 f"A3/A1 = {c.runs['A3'].peak('pitch') / c.runs['A1'].peak('pitch'):.2f}, "
                                 f"dominant {c.aw['A3']['f_dom_hz']:.3f} Hz"), explain="alpha_omega"))
    a(Row("A3", "Power boom δcy 0.003 cm", "peak |`Bc.tip_y`|", "cm", 0.003, pk("A3", "Bc.tip_y", 100),
          explain="energy_cap"))
    a(Row("A3", "PV array 0.1 cm", "peak |`B6.tip`| .. |`B9.tip`|", "cm", 0.1,
          pkmax("A3", ("B6.tip", "B7.tip", "B8.tip", "B9.tip"), 100), explain="energy_cap"))
    a(Row("A3", "radiator 0.05 cm", "peak |`B2.tip`| .. |`B5.tip`| (station and PV-array radiators)", "cm", 0.05,
          pkmax("A3", ("B2.tip", "B3.tip", "B4.tip", "B5.tip"), 100), explain="energy_cap"))
    a(Row("A3", "stinger δ1z negligible", "peak |`B1.tip_z`| / 1 cm", "", None,
          claim=lambda c: (c.runs["A3"].peak("B1.tip_z") < 1e-3 * 0.01,
                           f"{c.runs['A3'].peak('B1.tip_z') / 0.01:.1e} of the 1 cm start"), explain=""))
    a(Row("A3", "Max drift 0.0025 deg/s about X_c", "peak |`omega_rel_x`|", "deg/s", 0.0025,
          pk("A3", "omega_rel_x", dps), same=("limit", 0.005), explain="alpha_omega"))
    a(Row("A3", "max α 300 ug/m about Y_c", "peak |`alpha_y_ugpm`| (about Y_c, as the study says)", "ug/m", 300.0,
          pk("A3", "alpha_y_ugpm"), same=("limit", ALPHA_LIMIT), explain="alpha_omega"))
    a(Row("A3", "boom 6 ug in the local vertical", "peak |`boom_tip.acc_y`|", "ug", 6.0,
          pk("A3", "boom_tip.acc_y"), explain="acc"))
    a(Row("A4", "Pitch virtually unexcited; roll and yaw significant", "peak |pitch| vs peak |roll|, |yaw| "
          "minus the rest run's (the PMC's equilibrium offset)", "", None,
          claim=lambda c: (c.a4_claim[0], c.a4_claim[1]), explain="baseline"))
    a(Row("A4", "Boom and stinger δy small", "peak |`Bc.tip_y`|, |`B1.tip_y`| / 1 cm", "", None,
          claim=lambda c: (max(c.runs["A4"].peak("Bc.tip_y"), c.runs["A4"].peak("B1.tip_y")) < 0.1 * 0.01,
                           f"{max(c.runs['A4'].peak('Bc.tip_y'), c.runs['A4'].peak('B1.tip_y')) * 100:.2g} cm"),
          explain=""))
    a(Row("A4", "max array ε6x 0.01 cm", "peak |`B6.tip`| .. |`B9.tip`|", "cm", 0.01,
          pkmax("A4", ("B6.tip", "B7.tip", "B8.tip", "B9.tip"), 100), explain="energy_cap"))
    a(Row("A4", "ω max 0.3e-6 deg/s", "peak |`omega_rel_z`| (about Z_c)", "deg/s", 0.3e-6,
          pk("A4", "omega_rel_z", dps), same=("limit", 0.005), explain="alpha_omega"))
    a(Row("A4", "α 0.01 ug/m, both about Z_c", "peak |`alpha_z_ugpm`|", "ug/m", 0.01, pk("A4", "alpha_z_ugpm"),
          same=("limit", ALPHA_LIMIT), explain="alpha_omega"))
    a(Row("A4", "boom 0.02 ug", "peak |`boom_tip.acc_y`|, |`boom_tip.acc_z`|", "ug", 0.02,
          pkmax("A4", ("boom_tip.acc_y", "boom_tip.acc_z")), explain="acc"))
    a(Row("A4", "Within the limits", "drift below 0.872e-4 rad/s and alpha below 1 ug/m", "", None,
          claim=lambda c: (c.within("A4"), c.limits_text("A4")), explain="alpha_omega"))
    # ---------------------------------------------------------------- case B
    def bmin(k, var, scale=DEG):
        return lambda c: c.runs[k].min(var) * scale
    def after_pp(k, var):
        return lambda c: c.runs[k].pp(var, c.runs[k].after_transition()) * 100
    def stable(k):
        return lambda c: (math.isinf(c.runs[k].tumble_time()),
                          c.runs[k].verdict + (f", max |pitch| {c.runs[k].peak('pitch') * DEG:.1f} deg"))
    a(Row("B1", "Only pitch excited", "peak |roll|, |yaw| / peak |pitch|", "", None,
          claim=lambda c: (max(c.runs["B1"].peak("roll"), c.runs["B1"].peak("yaw")) < 1e-6 * c.runs["B1"].peak("pitch"),
                           f"{max(c.runs['B1'].peak('roll'), c.runs['B1'].peak('yaw')) / c.runs['B1'].peak('pitch'):.1e}"),
          explain=""))
    a(Row("B1", "Stable", "no |pitch| or |roll| >= 90 deg within 0.5 orbit", "", None, claim=stable("B1"),
          explain="momentum"))
    a(Row("B1", "Pitch minimum −63°", "min pitch over 0.5 orbit, 1 s samples", "deg", -63.0, bmin("B1", "pitch"),
          explain="momentum"))
    a(Row("B1", "afterwards they vibrate at about 0.0025 cm peak-to-peak",
          "max - min of `B1.tip` after the deployment (t > 601 s), 1 s samples", "cm", 0.0025,
          after_pp("B1", "B1.tip"), explain="tip_b1"))
    a(Row("B2", "Pitch minimum −5.8°", "min pitch over 0.5 orbit", "deg", -5.8, bmin("B2", "pitch"),
          explain="symmetry"))
    a(Row("B2", "Pedal vibration about two orders smaller than B1",
          "p-p of `B1.tip` after deployment, B2 / B1", "", 1e-2,
          lambda c: c.runs["B2"].pp("B1.tip", c.runs["B2"].after_transition())
          / c.runs["B1"].pp("B1.tip", c.runs["B1"].after_transition()), same=("below", 0.1), explain="symmetry"))
    a(Row("B2", "Roll and yaw excited, of order 1e-5 after 0.5 orbit",
          "max(|roll|, |yaw|) at the end of the run (degrees assumed)", "deg", 1e-5,
          lambda c: max(abs(c.runs["B2"].end("roll")), abs(c.runs["B2"].end("yaw"))) * DEG, explain="symmetry"))
    a(Row("B3", "Libration and vibration essentially as in B1", "min pitch of B3 / min pitch of B1", "", 1.0,
          lambda c: c.runs["B3"].min("pitch") / c.runs["B1"].min("pitch"), same=("factor", 1.1),
          explain="momentum"))
    a(Row("B4", "Pitch minimum −2.6°", "min pitch over 0.5 orbit", "deg", -2.6, bmin("B4", "pitch"),
          explain="symmetry"))
    a(Row("B4", "Roll −12.9°", "min roll over 0.5 orbit", "deg", -12.9, bmin("B4", "roll"), explain="symmetry"))
    a(Row("B4", "yaw −2.7° over 0.5 orbit", "min yaw over 0.5 orbit", "deg", -2.7, bmin("B4", "yaw"),
          explain="symmetry"))
    a(Row("B4", "Pedal 0.0002 cm peak-to-peak after deployment", "p-p of `B2.tip` after deployment", "cm", 0.0002,
          after_pp("B4", "B2.tip"), explain="symmetry"))
    a(Row("B4", "(one order above B2)", "p-p of the deploying pedal after deployment: B4 > 3 x B2, and above "
          "round-off (1e-9 cm)", "", None, claim=lambda c: c.b4_claim, explain="symmetry"))
    a(Row("B5", "Stable", "no |pitch| or |roll| >= 90 deg within 0.5 orbit", "", None, claim=stable("B5"),
          explain="symmetry"))
    a(Row("B5", "Max pitch 6°", "max pitch over 0.5 orbit", "deg", 6.0, lambda c: c.runs["B5"].max("pitch") * DEG,
          explain="symmetry"))
    a(Row("B5", "At 0.5 orbit roll −0.0013°", "roll at the end", "deg", -0.0013,
          lambda c: c.runs["B5"].end("roll") * DEG, explain="symmetry"))
    a(Row("B5", "yaw −0.0005°", "yaw at the end", "deg", -0.0005, lambda c: c.runs["B5"].end("yaw") * DEG,
          explain="symmetry"))
    a(Row("B5", "Minimum deflection −0.5e-5 cm", "min `B1.tip`", "cm", -0.5e-5,
          lambda c: c.runs["B5"].min("B1.tip") * 100, explain="symmetry"))
    a(Row("B5", "afterwards under 1e-7 cm peak-to-peak", "p-p of `B1.tip` after the retrieval", "cm", 1e-7,
          after_pp("B5", "B1.tip"), kind="under", explain="symmetry"))
    a(Row("B6", "Libration unchanged from B5", "max |libration difference| B6 - B5 (deg)", "", None,
          claim=lambda c: c.b6_claim, explain="symmetry"))
    a(Row("B6", "Minimum deflection −0.64e-5 cm", "min `B1.tip`", "cm", -0.64e-5,
          lambda c: c.runs["B6"].min("B1.tip") * 100, explain="symmetry"))
    a(Row("B7", "Unstable", "B7 5, 10 and 20 min: any |pitch| >= 90 deg within 0.5 orbit", "", None,
          claim=lambda c: (not all(math.isinf(c.runs[k].tumble_time()) for k in ("B7-5", "B7-10", "B7-20")),
                           ", ".join(f"{k}: max |pitch| {c.runs[k].peak('pitch') * DEG:.1f} deg"
                                     for k in ("B7-5", "B7-10", "B7-20"))), explain="energy"))
    def tumble(k):
        return lambda c: c.runs[k].tumble_time() / PERIOD_SFU
    a(Row("B7", "5 min: tumbles after 0.004 orbit", "first time |pitch| >= 90 deg (B7 5 min)", "orbit", 0.004,
          tumble("B7-5"), explain="energy"))
    a(Row("B7", "tip deflections over 50 cm", "peak |`B1.tip`|, |`B2.tip`| (B7 5 min)", "cm", 50.0,
          lambda c: max(c.runs["B7-5"].peak("B1.tip"), c.runs["B7-5"].peak("B2.tip")) * 100, kind="over",
          explain="energy"))
    a(Row("B7", "10 min: tumbling from 0.008 orbit", "first time |pitch| >= 90 deg (B7 10 min)", "orbit", 0.008,
          tumble("B7-10"), explain="energy"))
    a(Row("B7", "20 min: stable only up to 0.13 orbit", "first time |pitch| >= 90 deg (B7 20 min)", "orbit", 0.13,
          tumble("B7-20"), explain="energy"))
    a(Row("B8", "Unstable", "B8 in-plane and out-of-plane: any |pitch| or |roll| >= 90 deg within 0.5 orbit", "",
          None, claim=lambda c: (not all(math.isinf(c.runs[k].tumble_time()) for k in ("B8-in", "B8-out")),
                                 ", ".join(f"{k}: max |pitch| {c.runs[k].peak('pitch') * DEG:.2g} deg"
                                           for k in ("B8-in", "B8-out"))), explain="energy"))
    return R


# ============================================================================ verdicts
def verdict(row: Row, v) -> str:
    """reproduced (within 10 %, or the study's bound holds), same conclusion (the row's criterion),
    contradicted, or not evaluated (no value: the run was too short)."""
    if row.claim is not None:
        return "reproduced" if v else "contradicted"
    if v is None or not np.isfinite(v) and not math.isinf(v):
        return "not evaluated"
    s = row.study
    if row.kind == "over":
        holds = v >= (1 - TOL) * s
    elif row.kind == "under":
        holds = abs(v) <= (1 + TOL) * abs(s)
    else:
        holds = math.isfinite(v) and abs(v / s - 1) <= TOL
    if holds:
        return "reproduced"
    how, x = row.same
    if how == "factor":
        r = v / s if s else math.inf
        same = math.isfinite(r) and 1 / x <= r <= x
    elif how == "limit":
        same = (abs(v) < x) == (abs(s) < x)
    elif how == "below":
        same = v < x
    else:
        raise ValueError(f"row {row.case} {row.quote!r}: unknown criterion {how!r}")
    return "same conclusion" if same else "contradicted"


def criterion_text(row: Row) -> str:
    if row.claim is not None:
        return "the test in the definition column"
    how, x = row.same
    return {"factor": f"within a factor {x:g}", "limit": f"same side of {x:g} {row.unit}",
            "below": f"flexfmu below {x:g}"}[how]


def fmt(x, unit=""):
    if x is None:
        return "—"
    if isinstance(x, str):
        return x
    if math.isinf(x):
        return "none" if unit == "orbit" else ("∞" if x > 0 else "−∞")
    if not np.isfinite(x):
        return "n/a"
    if x == 0:
        return "0"
    return f"{x:.3g}"


# ============================================================================ context
class Ctx:
    """Everything the rows and explanations read: the runs and the analyses."""

    def __init__(self, settings: Settings, runner: Runner):
        self.s = settings
        self.runner = runner
        self.runs = {k: runner.scenario(k) for k in SCEN}
        self.aw = {k: alpha_omega_of(self.runs[k]) for k in ("A1", "A2", "A3", "A4")}
        self.fe, self.fe_stages = fe_analysis(settings.fast)
        # the PMC starts at zero libration, off its equilibrium (I_xz, the centre-of-mass offset): the
        # same A scenario with no initial deflection gives that drift; a case's own excitation exceeds it
        self.rest = runner.scenario("A1", (("sc.Bc.tip_y0", 0.0),), label="PMC from rest (A1 with no deflection)")
        self.excess = {k: {v: self.runs[k].peak(v) - self.rest.peak(v) for v in ("pitch", "roll", "yaw")}
                       for k in ("A1", "A2", "A3", "A4")}
        ex = self.excess["A4"]
        self.a4_claim = (ex["pitch"] < max(ex["roll"], ex["yaw"]),
                         f"excess over the rest run: pitch {ex['pitch'] * DEG:.1e}, roll {ex['roll'] * DEG:.1e}, "
                         f"yaw {ex['yaw'] * DEG:.1e} deg")
        pp4 = self.runs["B4"].pp("B2.tip", self.runs["B4"].after_transition()) * 100
        pp2 = self.runs["B2"].pp("B2.tip", self.runs["B2"].after_transition()) * 100
        self.b4_claim = (bool(pp4 > 3 * pp2 and pp4 > 1e-9), f"B4 {pp4:.2g} cm, B2 {pp2:.2g} cm")
        b5, b6 = self.runs["B5"], self.runs["B6"]
        n = min(b5.t.size, b6.t.size)
        dmax = max(float(np.max(np.abs(b6.col(k)[:n] - b5.col(k)[:n]))) for k in ("pitch", "roll", "yaw")) * DEG
        self.b6_claim = (dmax < 0.1, f"max difference {dmax:.1e} deg (zero start; see the extra runs for 0.1 deg)")

    def within(self, k):
        r = self.runs[k]
        drift = max(r.peak(f"omega_rel_{x}") for x in "xyz")
        alpha = max(r.peak(f"alpha_{x}_ugpm") for x in "xyz")
        return drift < DRIFT_LIMIT and alpha < ALPHA_LIMIT

    def limits_text(self, k):
        r = self.runs[k]
        drift = max(r.peak(f"omega_rel_{x}") for x in "xyz")
        alpha = max(r.peak(f"alpha_{x}_ugpm") for x in "xyz")
        return f"drift {drift:.2e} rad/s, alpha {alpha:.3g} ug/m (all axes)"


def alpha_omega_of(run: Run) -> dict:
    """flexfmu's alpha/omega per axis [rad/s] and the dominant frequency of its rates."""
    out = {}
    best = max("xyz", key=lambda x: run.peak(f"omega_rel_{x}"))
    for x in "xyz":
        w = run.peak(f"omega_rel_{x}")
        al = F.ugpm_to_rad_s2(run.peak(f"alpha_{x}_ugpm"))
        out[x] = dict(omega=w, alpha=float(al), ratio=float(al / w) if w > 0 else math.nan)
    sig = run.col(f"omega_rel_{best}")
    out["f_dom_hz"] = F.dominant_frequency(run.t, sig) / (2 * math.pi) if run.t.size > 8 else math.nan
    out["axis"] = best
    return out


# ============================================================================ FE
MB1_VARIANTS = [
    ("baseline: d = 5 m, GJ = EI/1.3, t = 0.25 m, nu = 0.3, h = 2.5 m", {}),
    ("truss depth d = 2.5 m (EA x 4)", {"EA": 4.0}),
    ("truss depth d = 10 m (EA / 4)", {"EA": 0.25}),
    ("truss GJ x 0.1", {"GJ": 0.1}),
    ("truss GJ x 10", {"GJ": 10.0}),
    ("truss GJ x 1000 (torsionally rigid)", {"GJ": 1000.0}),
    ("plate thickness 0.1 m", {"thickness": 0.1}),
    ("plate thickness 0.5 m", {"thickness": 0.5}),
    ("Poisson ratio 0.2", {"poisson_ratio": 0.2}),
    ("Poisson ratio 0.4", {"poisson_ratio": 0.4}),
    ("mesh h = 1.25 m", {"h": 1.25}),
    ("soft: d = 10 m, GJ x 0.1, t = 0.1 m", {"EA": 0.25, "GJ": 0.1, "thickness": 0.1}),
    ("stiff: d = 2.5 m, GJ x 1000, t = 0.5 m", {"EA": 4.0, "GJ": 1000.0, "thickness": 0.5}),
]


def _stage_variant(text: str, change: dict) -> str:
    """mb1.toml's text with the truss EA/GJ scaled and the plate defaults replaced (the study
    publishes none of them, docs/fem.md); ValueError if a key is missing from the file."""
    import re

    for key in ("EA", "GJ"):
        if key in change:
            pat = re.compile(rf"^({key}\s*=\s*)([0-9.eE+\-]+)", re.M)
            if not pat.search(text):
                raise ValueError(f"mb1.toml: no '{key} =' line in [sections.truss]")
            text = pat.sub(lambda m: f"{m.group(1)}{float(m.group(2)) * change[key]!r}", text, count=1)
    for key in ("thickness", "poisson_ratio"):
        if key in change:
            pat = re.compile(rf"^({key}\s*=\s*)([0-9.eE+\-]+)", re.M)
            if not pat.search(text):
                raise ValueError(f"mb1.toml: no '{key} =' line in [plate_defaults]")
            text = pat.sub(lambda m: f"{m.group(1)}{change[key]!r}", text, count=1)
    return text


def count_below(res: dict, f_hz=5.0) -> int:
    return sum(1 for m in res["modes"] if not m["rigid"] and m["frequency_hz"] < f_hz)


def fe_analysis(fast=False):
    """MB-1's count below 5 Hz for each stiffness assumption, its first elastic mode, and the
    first array / truss frequencies of every stage."""
    import tempfile

    from flexfmu.config.stages import load_stage_model, stage_path
    from flexfmu.fem.analysis import analyse

    base_text = stage_path("mb1").read_text()
    variants = []
    with tempfile.TemporaryDirectory() as tmp:
        # --fast: the baseline and the two extremes only (the same loop)
        for label, ch in (MB1_VARIANTS[:1] + MB1_VARIANTS[-2:] if fast else MB1_VARIANTS):
            p = Path(tmp) / "mb1.toml"
            p.write_text(_stage_variant(base_text, ch))
            res = analyse(load_stage_model(str(p), element_length=ch.get("h")), count=60)
            n = count_below(res)
            if n >= 60 - res["n_rigid"]:
                raise RuntimeError(f"MB-1 {label}: all 60 computed modes are below 5 Hz; ask for more")
            fl = [m["frequency_hz"] for m in res["modes"] if not m["rigid"]]
            variants.append(dict(label=label, count=n, f_below=max(f for f in fl if f < 5.0),
                                 f_above=min(f for f in fl if f >= 5.0)))
        base = analyse(load_stage_model("mb1"), count=60)
    elastic = [m for m in base["modes"] if not m["rigid"]]
    first = elastic[0]
    first_array = next(m for m in elastic if m["dominant"] in ("B6", "B7"))
    fe = dict(count=count_below(base), variants=variants, first=first, first_array_hz=first_array["frequency_hz"],
              first_array=first_array,
              # the radiator mode becomes the second if its frequency rose above the arrays': f ~ sqrt(EI)
              ei_factor_to_swap=(first_array["frequency_hz"] / first["frequency_hz"]) ** 2,
              modes=[(m["frequency_hz"], m["dominant"], m["direction"]) for m in elastic[:30]])
    stages = {}
    for name in ("mb1", "mb2", "mb3", "pmc"):
        r = analyse(load_stage_model(name), count=40)
        el = [m for m in r["modes"] if not m["rigid"]]
        arr = next(m["frequency_hz"] for m in el if m["dominant"] in ("B6", "B7", "B8", "B9"))
        tr = next((m["frequency_hz"] for m in el if m["dominant"] in ("truss", "cluster")), math.nan)
        stages[name] = dict(array_hz=arr, truss_hz=tr)
    arr = [v["array_hz"] for v in stages.values()]
    tr = [v["truss_hz"] for v in stages.values() if np.isfinite(v["truss_hz"])]
    fs = dict(stages=stages, array_spread=max(arr) / min(arr) - 1, truss_spread=max(tr) / min(tr) - 1)
    return fe, fs


# ============================================================================ explanations
@dataclass(frozen=True)
class SfuHistory:
    """The SFU's pitch inertia history for one deployment or retrieval: I(t) and dI(t) = I_h - I_v
    [kg m^2] as exact polynomials of the moving pedal's length (the inertia is a polynomial of
    degree <= 4 in l, the length is linear in t), sampled at ``t`` [s] as ``I`` and ``dI``."""

    t: np.ndarray
    I: np.ndarray
    dI: np.ndarray
    p_I: np.ndarray
    p_dI: np.ndarray
    a: float
    b: float
    duration: float

    def length(self, t):
        return F.length_profile(t, self.a, self.b, self.duration)

    def I_fn(self, t):
        return np.polyval(self.p_I, self.length(t))

    def dI_fn(self, t):
        return np.polyval(self.p_dI, self.length(t))

    def Idot_fn(self, t):
        rate = (self.b - self.a) / self.duration if t < self.duration else 0.0
        return np.polyval(np.polyder(self.p_I), self.length(t)) * rate

    def rigid(self, psi0=0.0, rate0=0.0, n=N_SFU):
        return F.rigid_pitch(self.t, self.I_fn, self.dI_fn, n, psi0, rate0, inertia_rate_fn=self.Idot_fn,
                             breaks=(self.duration,))


def sfu_history(ctx_s: Settings, model: str, pedals=(True, True), retrieve=False, duration=600.0,
                r_root=F.SFU_ROOT, r_stow=F.SFU_STOW, orientation="in-plane", stop=PERIOD_SFU / 2) -> SfuHistory:
    """The inertia history of the SFU [s, kg m^2] for a deployment (or retrieval) of the pedals in
    ``pedals`` over ``duration`` [s]; a pedal that does not move stays stowed (3 m) for a deployment
    and deployed (9.7 m) for a retrieval."""
    inert = F.SfuInertia(pedal=model, r_root=r_root, r_stow=r_stow)
    a, b = (9.7, 3.0) if retrieve else (3.0, 9.7)

    def axes(l):
        return F.pitch_axes(inert.body(l if pedals[0] else a, l if pedals[1] else a), orientation)

    ls = np.linspace(3.0, 9.7, 25)
    vals = np.array([axes(l) for l in ls])
    p_I, p_dI = np.polyfit(ls, vals[:, 0], 6), np.polyfit(ls, vals[:, 1], 6)
    resid = max(np.max(np.abs(np.polyval(p_I, ls) - vals[:, 0])), np.max(np.abs(np.polyval(p_dI, ls) - vals[:, 1])))
    if resid > 1e-6 * np.max(np.abs(vals)):
        raise RuntimeError(f"sfu_history: the inertia is not a polynomial of the length (residual {resid:.2e})")
    t = np.linspace(0.0, stop, int(round(stop)) + 1)
    h = SfuHistory(t, np.zeros(0), np.zeros(0), p_I, p_dI, a, b, duration)
    return SfuHistory(t, h.I_fn(t), h.dI_fn(t), p_I, p_dI, a, b, duration)


def deployment_bounds(hist: SfuHistory, n=N_SFU, rigid=True):
    """The momentum bound over the transition, the gravity-gradient impulse check, the
    post-transition swing cap [rad] and a rigid-body estimate of the pitch extremes [rad]."""
    t, I, dI, duration = hist.t, hist.I, hist.dI, hist.duration
    k = int(np.searchsorted(t, duration))
    b = F.momentum_bound(t[:k + 1], I[:k + 1], n)
    b_end = float(b[-1])
    rate_free = n * (I[0] / I[k] - 1.0)            # psi' at the end if no gravity-gradient torque
    impulse = F.gg_impulse_bound(t[:k + 1], dI[:k + 1], n, abs(b).max())
    deficit = abs(I[k] * rate_free)
    valid = impulse <= 2 * deficit                 # the restoring impulse cannot reverse the rate beyond |rate_free|
    cap = F.swing_after(abs(b_end), abs(rate_free), I[k], dI[k], n) if dI[k] > 0 else math.inf
    cap = max(cap, float(np.max(np.abs(b))))
    psi, w = hist.rigid() if rigid else (np.full(t.size, math.nan), np.full(t.size, math.nan))
    return dict(b=b_end, b_min=float(b.min()), b_max=float(b.max()), rate_free=rate_free, impulse=impulse,
                deficit=deficit, valid=valid, cap=cap, rigid_min=float(psi.min()), rigid_max=float(psi.max()),
                I0=float(I[0]), If=float(I[k]), dIf=float(dI[k]), t=t, psi=psi, w=w, bcurve=b, k=k,
                E_end=float(F.libration_energy(I[k], dI[k], n, psi[k], w[k])), barrier=F.tumble_barrier(dI[k], n))


def explain_momentum(ctx: Ctx) -> dict:
    """B1/B3: the angular-momentum bound, the energy cap and a rigid estimate, Table 2 and model
    inertia; a gravity-off flexfmu run checks the bound; root and stowage radius sensitivity."""
    s = ctx.s
    stop = min(PERIOD_SFU / 2, ctx.runs["B1"].t[-1])
    dur = 600.0
    out = {"cases": {}}
    for case, pedals in (("B1", (True, True)), ("B3", (False, True))):
        for model in ("table2", "uniform"):
            out["cases"][(case, model)] = deployment_bounds(sfu_history(s, model, pedals, stop=max(stop, dur)))
    # flexfmu with gravity off: pitch at the end of the deployment must equal the momentum bound of
    # the model's (uniform) inertia
    T = s.deploy_stop
    g_off = ctx.runner.monolithic("sfu", {"options.gravity": False}, T, label="sfu, gravity off")
    h = sfu_history(s, "uniform", stop=T)
    b_model = float(F.momentum_bound(h.t, h.I, N_SFU)[-1])
    out["gravity_off"] = dict(T=T, pitch=float(g_off.col("pitch")[-1]), bound=b_model)
    # sensitivity to the root radius and the stowage radius (Table 2 pedal inertia)
    sens = []
    for r_root in s.roots_m:
        for r_stow in sorted({0.0, r_root, F.SFU_STOW, F.SFU_ROOT}):
            d = deployment_bounds(sfu_history(s, "table2", r_root=r_root, r_stow=r_stow, stop=PERIOD_SFU / 2))
            sens.append(dict(r_root=r_root, r_stow=r_stow, b=d["b"], cap=d["cap"], rigid=d["rigid_min"]))
    out["sens"] = sens
    # the root radius the cap would need to allow the study's -63 deg
    from scipy.optimize import brentq

    def cap_minus(r):
        d = deployment_bounds(sfu_history(s, "table2", r_root=r, r_stow=r, stop=700.0), rigid=False)
        return min(d["cap"], 2.0) - math.radians(63.0)

    lo, hi = cap_minus(0.0), cap_minus(60.0)
    out["r_for_63"] = (0.0 if lo >= 0 else brentq(cap_minus, 0.0, 60.0, xtol=1e-3) if hi > 0 else math.inf)
    # flexfmu runs with the pedal roots and the stowed stacks moved (monolithic: a geometry change):
    # the stack at the root (r, r) for each root radius, and the stack at each stowage radius with the
    # roots at B_c's faces; the pedal keeps mu = 57/9.7 and 9.7 m that deploy, so its material is
    # 9.7 m + the channel d = |r - s| (B_c stays sfu's, which excludes the default 0.45 m channels)
    runs = []
    pairs = [(r, r) for r in s.roots_m] + [(F.SFU_ROOT, rs) for rs in s.stowage_m if rs != F.SFU_ROOT]
    for r, rs in pairs:
        d = abs(r - rs)
        ov = {}
        for b, sg in (("B1", 1.0), ("B2", -1.0)):
            ov.update({f"{b}.position": [0.0, sg * r, 0.0], f"{b}.stowage": [0.0, sg * rs, 0.0],
                       f"{b}.length": round(9.7 + d, 12), f"{b}.mass_per_length": 57.0 / 9.7})
        stop_t = s.b_stop or PERIOD_SFU / 2
        b1 = ctx.runner.monolithic("sfu", ov, stop_t, label=f"B1, roots at {r} m, stacks at {rs} m")
        ov7 = dict(ov, **{"B1.deploy.from": 9.7, "B1.deploy.to": 3.0, "B1.deploy.duration": 300.0,
                          "B2.deploy.from": 9.7, "B2.deploy.to": 3.0, "B2.deploy.duration": 300.0})
        b7 = ctx.runner.monolithic("sfu", ov7, stop_t, label=f"B7 5 min, roots at {r} m, stacks at {rs} m")
        runs.append(dict(r=r, r_stow=rs, dm=2 * (57.0 / 9.7) * (d - (F.SFU_ROOT - F.SFU_STOW)),
                         b1_min=b1.min("pitch"), b7_max=b7.max("pitch"), verdicts=(b1.verdict, b7.verdict),
                         peak=max(b1.peak("pitch"), b7.peak("pitch"))))
    out["root_runs"] = runs
    out["stowage_option"] = stowage_available()
    return out


def stowage_verdict(runs: list) -> str:
    """Whether the study's in-plane stability conclusions survive the root / stowage geometries of
    ``runs`` (each with its two verdicts and its largest |pitch| [rad]): one sentence."""
    tumbled = [x for x in runs if any(v != "completed" for v in x["verdicts"])]
    worst = max(runs, key=lambda x: x["peak"])
    where = f"roots at {worst['r']:g} m, stacks at {worst['r_stow']:g} m"
    if tumbled:
        names = ", ".join(f"roots {x['r']:g} m / stacks {x['r_stow']:g} m ({'/'.join(x['verdicts'])})" for x in tumbled)
        return (f"**The stability conclusions do not survive every geometry**: {names}. The largest swing is "
                f"{math.degrees(worst['peak']):.1f}° ({where}).")
    return (f"**The study's in-plane conclusions survive every geometry above**: no B1 deployment or 5-minute B7 "
            f"retrieval tumbles (all {2 * len(runs)} runs completed); the largest swing is "
            f"{math.degrees(worst['peak']):.1f}° ({where}), {90 - math.degrees(worst['peak']):.1f}° short of the "
            f"90° barrier." + _stack_trend(runs))


def _stack_trend(runs: list) -> str:
    """The retrieval swing against the stack radius at sfu's roots, from ``runs`` (a sentence, or "")."""
    at_root = sorted((x for x in runs if x["r"] == F.SFU_ROOT), key=lambda x: x["r_stow"])
    if len(at_root) < 2:
        return ""
    peaks = [abs(x["b7_max"]) for x in at_root]
    falls = all(a > b for a, b in zip(peaks, peaks[1:]))
    pairs = ", ".join(f"{math.degrees(p):.1f}° at {x['r_stow']:g} m" for x, p in zip(at_root, peaks))
    return (f" With the roots at {F.SFU_ROOT:g} m the 5-minute retrieval's swing "
            + ("falls as the stack moves outward" if falls else "does not change monotonically with the stack radius")
            + f" ({pairs}): the retrieved material ends at the stack, so a stack further in makes a larger "
              "inertia drop (the momentum bound above).")


def stowage_available() -> bool:
    """Whether the spacecraft schema has the physics issue's ``stowage`` option yet."""
    try:
        from flexfmu.config import override_names

        return any("stowage" in n for n in override_names([]))
    except Exception:                          # an older or newer signature: look in the docs instead
        return "stowage" in (ROOT / "docs" / "spacecraft-toml.md").read_text()


def explain_symmetry(ctx: Ctx) -> dict:
    """Out-of-plane cases: the deployment leaves the pitch inertia unchanged (momentum bound 0) and
    its Coriolis force vanishes; the attitude is a saddle (linearize); the initial error the
    study's numbers would need, from flexfmu's 0.1 deg runs."""
    from flexfmu.config import load_spacecraft
    from flexfmu.dynamics.linear import linearize
    from flexfmu.dynamics.structure import build

    out = {}
    for model in ("table2", "uniform"):
        for pedals, label in (((True, True), "B2"), ((False, True), "B4")):
            h = sfu_history(ctx.s, model, pedals, orientation="out-of-plane", stop=700.0)
            out[(label, model)] = dict(dI_pitch=float(h.I[600] - h.I[0]),
                                       b=float(F.momentum_bound(h.t, h.I, N_SFU)[600]), dI=float(h.dI[0]))
    # Coriolis force of the deployment: 2 Omega x l' with Omega along the orbit normal and l' along
    # the pedal axis (B1 +x_B, B2 -x_B out-of-plane)
    omega = np.array([N_SFU, 0.0, 0.0])
    out["coriolis"] = float(np.linalg.norm(np.cross(omega, [6.7 / 600.0, 0.0, 0.0])))
    lin = {}
    for label, ov in (("stowed", {"orientation": "out-of-plane"}),
                      ("deployed", {"orientation": "out-of-plane", "B1.deploy.from": 9.7, "B1.deploy.enabled": False,
                                    "B2.deploy.from": 9.7, "B2.deploy.enabled": False}),
                      ("in-plane deployed", {"B1.deploy.from": 9.7, "B1.deploy.enabled": False,
                                             "B2.deploy.from": 9.7, "B2.deploy.enabled": False})):
        sc = load_spacecraft("sfu", overrides=ov)
        ev = linearize(build(sc), sc.orbit.to_orbit()).eigenvalues()
        real = np.sort(ev.real)[::-1]
        lin[label] = dict(max_real=float(real[0]), pair=float(max((e.real for e in ev if abs(e.imag) > 1e-9
                                                                 and abs(e.imag) < 1e-2), default=0.0)))
    out["lin"] = lin
    out["axes"] = axes_sensitivity()
    lam = lin["deployed"]["max_real"]
    out["efold_s"] = 1 / lam
    out["growth_half_orbit"] = F.growth_from_rest(lam, PERIOD_SFU / 2)
    out["t90"] = {e: F.time_to_grow(lam, e, 90.0) for e in ctx.s.errors_deg}
    return out


SFU_INERTIA_RE = r"(?m)^inertia = \[([^\]]*)\]"       # [central] inertia of sfu.toml (the first one)


def axes_sensitivity() -> dict:
    """Largest real eigenvalue [1/s] of the SFU's linear model for both readings of Table 2's axes
    (B_c's x = 7524 kg m^2 or its z = 5764 kg m^2 along the orbit normal in the in-plane attitude:
    the study does not say which), both orientations, stowed and deployed (``flexfmu linearize``)."""
    from flexfmu.config import loads_spacecraft
    from flexfmu.dynamics.linear import linearize
    from flexfmu.dynamics.structure import build

    import re

    path = ROOT / "src" / "flexfmu" / "data" / "sfu.toml"
    text = path.read_text()
    m = re.search(SFU_INERTIA_RE, text)
    if m is None:
        raise RuntimeError(f"{path}: no [central] line 'inertia = [...]' (the axes sensitivity swaps its x and z)")
    # the file's B_c is Table 2's after-deployment body less the pedals' channels (docs/configurations.md):
    # swap Table 2's x and z and take the same channels out again
    file_I = [float(v) for v in m.group(1).split(",")]
    t2 = F.TABLE2["Ic_after"]
    ch = [t2[i] - file_I[i] for i in range(3)]
    swapped = [t2[2] - ch[0], t2[1] - ch[1], t2[0] - ch[2]] + file_I[3:]
    readings = {"x (flexfmu)": text,
                "z": text[:m.start()] + f"inertia = [{', '.join(repr(v) for v in swapped)}]" + text[m.end():]}
    deployed = {"B1.deploy.from": 9.7, "B1.deploy.enabled": False, "B2.deploy.from": 9.7, "B2.deploy.enabled": False}
    out = {}
    for reading, t in readings.items():
        for orient in ("in-plane", "out-of-plane"):
            for state, ov in (("stowed", {}), ("deployed", deployed)):
                sc = loads_spacecraft(t, file=str(path), overrides=dict(ov, orientation=orient))
                out[(reading, orient, state)] = float(np.max(linearize(build(sc), sc.orbit.to_orbit()).eigenvalues().real))
    return out


def explain_energy(ctx: Ctx) -> dict:
    """In-plane retrievals: the energy a tumble needs against the energy the retrieval gives."""
    out = {}
    for model in ("table2", "uniform"):
        for dur, key in ((300.0, "B7-5"), (600.0, "B7-10"), (1200.0, "B7-20")):
            d = deployment_bounds(sfu_history(ctx.s, model, retrieve=True, duration=dur))
            out[(key, model)] = dict(d, rigid_max=float(np.abs(d["psi"]).max()))
        d = deployment_bounds(sfu_history(ctx.s, model, pedals=(False, True), retrieve=True, duration=600.0))
        out[("B8-in", model)] = dict(d, rigid_max=float(np.abs(d["psi"]).max()))
    # the energy a tumble within the study's time needs
    need = {}
    for key, t_orbit in (("B7-5", 0.004), ("B7-10", 0.008), ("B7-20", 0.13)):
        I_at = F.pitch_axes(F.SfuInertia("table2").body(9.7, 9.7), "in-plane")[0]
        need[key] = dict(t=t_orbit * PERIOD_SFU, E=F.kinetic_energy_to_turn(I_at, math.pi / 2, t_orbit * PERIOD_SFU))
    out["need"] = need
    # energy injected by t_study (rigid, Table 2) for the fast retrievals
    for key, dur in (("B7-5", 300.0), ("B7-10", 600.0)):
        h = sfu_history(ctx.s, "table2", retrieve=True, duration=dur, stop=200.0)
        psi, w = h.rigid()
        k = int(round(need[key]["t"]))
        need[key]["E_by_t"] = float(F.libration_energy(h.I[k], h.dI[k], N_SFU, psi[k], w[k]))
    # elastic energy of a 50 cm tip deflection (one pedal, first mode) at the stowed and full lengths
    mu = 57.0 / 9.7
    out["tip50"] = {l: 0.5 * F.cantilever_tip_stiffness(mu * l, 0.185 * (9.7 / l) ** 2) * 0.5 ** 2 for l in (3.0, 9.7)}
    # the flexfmu run's libration energy at its end (model inertia, pitch rate from the samples)
    flex = {}
    for key in ("B7-5", "B7-10", "B7-20"):
        r = ctx.runs[key]
        psi = r.col("pitch")
        w = np.gradient(psi, r.t) if r.t.size > 2 else np.zeros_like(psi)
        l1, l2 = r.col("B1.length")[-1], r.col("B2.length")[-1]
        Ip, dIp = F.pitch_axes(F.SfuInertia("uniform").body(l1, l2), "in-plane")
        flex[key] = dict(E=float(F.libration_energy(Ip, dIp, N_SFU, psi[-1], w[-1])),
                         barrier=F.tumble_barrier(dIp, N_SFU))
    out["flex"] = flex
    return out


def explain_alpha_omega(ctx: Ctx) -> dict:
    """The study's alpha/omega pairs against the PMC's frequencies (linearize) and flexfmu's pairs."""
    from flexfmu.config import load_spacecraft
    from flexfmu.dynamics.linear import linearize
    from flexfmu.dynamics.structure import build

    sc = load_spacecraft("pmc")
    f = linearize(build(sc), sc.orbit.to_orbit()).frequencies_hz()
    pairs = {"A1": (0.004, 500.0, "x", "x"), "A2": (2e-4, 10.0, "x", "x"), "A3": (0.0025, 300.0, "x", "y"),
             "A4": (0.3e-6, 0.01, "z", "z")}
    out = dict(f_max=float(f.max()), f_min=float(f[f > 1e-3].min()), pairs={})
    for k, (w, al, aw, aa) in pairs.items():
        ratio = float(F.alpha_over_omega(F.ugpm_to_rad_s2(al), F.deg_s_to_rad_s(w)))
        fx = ctx.aw[k]
        flex_ratio = F.ugpm_to_rad_s2(ctx.runs[k].peak(f"alpha_{aa}_ugpm")) / ctx.runs[k].peak(f"omega_rel_{aw}")
        big = max("xyz", key=lambda x: ctx.runs[k].peak(f"alpha_{x}_ugpm"))
        out["pairs"][k] = dict(study=ratio, study_hz=ratio / (2 * math.pi), axes=(aw, aa), flex=float(flex_ratio),
                               alpha_big=(big, ctx.runs[k].peak(f"alpha_{big}_ugpm")),
                               flex_hz=float(flex_ratio) / (2 * math.pi), f_dom=fx["f_dom_hz"],
                               alpha_implied=float(F.deg_s_to_rad_s(w) * 2 * math.pi * f.max() / (1e-6 * F.G0)))
    return out


CAP_ROWS = [  # (case, the study's quantity, coordinates, the study's amplitude [cm], Table 1 member)
    ("A1", "stinger δ1y (half the 0.6 cm p-p)", ("B1.y1",), 0.3, "stinger"),
    ("A1", "PV-array radiator ε4x", ("B4.z1", "B5.z1"), 2.5, "PV-array radiator"),
    ("A2", "stinger δ1y", ("B1.y1",), 0.01, "stinger"),
    ("A2", "PV-array radiator ε4x", ("B4.z1", "B5.z1"), 0.1, "PV-array radiator"),
    ("A2", "station radiator ε2x", ("B2.z1", "B3.z1"), 1.0, "station radiator"),
    ("A2", "PV array ε6x", ("B6.z1", "B7.z1", "B8.z1", "B9.z1"), 2.5, "PV array"),
    ("A3", "power boom δcy", ("Bc.y1",), 0.003, "boom"),
    ("A3", "PV array", ("B6.z1", "B7.z1", "B8.z1", "B9.z1"), 0.1, "PV array"),
    ("A3", "radiator", ("B2.z1", "B3.z1", "B4.z1", "B5.z1"), 0.05, "PV-array radiator"),
    ("A4", "array ε6x", ("B6.z1", "B7.z1", "B8.z1", "B9.z1"), 0.01, "PV array"),
]
A_START = {"A1": "Bc.y1", "A2": "Bc.z1", "A3": "B1.y1", "A4": "B1.z1"}


def linear_amplitude_bounds(lin, start: str, amount: float) -> dict:
    """Upper bound [m, rad] on every state in the linear model ``lin`` released at rest with
    coordinate ``start`` = ``amount`` and everything else 0: x(t) - x_op = V exp(L t) c with
    c = V^-1 (x0 - x_op), so |x_i(t)| <= |x_op,i| + sum_k |V_ik| |c_k| while the modes do not grow
    (the largest real part is returned with the bounds)."""
    lam, V = np.linalg.eig(lin.A)
    x0 = np.zeros(lin.A.shape[0])                 # the scenarios start at zero libration, not at x_op
    x0[lin.state_names.index(start)] = amount
    c = np.linalg.solve(V, x0 - lin.x_op)
    amp = np.abs(V) @ np.abs(c) + np.abs(lin.x_op)
    return {n_: float(amp[i]) for i, n_ in enumerate(lin.state_names)}, float(np.max(lam.real))


def explain_energy_cap(ctx: Ctx) -> dict:
    """A cases: the initial elastic energy (the model at t = 0) caps every member's tip amplitude;
    the linear model (``flexfmu linearize pmc``) bounds each member's response at any time."""
    from flexfmu.config import load_spacecraft
    from flexfmu.dynamics.linear import linearize
    from flexfmu.dynamics.structure import build

    members = {"stinger": (270.0, 0.5), "station radiator": (1395.0, 0.1), "PV-array radiator": (450.0, 0.1),
               "PV array": (444.0, 0.1)}
    out = {}
    for k, coord in A_START.items():
        ov = {coord.replace("y1", "tip_y").replace("z1", "tip_z"): 0.01}
        r = ctx.runner.monolithic("pmc", ov, 0.5, interval=0.5, label=f"{k} at t = 0")
        E0 = float(r.col("elastic_energy")[0])
        out[k] = dict(E0=E0, caps={m: F.deflection_cap(E0, *mf) * 100 for m, mf in members.items()})
    out["k_boom"] = 2 * out["A1"]["E0"] / 0.01 ** 2            # the boom's modal stiffness from A1's start
    out["cap_boom_A3"] = math.sqrt(2 * out["A3"]["E0"] / out["k_boom"]) * 100
    sc = load_spacecraft("pmc")
    lin = linearize(build(sc), sc.orbit.to_orbit())
    bounds = {k: linear_amplitude_bounds(lin, c, 0.01) for k, c in A_START.items()}
    out["max_real"] = max(b[1] for b in bounds.values())
    out["pitch_bounds"] = {k: b[0]["pitch"] for k, b in bounds.items()}
    table = []
    for case, what, coords, study, member in CAP_ROWS:
        flex = max(ctx.runs[case].peak(c.replace(".y1", ".tip_y").replace(".z1", ".tip_z") if c.startswith(("Bc", "B1."))
                                       else c.replace(".z1", ".tip")) for c in coords) * 100
        lb = max(bounds[case][0][c] for c in coords) * 100
        cap = out["cap_boom_A3"] if member == "boom" else out[case]["caps"][member]
        table.append(dict(case=case, what=what, study=study, flex=flex, linear=lb, cap=cap))
    out["table"] = table
    return out


def explain_acc(ctx: Ctx) -> dict:
    """Accelerations: a = w^2 d at the boom tip, alpha x r for the rigid rotation."""
    w = 2 * math.pi * 0.193
    out = dict(tip_1cm=w * w * 0.01 / (1e-6 * F.G0))
    out["study_A1_lab"] = 500.0 * 10.0                    # ug: the study's own alpha_x times 10 m
    out["flex_A1_lab"] = ctx.runs["A1"].peak("alpha_x_ugpm") * 10.0
    out["A3_study_pair"] = w * w * 0.003e-2 / (1e-6 * F.G0)  # ug from the study's own 0.003 cm
    out["A3_flex_pair"] = w * w * ctx.runs["A3"].peak("Bc.tip_y") / (1e-6 * F.G0)
    out["A4_rot"] = 0.01 * 57.5                          # ug: the study's alpha_z times the boom half-length
    out["A4_flex_rot"] = ctx.runs["A4"].peak("alpha_y_ugpm") * 57.5
    out["A2_flex"] = ctx.runs["A2"].peak("boom_tip.acc_z")
    return out


def explain_tip_b1(ctx: Ctx) -> dict:
    """B1's pedal vibration after deployment: sampling and the Coriolis impulse."""
    r = ctx.runs["B1"]
    a = r.after_transition()
    x = r.col("B1.tip")[r.window(a)] if np.isfinite(a) else np.array([])
    f = F.dominant_frequency(r.t[r.window(a)], x) / (2 * math.pi) if x.size > 16 else math.nan
    # Coriolis load 2 n l' on the tip-normalised mode; its quasi-static deflection at the end 2 n l' P / w^2
    ldot = 6.7 / 600.0
    w = 2 * math.pi * 0.185
    return dict(f=f, qs=2 * N_SFU * ldot * 1.5660 / w ** 2 * 100, stop_jump=2 * 2 * N_SFU * ldot * 1.5660 / w ** 2 * 100)


# ============================================================================ extra runs
def extra_runs(ctx: Ctx) -> dict:
    """Every B scenario from initial libration errors (pitch = roll = yaw = eps), and two long runs."""
    out = {}
    for key in B_RUNS:
        for e in ctx.s.errors_deg:
            r = ctx.runner.scenario(key, errors_overrides(e))
            out[(key, e)] = dict(verdict=r.verdict, tumble=r.tumble_time(), pitch=r.peak("pitch") * DEG,
                                 roll=r.peak("roll") * DEG, yaw=r.peak("yaw") * DEG,
                                 end=max(abs(r.end(k)) for k in ("pitch", "roll", "yaw")) * DEG,
                                 pitch_min=r.min("pitch") * DEG, roll_min=r.min("roll") * DEG,
                                 yaw_min=r.min("yaw") * DEG, tip=max(r.peak("B1.tip"), r.peak("B2.tip")) * 100,
                                 run=r)
    long = {}
    for key in ("B2", "B5", "B1"):
        r = ctx.runner.scenario(key, errors_overrides(1.0), stop_time=ctx.s.long_stop)
        long[key] = dict(verdict=r.verdict, tumble=r.tumble_time(), pitch=r.peak("pitch") * DEG, stop=ctx.s.long_stop,
                         run=r)
    out["long"] = long
    return out


# ============================================================================ plots
def plots(ctx: Ctx, rows, values, expl, extra, outdir: Path) -> list:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    outdir.mkdir(parents=True, exist_ok=True)
    made = []
    by_case = {}
    for row, v in zip(rows, values):
        by_case.setdefault(row.case, []).append((row, v))

    def band(ax, y, label):
        ax.axhline(y, color="tab:red", ls="--", lw=1.2, label=label)
        ax.axhspan(y * (1 - TOL), y * (1 + TOL), color="tab:red", alpha=0.12)

    b_marks = {  # run -> (pitch-like marks [(var, deg value, label)], tip marks [(var, cm value, label, window)])
        "B1": ([("pitch", -63.0, "study: pitch min -63°")], [("B1.tip", 0.0025 / 2, "study: ±0.00125 cm (0.0025 p-p)")]),
        "B2": ([("pitch", -5.8, "study: pitch min -5.8°")], []),
        "B3": ([("pitch", -63.0, "study: 'as B1' (-63°)")], []),
        "B4": ([("pitch", -2.6, "study: pitch -2.6°"), ("roll", -12.9, "study: roll -12.9°"),
                ("yaw", -2.7, "study: yaw -2.7°")], [("B2.tip", 0.0002 / 2, "study: ±0.0001 cm (0.0002 p-p)")]),
        "B5": ([("pitch", 6.0, "study: max pitch 6°"), ("roll", -0.0013, "study: roll -0.0013°")],
               [("B1.tip", -0.5e-5, "study: min -0.5e-5 cm")]),
        "B6": ([("pitch", 6.0, "study: as B5 (6°)")], [("B1.tip", -0.64e-5, "study: min -0.64e-5 cm")]),
        "B7-5": ([("pitch", 90.0, "study: tumbles (90°) after 0.004 orbit")], [("B1.tip", 50.0, "study: over 50 cm")]),
        "B7-10": ([("pitch", 90.0, "study: tumbling from 0.008 orbit")], []),
        "B7-20": ([("pitch", 90.0, "study: stable only up to 0.13 orbit")], []),
        "B8-in": ([("pitch", 90.0, "study: unstable (tumbles)")], []),
        "B8-out": ([("pitch", 90.0, "study: unstable (tumbles)")], []),
    }
    tumble_times = {"B7-5": 0.004, "B7-10": 0.008, "B7-20": 0.13}
    for key in B_RUNS:
        r = ctx.runs[key]
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        for var, c in (("pitch", "tab:blue"), ("roll", "tab:green"), ("yaw", "tab:orange")):
            a1.plot(r.t / PERIOD_SFU, r.col(var) * DEG, color=c, label=f"flexfmu {var}")
        for var, y, label in b_marks[key][0]:
            band(a1, y, label)
        if key in tumble_times:
            a1.axvline(tumble_times[key], color="tab:red", ls=":", label="study: tumble time")
        if key == "B1":
            m = expl["momentum"]["cases"][("B1", "table2")]
            k = m["t"] <= r.t[-1]
            a1.plot(m["t"][k] / PERIOD_SFU, m["psi"][k] * DEG, "k:", label="rigid, Table 2 inertia")
            kb = m["t"][: m["bcurve"].size]
            a1.plot(kb / PERIOD_SFU, m["bcurve"] * DEG, "k--", lw=0.8, label="momentum bound (Table 2)")
            a1.axhline(-m["cap"] * DEG, color="k", lw=0.8, ls="-.", label="energy cap (Table 2)")
        a1.set_ylabel("angle [deg]")
        a1.legend(fontsize=7, loc="best")
        a1.set_title(f"{SCEN[key]}: flexfmu vs the study")
        for var in ("B1.tip", "B2.tip"):
            a2.plot(r.t / PERIOD_SFU, r.col(var) * 100, label=f"flexfmu {var}")
        for var, y, label in b_marks[key][1]:
            band(a2, y, label)
        a2.set_ylabel("tip deflection [cm]")
        a2.set_xlabel("time [orbit]")
        a2.legend(fontsize=7, loc="best")
        fig.tight_layout()
        p = outdir / f"{SCEN[key]}.png"
        fig.savefig(p, dpi=ctx.s.dpi)
        plt.close(fig)
        made.append(p)
    # A cases: each key quantity, flexfmu's history beside the study's number
    a_marks = {
        "A1": [("omega_rel_x", DEG, "deg/s", 0.004), ("alpha_x_ugpm", 1, "ug/m", 500.0), ("B4.tip", 100, "cm", 2.5),
               ("lab.acc", 1, "ug", 1000.0)],
        "A2": [("omega_rel_x", DEG, "deg/s", 2e-4), ("alpha_x_ugpm", 1, "ug/m", 10.0), ("B6.tip", 100, "cm", 2.5),
               ("boom_tip.acc_z", 1, "ug", 1000.0)],
        "A3": [("omega_rel_x", DEG, "deg/s", 0.0025), ("alpha_y_ugpm", 1, "ug/m", 300.0), ("Bc.tip_y", 100, "cm", 0.003),
               ("boom_tip.acc_y", 1, "ug", 6.0)],
        "A4": [("omega_rel_z", DEG, "deg/s", 0.3e-6), ("alpha_z_ugpm", 1, "ug/m", 0.01), ("B6.tip", 100, "cm", 0.01),
               ("boom_tip.acc_z", 1, "ug", 0.02)],
    }
    for key, marks in a_marks.items():
        r = ctx.runs[key]
        fig, axs = plt.subplots(len(marks), 1, figsize=(8, 8), sharex=True)
        for ax, (var, sc, unit, y) in zip(axs, marks):
            ax.plot(r.t, np.abs(r.col(var)) * sc, label=f"flexfmu |{var}|")
            band(ax, y, f"study: {y:g} {unit}")
            limit = {"deg/s": 0.005, "ug/m": ALPHA_LIMIT}.get(unit)
            if limit:
                ax.axhline(limit, color="0.4", ls=":", label=f"requirement {limit:g} {unit}")
            ax.set_yscale("log")
            ax.set_ylabel(unit)
            ax.legend(fontsize=7, loc="lower right")
        axs[0].set_title(f"{SCEN[key]}: flexfmu (|value|, log scale) vs the study")
        axs[-1].set_xlabel("time [s]")
        fig.tight_layout()
        p = outdir / f"{SCEN[key]}.png"
        fig.savefig(p, dpi=ctx.s.dpi)
        plt.close(fig)
        made.append(p)
    # extra runs: the out-of-plane saddle and the in-plane retrievals from 0, 0.1 and 1 deg
    fig, axs = plt.subplots(1, 2, figsize=(10, 4))
    for ax, key in zip(axs, ("B2", "B7-5")):
        ax.plot(ctx.runs[key].t / PERIOD_SFU, ctx.runs[key].col("pitch") * DEG, label="0 deg")
        for e in ctx.s.errors_deg:
            r = extra[(key, e)]["run"]
            ax.plot(r.t / PERIOD_SFU, r.col("pitch") * DEG, label=f"{e:g} deg")
        ax.set_title(f"{SCEN[key]}: pitch from initial errors")
        ax.set_xlabel("time [orbit]")
        ax.set_ylabel("pitch [deg]")
        ax.legend(fontsize=7)
    fig.tight_layout()
    p = outdir / "initial-errors.png"
    fig.savefig(p, dpi=ctx.s.dpi)
    plt.close(fig)
    made.append(p)
    # MB-1 sensitivity
    fe = ctx.fe
    fig, ax = plt.subplots(figsize=(8, 4.5))
    labels = [v["label"].split(":")[0] for v in fe["variants"]]
    ax.barh(range(len(labels)), [v["count"] for v in fe["variants"]], color="tab:blue", label="flexfmu modes mb1")
    ax.axvline(24, color="tab:red", ls="--", label="study: 24")
    ax.set_yticks(range(len(labels)), labels, fontsize=7)
    ax.set_xlabel("elastic modes below 5 Hz")
    ax.legend(fontsize=7)
    fig.tight_layout()
    p = outdir / "mb1-mode-count.png"
    fig.savefig(p, dpi=ctx.s.dpi)
    plt.close(fig)
    made.append(p)
    return made


# ============================================================================ the page
def explanation_text(key: str, ctx: Ctx, E: dict, extra: dict) -> list[str]:
    """The markdown of one explanation: what is computed and its result."""
    d = lambda x: f"{x * DEG:.1f}°"
    L = []
    if key == "momentum":
        m = E["momentum"]
        for case in ("B1", "B3"):
            for model, name in (("table2", "Table 2 inertia"), ("uniform", "flexfmu's uniform-strip inertia")):
                c = m["cases"][(case, model)]
                L.append(f"- **{case}, {name}**: I about the orbit normal (about the centre of mass) {c['I0']:.0f} → "
                         f"{c['If']:.0f} kg m²; momentum bound ∫₀^600 n (I0/I − 1) dt = {d(c['b'])} (pitch cannot "
                         f"swing further during the deployment); rate left at its end n (I0/I_f − 1) = "
                         f"{c['rate_free']:.2e} rad/s (gravity-gradient impulse ≤ {c['impulse']:.2f} N m s against a "
                         f"momentum deficit {c['deficit']:.2f} N m s: the bound {'holds' if c['valid'] else 'does NOT hold'}); "
                         f"the libration energy after it caps |pitch| at **{d(c['cap'])}**; a rigid body with this "
                         f"inertia history reaches {d(c['rigid_min'])}.")
        b1 = m["cases"][("B1", "table2")]
        L.append(f"- The study's −63° is {math.radians(63) / b1['cap']:.1f} × the cap of its own Table 2 inertia; "
                 f"flexfmu's B1 minimum is {d(ctx.runs['B1'].min('pitch'))} (its rigid estimate "
                 f"{d(m['cases'][('B1', 'uniform')]['rigid_min'])}). B3 / B1 from the bound: "
                 f"{m['cases'][('B3', 'table2')]['cap'] / b1['cap']:.2f} (cap), "
                 f"{m['cases'][('B3', 'table2')]['rigid_min'] / b1['rigid_min']:.2f} (rigid): one pedal exchanges "
                 "about half the momentum, so B3 cannot be 'as B1'.")
        g = m["gravity_off"]
        L.append(f"- Check of the bound on flexfmu itself: with gravity off (`--set options.gravity=false`) flexfmu's "
                 f"pitch at {g['T']:.0f} s is {d(g['pitch'])}; the momentum bound of its inertia is {d(g['bound'])} "
                 f"(relative difference {abs(g['pitch'] / g['bound'] - 1):.1e}, the elastic pedals' share).")
        L.append("- Sensitivity to the pedal root radius r and the stowage radius r_s (Table 2 pedal inertia; "
                 "bound / cap / rigid estimate):")
        L.append("")
        L.append("  | r [m] | r_s [m] | bound | cap | rigid |")
        L.append("  |---|---|---|---|---|")
        for s_ in m["sens"]:
            L.append(f"  | {s_['r_root']:g} | {s_['r_stow']:g} | {d(s_['b'])} | {d(s_['cap'])} | {d(s_['rigid'])} |")
        L.append("")
        L.append((f"- The cap reaches 63° only with the roots at r = {m['r_for_63']:.1f} m" if math.isfinite(m["r_for_63"])
                  else "- No root radius from 0 to 60 m (root and stowed stack together) lifts the cap to 63°")
                 + " (the body is 4.9 m long; flexfmu's sfu has its roots at l_c / 2 = 2.45 m and the stowed "
                 "stacks at r_s = 2.0 m, derived from Table 2's inertia drop).")
        if not m["stowage_option"]:
            raise RuntimeError("the spacecraft schema has no `stowage` key: the root / stowage runs need it")
        L.append("- flexfmu runs with the roots and the stowed stacks moved (`B*.position`, `B*.stowage` overrides, "
                 "the pedal's `length` 9.7 m + its channel d = |r − r_s| at μ = 57/9.7, monolithic `flexfmu.simulate`; "
                 "B_c stays sfu's, so the total mass differs from 4000 kg by 2 μ (d − 0.45 m)): "
                 + "; ".join(f"r = {x['r']:g} m, r_s = {x['r_stow']:g} m ({x['dm']:+.1f} kg): B1 min "
                             f"{d(x['b1_min'])}, B7 5 min max {d(x['b7_max'])}" for x in m["root_runs"]) + ".")
        L.append("- " + stowage_verdict(m["root_runs"]))
    elif key == "symmetry":
        m = E["symmetry"]
        L.append(f"- Out-of-plane the pedals extend along the orbit normal. Pitch inertia change over the "
                 f"deployment: Table 2 {m[('B2', 'table2')]['dI_pitch']:.3g} kg m² (B2), "
                 f"{m[('B4', 'table2')]['dI_pitch']:.3g} (B4); flexfmu's inertia {m[('B2', 'uniform')]['dI_pitch']:.3g}, "
                 f"{m[('B4', 'uniform')]['dI_pitch']:.3g}. The momentum bound is therefore "
                 f"{d(m[('B2', 'table2')]['b'])}: the deployment exchanges no angular momentum with pitch. Its "
                 f"Coriolis force |2 Ω × l'| per unit mass is {m['coriolis']:.1e} m/s² (Ω ∥ l'). From a zero start "
                 "nothing drives pitch, roll, yaw or the pedals: flexfmu's values are round-off.")
        lin = m["lin"]
        L.append(f"- `flexfmu linearize sfu --set orientation=out-of-plane`: the attitude is a saddle, largest real "
                 f"eigenvalue {lin['stowed']['max_real']:.3e} 1/s stowed, {lin['deployed']['max_real']:.3e} deployed "
                 f"(pitch; dI = I_h − I_v = {m[('B2', 'table2')]['dI']:.0f} kg m² < 0 with Table 2), roll/yaw pair "
                 f"growing at {lin['deployed']['pair']:.2e} 1/s; in-plane the largest real part is "
                 f"{lin['in-plane deployed']['max_real']:.1e} (neutral). E-folding time {m['efold_s']:.0f} s; from "
                 f"rest an error grows ×{m['growth_half_orbit']:.1f} in 0.5 orbit and reaches 90° after "
                 + ", ".join(f"{v / PERIOD_SFU:.2f} orbit from {e:g}°" for e, v in m["t90"].items()) + " (linear).")
        ax = m["axes"]
        L.append("- Which of B_c's axes is the orbit normal in the in-plane attitude is not in the study (Table 2 gives "
                 "the inertias only). Largest real eigenvalue [1/s] of `flexfmu linearize sfu` for both readings "
                 "(stowed / deployed): "
                 + "; ".join(f"{r} normal, {o}: {ax[(r, o, 'stowed')]:.2e} / {ax[(r, o, 'deployed')]:.2e}"
                             for r in ("x (flexfmu)", "z") for o in ("in-plane", "out-of-plane"))
                 + ". Round-off is ~1e-18; a value of 1e-4 or more is an unstable attitude (e-folding 1/λ): "
                   "out-of-plane is unstable under both readings; in-plane is stable only with the 7524 kg m² axis "
                   "along the orbit normal, flexfmu's reading.")
        e_lo = min(ctx.s.errors_deg)
        need = []
        for key_, var, study in (("B2", "pitch", -5.8), ("B4", "pitch", -2.6), ("B4", "roll", -12.9),
                                 ("B4", "yaw", -2.7), ("B5", "pitch", 6.0)):
            x = extra.get((key_, e_lo))                # peak |angle| over the run from e_lo on all three angles
            if x and abs(x[var]) > 0:
                need.append(f"{key_} {var} {study:g}° needs ≈ {abs(study) / abs(x[var]) * e_lo:.2g}°")
        L.append("- The study's out-of-plane librations are what this saddle makes of an initial error: from "
                 f"flexfmu's {e_lo:g}° runs (pitch = roll = yaw = {e_lo:g}°), scaling linearly, "
                 + "; ".join(need) + " of initial error. The study states none.")
    elif key == "energy":
        m = E["energy"]
        for key_ in ("B7-5", "B7-10", "B7-20"):
            c = m[(key_, "table2")]
            L.append(f"- **{key_}** (Table 2 inertia): retrieval momentum bound {d(c['b'])}, energy left at its end "
                     f"{c['E_end']:.2e} J against the 90° barrier 1.5 n² ΔI = {c['barrier']:.2e} J "
                     f"({c['E_end'] / c['barrier']:.2f} of it); rigid estimate max |pitch| {d(c['rigid_max'])}; "
                     f"flexfmu {d(ctx.runs[key_].peak('pitch'))} (its own libration energy at the end "
                     f"{m['flex'][key_]['E']:.2e} J, barrier {m['flex'][key_]['barrier']:.2e} J).")
        for key_, n_ in m["need"].items():
            extra_txt = (f"; the retrieval has given {n_['E_by_t']:.1e} J by then (rigid, Table 2)"
                         if "E_by_t" in n_ else "")
            L.append(f"- To turn 90° within {n_['t']:.0f} s ({key_}'s reported tumble time) the body needs at least "
                     f"0.5 I (π/2 / t)² = {n_['E']:.2e} J of kinetic energy{extra_txt}.")
        L.append(f"- A 50 cm tip deflection of one pedal stores 0.5 k δ² = {m['tip50'][9.7]:.2f} J at 9.7 m, "
                 f"{m['tip50'][3.0]:.0f} J at 3 m (k = 0.25 m ω² of the first mode); the whole retrieval gives the "
                 f"libration {m[('B7-5', 'table2')]['E_end']:.1e} J.")
        b8 = m[("B8-in", "table2")]
        L.append(f"- B8 in-plane (one pedal, Table 2): rigid estimate max |pitch| {d(b8['rigid_max'])}, energy "
                 f"{b8['E_end']:.1e} J against the barrier {b8['barrier']:.1e} J.")
    elif key == "alpha_omega":
        m = E["alpha_omega"]
        L.append(f"- For a harmonic ω = W sin(Ωt), α_max/ω_max = Ω. The PMC model's natural frequencies "
                 f"(`flexfmu linearize pmc`) span {m['f_min']:.3g}–{m['f_max']:.3g} Hz.")
        for k, p in m["pairs"].items():
            L.append(f"- {k}: the study's α/ω (α about {p['axes'][1]}, ω about {p['axes'][0]}) = {p['study']:.3g} rad/s "
                     f"= **{p['study_hz']:.2g} Hz**; flexfmu's = {p['flex']:.3g} rad/s = {p['flex_hz']:.2g} Hz "
                     f"(dominant frequency of its rate {p['f_dom']:.3g} Hz). With the study's own ω, the highest model "
                     f"frequency allows at most α ≈ {p['alpha_implied']:.3g} ug/m. flexfmu's largest α is about "
                     f"{p['alpha_big'][0]}: {p['alpha_big'][1]:.3g} ug/m.")
    elif key == "energy_cap":
        m = E["energy_cap"]
        L.append("- Energy: the initial elastic energy (flexfmu at t = 0) is "
                 + ", ".join(f"{k} {m[k]['E0']:.3g} J" for k in A_START) + "; put wholly into one member's first mode "
                 "(k = 0.25 m ω², Table 1's mass and frequency) it gives the member's largest possible amplitude, "
                 "the energy cap.")
        L.append(f"- Coupling: the PMC's linear model (`flexfmu linearize pmc`, largest real part "
                 f"{m['max_real']:.1e} 1/s) released from the same 1 cm start bounds each member at any time by "
                 "Σ_k |V_ik c_k| (c = V⁻¹ x0): the linear bound. A study amplitude above it cannot come from this "
                 "geometry and these component frequencies at any time, however long the run.")
        L.append("")
        L.append("  | case | quantity | study [cm] | flexfmu peak [cm] | linear bound [cm] | energy cap [cm] | reading |")
        L.append("  |---|---|---|---|---|---|---|")
        for r_ in m["table"]:
            if r_["study"] > r_["cap"]:
                why = "study above the energy cap: impossible with Table 1"
            elif r_["study"] > 1.1 * r_["linear"]:
                why = "study above the linear bound: needs a coupling this geometry lacks"
            else:
                why = "study within both bounds: flexfmu's value is its own coupled response"
            L.append(f"  | {r_['case']} | {r_['what']} | {r_['study']:.3g} | {r_['flex']:.3g} | {r_['linear']:.3g} | "
                     f"{r_['cap']:.3g} | {why} |")
        L.append("")
        L.append("- The member positions and directions that set this coupling are assumptions (docs/configurations.md: "
                 "radiators hanging towards the Earth, stinger aft); the study does not give them.")
    elif key == "acc":
        m = E["acc"]
        L.append(f"- At the boom tip a 1 cm first-mode deflection at 0.193 Hz accelerates at ω² δ = "
                 f"{m['tip_1cm']:.0f} ug; flexfmu's A2 boom tip reaches {m['A2_flex']:.0f} ug (the coupled modes are "
                 "lower, 0.09–0.14 Hz). Near the boom centre the shape, hence the acceleration, vanishes: the lab "
                 f"point 10 m from O_c feels the rotation α r: the study's own α_x gives {m['study_A1_lab']:.0f} ug, "
                 f"flexfmu's {m['flex_A1_lab']:.3g} ug (its `lab.acc` {ctx.runs['A1'].peak('lab.acc'):.3g} ug).")
        L.append(f"- A3: the study's own δcy = 0.003 cm gives ω² δ = {m['A3_study_pair']:.2g} ug at 0.193 Hz "
                 f"(it reports 6 ug); flexfmu's δcy gives {m['A3_flex_pair']:.2g} ug "
                 f"(`boom_tip.acc_y` {ctx.runs['A3'].peak('boom_tip.acc_y'):.3g} ug).")
        L.append(f"- A4: a rotation α about an axis across the boom accelerates its tip by α × 57.5 m: the study's "
                 f"α = 0.01 ug/m gives {m['A4_rot']:.2g} ug there, above its reported boom 0.02 ug; flexfmu's α_y "
                 f"gives {m['A4_flex_rot']:.3g} ug (its boom-tip value).")
    elif key == "baseline":
        pb = E["energy_cap"]["pitch_bounds"]
        r = ctx.rest
        L.append(f"- A1's scenario with no initial deflection: the PMC released at zero libration drifts by pitch "
                 f"{r.peak('pitch') * DEG:.3g}°, roll {r.peak('roll') * DEG:.2g}°, yaw {r.peak('yaw') * DEG:.2g}° in "
                 "0.02 orbit (zero libration is not its equilibrium: I_xz and the centre-of-mass offset). Each case's "
                 "own excitation is its excess over this: "
                 + "; ".join(f"{k} pitch {v['pitch'] * DEG:.2g}°, roll {v['roll'] * DEG:.2g}°, yaw {v['yaw'] * DEG:.2g}°"
                             for k, v in ctx.excess.items()) + ".")
        L.append("- Linear bound on the pitch excursion from each 1 cm start (`flexfmu linearize pmc`, Σ_k |V_ik c_k|): "
                 + ", ".join(f"{k} {v * DEG:.2g}°" for k, v in pb.items()) + ". A2's pitch comes from the PV arrays: "
                 "they bend along the local horizontal at ±33 m along the local vertical, so their antisymmetric "
                 "motion carries angular momentum about the orbit normal; the boom's horizontal bending drives them. "
                 "That arrangement (one array up, one down at each end) is an assumption of docs/configurations.md.")
    elif key == "tip_b1":
        m = E["tip_b1"]
        L.append(f"- After the deployment flexfmu's pedal vibrates at {m['f']:.3g} Hz (the 0.185 Hz pedal coupled to "
                 "pitch), resolved by the 1 s samples. The Coriolis load 2 n l' on the tip-normalised mode "
                 f"(participation 1.566) deflects the tip quasi-statically by {m['qs']:.2g} cm during the deployment; "
                 f"its stop at 600 s leaves a free vibration of up to {m['stop_jump']:.2g} cm peak-to-peak.")
    elif key == "fe":
        fe = ctx.fe
        L.append("- `flexfmu modes mb1 --count 60` for each stiffness assumption the study omits (docs/fem.md: "
                 "truss EA from its depth d, GJ = EI/(1+ν), plate thickness, ν, mesh):")
        L.append("")
        L.append("  | assumption | modes below 5 Hz | last below / first above [Hz] |")
        L.append("  |---|---|---|")
        for v in fe["variants"]:
            L.append(f"  | {v['label']} | {v['count']} | {v['f_below']:.3f} / {v['f_above']:.3f} |")
        cs = [v["count"] for v in fe["variants"]]
        L.append("")
        hit = [v["label"] for v in fe["variants"] if v["count"] == 24]
        L.append(f"- Range {min(cs)}–{max(cs)}: "
                 + (f"the study's 24 is inside it; it needs {' or '.join(hit)} (a thicker panel is softer in plane: "
                    "in-plane EI = (b/t)² EI_out), which the study does not state." if hit else
                    "the study's 24 is outside it: no assumption in this range gives 24 modes."))
    elif key == "fe_first":
        fe = ctx.fe
        L.append(f"- MB-1's first elastic mode is {fe['first']['dominant']} ({fe['first']['direction']}) at "
                 f"{fe['first']['frequency_hz']:.4f} Hz; the first array mode is at {fe['first_array_hz']:.4f} Hz. "
                 f"Table 1 gives both components 0.1 Hz clamped, so the order is decided by their coupling to the "
                 f"truss: the arrays come first only if the radiator's EI were ×{fe['ei_factor_to_swap']:.2f} "
                 "(f ∝ √EI), outside Table 1.")
    elif key == "fe_stages":
        st = ctx.fe_stages
        L.append("- First PV-array-dominated / first truss-or-cluster-dominated frequency per stage (`flexfmu modes`): "
                 + "; ".join(f"{k} {v['array_hz']:.4f} / {v['truss_hz']:.4f} Hz" for k, v in st["stages"].items())
                 + ".")
    return L


def conclusions(ctx: Ctx, extra: dict, expl: dict) -> list[tuple[str, str, str]]:
    """The study's summary claims: (claim, verdict, the runs that show it)."""
    r = ctx.runs
    ax = expl["symmetry"]["axes"]
    z_in = max(ax[("z", "in-plane", "stowed")], ax[("z", "in-plane", "deployed")])
    axes_note = (f" In-plane stability rests on reading Table 2's 7524 kg m² axis as the orbit normal: with its "
                 f"5764 kg m² axis there instead the in-plane attitude is itself unstable (λ = {z_in:.1e} 1/s, "
                 f"e-folding {1 / z_in:.0f} s; explanation 'symmetry').")
    t = lambda k: "no tumble" if math.isinf(r[k].tumble_time()) else f"tumbles at {r[k].tumble_time():.0f} s"
    pk = lambda k: f"{r[k].peak('pitch') * DEG:.3g}°"
    half = "0.5 orbit" if not ctx.s.fast else f"{r['B1'].t[-1]:.0f} s (fast mode)"
    ex = lambda k, e: extra[(k, e)]
    e_hi = max(ctx.s.errors_deg)
    out = []
    dep_ok = all(math.isinf(r[k].tumble_time()) for k in ("B1", "B2", "B3", "B4"))
    dep_err = all(math.isinf(ex(k, e_hi)["tumble"]) for k in ("B1", "B2", "B3", "B4"))
    lg = extra["long"]["B2"]
    lg_t = lg["tumble"]
    out.append(("Deployment is stable, symmetric or not.",
                ("contradicted" if not dep_ok else
                 "confirmed in-plane; out-of-plane only from a zero start" +
                 (f" (from {e_hi:g}° B2 tumbles at {lg_t / PERIOD_SFU:.2f} orbit)" if math.isfinite(lg_t) else "")
                 if not dep_err or math.isfinite(lg_t) else "confirmed"),
                f"B1 {t('B1')} (max |pitch| {pk('B1')}), B3 {t('B3')} ({pk('B3')}), B2 {pk('B2')}, B4 {pk('B4')} over "
                f"{half}. From {e_hi:g}° the in-plane cases stay bounded (B1 {ex('B1', e_hi)['pitch']:.3g}°, B3 "
                f"{ex('B3', e_hi)['pitch']:.3g}°) but out-of-plane the error grows (B2 max {ex('B2', e_hi)['pitch']:.3g}°, "
                f"B4 {ex('B4', e_hi)['pitch']:.3g}° at 0.5 orbit; B2 over {lg['stop'] / PERIOD_SFU:.2g} orbit: "
                f"{'tumbles at ' + format(lg['tumble'] / PERIOD_SFU, '.2f') + ' orbit' if math.isfinite(lg['tumble']) else 'max ' + format(lg['pitch'], '.3g') + '°'}): "
                "the out-of-plane attitude is a gravity-gradient saddle, stable only in the sense that 0.5 orbit is "
                "short." + axes_note))
    smaller = r["B2"].peak("pitch") < r["B1"].peak("pitch")
    out.append(("Out-of-plane deployment gives a smaller pitch response.",
                "confirmed" if smaller else "contradicted",
                f"B2 {pk('B2')} vs B1 {pk('B1')}: out-of-plane the deployment exchanges no momentum with pitch "
                f"(explanation 'symmetry'). With {e_hi:g}° of initial error B2 reaches {ex('B2', e_hi)['pitch']:.3g}° "
                f"against B1's {ex('B1', e_hi)['pitch']:.3g}°: "
                + ("still smaller." if ex("B2", e_hi)["pitch"] < ex("B1", e_hi)["pitch"] else
                   "no longer smaller: the saddle's growth, not the deployment, sets the out-of-plane pitch.")))
    sym = all(math.isinf(r[k].tumble_time()) for k in ("B5", "B6"))
    l5 = extra["long"]["B5"]["tumble"]
    sym_err = all(math.isinf(ex(k, e_hi)["tumble"]) for k in ("B5", "B6")) and math.isinf(l5)
    out.append(("Symmetric out-of-plane retrieval presents no problem.",
                ("contradicted" if not sym else "confirmed" if sym_err else
                 "confirmed only from a zero start" + (f" (from {e_hi:g}° B5 tumbles at {l5 / PERIOD_SFU:.2f} orbit)"
                                                       if math.isfinite(l5) else "")),
                f"B5 {pk('B5')}, B6 {pk('B6')} from zero; from {e_hi:g}°: B5 max {ex('B5', e_hi)['pitch']:.3g}°, "
                f"B6 {ex('B6', e_hi)['pitch']:.3g}° within 0.5 orbit, growing (saddle); B5 over "
                f"{extra['long']['B5']['stop'] / PERIOD_SFU:.2g} orbit: "
                + (f"tumbles at {extra['long']['B5']['tumble'] / PERIOD_SFU:.2f} orbit"
                   if math.isfinite(extra["long"]["B5"]["tumble"]) else f"max {extra['long']['B5']['pitch']:.3g}°") + "."))
    asym = not math.isinf(r["B8-out"].tumble_time())
    out.append(("Asymmetric out-of-plane retrieval is unstable even when slow.",
                "confirmed" if asym else "contradicted",
                f"B8 out-of-plane from zero: max |pitch| {pk('B8-out')} (no forcing, explanation 'symmetry'); from "
                f"{e_hi:g}°: {ex('B8-out', e_hi)['pitch']:.3g}° against symmetric B6's {ex('B6', e_hi)['pitch']:.3g}°: "
                "the growth is the attitude's saddle, the same with or without asymmetry."))
    inpl = [k for k in ("B7-5", "B7-10", "B7-20", "B8-in") if not math.isinf(r[k].tumble_time())]
    out.append(("In-plane retrieval is unstable whatever its symmetry or duration.",
                "confirmed" if len(inpl) == 4 else "contradicted",
                ", ".join(f"{k} {pk(k)}" for k in ("B7-5", "B7-10", "B7-20", "B8-in")) + f" over {half}; from "
                f"{e_hi:g}°: " + ", ".join(f"{k} {ex(k, e_hi)['pitch']:.3g}°"
                                          f"{' (tumbles)' if math.isfinite(ex(k, e_hi)['tumble']) else ''}"
                                          for k in ("B7-5", "B7-10", "B7-20", "B8-in"))
                + ". The retrieval's libration energy stays below the 90° barrier (explanation 'energy'); the faster "
                  "the retrieval the larger the swing." + axes_note))
    return out


EXPL_TITLES = {
    "momentum": "Angular momentum bound on the in-plane deployment (B1, B3)",
    "symmetry": "Out-of-plane cases: no momentum exchange, and the saddle (B2, B4, B5, B6, B8)",
    "energy": "In-plane retrieval: the energy a tumble needs against the energy the retrieval gives (B7, B8)",
    "alpha_omega": "α/ω against the dominant frequency (A1-A4)",
    "energy_cap": "The initial elastic energy caps the deflections (A1-A4)",
    "acc": "Accelerations: ω² δ and α r (A1-A4)",
    "tip_b1": "B1's pedal vibration after deployment",
    "baseline": "The PMC's drift from rest (A claims about libration)",
    "fe": "MB-1 mode count against the stiffness assumptions the study omits",
    "fe_first": "MB-1's first elastic mode",
    "fe_stages": "Appendage and truss frequencies across the assembly stages",
}


def headlines(ctx: Ctx, E: dict, extra: dict, rows, values, verdicts) -> list[str]:
    """The findings a reader needs first, each with the number that carries it."""
    def rng(unit):
        r = [v / row.study for row, v in zip(rows, values) if row.case.startswith("A") and row.unit == unit
             and row.claim is None and np.isfinite(v)]
        return f"{min(r):.2g}–{max(r):.2g}" if r else "n/a"

    lim = [(row, vd) for row, vd in zip(rows, verdicts) if row.case.startswith("A") and row.same[0] == "limit"
           and row.claim is None]
    agree = sum(vd != "contradicted" for _, vd in lim)
    disagree = [f"{row.case} {row.quote}" for row, vd in lim if vd == "contradicted"]
    m, sy, en, aw, fe = E["momentum"], E["symmetry"], E["energy"], E["alpha_omega"], ctx.fe
    b1 = m["cases"][("B1", "table2")]
    e_hi = max(ctx.s.errors_deg)
    lg = extra["long"]["B2"]
    hit = [v["label"] for v in fe["variants"] if v["count"] == 24]
    L = [f"- **B1's −63° is impossible with the study's own Table 2**: angular momentum caps the in-plane "
         f"deployment's pitch swing at {b1['cap'] * DEG:.1f}° (a rigid body with Table 2's inertia reaches "
         f"{b1['rigid_min'] * DEG:.1f}°); flexfmu gives {ctx.runs['B1'].min('pitch') * DEG:.1f}°, and its own inertia's "
         f"rigid estimate {m['cases'][('B1', 'uniform')]['rigid_min'] * DEG:.1f}°.",
         f"- **The study's A-case α/ω pairs imply {aw['pairs']['A1']['study_hz']:.0f} Hz (A1)**, far above the PMC "
         f"model's highest frequency {aw['f_max']:.2f} Hz; flexfmu/study is {rng('ug/m')} for the angular "
         f"accelerations and {rng('deg/s')} for the drift rates; {agree} of {len(lim)} rows judged against a "
         "requirement reach the study's side of it"
         + (f" (not: {', '.join(disagree)})." if disagree else "."),
         f"- **No in-plane retrieval tumbles**: tumbling within the reported 0.004 orbit needs "
         f"{en['need']['B7-5']['E']:.0f} J; the retrieval has given {en['need']['B7-5']['E_by_t']:.1e} J by then and "
         f"{en[('B7-5', 'table2')]['E_end']:.1e} J in all, {en[('B7-5', 'table2')]['E_end'] / en[('B7-5', 'table2')]['barrier']:.2f} "
         "of the 90° barrier (Table 2 inertia). flexfmu's B7 swings reach "
         + ", ".join(f"{ctx.runs[k].peak('pitch') * DEG:.0f}°" for k in ("B7-5", "B7-10", "B7-20")) + ".",
         f"- **The out-of-plane attitude is a gravity-gradient saddle** (λ = {sy['lin']['deployed']['max_real']:.2e} 1/s, "
         f"e-folding {sy['efold_s']:.0f} s): from zero libration nothing drives it (exact symmetry, so flexfmu's B2, B4, "
         f"B5, B6, B8 out-of-plane stay at round-off where the study reports degrees), but from {e_hi:g}° B2 "
         + (f"tumbles at {lg['tumble'] / PERIOD_SFU:.2f} orbit" if math.isfinite(lg["tumble"]) else
            f"reaches {lg['pitch']:.0f}° in {lg['stop'] / PERIOD_SFU:.2g} orbit")
         + ". The study's 'stable' out-of-plane verdicts hold only for a perfect start and half an orbit.",
         f"- **MB-1 has {fe['count']} elastic modes below 5 Hz, not 24**; 24 needs "
         + (" or ".join(hit) if hit else "an assumption outside the documented range")
         + f"; the first elastic mode is the PV-array radiator ({fe['first']['frequency_hz']:.3f} Hz), not the arrays.",
         ]
    return L


def cell(text: str) -> str:
    """``text`` safe inside a markdown table cell (a literal | would end the cell)."""
    return str(text).replace("|", "\\|")


def write_page(ctx, rows, values, verdicts, texts, expl, extra, concl, made, outdir: Path, settings, wall) -> Path:
    L = ["# Reproduction of the study's results", "",
         "Generated by `python tools/reproduction_report.py`" + (" --fast (SHORTENED RUNS: the numbers are "
                                                                 "not the study's sampling)" if settings.fast else "")
         + f" in {wall:.0f} s. Every number the study reports (`../shared/reference/study-results.md`) beside "
         "flexfmu's, with the same definition, units and sampling where the study gives them (the row says "
         "flexfmu's definition). Verdicts: **reproduced** (within 10 %, or the study's bound holds), **same "
         f"conclusion** (the row's criterion: same side of the requirement, or within a factor {FACTOR:g}), "
         "**contradicted**. Every row that is not reproduced names an explanation below; each explanation is a "
         "computation this script runs. The model was not changed to match any number.", ""]
    counts = {v: verdicts.count(v) for v in VERDICTS}
    L.append("Totals: " + ", ".join(f"{n} {v}" for v, n in counts.items() if n) + f" (of {len(rows)} rows).")
    L.append("")
    L += ["## Headlines", ""] + headlines(ctx, expl, extra, rows, values, verdicts) + [""]
    L.append("## Rows")
    L.append("")
    sections = [("Finite elements (study 4.1)", ("FE",)), ("Requirements (study section 5)", ("requirements",)),
                ("Case A: Space Station PMC, 0.02 orbit", ("A1", "A2", "A3", "A4")),
                ("Case B: Space Flyer Unit, 0.5 orbit", ("B1", "B2", "B3", "B4", "B5", "B6", "B7", "B8"))]
    for title, cases in sections:
        L += [f"### {title}", "", "| case | the study | flexfmu's definition | study | flexfmu | ratio | verdict "
              "(criterion) | explanation |", "|---|---|---|---|---|---|---|---|"]
        for row, v, vd, tx in zip(rows, values, verdicts, texts):
            if row.case not in cases:
                continue
            if row.claim is not None:
                st, fx, ratio = "(claim)", tx, "—"
            else:
                st, fx = fmt(row.study), fmt(v, row.unit)
                ratio = fmt(v / row.study) if (row.study and v is not None and np.isfinite(v)) else "—"
            unit = f" {row.unit}" if row.unit and row.claim is None else ""
            ex = f"[{row.explain}](#{row.explain.replace('_', '-')})" if row.explain and vd != "reproduced" else ""
            L.append(f"| {row.case} | {cell(row.quote)} | {cell(row.quantity)} | {st}{unit} | {cell(fx)} | {ratio} | "
                     f"{vd} ({criterion_text(row)}) | {ex} |")
        L.append("")
    L += ["## The study's conclusions", "", "| claim | verdict | the runs that show it |", "|---|---|---|"]
    for c, v, why in concl:
        L.append(f"| {cell(c)} | **{cell(v)}** | {cell(why)} |")
    L.append("")
    L += ["## Explanations", ""]
    used = [k for k in EXPL_TITLES if any(r.explain == k for r in rows)]
    for k in used:
        L += [f"### {k.replace('_', '-')}", "", f"**{EXPL_TITLES[k]}**", ""]
        L += explanation_text(k, ctx, expl, extra)
        L.append("")
    L += ["## Extra runs: initial libration errors", "",
          "Every B scenario started with pitch = roll = yaw = ε (`flexfmu.run(..., {'sc.pitch0': ε, 'sc.roll0': ε, "
          "'sc.yaw0': ε})`), same stop time. 'tumbles' = |pitch| or |roll| reaches 90°.", "",
          "| scenario | ε [deg] | verdict | tumble [orbit] | max pitch / roll / yaw [deg] | largest final angle [deg] "
          "| max tip [cm] |", "|---|---|---|---|---|---|---|"]
    for key in B_RUNS:
        r0 = ctx.runs[key]
        L.append(f"| {SCEN[key]} | 0 | {r0.verdict} | {fmt(r0.tumble_time() / PERIOD_SFU, 'orbit')} | "
                 f"{r0.peak('pitch') * DEG:.3g} / {r0.peak('roll') * DEG:.2g} / {r0.peak('yaw') * DEG:.2g} | "
                 f"{max(abs(r0.end(k)) for k in ('pitch', 'roll', 'yaw')) * DEG:.3g} | "
                 f"{max(r0.peak('B1.tip'), r0.peak('B2.tip')) * 100:.2g} |")
        for e in settings.errors_deg:
            x = extra[(key, e)]
            L.append(f"| | {e:g} | {x['verdict']} | {fmt(x['tumble'] / PERIOD_SFU, 'orbit')} | {x['pitch']:.3g} / "
                     f"{x['roll']:.3g} / {x['yaw']:.3g} | {x['end']:.3g} | {x['tip']:.2g} |")
    L.append("")
    L.append("Longer runs from 1°: " + "; ".join(
        f"{SCEN[k]} over {v['stop'] / PERIOD_SFU:.2g} orbit: {v['verdict']}, "
        + (f"tumbles at {v['tumble'] / PERIOD_SFU:.2f} orbit" if math.isfinite(v["tumble"]) else
           f"max |pitch| {v['pitch']:.3g}°") for k, v in extra["long"].items()) + ".")
    L.append("")
    L.append("![pitch from initial errors](reproduction/initial-errors.png)")
    L.append("")
    L += ["## Plots", "", "flexfmu's response (lines) beside the study's number (red dashed line, ±10 % band).", ""]
    for p in made:
        L.append(f"![{p.stem}](reproduction/{p.name})")
        L.append("")
    L += ["## Runs", "", "| run | overrides | stop [s] | verdict | wall [s] |", "|---|---|---|---|---|"]
    for name, ov, stop, vd, w in ctx.runner.log:
        L.append(f"| {name} | {ov or '—'} | {fmt(stop) if stop else 'scenario'} | {vd} | {w:.1f} |")
    L.append("")
    path = outdir / "reproduction.md"
    path.write_text("\n".join(L))
    return path


# ============================================================================ main
def coverage(rows: list[Row], study_file: Path) -> list[str]:
    """Problems: numbers of study-results.md no row quotes, quotes not in it, cells with no row."""
    cells = parse(study_file)
    problems = []
    for c in cells:
        if c.kind == "summary":
            continue                              # the conclusions section covers every summary claim
        quotes = [r.quote for r in rows if r.case == c.case and r.quote in c.text]
        if not quotes:
            problems.append(f"{study_file}:{c.line}: no row for {c.case}: {c.text[:60]!r}")
            continue
        miss = uncovered(c, quotes)
        if miss:
            problems.append(f"{study_file}:{c.line}: {c.case}: numbers with no row: {miss}")
    for r in rows:
        if not any(r.quote in c.text for c in cells if c.case == r.case):
            problems.append(f"row {r.case} quote {r.quote!r} is not in {study_file}")
    summary = [c for c in cells if c.kind == "summary"]
    return problems, summary


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fast", action="store_true", help="shortened runs (CI), the same code path")
    ap.add_argument("--out", default=str(ROOT / "docs"), help="folder for reproduction.md and reproduction/")
    ap.add_argument("--fmus", default=None, help="FMU folder (default: flexfmu.run's cache)")
    ap.add_argument("--study-results", default=str(STUDY_RESULTS), help="the study's reported results")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    study = Path(a.study_results)
    rows = rows_spec()
    try:
        problems, summary = coverage(rows, study)
    except ValueError as e:                        # StudyResultsError: names the file and line
        print(f"reproduction_report: {e}", file=sys.stderr)
        return 2
    if problems:
        for p in problems:
            print(f"reproduction_report: {p}", file=sys.stderr)
        return 2
    s = Settings(fast=a.fast, fmus=Path(a.fmus) if a.fmus else None)
    runner = Runner(s)
    ctx = Ctx(s, runner)
    values, verdicts, texts = [], [], []
    for r in rows:
        if r.claim is not None:
            ok, txt = r.claim(ctx)
            values.append(bool(ok))
            texts.append(txt)
            verdicts.append(verdict(r, ok))
        else:
            v = float(r.value(ctx))
            values.append(v)
            texts.append(fmt(v))
            verdicts.append(verdict(r, v))
    missing = [f"{r.case} {r.quote!r}" for r, vd in zip(rows, verdicts)
               if vd in ("same conclusion", "contradicted") and not r.explain]
    if missing:
        print("reproduction_report: rows not reproduced without an explanation: " + "; ".join(missing), file=sys.stderr)
        return 3
    expl = {}
    for key, fn in (("momentum", explain_momentum), ("symmetry", explain_symmetry), ("energy", explain_energy),
                    ("alpha_omega", explain_alpha_omega), ("energy_cap", explain_energy_cap), ("acc", explain_acc),
                    ("tip_b1", explain_tip_b1)):
        expl[key] = fn(ctx)
    extra = extra_runs(ctx)
    concl = conclusions(ctx, extra, expl)
    if len(concl) != len(summary) or any(c[0] != sc.text for c, sc in zip(concl, summary)):
        print("reproduction_report: the summary claims of the study-results file and of the report differ: "
              f"{[c.text for c in summary]}", file=sys.stderr)
        return 2
    outdir = Path(a.out)
    made = plots(ctx, rows, values, expl, extra, outdir / "reproduction")
    page = write_page(ctx, rows, values, verdicts, texts, expl, extra, concl, made, outdir, s,
                      time.perf_counter() - t0)
    data = [dict(case=r.case, quote=r.quote, quantity=r.quantity, unit=r.unit, study=r.study,
                 flexfmu=(t if r.claim is not None else (v if np.isfinite(v) else None)), verdict=vd,
                 explanation=r.explain if vd != "reproduced" else "")
            for r, v, vd, t in zip(rows, values, verdicts, texts)]
    data_conc = [dict(claim=c, verdict=v, runs=w) for c, v, w in concl]
    (outdir / "reproduction" / "rows.json").write_text(json.dumps(dict(rows=data, conclusions=data_conc,
                                                                       fast=s.fast), indent=1, default=str))
    print(f"wrote {page} ({len(rows)} rows: " + ", ".join(f"{verdicts.count(v)} {v}" for v in VERDICTS
                                                         if verdicts.count(v)) + f") in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
