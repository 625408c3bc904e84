#!/usr/bin/env python3
"""Derive the numbers of the built-in SFU and PMC descriptions and check them.

Reproducible derivation of ``src/flexfmu/data/sfu.toml`` and
``src/flexfmu/data/pmc.toml`` from the reference study
(``/work/shared/reference/study.md``: sections 5 and 6, Tables 1 and 2).
The reasoning behind every number is in ``docs/configurations.md``.

    python tools/derive_configurations.py            # derive, compare with the files, print the checks
    python tools/derive_configurations.py --write    # (re)write the two TOML files, then check them

Every check is evaluated on the files as the loader reads them
(``flexfmu.config.load_spacecraft``) and as the model builds them
(``flexfmu.dynamics.structure.build``), so what is printed is what the
simulations use.  The exit status is 1 if a file differs from the derivation
or a check fails its tolerance.

Formulas
--------
* uniform cantilever, first mode: f = (beta_1^2 / 2 pi) sqrt(EI / (mu l^4)),
  beta_1 = 1.87510407  =>  EI = mu l^4 (2 pi f / beta_1^2)^2;
* uniform strip of width w about its root (member frame, x along the member,
  z the plate normal): I_x = m w^2/12, I_y = m l^2/3, I_z = m l^2/3 + m w^2/12;
  a plate's width therefore follows from its tabulated I_xx: w = sqrt(12 I_xx / m);
* uniform line of mass m_t and length L about its centre: I = m_t L^2 / 12;
* SFU pedal roots at B_c's faces, r = l_c / 2 = 2.45 m; the stowed stack on B_c's y axis
  at distance s: dI_xx = dI_zz = m s^2, s = sqrt(315.2 / 78.8) = 2.0 m (the channel from s
  to r holds mu (r - s) before and after the deployment, so it drops out of the drop);
  the channel's material is booked in the pedal (length 9.7 + (r - s)) and taken out of
  B_c's tabulated mass and inertia, so that Table 2's B_c figures come out of the model;
* free-free power boom: the truss EI is scaled (frequency ~ sqrt(EI), exact for a
  linear model) until the first elastic frequency of the boom alone
  (cluster + truss, no appendages, no gravity, no orbital rate), linearized
  from the model's own equations of motion, is 0.193 Hz.  Cross-check: a
  finite-element free-free beam with the cluster as a central point mass
  (``flexfmu.fem``), EI found with brentq.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from flexfmu.config import builtin_path, load_spacecraft, spacecraft_from_dict
from flexfmu.dynamics.eom import Inputs, derivative, lengths_at
from flexfmu.dynamics.shapes import cantilever_beta
from flexfmu.dynamics.structure import build

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "src" / "flexfmu" / "data"
BETA1 = cantilever_beta(1)          # 1.8751040687...
NMI = 1852.0                        # m per nautical mile

FAILURES: list[str] = []


# --------------------------------------------------------------------------- helpers
def cantilever_EI(mu: float, length: float, f: float) -> float:
    """EI [N m^2] of a uniform cantilever (mu [kg/m], length [m]) whose first frequency is f [Hz]."""
    return mu * length**4 * (2.0 * math.pi * f / BETA1**2) ** 2


def cantilever_f(mu: float, length: float, EI: float) -> float:
    """First frequency [Hz] of a uniform cantilever."""
    return BETA1**2 / (2.0 * math.pi) * math.sqrt(EI / (mu * length**4))


def sig(x: float, n: int = 6) -> float:
    """x rounded to n significant digits (the precision written to the files)."""
    return float(f"{x:.{n}g}")


def check(label: str, value: float, reference: float, rtol: float, unit: str = "", note: str = "") -> None:
    """Print value vs reference with the relative difference; record a failure above rtol."""
    rel = (value - reference) / reference if reference else value - reference
    ok = abs(rel) <= rtol
    if not ok:
        FAILURES.append(label)
    print(f"  {label:<46s} {value:>14.6g} {reference:>14.6g} {unit:<6s} {rel:+9.2e}  "
          f"{'ok' if ok else 'FAIL'}{'  ' + note if note else ''}")


def header(title: str) -> None:
    print()
    print(title)
    print("-" * len(title))


def cols() -> None:
    print(f"  {'quantity':<46s} {'model':>14s} {'reference':>14s} {'unit':<6s} {'rel.diff':>9s}")


def linear_frequencies(model, t: float = 0.0):
    """Elastic frequencies [Hz] and modes of the model linearized about rest.

    Rest: B aligned with O, omega = 0, p = p_dot = 0, at time t (deploying
    lengths l(t)); call with a spacecraft whose gravity is off (or accept the
    gravity-gradient terms as part of the linearization).  The orbital rate is
    set to zero: these are the structure's inertial vibration frequencies.
    dp''/dp is taken by central differences of the model's right-hand side
    (which solves the full coupled libration + vibration mass matrix).
    """
    n = model.layout.n
    x0 = np.zeros(model.layout.size)
    x0[0] = 1.0
    u = Inputs.zero(model)
    lengths = lengths_at(model, t) if model.deploying else None
    h = 1e-6
    A = np.zeros((n, n))
    for k in range(n):
        xp, xm = x0.copy(), x0.copy()
        xp[7 + k] += h
        xm[7 + k] -= h
        fp = derivative(model, t, xp, u, 0.0, 0.0, lengths)[0][7 + n:7 + 2 * n]
        fm = derivative(model, t, xm, u, 0.0, 0.0, lengths)[0][7 + n:7 + 2 * n]
        A[:, k] = (fp - fm) / (2 * h)
    lam, V = np.linalg.eig(-A)
    order = np.argsort(lam.real)
    lam, V = lam.real[order], V.real[:, order]
    return np.sqrt(np.clip(lam, 0.0, None)) / (2 * math.pi), V


def own_modal(model, k: int) -> tuple[float, float]:
    """(K_kk [N/m], own modal mass [kg]) of coordinate k of a fixed-length member,
    the mass summed over the model's quadrature points (clamped-root quantity)."""
    ps = model.static
    m_own = float(np.sum(ps.m * np.sum(ps.Phi[:, :, k] ** 2, axis=1)))
    return float(model.K[k, k]), m_own


def tip_direction(model, k: int) -> np.ndarray:
    """Unit direction in B in which coordinate k moves the point it moves most."""
    ps = model.static
    a = ps.Phi[:, :, k]
    j = int(np.argmax(np.sum(a * a, axis=1)))
    return a[j] / np.linalg.norm(a[j])


def axis_name(d: np.ndarray) -> str:
    names = ("x_B (orbit normal)", "y_B (local vertical)", "z_B (local horizontal)")
    i = int(np.argmax(np.abs(d)))
    return ("+" if d[i] > 0 else "-") + names[i]


def member_inertia_about_root(model, sc, name: str) -> np.ndarray:
    """(I_x, I_y, I_z) of a fixed-length member's quadrature points about its root, member axes."""
    m = sc.member(name)
    x = np.asarray(m.axis, float) / np.linalg.norm(m.axis)
    z = np.asarray(m.normal, float) / np.linalg.norm(m.normal)
    C = np.column_stack([x, np.cross(z, x), z])          # member -> B (parent Bc, in-plane)
    ps = model.static
    root = np.asarray(m.position, float)
    # the member's points: those moved by its own coordinates, or (no modes) by position
    ks = model.layout.of_member(name)
    sel = np.any(np.abs(ps.Phi[:, :, ks]).sum(axis=2) > 0, axis=1)
    r = (ps.rho0[sel] - root) @ C                         # member components
    mj = ps.m[sel]
    I = np.array([np.sum(mj * (r[:, 1] ** 2 + r[:, 2] ** 2)), np.sum(mj * (r[:, 0] ** 2 + r[:, 2] ** 2)),
                  np.sum(mj * (r[:, 0] ** 2 + r[:, 1] ** 2))])
    return I


def fmt(x: float) -> str:
    """A TOML float literal."""
    s = repr(float(x))
    return s if ("." in s or "e" in s or "inf" in s or "nan" in s) else s + ".0"


def vec(v) -> str:
    return "[" + ", ".join(fmt(c) for c in v) + "]"


# =========================================================================== SFU
TABLE2 = dict(
    m_c_before=3964.8, m_c_after=3886.0,
    I_before=(7839.2, 4410.0, 6079.2), I_after=(7524.0, 4410.0, 5764.0),
    l_before=3.0, l_after=9.7, m_before=17.6, m_after=57.0, f_before=1.934, f_after=0.185,
    sap_I_before=(20.0, 68.7, 69.0), sap_I_after=(20.0, 2321.0, 2331.0),
    width=2.4, l_c=4.9,
)


def channel_inertia(m_ch: float, a: float, b: float, w: float) -> np.ndarray:
    """(I_xx, I_yy, I_zz) [kg m^2] about O_c of a pedal's channel: a uniform rod of mass m_ch
    on B_c's y axis from |y| = a to b, spread over the width w along x (the model's 2 Gauss
    points across the width: sum x^2 = w^2/12 per kg): int y^2 = m_ch (a^2 + a b + b^2)/3."""
    yy = m_ch * (a * a + a * b + b * b) / 3.0
    xx = m_ch * w * w / 12.0
    return np.array([yy, xx, yy + xx])


def derive_sfu() -> dict:
    t = TABLE2
    mu_full = t["m_after"] / t["l_after"]
    mu_stowed = t["m_before"] / t["l_before"]
    stowed = 2 * (t["m_after"] - t["m_before"])                  # 78.8 kg, both pedals
    dIxx = t["I_before"][0] - t["I_after"][0]                    # 315.2
    dIzz = t["I_before"][2] - t["I_after"][2]                    # 315.2
    r_stow = math.sqrt(dIxx / stowed)                            # 2.0 m: the stack
    r_root = t["l_c"] / 2.0                                      # 2.45 m: B_c's faces
    d_chan = r_root - r_stow                                     # 0.45 m of channel
    m_chan = mu_full * d_chan                                    # per pedal, never deployed
    I_chan = 2.0 * channel_inertia(m_chan, r_stow, r_root, t["width"])   # both pedals
    m_central = t["m_c_after"] - 2.0 * m_chan
    I_central = np.array(t["I_after"]) - I_chan
    EI_after = cantilever_EI(mu_full, t["l_after"], t["f_after"])
    EI_before = cantilever_EI(mu_full, t["l_before"], t["f_before"])
    EI_before_own_mu = cantilever_EI(mu_stowed, t["l_before"], t["f_before"])
    return dict(mu_full=mu_full, mu_stowed=mu_stowed, stowed=stowed, dIxx=dIxx, dIzz=dIzz,
                r_root=r_root, r_stow=r_stow, d_chan=d_chan, m_chan=m_chan, I_chan=I_chan,
                m_central=m_central, I_central=I_central, L=t["l_after"] + d_chan,
                EI_after=EI_after, EI_before=EI_before,
                EI_before_own_mu=EI_before_own_mu, EI=sig(EI_after, 6))


def kv(key: str, value: str, comment: str = "") -> str:
    """One aligned TOML line ``key = value   # comment``."""
    text = f"{key} = {value}"
    return f"{text:<38s}  # {comment}" if comment else text


def sfu_toml(d: dict) -> str:
    t = TABLE2
    r = round(d["r_root"], 9)
    rs = round(d["r_stow"], 9)
    Ic = d["I_central"]
    out = [
        "# Space Flyer Unit (SFU): the reference study's case B (section 6, Table 2).",
        "# Generated by tools/derive_configurations.py (--write); every number is explained in",
        "# docs/configurations.md.",
        "#",
        "# Frames: B = orbital frame O at zero libration: x orbit normal, y local vertical",
        "# (away from the Earth), z local horizontal (flight direction).  In-plane",
        "# orientation: the pedal axes lie along the local vertical, B1 away from the",
        "# Earth (+y), B2 towards it (-y); the pedals bend along their plate normal z_B.",
        "# orientation = \"out-of-plane\" rolls the structure 90 deg about z: the pedal axes",
        "# then lie along the orbit normal (B1 +x, B2 -x) and they still bend along z_B.",
        "# Generalized coordinates: pitch, roll, yaw, B1.z1 (e_1), B2.z1 (e_2).",
        "",
        kv("name", '"sfu"'),
        kv("description", '"Space Flyer Unit: rigid octagonal body with two deployable solar array pedals (Table 2)"'),
        kv("orientation", '"in-plane"'),
        "",
        "[central]",
        kv("mass", fmt(d["m_central"]), "kg: B_c after deployment, 3886, less the 2 x 2.644 kg in the channels"),
        kv("inertia", f"[{fmt(Ic[0])}, {fmt(Ic[1])}, {fmt(Ic[2])}, 0.0, 0.0, 0.0]",
           "kg m^2 about O_c: Table 2 after, less the channels'"),
        kv("cm", "[0.0, 0.0, 0.0]", "m"),
    ]
    for name, sgn, idx, note in (("B1", 1.0, 1, "+y_B: away from the Earth"),
                                 ("B2", -1.0, 2, "-y_B: towards the Earth (experiment B3)")):
        out += [
            "",
            "[[members]]",
            kv("name", f'"{name}"', f"solar array pedal, towards {note}"),
            kv("parent", '"Bc"'),
            kv("type", '"plate"'),
            kv("length", fmt(round(d["L"], 9)), "m: all of the material, 9.7 m (Table 2) + 0.45 m in the channel"),
            kv("mass", fmt(d["mu_full"] * round(d["L"], 9)),
               f"kg: uniform 57/9.7 = {d['mu_full']:.4f} kg/m (17.6/3 = {d['mu_stowed']:.4f}) over 10.15 m"),
            kv("width", fmt(t["width"]), "m: 9.7 m x 2.4 m plates (study section 6)"),
            kv("position", vec([0.0, sgn * r, 0.0]), "m: root at B_c's face, l_c / 2 = 4.9 / 2 = 2.45 m"),
            kv("stowage", vec([0.0, sgn * rs, 0.0]), "m: the stowed stack, s = sqrt(315.2 / 78.8) = 2.0 m"),
            kv("axis", vec([0.0, sgn, 0.0]), f"member x = {'+' if sgn > 0 else '-'}y_B"),
            kv("normal", "[0.0, 0.0, 1.0]", "plate normal (member z) = z_B, the local horizontal"),
            kv("EI_z", fmt(d["EI"]), "N m^2: uniform cantilever, 0.185 Hz at 9.7 m (1.934 Hz at 3 m)"),
            kv("modes", "{ z = 1 }", f"first SAP mode only (e_{idx}), along the plate normal"),
            kv("damping_ratio", "0.0", "the study specifies no structural damping"),
            kv("rigid_below", "3.0", "m: the pedal stays rigid until 3 m is out"),
            "",
            "[members.deploy]",
            kv("from", "3.0", "m"),
            kv("to", "9.7", "m"),
            kv("duration", "600.0", "s: 10 minutes, constant velocity (no acceleration key)"),
            kv("start", "0.0", "s"),
        ]
    out += [
        "",
        "[orbit]",
        kv("period", "5400.0", "s: 90-minute circular orbit"),
        "",
        "[initial]",
        kv("pitch", "0.0", "rad; zero libration, the experiments override"),
        kv("roll", "0.0"),
        kv("yaw", "0.0"),
        "",
        "[options]",
        kv("stiffening", "true"),
        kv("gravity", "true"),
        kv("quadrature", "12"),
        "",
    ]
    return "\n".join(out)


def check_sfu(d: dict) -> None:
    t = TABLE2
    sc = load_spacecraft(str(DATA / "sfu.toml"))
    model = build(sc)
    header("SFU (Table 2): derivation")
    print(f"  mass per length            57/9.7 = {d['mu_full']:.5f} kg/m   17.6/3 = {d['mu_stowed']:.5f} kg/m"
          f"   (differ by {100 * (d['mu_stowed'] / d['mu_full'] - 1):+.2f} %)")
    print(f"  stowed material            2 (57 - 17.6) = {d['stowed']:.1f} kg = m_c before - after "
          f"= {t['m_c_before'] - t['m_c_after']:.1f} kg")
    print(f"  inertia drop               dIxx = {d['dIxx']:.1f}, dIzz = {d['dIzz']:.1f}, "
          f"dIyy = {t['I_before'][1] - t['I_after'][1]:.1f} kg m^2  ->  stack at s = sqrt(315.2/78.8) = "
          f"{d['r_stow']:.4f} m")
    print(f"  roots                      B_c's faces, r = l_c / 2 = {t['l_c']} / 2 = {d['r_root']:.4f} m; channel "
          f"d = r - s = {d['d_chan']:.4f} m holds mu d = {d['m_chan']:.4f} kg per pedal, before and after")
    print(f"  channel booked             in the pedal: L = 9.7 + d = {d['L']:.4f} m, mu L = {d['mu_full'] * d['L']:.4f} kg;"
          f" B_c: 3886 - 2 mu d = {d['m_central']:.4f} kg")
    print(f"  channel inertia (2 rods)   2 mu d (s^2 + s r + r^2)/3 = {d['I_chan'][0]:.4f}, width 2 mu d w^2/12 = "
          f"{d['I_chan'][1]:.4f} kg m^2  ->  B_c inertia = Table 2 after - channels = "
          f"({d['I_central'][0]:.4f}, {d['I_central'][1]:.4f}, {d['I_central'][2]:.4f})")
    print(f"  EI from (9.7 m, 0.185 Hz), mu = 57/9.7   = {d['EI_after']:.2f} N m^2")
    print(f"  EI from (3.0 m, 1.934 Hz), mu = 57/9.7   = {d['EI_before']:.2f} N m^2"
          f"   ({100 * (d['EI_before'] / d['EI_after'] - 1):+.4f} %)")
    print(f"  EI from (3.0 m, 1.934 Hz), mu = 17.6/3   = {d['EI_before_own_mu']:.2f} N m^2"
          f"   ({100 * (d['EI_before_own_mu'] / d['EI_after'] - 1):+.4f} %)")
    print(f"  frequency ratio 1.934/0.185 = {t['f_before'] / t['f_after']:.5f}   (9.7/3)^2 = "
          f"{(t['l_after'] / t['l_before']) ** 2:.5f}")
    print(f"  chosen EI_z = {d['EI']} N m^2 (the fully deployed pair, 6 significant digits)")

    header("SFU: checks on sfu.toml as built by the model")
    cols()
    print("  coordinates:", ", ".join(["pitch", "roll", "yaw"] + model.layout.names))
    check("total mass (any length)", model.mass, t["m_c_after"] + 2 * t["m_after"], 1e-12, "kg")
    check("total mass vs Table 2 before (3964.8 + 2*17.6)", model.mass, t["m_c_before"] + 2 * t["m_before"],
          1e-12, "kg")
    # B_c + stowed material (stack + channel) as the model builds it: every point but the
    # deployed ones, at l = 3 m (t = 0) and l = 9.7 m (after the deployment)
    m3, I3 = stowed_mass_inertia(model, 0.0)
    m97, I97 = stowed_mass_inertia(model, 601.0)
    for i, dm in enumerate(model.deploying):
        check(f"{dm.name} channel length d = |root - stowage|", dm.channel_length, d["d_chan"], 1e-12, "m")
    check("B_c + channels mass at 9.7 m (nothing stowed)", m97, t["m_c_after"], 1e-12, "kg")
    for i, ax in enumerate("xyz"):
        check(f"B_c + channels I_{ax}{ax} at 9.7 m", I97[i, i], t["I_after"][i], 1e-12, "kg m2")
    check("channels I_xx: model points vs closed form", I97[0, 0] - model.I_c[0, 0], d["I_chan"][0], 1e-12, "kg m2")
    check("channels I_yy: model points vs closed form", I97[1, 1] - model.I_c[1, 1], d["I_chan"][1], 1e-12, "kg m2")
    check("B_c + stowed mass at l = 3 m", m3, t["m_c_before"], 1e-4, "kg", "stowed = 2 mu (9.7 - 3)")
    # Table 2 treats the stack as a point on the y axis: the model's, less its width spread
    ms = sum(dm.mu * (dm.length - dm.channel_length - 3.0) for dm in model.deploying)
    extra = ms * t["width"] ** 2 / 12
    Ipt = I3.copy()
    Ipt[1, 1] -= extra
    Ipt[2, 2] -= extra
    for i, ax in enumerate("xyz"):
        check(f"B_c + stowed I_{ax}{ax} at 3 m, stack as a point at s", Ipt[i, i], t["I_before"][i], 1e-4, "kg m2")
    for i, ax in enumerate("xyz"):
        print(f"  {'B_c + stowed I_' + ax + ax + ' at 3 m, spread over the width':<46s} {I3[i, i]:>14.6g} "
              f"{t['I_before'][i]:>14.6g} kg m2  {(I3[i, i] / t['I_before'][i] - 1):+9.2e}  (info)")
    point = sum(dm.mu * (dm.length - dm.channel_length - 3.0) * (dm.stowage @ dm.stowage) for dm in model.deploying)
    check("stack I_xx at 3 m = m_s s^2 (model points)", I3[0, 0] - I97[0, 0], point, 1e-12, "kg m2")
    check("stack width spread adds m_s w^2/12 to I_yy", I3[1, 1] - I97[1, 1], extra, 1e-9, "kg m2")
    # pedal frequencies at 3 m and 9.7 m from the model's stiffness and mass
    ds = model.deploy_points
    for l_, f_ref in ((t["l_before"], t["f_before"]), (t["l_after"], t["f_after"])):
        for i, dm in enumerate(model.deploying):
            k = model.layout.index(f"{dm.name}.z1")
            sel = ds.member == i
            m_own = float(np.sum(dm.mu * l_ * ds.w[sel] * np.sum(ds.Phi[sel][:, :, k] ** 2, axis=1)))
            f = math.sqrt(dm.K_hat[k, k] / l_**3 / m_own) / (2 * math.pi)
            check(f"{dm.name} clamped frequency at l = {l_} m", f, f_ref, 2e-3, "Hz")
    for i, dm in enumerate(model.deploying):
        k = model.layout.index(f"{dm.name}.z1")
        d_ = dm.e1  # axis
        print(f"  in-plane: {dm.name}: axis {axis_name(d_)}, root {dm.root}, bends along "
              f"{axis_name(ds.Phi[ds.member == i][-1][:, k] / np.abs(ds.Phi[ds.member == i][-1][:, k]).max())}")
    oop = build(load_spacecraft(str(DATA / "sfu.toml"), overrides={"orientation": "out-of-plane"}))
    for i, dm in enumerate(oop.deploying):
        k = oop.layout.index(f"{dm.name}.z1")
        ph = oop.deploy_points.Phi[oop.deploy_points.member == i][-1][:, k]
        print(f"  out-of-plane: {dm.name}: axis {axis_name(dm.e1)}, root {np.round(dm.root, 12) + 0.0}, "
              f"bends along {axis_name(ph)}")
    # pedal own inertia vs Table 2 (member axes: x along the pedal, y across the width, z normal)
    print("  pedal inertia about its root, uniform strip (x along, y width, z normal) vs Table 2:")
    for l_, m_, Iref in ((t["l_before"], t["m_before"], t["sap_I_before"]),
                         (t["l_after"], t["m_after"], t["sap_I_after"])):
        mu = d["mu_full"]
        m_ = mu * l_
        w = t["width"]
        I = (m_ * w * w / 12, m_ * l_ * l_ / 3, m_ * l_ * l_ / 3 + m_ * w * w / 12)
        print(f"    l = {l_:>4} m: m = {m_:6.2f} kg  I = ({I[0]:7.1f}, {I[1]:7.1f}, {I[2]:7.1f})   "
              f"Table 2: ({Iref[0]:.1f}, {Iref[1]:.1f}, {Iref[2]:.1f})   "
              f"Table I_yy / (m l^2) = {Iref[1] / (m_ * l_ * l_):.4f} (uniform: 0.3333)")
    # coupled (free-free) pedal frequencies of the whole SFU, no gravity, no orbital rate
    free = spacecraft_from_dict(_dict_of(sc), overrides={"options.gravity": False})
    mfree = build(free)
    for t_, lab in ((0.0, "3 m (t = 0)"), (601.0, "9.7 m (after deployment)")):
        f, V = linear_frequencies(mfree, t_)
        kinds = ["tips both +z: translation-coupled" if abs(V[0, j] - V[1, j]) < 1e-6 * np.abs(V[:, j]).max()
                 else "tips opposite: pitch-coupled" for j in range(len(f))]
        print(f"  whole SFU free-free at {lab}: " +
              ", ".join(f"{fj:.4f} Hz ({kj})" for fj, kj in zip(f, kinds)))


def stowed_mass_inertia(model, t: float):
    """(mass [kg], inertia about O_c (3, 3) [kg m^2]) of B_c with the stowed stacks and the
    channels at time t: the model's kinematics at p = 0 without the deployed points."""
    from flexfmu.dynamics.eom import kinematics

    n = model.layout.n
    kin = kinematics(model, t, np.zeros(n), np.zeros(n))
    keep = np.ones(kin.m.size, bool)
    ns = model.static.m.size
    keep[ns:ns + model.deploy_points.xi.size] = False
    keep[:ns] = np.all(model.static.Phi == 0.0, axis=(1, 2))      # the rigid central body
    m, r = kin.m[keep], kin.rho[keep]
    P = r.T @ (m[:, None] * r)
    return float(m.sum()), np.trace(P) * np.eye(3) - P + model.I_c


def _dict_of(sc) -> dict:
    """The TOML file of a loaded spacecraft as a dict (to rebuild it with overrides)."""
    import tomllib

    path = DATA / f"{sc.name}.toml"
    with open(path, "rb") as fh:
        return tomllib.load(fh)


# =========================================================================== PMC
TABLE1 = dict(
    boom=dict(l=115.0, m=154583.0, f=0.193, I=(1.44e6, 43.26e6, 43.26e6), Ixz=0.18e5),
    stinger=dict(l=26.7, m=270.0, f=0.5, I=(3844.0, 64160.0, 64160.0)),
    station_radiator=dict(l=11.5, m=1395.0, f=0.1, I=(0.0, 61496.0, 65340.0)),
    pv_radiator=dict(l=11.5, m=450.0, f=0.1, I=(50.0, 19837.0, 19887.0)),
    pv_array=dict(l=33.0, m=444.0, f=0.1, I=(1332.0, 161172.0, 162504.0)),
)
CLUSTER_MASS = 146000.0             # kg, module cluster at the truss's geometric centre (section 3)
PMC_ALTITUDE = 220 * NMI            # m: SSF assembly baseline orbit 220 nmi (NASA TM-107731, 1993)


def boom_only(cluster_I, mu_t, EI, L=115.0, modes=None) -> dict:
    return {
        "name": "pmc_boom",
        "central": {"mass": CLUSTER_MASS, "inertia": list(cluster_I),
                    "beam": {"length": L, "mass_per_length": mu_t, "EI_y": EI, "EI_z": EI,
                             "modes": modes or {"y": 1, "z": 1}}},
        "options": {"gravity": False},
    }


def fem_boom_frequency(EI: float, mu_t: float, J_cluster: np.ndarray, plane: str = "y", n_el: int = 46,
                       count: int = 4):
    """Free-free Euler-Bernoulli FE beam (115 m) with the cluster as a point mass with rotary
    inertia at its centre node; bending in one plane only.  Returns the ModalResult and the mesh."""
    from flexfmu.fem import DOF_NAMES, BeamSection, Member, Node, PointMass, Structure, Support, assemble, modes

    L = 115.0
    active = ("uy", "rz") if plane == "y" else ("uz", "ry")
    passive = tuple(dn for dn in DOF_NAMES if dn not in active)
    sec = BeamSection(EA=1e12, GJ=1e12, EI_y=EI, EI_z=EI, mass_per_length=mu_t, polar_inertia=0.0)
    nodes = [Node(k, (-L / 2 + L * k / n_el, 0.0, 0.0)) for k in range(n_el + 1)]
    members = [Member(k, k + 1, sec, (0.0, 1.0, 0.0)) for k in range(n_el)]
    supports = [Support(k, passive) for k in range(n_el + 1)]
    pm = [PointMass(n_el // 2, CLUSTER_MASS, tuple(map(tuple, J_cluster)))]
    system = assemble(Structure(nodes, members, point_masses=pm, supports=supports))
    return modes(system.K, system.M, count), system


def derive_pmc() -> dict:
    b = TABLE1["boom"]
    m_t = b["m"] - CLUSTER_MASS
    mu_t = m_t / b["l"]
    I_t = m_t * b["l"] ** 2 / 12
    cluster_I = (b["I"][0], b["I"][1] - I_t, b["I"][2] - I_t, 0.0, b["Ixz"], 0.0)
    EI = {k: cantilever_EI(v["m"] / v["l"], v["l"], v["f"]) for k, v in TABLE1.items() if k != "boom"}
    widths = {k: math.sqrt(12 * TABLE1[k]["I"][0] / TABLE1[k]["m"]) for k in ("pv_radiator", "pv_array")}
    # station radiator: I_xx ~ 0 in Table 1 but I_zz - I_yy = 3844 -> the width of a flat strip
    sr = TABLE1["station_radiator"]
    widths["station_radiator_from_Izz_Iyy"] = math.sqrt(12 * (sr["I"][2] - sr["I"][1]) / sr["m"])
    # boom EI: scale a trial value until the model's boom alone has 0.193 Hz
    EI_trial = 1.0e9
    f_trial, _ = linear_frequencies(build(spacecraft_from_dict(boom_only(cluster_I, mu_t, EI_trial))))
    EI_boom = EI_trial * (b["f"] / f_trial[0]) ** 2
    return dict(m_t=m_t, mu_t=mu_t, I_t=I_t, cluster_I=cluster_I, EI=EI, widths=widths,
                EI_boom_exact=EI_boom, EI_boom=sig(EI_boom, 6), f_trial=f_trial)


def pmc_toml(d: dict) -> str:
    T = TABLE1
    EI = {k: sig(v, 6) for k, v in d["EI"].items()}
    w_sr = round(d["widths"]["station_radiator_from_Izz_Iyy"], 2)      # 5.75 m
    w_pvr = round(d["widths"]["pv_radiator"], 4)                       # 1.1547 m = 2/sqrt(3)
    w_pv = round(d["widths"]["pv_array"], 4)                           # 6.0 m
    ci = d["cluster_I"]
    out = [
        "# Space Station Freedom, permanently manned configuration (PMC): the reference",
        "# study's case A (section 5, Table 1).  Generated by tools/derive_configurations.py",
        "# (--write); every number is explained in docs/configurations.md.",
        "#",
        "# Frames: B = orbital frame O at zero libration: x orbit normal, y local vertical",
        "# (away from the Earth), z local horizontal (flight direction).  The 115 m power",
        "# boom (the central free-free beam) lies along x_B = the orbit normal, so it bends",
        "# in the local vertical (Bc.y1 = d_c^y) and the local horizontal (Bc.z1 = d_c^z).",
        "# Generalized coordinates (15): pitch, roll, yaw, Bc.y1, Bc.z1, B1.y1 (d_1^y, local",
        "# vertical), B1.z1 (d_1^z, orbit normal), B2.z1 .. B9.z1 (e_2 .. e_9).",
        "",
        kv("name", '"pmc"'),
        kv("description", '"Space Station Freedom PMC: free-free power boom with module cluster, stinger, '
                          'radiators and PV arrays (Table 1)"'),
        kv("orientation", '"in-plane"'),
        "",
        "[central]",
        kv("mass", fmt(CLUSTER_MASS), "kg: module cluster at the truss's geometric centre"),
        "# inertia [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] in kg m^2 about O_c: Table 1's boom inertia minus",
        f"# the truss's own m_t L^2 / 12 = {d['I_t']:.2f} about y and z (0 about x); Ixz = 0.18e5 as",
        "# tabulated, the product of inertia (integral of x z dm): the inertia matrix is",
        "# [[Ixx, -Ixy, -Ixz], [-Ixy, Iyy, -Iyz], [-Ixz, -Iyz, Izz]].",
        kv("inertia", "[" + ", ".join(fmt(c) for c in ci) + "]"),
        kv("cm", "[0.0, 0.0, 0.0]", "m"),
        "",
        "[central.beam]",
        kv("length", fmt(T["boom"]["l"]), "m: main truss"),
        kv("mass_per_length", fmt(d["mu_t"]), "kg/m: (154583 - 146000) kg / 115 m"),
        kv("EI_y", fmt(d["EI_boom"]), "N m^2: boom alone (cluster + truss) free-free at 0.193 Hz"),
        kv("EI_z", fmt(d["EI_boom"]), "N m^2: the same truss in both planes"),
        kv("modes", "{ y = 1, z = 1 }", "first (symmetric) mode per direction: d_c^y, d_c^z"),
        kv("damping_ratio", "0.0", "the study specifies no structural damping"),
        "",
        "[[members]]",
        kv("name", '"B1"', "stinger: cantilever beam along the local horizontal (aft)"),
        kv("parent", '"Bc"'),
        kv("type", '"beam"'),
        kv("length", fmt(T["stinger"]["l"]), "m"),
        kv("mass", fmt(T["stinger"]["m"]), "kg, uniform"),
        kv("position", "[0.0, 0.0, 0.0]", "m: at the truss centre"),
        kv("axis", "[0.0, 0.0, -1.0]", "member x = -z_B"),
        kv("normal", "[1.0, 0.0, 0.0]", "member z = +x_B (orbit normal); member y = +y_B (local vertical)"),
        kv("EI_y", fmt(EI["stinger"]), "N m^2: uniform cantilever, 0.5 Hz"),
        kv("EI_z", fmt(EI["stinger"]), "N m^2: the same in both planes"),
        kv("modes", "{ y = 1, z = 1 }", "d_1^y (local vertical), d_1^z (orbit normal)"),
        kv("damping_ratio", "0.0"),
    ]
    sr, pvr, pv = T["station_radiator"], T["pv_radiator"], T["pv_array"]
    w_sr_note = "m: sqrt(12 (I_zz - I_yy) / m) from Table 1, see docs"
    w_pvr_note = "m: sqrt(12 I_xx / m) = 2/sqrt(3) from Table 1"
    w_pv_note = "m: sqrt(12 I_xx / m) from Table 1 = the 33 m x 6 m panels"
    rows = [
        ("B2", "station radiator, +x side", sr, w_sr, w_sr_note, [21.0, 0.0, 0.0], [0.0, -1.0, 0.0],
         [1.0, 0.0, 0.0], "+x_B, orbit normal", EI["station_radiator"], "e_2"),
        ("B3", "station radiator, -x side", sr, w_sr, w_sr_note, [-21.0, 0.0, 0.0], [0.0, -1.0, 0.0],
         [1.0, 0.0, 0.0], "+x_B, orbit normal", EI["station_radiator"], "e_3"),
        ("B4", "PV-array radiator, +x side", pvr, w_pvr, w_pvr_note, [40.0, 0.0, 0.0], [0.0, 0.0, 1.0],
         [0.0, 1.0, 0.0], "+y_B, local vertical", EI["pv_radiator"], "e_4"),
        ("B5", "PV-array radiator, -x side", pvr, w_pvr, w_pvr_note, [-40.0, 0.0, 0.0], [0.0, 0.0, 1.0],
         [0.0, 1.0, 0.0], "+y_B, local vertical", EI["pv_radiator"], "e_5"),
        ("B6", "PV array, +x end, up", pv, w_pv, w_pv_note, [57.5, 0.0, 0.0], [0.0, 1.0, 0.0],
         [0.0, 0.0, 1.0], "+z_B, local horizontal", EI["pv_array"], "e_6"),
        ("B7", "PV array, +x end, down", pv, w_pv, w_pv_note, [57.5, 0.0, 0.0], [0.0, -1.0, 0.0],
         [0.0, 0.0, 1.0], "+z_B, local horizontal", EI["pv_array"], "e_7"),
        ("B8", "PV array, -x end, up", pv, w_pv, w_pv_note, [-57.5, 0.0, 0.0], [0.0, 1.0, 0.0],
         [0.0, 0.0, 1.0], "+z_B, local horizontal", EI["pv_array"], "e_8"),
        ("B9", "PV array, -x end, down", pv, w_pv, w_pv_note, [-57.5, 0.0, 0.0], [0.0, -1.0, 0.0],
         [0.0, 0.0, 1.0], "+z_B, local horizontal", EI["pv_array"], "e_9"),
    ]
    for (name, what, tab, w, wn, pos, axis, normal, bend, EIv, coord) in rows:
        out += [
            "",
            "[[members]]",
            kv("name", f'"{name}"', what),
            kv("parent", '"Bc"'),
            kv("type", '"plate"'),
            kv("length", fmt(tab["l"]), "m"),
            kv("mass", fmt(tab["m"]), "kg, uniform"),
            kv("width", fmt(w), wn),
            kv("position", vec(pos), "m: root on the truss"),
            kv("axis", vec(axis), "member x in B"),
            kv("normal", vec(normal), f"plate normal = bending direction: {bend}"),
            kv("EI_z", fmt(EIv), f"N m^2: uniform cantilever, {tab['f']} Hz"),
            kv("modes", "{ z = 1 }", coord),
            kv("damping_ratio", "0.0"),
        ]
    out += [
        "",
        "[[points]]",
        kv("name", '"lab"', "laboratory-module experiment workspace, 10 m from O_c"),
        kv("member", '"Bc"'),
        kv("position", "[0.0, 0.0, 10.0]", "m: along the flight direction, on the rigid cluster"),
        "",
        "[[points]]",
        kv("name", '"boom_tip"', "power-boom tip: a_c^y, a_c^z"),
        kv("member", '"Bc"'),
        kv("position", "[57.5, 0.0, 0.0]", "m"),
        "",
        "[orbit]",
        kv("altitude", fmt(PMC_ALTITUDE), "m: 220 nmi circular, SSF's baseline orbit (the study gives none)"),
        "",
        "[initial]",
        kv("pitch", "0.0", "rad; zero, experiments A1-A4 set the initial tips"),
        kv("roll", "0.0"),
        kv("yaw", "0.0"),
        "",
        "[options]",
        kv("stiffening", "true"),
        kv("gravity", "true"),
        kv("quadrature", "12"),
        "",
    ]
    return "\n".join(out)


def check_pmc(d: dict) -> None:
    T = TABLE1
    sc = load_spacecraft(str(DATA / "pmc.toml"))
    model = build(sc)
    header("PMC (Table 1): derivation")
    print(f"  truss                  m_t = 154583 - 146000 = {d['m_t']:.0f} kg, mu = {d['mu_t']:.5f} kg/m, "
          f"m_t L^2/12 = {d['I_t']:.2f} kg m^2")
    ci = d["cluster_I"]
    print(f"  cluster inertia        Ixx = {ci[0]:.6g}, Iyy = Izz = 43.26e6 - {d['I_t']:.2f} = {ci[1]:.2f}, "
          f"Ixz = {ci[4]:.6g} kg m^2")
    for k, v in d["EI"].items():
        tab = T[k]
        print(f"  EI {k:<18s}  mu = {tab['m'] / tab['l']:9.4f} kg/m, l = {tab['l']:5.1f} m, f = {tab['f']} Hz"
              f"  ->  EI = {v:.6g} N m^2")
    for k, v in T.items():
        if k == "boom":
            continue
        print(f"  I_yy check {k:<18s} m l^2/3 = {v['m'] * v['l'] ** 2 / 3:10.1f}  Table 1: {v['I'][1]:10.1f}   "
              f"I_zz - I_yy = {v['I'][2] - v['I'][1]:7.1f}, I_xx = {v['I'][0]:7.1f}")
    w = d["widths"]
    print(f"  widths: PV array sqrt(12*1332/444) = {w['pv_array']:.4f} m; PV-array radiator sqrt(12*50/450) = "
          f"{w['pv_radiator']:.4f} m; station radiator sqrt(12*(65340-61496)/1395) = "
          f"{w['station_radiator_from_Izz_Iyy']:.4f} m")
    print(f"  boom EI: model, boom alone, trial EI 1e9 N m^2 -> {d['f_trial'][0]:.6f} Hz; scaled to 0.193 Hz: "
          f"EI = {d['EI_boom_exact']:.6g} N m^2 (written {d['EI_boom']:.6g})")

    header("PMC: checks on pmc.toml as built by the model")
    cols()
    names = ["pitch", "roll", "yaw"] + model.layout.names
    print(f"  {len(names)} coordinates:", ", ".join(names))
    check("number of generalized coordinates", len(names), 15, 0)
    total = T["boom"]["m"] + T["stinger"]["m"] + 2 * T["station_radiator"]["m"] + 2 * T["pv_radiator"]["m"] \
        + 4 * T["pv_array"]["m"]
    check("total mass", model.mass, total, 1e-12, "kg")
    # the boom component (cluster + truss) alone
    ps = model.static
    boom_pts = np.abs(ps.rho0[:, 1:]).sum(axis=1) == 0        # cluster and truss points lie on the x axis
    mb = ps.m[boom_pts]
    rb = ps.rho0[boom_pts]
    P = (rb * mb[:, None]).T @ rb
    Jb = model.I_c + np.trace(P) * np.eye(3) - P
    check("boom (cluster + truss) mass", mb.sum(), T["boom"]["m"], 1e-12, "kg")
    for i, ax in enumerate("xyz"):
        check(f"boom I_{ax}{ax} about O_c", Jb[i, i], T["boom"]["I"][i], 1e-12, "kg m2")
    check("boom I_xz (= -J[0, 2])", -Jb[0, 2], T["boom"]["Ixz"], 1e-12, "kg m2")
    # component frequencies
    boom = spacecraft_from_dict(boom_only(sc.central.inertia, sc.central.beam.mass_per_length.values[0],
                                          sc.central.beam.EI_y.values[0]))
    fb, _ = linear_frequencies(build(boom))
    check("boom alone, model, first elastic (d_c^y)", fb[0], T["boom"]["f"], 1e-5, "Hz")
    check("boom alone, model, first elastic (d_c^z)", fb[1], T["boom"]["f"], 1e-5, "Hz")
    table_of = {"B1": "stinger", "B2": "station_radiator", "B3": "station_radiator", "B4": "pv_radiator",
                "B5": "pv_radiator", "B6": "pv_array", "B7": "pv_array", "B8": "pv_array", "B9": "pv_array"}
    for k, c in enumerate(model.layout.coordinates):
        if c.member == "Bc":
            continue
        Kk, Mk = own_modal(model, k)
        f = math.sqrt(Kk / Mk) / (2 * math.pi)
        check(f"{c.name} clamped component frequency", f, T[table_of[c.member]]["f"], 1e-5, "Hz")
    for name, key in table_of.items():
        m = sc.member(name)
        I = member_inertia_about_root(model, sc, name)
        tab = T[key]
        check(f"{name} I_yy about root (member axes)", I[1], tab["I"][1], 1e-4, "kg m2")
        note = "Table: ~0 (see docs)" if key == "station_radiator" else ("Table: 3844 (see docs)" if key == "stinger"
                                                                        else "")
        print(f"      {name}: model (I_x, I_y, I_z) = ({I[0]:.1f}, {I[1]:.1f}, {I[2]:.1f}), Table 1 = "
              f"({tab['I'][0]:.0f}, {tab['I'][1]:.0f}, {tab['I'][2]:.0f}) {note}")
    print("  bending directions (B) of every elastic coordinate:")
    study = {"Bc.y1": "d_c^y", "Bc.z1": "d_c^z", "B1.y1": "d_1^y", "B1.z1": "d_1^z"}
    study.update({f"B{i}.z1": f"e_{i}" for i in range(2, 10)})
    for k, c in enumerate(model.layout.coordinates):
        print(f"    {c.name:<6s} = {study[c.name]:<6s} moves along {axis_name(tip_direction(model, k))}")

    header("PMC: free-free boom cross-check with flexfmu.fem (Euler-Bernoulli, cluster = point mass)")
    Jc = sc.central.inertia_matrix()
    EI_m = sc.central.beam.EI_y.values[0]
    mu_t = sc.central.beam.mass_per_length.values[0]
    for plane in ("y", "z"):
        res, system = fem_boom_frequency(EI_m, mu_t, Jc, plane)
        fe = res.elastic_frequency_hz
        u = system.expand(res.elastic_shapes)
        dof = 1 if plane == "y" else 2
        ends = (u[dof, 0], u[6 * 46 + dof, 0])
        kind = "symmetric" if abs(ends[0] - ends[1]) < 1e-6 * max(map(abs, ends)) else "antisymmetric"
        print(f"  plane {plane}: rigid modes {res.n_rigid}; elastic {', '.join(f'{x:.5f}' for x in fe)} Hz; "
              f"first is {kind}")
        check(f"FE first elastic ({plane}) with the model's EI", fe[0], T["boom"]["f"], 2e-2, "Hz",
              "model's 1-shape Ritz is an upper bound")
        fine, _ = fem_boom_frequency(EI_m, mu_t, Jc, plane, n_el=92)
        check(f"FE mesh convergence 46 -> 92 elements ({plane})", fine.elastic_frequency_hz[0], fe[0], 1e-6, "Hz")
        EI_fe = brentq(lambda e: fem_boom_frequency(e, mu_t, Jc, plane)[0].elastic_frequency_hz[0]
                       - T["boom"]["f"], 0.5 * EI_m, 2.0 * EI_m, xtol=1e-6 * EI_m, rtol=1e-12)
        check(f"EI for 0.193 Hz: FE (brentq) vs model ({plane})", EI_fe, EI_m, 5e-2, "N m2")
    # Rayleigh-Ritz convergence of the model's own boom with more shape functions
    fr = []
    for nm in (1, 3, 5):
        bm = spacecraft_from_dict(boom_only(sc.central.inertia, mu_t, EI_m, modes={"y": nm, "z": 0}))
        fr.append(linear_frequencies(build(bm))[0][0])
    print("  model boom, y shapes 1 / 3 / 5 (sym, anti, sym, ...): first elastic "
          + " / ".join(f"{x:.5f}" for x in fr) + " Hz")
    check("model boom with 5 y shapes vs FE", fr[-1], fem_boom_frequency(EI_m, mu_t, Jc, "y")[0]
          .elastic_frequency_hz[0], 1e-3, "Hz")

    header("PMC: whole structure, model linearized (no gravity, no orbital rate)")
    free = spacecraft_from_dict(_dict_of(sc), overrides={"options.gravity": False})
    f, V = linear_frequencies(build(free))
    lay = model.layout.names
    for j, fj in enumerate(f):
        dom = [i for i in np.argsort(-np.abs(V[:, j]))[:3] if abs(V[i, j]) > 0.05 * np.abs(V[:, j]).max()]
        print(f"  {fj:9.5f} Hz  dominant: " + ", ".join(f"{lay[i]} ({V[i, j] / np.abs(V[:, j]).max():+.2f})"
                                                    for i in dom))
    ps = model.static
    r_c = (ps.m[:, None] * ps.rho0).sum(0) / ps.m.sum()
    rr = ps.rho0 - r_c
    P = (rr * ps.m[:, None]).T @ rr
    J = model.I_c + np.trace(P) * np.eye(3) - P
    print(f"  whole PMC (undeformed): centre of mass {np.round(r_c, 4)} m from O_c; inertia about it [kg m^2]:")
    for row in J:
        print("    [" + ", ".join(f"{v:13.6g}" for v in row) + "]")
    orb = sc.orbit.to_orbit()
    print(f"  orbit: altitude {PMC_ALTITUDE / 1e3:.2f} km (220 nmi), a = {orb.a / 1e3:.2f} km, "
          f"period {2 * math.pi * math.sqrt(orb.a ** 3 / orb.mu):.1f} s")


# =========================================================================== main
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--write", action="store_true", help="(re)write sfu.toml and pmc.toml from the derivation")
    args = ap.parse_args(argv)
    np.set_printoptions(precision=4, suppress=True)
    dsfu = derive_sfu()
    dpmc = derive_pmc()
    texts = {"sfu": sfu_toml(dsfu), "pmc": pmc_toml(dpmc)}
    print("Derivation of the SFU and PMC descriptions (tools/derive_configurations.py)")
    print(f"beta_1 = {BETA1:.10f}")
    for name, text in texts.items():
        path = DATA / f"{name}.toml"
        if args.write:
            path.write_text(text)
            print(f"wrote {path.relative_to(ROOT)}")
        elif not path.exists() or path.read_text() != text:
            FAILURES.append(f"{name}.toml differs from the derivation (run with --write)")
            print(f"{path.relative_to(ROOT)}: DIFFERS from the derivation")
        else:
            print(f"{path.relative_to(ROOT)}: identical to the derivation")
        if path.exists() and builtin_path(name).resolve() != path.resolve():
            FAILURES.append(f"the built-in {name!r} is not {path} (installed elsewhere?)")
    check_sfu(dsfu)
    check_pmc(dpmc)
    print()
    if FAILURES:
        print("FAILED: " + "; ".join(FAILURES))
        return 1
    print("all checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
