#!/usr/bin/python3
"""Stability suite of sbdem (issue 7): the edges of the parameter space, each case asserted.

Run by tests/scripts/stability_suite.sh (ctest script.stability_suite); by hand:

    /usr/bin/python3 tests/stability/suite.py --bin build/sbdem --mpirun tools/mpirun \
        --work /tmp/stability [--jobs 2] [--only NAME,NAME] [--list]

Every case runs `sbdem run` on a tiny scene (tests/stability/cell.toml, ~360 particles, or the
verification scenes inputs/verify_bed.toml and inputs/verify_collision.toml) with a few
--set overrides, and states what must happen:

  stable             exit 0; the largest overlap (the final one in run.json, and the largest
                     over all snapshots, pairs with the seam images and walls included) below
                     the 25 % stop limit; every value in particles.h5 (and mu, p, nu in the
                     valid bins of fields.h5) finite; the kinetic energy of every snapshot
                     below the energy the run could have: 2 (E_0 + M (Omega R_o)^2), with E_0
                     the kinetic plus potential energy of the first snapshot (z from the
                     floor) and M the total mass; plus any check of the case (energy drift,
                     restitution, a warning that must be printed, ...).
  refused            exit 2 before running, the message names the key(s), no run.json.
  stopped            exit 1 with a run-time diagnostic matching the case's pattern (the
                     guards: NaN/inf, escape, overlap above 25 %).
  stable_or_stopped  time.allow_unstable_dt = true: either "stable" or "stopped" with a
                     diagnostic ("run-time failure ... step N ..."); never a hang (timeout) or
                     a death by signal.

Any other outcome (other exit code, signal, timeout, a failed check) fails the case; the
suite prints a table (case, expected, got, figures) and exits 1 when a case failed.
Expectations of the overlap-limited cases come from the undamped head-on estimate for the
largest pair landing from the loose fill (about 3 fill heights): delta = v sqrt(m_r/k_n),
v = sqrt(2 g h); it is printed in the 'est' column (fresh fills of the cell only).
"""
from __future__ import annotations

import argparse
import concurrent.futures as cf
import dataclasses
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import tomllib

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.path.dirname(os.path.dirname(HERE))
SCENES = {
    "cell": os.path.join(HERE, "cell.toml"),
    "bed": os.path.join(SOURCE, "inputs", "verify_bed.toml"),
    "collision": os.path.join(SOURCE, "inputs", "verify_collision.toml"),
}
OVERLAP_STOP = 0.25
SNAPSHOTS = 40
KE_RATIO_RAMP = 0.1  # resettle_kn1e4: measured 0.039 with the ramp, 0.23 without
RUNTIME_DIAG = r"run-time failure.*step \d+"


@dataclasses.dataclass
class Case:
    name: str
    scene: str  # key of SCENES
    sets: dict  # key -> TOML value text
    expect: str  # stable | refused | stopped | stable_or_stopped
    why: str  # one line: what the case covers, why this expectation
    pattern: str = ""  # regex the output must match (refused / stopped / stable warnings)
    ranks: int = 1
    rotation_degrees: float = 0.0  # cell: run this much rotation (sets time.steps)
    packing: bool = False  # start from the suite's prepared packing (run "prep")
    energy_drift: float = 0.0  # stable: max |E(t) - E(0)| / E(0) over snapshots (conservative)
    restitution: float = 0.0  # collision: |e_measured / e - 1| below this
    settle_ke: float = 0.0  # stable: final KE / (N m g d) below this
    ke_ratio_max: float = 1.0  # stable: max snapshot KE / the bound below this
    timeout: float = 150.0


def cases() -> list[Case]:
    c = []
    add = c.append
    add(Case("base", "cell", {}, "stable", "reference: k_n 100, g 9.81, e 0.875, 0.1 rev/s"))
    # stiffness
    add(Case("kn10_g1", "cell", {"material.stiffness": "10", "gravity.g": "1", "preparation.settle_max": "0.3"},
             "stable", "softest k_n of the study at kappa = 5e-4 (the default kappa)"))
    add(Case("kn10_g500", "cell", {"material.stiffness": "10", "gravity.g": "500", "preparation.settle_max": "0.03"},
             "stopped", "softest k_n under the strongest g: kappa = 0.25, overlaps of the order of the diameter",
             pattern=r"overlap of [0-9.e+]+ % of the mean diameter exceeds the limit of 25 %"))
    add(Case("kn1e6", "cell", {"material.stiffness": "1e6", "preparation.settle_max": "0.08"},
             "stable", "stiffest k_n (dt = 1.5e-7 s), g 9.81"))
    add(Case("kn1e6_g500", "cell", {"material.stiffness": "1e6", "gravity.g": "500", "preparation.settle_max": "0.015"},
             "stable", "stiffest k_n under the strongest g"))
    # gravity
    add(Case("g0.05", "cell", {"gravity.g": "0.05", "preparation.settle_max": "1.2"},
             "stable", "weakest g (fall time ~1 s), k_n 100"))
    add(Case("g500", "cell", {"gravity.g": "500", "preparation.settle_max": "0.03"},
             "stopped", "strongest g at k_n 100: the fill lands at ~3.7 m/s, overlaps ~60 % of d",
             pattern=r"overlap of [0-9.e+]+ % of the mean diameter exceeds the limit of 25 %"))
    add(Case("g500_kn1e4", "cell", {"gravity.g": "500", "material.stiffness": "1e4", "preparation.settle_max": "0.03"},
             "stable", "strongest g with k_n 1e4 (kappa = 2.5e-4)"))
    # restitution
    add(Case("e0.05", "cell", {"material.restitution": "0.05"},
             "refused", "e 0.05 with radius ratio 2: the smallest pair is overdamped",
             pattern=r"material\.restitution.*overdamped"))
    add(Case("e0.05_ratio1.2", "cell", {"material.restitution": "0.05", "particles.radius_ratio": "1.2"},
             "stable", "e 0.05 with radii within 1.2 (smallest pair still underdamped)"))
    add(Case("e1", "cell", {"material.restitution": "1.0"},
             "stable", "e 1 (no normal damping; frictionless settling keeps its energy)"))
    add(Case("bed_e0.05", "bed", {"material.restitution": "0.05"},
             "stable", "e 0.05, monodisperse bed: settles", settle_ke=1e-3))
    add(Case("bed_e1_frictionless", "bed", {"material.restitution": "1.0", "material.friction": "0"},
             "stable", "e 1, mu_p 0: energy conserved (kinetic + potential + elastic)", energy_drift=2e-3))
    add(Case("collision_e0.05", "collision", {"material.restitution": "0.05", "time.duration": "4e-3",
                                              "output.snapshot_interval": "1e-4"},
             "stable", "head-on pair, e 0.05: restitution within 2 %", restitution=0.02))
    add(Case("collision_e1", "collision", {"material.restitution": "1.0"},
             "stable", "head-on pair, e 1: restitution within 2 %", restitution=0.02))
    # rotation
    add(Case("hz2_np2", "cell", {"geometry.rotation_hz": "2"}, "stable",
             "2 rev/s for one full revolution (wall speed 0.35 m/s), 2 ranks", ranks=2, rotation_degrees=360.0))
    # time step
    add(Case("dt5", "cell", {"time.dt_fraction": "5"}, "refused",
             "dt = t_c/5 above the bound 2/sqrt(12 k_n/m_min) (dt_fraction >= 8)",
             pattern=r"time\.dt_fraction.*stability bound"))
    add(Case("dt5_unstable", "cell", {"time.dt_fraction": "5", "time.allow_unstable_dt": "true"},
             "stable_or_stopped", "the same with allow_unstable_dt"))
    add(Case("dt2_unstable_np2", "cell", {"time.dt_fraction": "2", "time.allow_unstable_dt": "true"},
             "stable_or_stopped", "dt = t_c/2, 2 ranks: blows up; the abort must reach both ranks", ranks=2))
    add(Case("dt8_at_bound", "cell", {"time.dt_fraction": "8"}, "stable",
             "dt_fraction 8, just inside the bound: runs, warns about the smallest pair",
             pattern=r"warning:.*time\.dt_fraction.*fewer than 10"))
    add(Case("bed_dt3", "bed", {"time.dt_fraction": "3"}, "refused",
             "monodisperse bed: dt_fraction 3 is above the bound (needs >= 4)",
             pattern=r"time\.dt_fraction.*stability bound"))
    add(Case("bed_dt0.5_unstable", "bed", {"time.dt_fraction": "0.5", "time.allow_unstable_dt": "true"},
             "stable_or_stopped", "dt = 2 t_c in an unbounded scene (kind particles): only the NaN guard"))
    # prepared packings (the sweep tool shares one packing; other g or k_n re-settle first)
    add(Case("resettle_g5", "cell", {"gravity.g": "5"}, "stable",
             "from a prepared packing (g 9.81) re-settled at g 5", packing=True))
    add(Case("resettle_kn10", "cell", {"material.stiffness": "10"}, "stable",
             "from a prepared packing (k_n 100) re-settled at k_n 10", packing=True))
    add(Case("resettle_kn1e4", "cell", {"material.stiffness": "1e4"}, "stable",
             "from a prepared packing (k_n 100) re-settled at k_n 1e4: the stiffness ramp keeps the "
             "bed from being thrown up by its stored overlaps", packing=True, ke_ratio_max=KE_RATIO_RAMP))
    return c


# ----------------------------------------------------------------------------- scene numbers

def scene_values(case: Case) -> dict:
    """The base scene with the case's overrides, as nested dicts (for the estimates only)."""
    with open(SCENES[case.scene], "rb") as f:
        s = tomllib.load(f)
    for key, text in case.sets.items():
        sec, k = key.split(".", 1)
        s.setdefault(sec, {})[k] = tomllib.loads("v = " + text)["v"]
    return s


def contact_time(k, e, m_r):
    return math.sqrt(m_r / k) * math.sqrt(math.pi ** 2 + math.log(e) ** 2)


def mean_particle(s):
    rho = s.get("material", {}).get("density", 2000.0)
    plist = s.get("particles", {}).get("list")
    if plist:
        radius = float(np.mean([p["radius"] for p in plist]))
        ratio = 1.0
    else:
        radius = s.get("particles", {}).get("radius_mean", 1.1e-3)
        ratio = s.get("particles", {}).get("radius_ratio", 2.0)
    return rho, radius, ratio


def time_numbers(case: Case):
    """(dt, simulated time of the whole run, estimated landing overlap / d or None)."""
    s = scene_values(case)
    rho, a, ratio = mean_particle(s)
    m = rho * 4.0 / 3.0 * math.pi * a ** 3
    mat = s.get("material", {})
    k, e = mat.get("stiffness", 100.0), mat.get("restitution", 0.875)
    dt = contact_time(k, e, m / 2.0) / s.get("time", {}).get("dt_fraction", 50.0)
    t = s.get("time", {})
    est = None
    if case.scene == "cell":
        geo = s["geometry"]
        if case.rotation_degrees:
            t["steps"] = int(math.ceil(case.rotation_degrees / 360.0 / geo["rotation_hz"] / dt))
            case.sets["time.steps"] = str(t["steps"])
        total = (0.0 if case.packing else s["preparation"]["settle_max"]) + t["steps"] * dt
        g = s.get("gravity", {}).get("g", 9.81)
        a_max = 2.0 * a * ratio / (1.0 + ratio)
        m_r_max = 0.5 * rho * 4.0 / 3.0 * math.pi * a_max ** 3
        if not case.packing:
            est = math.sqrt(2.0 * g * 3.0 * geo["fill_height"]) * math.sqrt(m_r_max / k) / (2.0 * a)
    else:
        total = t["steps"] * dt if "steps" in t else t.get("duration", 0.0)
    return dt, total, est


# ----------------------------------------------------------------------------- analysis

def _rot(x, ang):
    c, s = math.cos(ang), math.sin(ang)
    return np.stack([c * x[:, 0] - s * x[:, 1], s * x[:, 0] + c * x[:, 1], x[:, 2]], axis=1)


def max_overlap(x, r, scene, kind):
    """Largest overlap (m) of a snapshot: pairs (with the rotated seam images) and walls."""
    from scipy.spatial import cKDTree

    n = len(r)
    if kind == "split_bottom":
        g = scene.get("geometry", {})
        th = math.radians(g.get("sector_degrees", 90.0))
        pts = np.concatenate([x, _rot(x, th), _rot(x, -th)]) if th < 2 * math.pi - 1e-9 else x
    else:
        pts = x
    rr = np.concatenate([r] * (len(pts) // n))
    best = 0.0
    pairs = cKDTree(pts).query_pairs(2.0 * r.max(), output_type="ndarray")
    if len(pairs):
        pairs = pairs[(pairs[:, 0] < n) | (pairs[:, 1] < n)]
        d = np.linalg.norm(pts[pairs[:, 0]] - pts[pairs[:, 1]], axis=1)
        best = max(best, float(np.max(rr[pairs[:, 0]] + rr[pairs[:, 1]] - d, initial=0.0)))
    if kind == "split_bottom":
        g = scene.get("geometry", {})
        rho = np.hypot(x[:, 0], x[:, 1])
        for gap in (x[:, 2], rho - g["r_inner"], g["r_outer"] - rho):
            best = max(best, float(np.max(r - gap, initial=0.0)))
    for w in scene.get("walls", []):
        nrm = np.asarray(w["normal"], float)
        nrm /= np.linalg.norm(nrm)
        gap = (x - np.asarray(w["point"], float)) @ nrm
        best = max(best, float(np.max(r - gap, initial=0.0)))
    return best


def energies(x, v, w, r, rho, g):
    m = rho * 4.0 / 3.0 * np.pi * r ** 3
    ke = 0.5 * np.sum(m * np.sum(v * v, axis=1)) + 0.5 * np.sum(0.4 * m * r * r * np.sum(w * w, axis=1))
    pe = float(np.sum(m * g * x[:, 2]))
    return float(ke), pe, float(np.sum(m))


def elastic_energy(x, r, k_n, scene):
    from scipy.spatial import cKDTree

    e = 0.0
    pairs = cKDTree(x).query_pairs(2.0 * r.max(), output_type="ndarray")
    if len(pairs):
        d = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
        o = np.clip(r[pairs[:, 0]] + r[pairs[:, 1]] - d, 0.0, None)
        e += 0.5 * k_n * float(np.sum(o * o))
    for wall in scene.get("walls", []):
        nrm = np.asarray(wall["normal"], float)
        nrm /= np.linalg.norm(nrm)
        o = np.clip(r - (x - np.asarray(wall["point"], float)) @ nrm, 0.0, None)
        e += 0.5 * k_n * float(np.sum(o * o))
    return e


def check_stable(case: Case, out: str, log: str) -> tuple[list[str], dict]:
    """The checks of a stable run; returns (problems, figures)."""
    import h5py

    probs, fig = [], {}
    try:
        rj = json.load(open(os.path.join(out, "run.json")))
    except (OSError, ValueError) as exc:
        return [f"no readable run.json ({exc})"], fig
    par = rj.get("parameters", {})
    scene = tomllib.loads(rj.get("scene", ""))
    kind = scene.get("scene", {}).get("kind", "particles")
    d_mean = 2.0 * par.get("radius_mean_m", 1.1e-3)
    rho = par.get("density_kg_m3", 2000.0)
    g = par.get("gravity_m_s2", 0.0)
    omega = par.get("omega_rad_s", 0.0)
    fig["steps"] = rj.get("steps")
    fig["particles"] = rj.get("particles")
    fig["sim_s"] = rj.get("simulated_time_s")
    ov_final = rj.get("contacts", {}).get("max_overlap_over_mean_diameter")
    if ov_final is None or not math.isfinite(ov_final):
        probs.append(f"run.json contacts.max_overlap_over_mean_diameter = {ov_final}")
        ov_final = float("nan")
    with h5py.File(os.path.join(out, "particles.h5"), "r") as f:
        grp = f["particles/all"]
        arrays = {k: grp[k]["value"][()] for k in ("position", "velocity", "angular_velocity", "radius")}
    if len(arrays["radius"]) == 1:  # stored once (constant per particle) since issue 17
        arrays["radius"] = np.repeat(arrays["radius"], len(arrays["position"]), axis=0)
    for k, a in arrays.items():
        bad = ~np.isfinite(a)
        if bad.any():
            snap = int(np.argwhere(bad)[0][0])
            probs.append(f"particles.h5 {k}: {int(bad.sum())} non-finite values (first in snapshot {snap})")
    X, V, W, R = arrays["position"], arrays["velocity"], arrays["angular_velocity"], arrays["radius"]
    fig["snapshots"] = len(X)
    if probs:
        return probs, fig
    ov_snap, ke_max, e_series = 0.0, 0.0, []
    r_o = scene.get("geometry", {}).get("r_outer", 0.0) if kind == "split_bottom" else 0.0
    for i in range(len(X)):
        ov_snap = max(ov_snap, max_overlap(X[i], R[i], scene, kind))
        ke, pe, mass = energies(X[i], V[i], W[i], R[i], rho, g)
        if i == 0:
            bound = 2.0 * (ke + pe + mass * (omega * r_o) ** 2)
        ke_max = max(ke_max, ke)
        if case.energy_drift:
            e_series.append(ke + pe + elastic_energy(X[i], R[i], par["k_n_N_m"], scene))
    ov = max(ov_final, ov_snap / d_mean)
    fig["overlap_%"] = 100.0 * ov
    fig["ke_ratio"] = ke_max / bound if bound > 0 else float("inf")
    if not ov < OVERLAP_STOP:
        probs.append(f"overlap {100 * ov:.1f} % of d (final {100 * ov_final:.1f} %, snapshots "
                     f"{100 * ov_snap / d_mean:.1f} %) not below the {100 * OVERLAP_STOP:.0f} % limit")
    if not fig["ke_ratio"] <= case.ke_ratio_max:
        probs.append(f"kinetic energy {ke_max:.3e} J above {case.ke_ratio_max:g} x the bound {bound:.3e} J")
    if case.energy_drift:
        e0 = e_series[0]
        drift = max(abs(e - e0) for e in e_series) / e0
        fig["drift"] = drift
        if not drift < case.energy_drift:
            probs.append(f"energy drift {drift:.2e} above {case.energy_drift:.0e}")
    if case.settle_ke:
        n = len(R[-1])
        m_mean = rho * 4.0 / 3.0 * np.pi * (0.5 * d_mean) ** 3
        ke_end, _, _ = energies(X[-1], V[-1], W[-1], R[-1], rho, g)
        fig["ke_end"] = ke_end / (n * m_mean * g * d_mean)
        if not fig["ke_end"] < case.settle_ke:
            probs.append(f"final KE {fig['ke_end']:.2e} N m g d, not below {case.settle_ke:.0e} (not settled)")
    if case.restitution:
        e_nom = par["restitution"]
        v_rel0 = V[0][0, 0] - V[0][1, 0]
        v_rel1 = V[-1][0, 0] - V[-1][1, 0]
        e_meas = -v_rel1 / v_rel0
        fig["e_err"] = e_meas / e_nom - 1.0
        if not abs(fig["e_err"]) < case.restitution:
            probs.append(f"restitution {e_meas:.4f} against {e_nom} (error {fig['e_err']:+.2%})")
    fpath = os.path.join(out, "fields.h5")
    if os.path.exists(fpath):
        with h5py.File(fpath, "r") as f:
            valid = f["fields/valid"][()].astype(bool)
            for name in ("mu", "p", "nu"):
                a = f["fields/" + name][()]
                if (~np.isfinite(a[valid])).any():
                    probs.append(f"fields.h5 {name}: non-finite values in valid bins")
    return probs, fig


# ----------------------------------------------------------------------------- running

def command(args, case: Case, out: str) -> list[str]:
    cmd = [args.bin, "run", SCENES[case.scene], "--out", out, "--quiet"]
    for k, v in case.sets.items():
        cmd += ["--set", f"{k}={v}"]
    if case.ranks > 1:
        cmd = [args.mpirun, "-np", str(case.ranks)] + cmd
    return cmd


def run_process(cmd, log_path, timeout):
    """(exit code or None on timeout, signal number or 0, seconds). Kills the whole group on timeout."""
    t0 = time.monotonic()
    with open(log_path, "w") as log:
        p = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        try:
            rc = p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
            return None, 0, time.monotonic() - t0
    sig = -rc if rc < 0 else (rc - 128 if rc > 128 else 0)
    return rc, sig, time.monotonic() - t0


def run_case(args, case: Case) -> dict:
    out = os.path.join(args.work, case.name)
    log_path = out + ".log"
    shutil.rmtree(out, ignore_errors=True)
    dt, total, est = time_numbers(case)
    if case.packing:
        case.sets["preparation.packing"] = json.dumps(os.path.join(args.work, "prep", "prepared.h5"))
    case.sets.setdefault("output.snapshot_interval", repr(max(total / SNAPSHOTS, dt)))
    cmd = command(args, case, out)
    rc, sig, secs = run_process(cmd, log_path, case.timeout)
    text = open(log_path, errors="replace").read()
    res = {"case": case.name, "expected": case.expect, "rc": rc, "seconds": secs, "est": est,
           "cmd": " ".join(cmd), "log": log_path, "figures": {}, "problems": []}
    diag = ""
    for line in text.splitlines():
        if "error:" in line or "run-time failure" in line:
            diag = line.strip()
            break
    res["message"] = diag
    if rc is None:
        res["got"] = "hang"
        res["problems"].append(f"no exit within {case.timeout:.0f} s (killed)")
    elif sig or rc not in (0, 1, 2):
        res["got"] = f"signal {sig}" if sig else f"exit {rc}"
        res["problems"].append(f"died: exit code {rc}" + (f" (signal {sig})" if sig else ""))
    elif rc == 2:
        res["got"] = "refused"
        if os.path.exists(os.path.join(out, "run.json")):
            res["problems"].append("refused, yet a run.json was written")
    elif rc == 1:
        res["got"] = "stopped"
        if not re.search(RUNTIME_DIAG, text):
            res["problems"].append("exit 1 without a run-time diagnostic naming the step")
    else:
        probs, fig = check_stable(case, out, text)
        res["figures"] = fig
        res["got"] = "stable" if not probs else "ran, FAILED checks"
        res["problems"] += probs
    ok_got = {"stable": ("stable",), "refused": ("refused",), "stopped": ("stopped",),
              "stable_or_stopped": ("stable", "stopped")}[case.expect]
    if res["got"] not in ok_got:
        res["problems"].insert(0, f"expected {case.expect}, got {res['got']}")
    elif case.pattern and not re.search(case.pattern, text):
        res["problems"].append(f"output lacks /{case.pattern}/")
    res["ok"] = not res["problems"]
    return res


def prepare_packing(args):
    """The packing of the resettle cases: the cell settled (g 9.81, k_n 100) and glued."""
    out = os.path.join(args.work, "prep")
    shutil.rmtree(out, ignore_errors=True)
    cmd = [args.bin, "run", SCENES["cell"], "--out", out, "--quiet", "--set", "time.steps=10",
           "--set", "output.snapshot_interval=0"]
    rc, sig, secs = run_process(cmd, out + ".log", 120)
    if rc != 0 or not os.path.exists(os.path.join(out, "prepared.h5")):
        print(open(out + ".log", errors="replace").read())
        return f"preparing the packing failed (exit {rc}): {' '.join(cmd)}"
    return ""


def fmt(x, spec):
    return "-" if x is None else format(x, spec)


def table(results) -> str:
    head = f"{'case':<22} {'expected':<17} {'got':<18} {'ok':<4} {'wall s':>6} {'steps':>7} " \
           f"{'N':>4} {'ovl %d':>7} {'est %d':>7} {'KE/bnd':>8}  notes"
    lines = [head, "-" * len(head)]
    for r in results:
        f = r["figures"]
        notes = []
        for key, label, spec in (("drift", "drift", ".1e"), ("e_err", "e err", "+.2%"), ("ke_end", "KE_end", ".1e")):
            if key in f:
                notes.append(f"{label} {format(f[key], spec)}")
        if r["message"]:
            notes.append(re.sub(r"^sbdem: ", "", r["message"])[:150])
        notes += r["problems"]
        lines.append(
            f"{r['case']:<22} {r['expected']:<17} {r['got']:<18} {'yes' if r['ok'] else 'NO':<4} "
            f"{r['seconds']:6.1f} {fmt(f.get('steps'), 'd'):>7} {fmt(f.get('particles'), 'd'):>4} "
            f"{fmt(f.get('overlap_%'), '.2f'):>7} {fmt(None if r['est'] is None else 100 * r['est'], '.0f'):>7} "
            f"{fmt(f.get('ke_ratio'), '.2e'):>8}  {'; '.join(notes)}")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bin", default=os.environ.get("SBDEM_BIN"), help="sbdem executable")
    ap.add_argument("--mpirun", default=os.environ.get("SBDEM_MPIRUN", os.path.join(SOURCE, "tools", "mpirun")))
    ap.add_argument("--work", default=os.path.join(os.getcwd(), "stability"))
    ap.add_argument("--jobs", type=int, default=2, help="cases run at once (1-rank cases; 2-rank ones run alone)")
    ap.add_argument("--only", default="", help="comma-separated case names")
    ap.add_argument("--list", action="store_true", help="list the cases and exit")
    args = ap.parse_args()
    todo = cases()
    if args.list:
        for c in todo:
            print(f"{c.name:<22} {c.expect:<17} {c.why}")
        return 0
    if not args.bin:
        sys.exit("suite.py: --bin (or SBDEM_BIN) must name the sbdem executable")
    if args.only:
        names = set(args.only.split(","))
        unknown = names - {c.name for c in todo}
        if unknown:
            sys.exit(f"suite.py: unknown case(s): {', '.join(sorted(unknown))}")
        todo = [c for c in todo if c.name in names]
    os.makedirs(args.work, exist_ok=True)
    t0 = time.monotonic()
    results = {}
    if any(c.packing for c in todo):
        err = prepare_packing(args)
        if err:
            for c in todo:
                if c.packing:
                    results[c.name] = {"case": c.name, "expected": c.expect, "got": "not run", "ok": False,
                                       "rc": None, "seconds": 0.0, "est": None, "figures": {}, "message": "",
                                       "problems": [err], "cmd": "", "log": ""}
            todo = [c for c in todo if not c.packing]
    single = [c for c in todo if c.ranks == 1]
    multi = [c for c in todo if c.ranks > 1]
    with cf.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        for c, res in zip(single, pool.map(lambda c: run_case(args, c), single)):
            results[c.name] = res
            print(f"  {c.name}: {res['got']} ({res['seconds']:.1f} s){'' if res['ok'] else '  <-- FAIL'}", flush=True)
    for c in multi:
        res = run_case(args, c)
        results[c.name] = res
        print(f"  {c.name}: {res['got']} ({res['seconds']:.1f} s){'' if res['ok'] else '  <-- FAIL'}", flush=True)
    ordered = [results[c.name] for c in cases() if c.name in results]
    text = table(ordered)
    print()
    print(text)
    failed = [r for r in ordered if not r["ok"]]
    with open(os.path.join(args.work, "results.json"), "w") as f:
        json.dump(ordered, f, indent=1, default=str)
    with open(os.path.join(args.work, "table.txt"), "w") as f:
        f.write(text + "\n")
    print(f"\nstability suite: {len(ordered) - len(failed)} of {len(ordered)} cases as expected "
          f"({time.monotonic() - t0:.0f} s); table in {os.path.join(args.work, 'table.txt')}")
    for r in failed:
        print(f"FAIL {r['case']}: {'; '.join(r['problems'])}\n  reproduce: {r['cmd']}\n  log: {r['log']}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
