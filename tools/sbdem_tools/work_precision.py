"""Work-precision study of sbdem (issues 7, 26): error against the CPU time of the measured part.

Usage: tools/work_precision [--short] [--out DIR] [--bin SBDEM] [--mpirun MPIRUN] [--ranks N]
                            [--reuse] [--analyse-only]

Time axis: CPU seconds of the stepping of each run, from its run.json: the parts of
phase_seconds_over_ranks (integration, rebuild check and rebuilds, ghosts, pair and wall
contacts, averaging with the state guards; mean over the ranks) summed, times the ranks. Left
out: start-up (MPI, reading the scene, loading the packing), output (snapshots, checkpoints)
and the preparation of the packing, which every shear run shares. The whole-process wall and
CPU times (wait4) are kept beside it (run_wall_s, process_cpu_s).

(a) Collision: the head-on pair of inputs/verify_collision.toml for several restitutions e at
    dt = t_c/{10, 20, 50, 100, 200}. The restitution and the contact time are measured from the
    free flight before and after the contact (the first two and the last two snapshots of
    particles.h5: their separations are straight lines in t, exact in free flight): the
    contact starts and ends where the lines cross zero overlap, and e is minus the ratio of
    their slopes. Errors against the closed forms of SPEC 2 (e itself, and
    t_c = pi / sqrt(k_n/m_r - (eta_n/(2 m_r))^2)). The pair alone steps in microseconds, so the
    time is that of the same collision run 24^3 times at once (the pair copied on a grid,
    DIR/runs/collision_array24.toml, one rank), whose copies must give the same e and t_c; its
    stepping time grows with the steps (reported: the log-log slope of CPU time against steps).
(b) Split-bottom shear: the demo cell (inputs/demo.toml) from one shared prepared packing
    (DIR/runs/packing/prepared.h5, filled and settled once at dt = t_c/50 until the scene's own
    criterion, preparation.settle_ke_fraction, holds, the scene's preparation.settle_max its cap;
    same g and k_n, so no re-settling), sheared at each dt with averaging on. Quantities: mu, p
    and nu at the band centre (sbdem's, from the finest run's run.json, then used for all) and
    the surface angular-velocity profile (omega/Omega over r in the top valid row).
    Errors against the finest run: relative for mu, p, nu; root-mean-square of
    (omega - omega_ref)/Omega over r for the profile. Each error comes with its noise level,
    the combined standard error of the two runs (fields.h5 NAME_stderr, block averages): a
    difference below about twice the noise is statistical, not a time-step error.
(c) Averaging length: the demo at dt = t_c/50 averaged from its steady state (30 degrees) over
    windows of several lengths: the relative standard error of mu, p, nu at the band centre
    against the run's CPU time (and the window length; the expectation is window^-1/2).

Writes DIR/work_precision.md and DIR/work_precision.csv (every measured figure, one row
each), DIR/error_vs_runtime.csv (one row per quantity and run: cell, quantity, axis, value,
cpu_seconds, measured_error, stated_error, replicas; axis dt_fraction for (a) and (b),
window_degrees for (c), value its value; measured_error relative against the closed form (a)
or the finest run (b), empty where there is no reference; stated_error the run's own relative
standard error, NAME_stderr / |NAME|, empty for (a); replicas 1), DIR/orders.csv, and log-log
plots of error against CPU time: DIR/collision.png, DIR/shear.png, DIR/averaging.png. Prints
the measured convergence order of each quantity: the least-squares slope of log(error) against
log(dt) (and of the standard error against the window length in (c)), with the points at the
noise level left out and counted.

--short: fewer dt values (t_c/{10, 20, 50}, finest t_c/50) and e values, shorter shear runs,
short windows: about a minute on 1 rank (ctest script.work_precision_short runs it). Its
errors of (b) are mostly at the noise level. The full version runs for about 10-15 minutes.
Runs go to DIR/runs/NAME (sbdem output directories) with NAME.log, NAME.cmd and NAME.cost.json
beside; --reuse skips a run whose directory holds a run.json made by the same command line on
the same scene text; --analyse-only only reads the runs already there.
Defaults: DIR = out/work_precision (or out/work_precision_short), SBDEM = $SBDEM_BIN or
build/sbdem, MPIRUN = $SBDEM_MPIRUN or tools/mpirun, 2 ranks for the shear runs (the collision
runs on one).
Exit status: 0 on success, 1 when a run failed (its log is named) or the packing did not
settle, 2 on bad arguments.
"""
from __future__ import annotations

import argparse
import csv
import hashlib
import json
import math
import os
import shlex
import shutil
import subprocess
import sys
import time
import tomllib

import numpy as np

from . import paths  # noqa: E402
from .fields import Run  # noqa: E402

try:
    import h5py
    import matplotlib
except ImportError as err:  # pragma: no cover - depends on the machine
    sys.exit(f"tools/work_precision: needs numpy, h5py and matplotlib ({err}); run it with /usr/bin/python3")

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

# The scenes of the clone or install tree (or of the sbdem on PATH: sbdem_tools.paths).
COLLISION = paths.input_scene("verify_collision.toml")
DEMO = paths.input_scene("demo.toml")

# No settling time here: the packing run settles until the scene's criterion holds.
CONFIG = {
    "full": {
        "coll_fracs": [10, 20, 50, 100, 200],
        "coll_e": [0.3, 0.6, 0.875, 1.0],
        "shear_fracs": [10, 20, 50, 100, 200],
        "shear_degrees": 25.0,      # (b) run length, degrees of rotation from the packing
        "shear_start": 10.0,        # (b) averaging from here (window 15 degrees)
        "avg_start": 30.0,          # (c) the demo's steady state
        "avg_ends": [35.0, 40.0, 50.0, 70.0],  # (c) windows of 5, 10, 20, 40 degrees
    },
    "short": {
        "coll_fracs": [10, 20, 50],
        "coll_e": [0.3, 0.875, 1.0],
        "shear_fracs": [10, 20, 50],
        "shear_degrees": 6.0,
        "shear_start": 3.0,
        "avg_start": 3.0,
        "avg_ends": [7.0, 9.0, 11.0],  # windows of 4, 6, 8 degrees (5 to 11 blocks of 10 samples)
    },
}
AVG_FRACTION = 50  # (c): the demo's dt = t_c/50
MIN_BLOCKS = 3  # (c): a standard error from fewer blocks is not used in the slope
NOISE_FACTOR = 2.0  # an error below NOISE_FACTOR * noise is not counted as resolved
NOT_MEASURED = ("output",)  # parts of run.json phase_seconds left out of the time axis


# --------------------------------------------------------------------------- running sbdem

class Runner:
    def __init__(self, args):
        self.args = args
        self.runs = os.path.join(args.out, "runs")
        os.makedirs(self.runs, exist_ok=True)
        self.total_wall = 0.0

    def command(self, out, scene, sets, ranks):
        cmd = [self.args.bin, "run", scene, "--out", out, "--quiet"]
        for k, v in sets.items():
            cmd += ["--set", f"{k}={v}"]
        if ranks > 1:
            cmd = [self.args.mpirun, "-np", str(ranks)] + cmd
        with open(scene, "rb") as f:  # --reuse: the same command on the same scene text
            return cmd, shlex.join(cmd) + "\n# scene sha256 " + hashlib.sha256(f.read()).hexdigest()

    def reusable(self, out, line):
        if self.args.analyse_only:
            return True
        cmd_file = out + ".cmd"
        return (self.args.reuse and os.path.exists(os.path.join(out, "run.json")) and os.path.exists(cmd_file)
                and open(cmd_file).read().strip() == line)

    def run(self, name, scene, sets, ranks):
        """Run sbdem (or reuse the run); returns the run directory. Exits 1 when it fails."""
        out = os.path.join(self.runs, name)
        cmd, line = self.command(out, scene, sets, ranks)
        if self.reusable(out, line):
            if not os.path.exists(os.path.join(out, "run.json")):
                sys.exit(f"tools/work_precision: --analyse-only: {out} has no run.json")
            self.total_wall += process_cost(out).get("process_wall_s", 0.0)
            return out
        shutil.rmtree(out, ignore_errors=True)
        with open(out + ".cmd", "w") as f:
            f.write(line + "\n")
        print(f"  run {name}", end="", flush=True)
        rc, secs = self.execute(cmd, out)
        self.total_wall += secs
        print(f"  ({secs:.1f} s)", flush=True)
        if rc != 0:
            tail = open(out + ".log", errors="replace").read().splitlines()[-8:]
            print("\n".join("    " + t for t in tail), file=sys.stderr)
            sys.exit(f"tools/work_precision: run {name} failed (exit {rc}); log {out}.log\n  {line}")
        return out

    def execute(self, cmd, out):
        """Runs cmd with its output in OUT.log; OUT.cost.json gets the whole process's wall time
        and CPU time (wait4: the run and every process it waited for, mpirun's ranks)."""
        t0 = time.monotonic()
        with open(out + ".log", "w") as log:
            p = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
            _, status, usage = os.wait4(p.pid, 0)
            rc = p.returncode = os.waitstatus_to_exitcode(status)
        secs = time.monotonic() - t0
        with open(out + ".cost.json", "w") as f:
            json.dump({"process_wall_s": secs, "cpu_s": usage.ru_utime + usage.ru_stime}, f)
        return rc, secs


def process_cost(run_dir):
    try:
        with open(run_dir + ".cost.json") as f:
            return json.load(f)
    except (OSError, ValueError):
        return {}


def measured_seconds(j):
    """(wall, CPU) seconds of a run's stepping: every part of run.json phase_seconds_over_ranks
    but NOT_MEASURED, mean over the ranks, summed; CPU = ranks x that wall."""
    over = j["phase_seconds_over_ranks"]
    wall = sum(v["avg"] for k, v in over.items() if isinstance(v, dict) and k not in NOT_MEASURED)
    return wall, j["ranks"] * wall


def run_json(run_dir):
    """run.json with the run's cost: measured_wall_s, measured_cpu_s (the time axis),
    process_wall_s, process_cpu_s (the whole process), run_steps (this run's own steps: a run
    from a prepared packing continues the packing's step count)."""
    with open(os.path.join(run_dir, "run.json")) as f:
        j = json.load(f)
    cost = process_cost(run_dir)
    j["process_wall_s"] = cost.get("process_wall_s", math.nan)
    j["process_cpu_s"] = cost.get("cpu_s", math.nan)
    j["measured_wall_s"], j["measured_cpu_s"] = measured_seconds(j)
    j["run_steps"] = int(j["phase_seconds"]["steps"])
    return j


def cost_fields(j):
    """The cost columns of a row of work_precision.csv."""
    return {"steps": j["run_steps"], "particles": j["particles"], "ranks": j["ranks"], "wall_s": j["measured_wall_s"],
            "cpu_s": j["measured_cpu_s"], "run_wall_s": j["wall_seconds"], "process_cpu_s": j["process_cpu_s"]}


# --------------------------------------------------------------------------- (a) collision

def collision_closed_form(par):
    """(t_c, e) of SPEC 2 for the pair of the run (reduced mass of the two spheres)."""
    k, eta = par["k_n_N_m"], par["eta_n_kg_s"]
    m_r = 0.5 * par["mass_mean_kg"]
    return math.pi / math.sqrt(k / m_r - (eta / (2.0 * m_r)) ** 2), par["restitution"]


def measure_collisions(run_dir):
    """Arrays (contact time, restitution) of the pairs (rows 2k, 2k+1 of particles.h5, rows by
    id), from the free flight before and after the contact."""
    with h5py.File(os.path.join(run_dir, "particles.h5"), "r") as f:
        g = f["particles/all"]
        x = g["position/value"][()]
        t = g["position/time"][()]
        r = g["radius/value"][0]
    if len(t) < 4:
        raise RuntimeError(f"{run_dir}: only {len(t)} snapshots")
    overlap = r[0::2] + r[1::2] - np.linalg.norm(x[:, 0::2] - x[:, 1::2], axis=2)  # (snapshot, pair)
    if not ((overlap[[0, 1, -2, -1]] < 0).all() and (overlap.max(axis=0) > 0).all()):
        raise RuntimeError(f"{run_dir}: the snapshots do not bracket one contact of every pair")
    s_in = (overlap[1] - overlap[0]) / (t[1] - t[0])
    s_out = (overlap[-1] - overlap[-2]) / (t[-1] - t[-2])
    t_start = t[0] - overlap[0] / s_in
    t_end = t[-1] - overlap[-1] / s_out
    return t_end - t_start, -s_out / s_in


def write_collision_array(path, side):
    """inputs/verify_collision.toml replicated on a side^3 grid of pairs (8 mm apart along x,
    4 mm across; they never meet): the same collision side^3 times, so that the stepping of a
    run takes long enough to be timed."""
    with open(COLLISION, "rb") as f:
        sc = tomllib.load(f)
    pair = sc["particles"]["list"]

    def vec(v):
        return "[" + ", ".join(repr(float(c)) for c in v) + "]"
    lines = [f"# Generated by tools/work_precision from {COLLISION}: {side ** 3} copies of its pair.",
             "[scene]", 'kind = "particles"', f"seed = {sc['scene'].get('seed', 1)}", "", "[material]"]
    lines += [f"{k} = {v!r}" for k, v in sc["material"].items()]
    lines += ["", "[gravity]", "g = 0.0", "", "[time]"]
    lines += [f"{k} = {v!r}" for k, v in sc["time"].items()]
    lines += ["", "[particles]", "list = ["]
    for i in range(side):
        for j in range(side):
            for k in range(side):
                off = np.array([8e-3 * i, 4e-3 * j, 4e-3 * k])
                for p in pair:
                    lines.append(f"  {{position = {vec(np.asarray(p['position']) + off)}, "
                                 f"velocity = {vec(p.get('velocity', [0, 0, 0]))}, radius = {p['radius']!r}}},")
    lines.append("]")
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


ARRAY_SIDE = 24  # (a): the cost runs hold 24^3 = 13824 copies of the pair (27648 spheres)


def collision_sets(e, frac):
    # Snapshots every 0.8 ms over 10 ms: the first two before the contact (it starts at 1 ms),
    # the last two after it (it ends before 1.9 ms for e >= 0.1); the output is not timed.
    return {"material.restitution": repr(e), "time.dt_fraction": str(frac), "time.duration": "1.0e-2",
            "output.snapshot_interval": "8.0e-4"}


def array_spread(da, tc, e_meas, tc_exact):
    """Largest deviation of the array run's copies from the single pair (kept in
    DA.measure.json: the copies' snapshots, ~40 MB a run, are removed once measured)."""
    check = da + ".measure.json"
    if not os.path.exists(os.path.join(da, "particles.h5")):
        with open(check) as f:
            return json.load(f)["max_deviation_from_the_single_pair"]
    tca, ea = measure_collisions(da)
    spread = max(float(np.max(np.abs(ea - e_meas))), float(np.max(np.abs(tca - tc)) / tc_exact))
    with open(check, "w") as f:
        json.dump({"copies": len(ea), "max_deviation_from_the_single_pair": spread}, f)
    for big in ("particles.h5", "particles.xdmf", "checkpoint.h5"):
        if os.path.exists(os.path.join(da, big)):
            os.remove(os.path.join(da, big))
    return spread


def collision_point(runner, array_scene, e, frac):
    """One (e, dt) point: the errors from the single pair, the cost from the array run."""
    name = f"collision_e{e:g}_f{frac}"
    d = runner.run(name, COLLISION, collision_sets(e, frac), 1)
    j = run_json(d)
    tc_exact, e_exact = collision_closed_form(j["parameters"])
    tc, e_meas = (float(v[0]) for v in measure_collisions(d))
    da = runner.run(f"collision_array_e{e:g}_f{frac}", array_scene, collision_sets(e, frac), 1)
    spread = array_spread(da, tc, e_meas, tc_exact)
    if spread > 1e-6:
        sys.exit(f"tools/work_precision: {da}: the copies of the pair differ from the single pair by {spread:.2e}")
    return {"study": "collision", "run": name, "e": e, "dt_fraction": frac, "dt_s": j["parameters"]["dt_s"],
            **cost_fields(run_json(da)), "wall_pair_s": j["wall_seconds"], "copies_spread": spread,
            "t_c_s": tc_exact, "t_c_meas_s": tc, "e_meas": e_meas,
            "err_e": abs(e_meas - e_exact) / e_exact, "err_tc": abs(tc - tc_exact) / tc_exact,
            "signed_err_e": e_meas / e_exact - 1.0, "signed_err_tc": tc / tc_exact - 1.0}


def study_collision(runner, cfg):
    """The pair of inputs/verify_collision.toml gives the errors; the same pair replicated
    ARRAY_SIDE^3 times (one run per e and dt, one rank) gives the time, and must give the
    same errors (checked)."""
    array_scene = os.path.join(runner.runs, f"collision_array{ARRAY_SIDE}.toml")
    write_collision_array(array_scene, ARRAY_SIDE)
    return [collision_point(runner, array_scene, e, frac) for e in cfg["coll_e"] for frac in cfg["coll_fracs"]]


# --------------------------------------------------------------------------- (b), (c) shear

def load_fields(run_dir):
    """The fields the study compares, read by sbdem_tools.fields (the one fields.h5 reader),
    with the band centre sbdem found (run.json, defined once in src/averaging/band_centre.cpp)."""
    run = Run(run_dir)
    if not run.ok:
        raise RuntimeError(f"{run_dir}: {run.error}")
    out = {k: run.get(k) for k in ("mu", "p", "nu", "gammadot", "angular_velocity")}
    for k in ("mu", "p", "nu", "angular_velocity"):
        out[k + "_stderr"] = run.stderr(k)
    out["valid"], out["r"], out["z"], out["z_edges"] = run.valid, run.r, run.z, run.z_edges
    out["n_samples"] = int(run.attrs.get("n_samples", -1))
    out["n_blocks"] = int(run.attrs.get("n_blocks", -1))
    out["band_centre"] = run.band_centre()
    return out


def shared_selection(fields):
    """Band-centre bin (from the reference, the last entry) and the surface row, valid in all runs."""
    valid = np.logical_and.reduce([f["valid"] for f in fields])
    ref = fields[-1]
    if ref["band_centre"] is None:
        raise RuntimeError("the reference run's run.json has no band centre")
    i, k = ref["band_centre"]
    if not valid[i, k]:
        raise RuntimeError("the reference run's band centre is not valid in every run")
    rows = np.nonzero(valid.any(axis=0))[0]
    top = int(rows.max())
    cols = np.nonzero(valid[:, top])[0]
    return (i, k), top, cols


def shear_quantities(fl, bc, top, cols, omega):
    i, k = bc
    q = {}
    for name in ("mu", "p", "nu"):
        q[name] = (float(fl[name][i, k]), float(fl[name + "_stderr"][i, k]))
    q["omega_profile"] = (fl["angular_velocity"][cols, top] / omega, fl["angular_velocity_stderr"][cols, top] / omega)
    return q


def prepare_packing(runner, ranks):
    """Fills and settles the demo cell once (one shear step), with the scene's own settling:
    it ends when preparation.settle_ke_fraction's criterion holds, preparation.settle_max only
    caps it (sbdem exits 1 on a bed that has not settled by then). Returns (prepared.h5, the
    settling as run.json and the scene as run report it)."""
    d = runner.run("packing", DEMO, {"time.steps": "1", "output.snapshot_interval": "0"}, ranks)
    j = run_json(d)
    settle = dict(j.get("protocol", {}).get("settle", {}))
    if not settle.get("settled"):
        sys.exit(f"tools/work_precision: {d}: the demo bed did not settle (run.json protocol.settle: {settle})")
    prep = tomllib.loads(j["scene_as_run"]).get("preparation", {})
    settle.update(settle_ke_fraction=prep.get("settle_ke_fraction"), settle_max_s=prep.get("settle_max"),
                  cpu_s=j["measured_cpu_s"], process_wall_s=j["process_wall_s"])
    return os.path.join(os.path.abspath(d), "prepared.h5"), settle


def shear_sets(packing, frac, degrees, start):
    return {"preparation.packing": json.dumps(packing), "time.dt_fraction": str(frac),
            "time.rotation_degrees": repr(degrees), "averaging.start_degrees": repr(start),
            "output.snapshot_interval": "0"}


def shear_row(frac, d, j, q, ref, fl):
    """A row of (b): the run's values and their errors against the reference run's."""
    row = {"study": "shear", "run": os.path.basename(d), "dt_fraction": frac, "dt_s": j["parameters"]["dt_s"],
           **cost_fields(j), "n_samples": fl["n_samples"], "reference": q is ref}
    for name in ("mu", "p", "nu"):
        (v, se), (v0, se0) = q[name], ref[name]
        row[name], row[name + "_stderr"] = v, se
        row["err_" + name] = abs(v - v0) / abs(v0)
        row["noise_" + name] = math.hypot(se, se0) / abs(v0)
    (prof, se), (prof0, se0) = q["omega_profile"], ref["omega_profile"]
    row["omega_surface_mean"] = float(np.mean(prof))
    row["omega_stderr_rms"] = float(np.sqrt(np.mean(se ** 2)))
    row["err_omega"] = float(np.sqrt(np.mean((prof - prof0) ** 2)))
    row["noise_omega"] = float(np.sqrt(np.mean(se ** 2 + se0 ** 2)))
    return row


def study_shear(runner, cfg, packing, ranks):
    fracs = sorted(cfg["shear_fracs"])
    dirs = [runner.run(f"shear_f{frac}", DEMO, shear_sets(packing, frac, cfg["shear_degrees"], cfg["shear_start"]),
                       ranks) for frac in fracs]
    fields = [load_fields(d) for d in dirs]
    js = [run_json(d) for d in dirs]
    omega = js[-1]["parameters"]["omega_rad_s"]
    bc, top, cols = shared_selection(fields)
    qs = [shear_quantities(f, bc, top, cols, omega) for f in fields]
    rows = [shear_row(*a, qs[-1], fl) for a, fl in zip(zip(fracs, dirs, js, qs), fields)]
    sel = {"band_r_m": float(fields[-1]["r"][bc[0]]), "band_z_m": float(fields[-1]["z"][bc[1]]),
           "surface_z_m": float(fields[-1]["z"][top]), "surface_r_m": [float(x) for x in fields[-1]["r"][cols]],
           "profile_ref": [float(x) for x in qs[-1]["omega_profile"][0]]}
    return rows, sel


def study_averaging(runner, cfg, packing, ranks):
    ends = sorted(cfg["avg_ends"])
    dirs = [runner.run(f"avg_to{end:g}", DEMO, shear_sets(packing, AVG_FRACTION, end, cfg["avg_start"]), ranks)
            for end in ends]
    fields = [load_fields(d) for d in dirs]
    (i, k), _, _ = shared_selection(fields)  # band centre of the longest window
    rows = []
    for end, d, fl in zip(ends, dirs, fields):
        row = {"study": "averaging", "run": os.path.basename(d), "dt_fraction": AVG_FRACTION,
               "window_degrees": end - cfg["avg_start"], **cost_fields(run_json(d)),
               "n_samples": fl["n_samples"], "n_blocks": fl["n_blocks"]}
        for name in ("mu", "p", "nu"):
            v, se = float(fl[name][i, k]), float(fl[name + "_stderr"][i, k])
            row[name], row[name + "_stderr"], row["rel_se_" + name] = v, se, se / abs(v)
        rows.append(row)
    return rows, {"band_r_m": float(fields[-1]["r"][i]), "band_z_m": float(fields[-1]["z"][k])}


# --------------------------------------------------------------------------- analysis

def slope(x, y):
    """Least-squares slope of log y against log x (None with fewer than two points)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = (x > 0) & (y > 0) & np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 2:
        return None
    return float(np.polyfit(np.log(x[ok]), np.log(y[ok]), 1)[0])


def slopes(rs, xkey, ykey):
    """The slopes of log(y) against log(x), log(stepping wall s), log(CPU s) over rows rs."""
    y = [r[ykey] for r in rs]
    return {"slope_x": slope([r[xkey] for r in rs], y), "slope_wall": slope([r["wall_s"] for r in rs], y),
            "slope_cpu": slope([r["cpu_s"] for r in rs], y)}


def cpu_vs_steps(rs):
    return slope([r["steps"] for r in rs], [r["cpu_s"] for r in rs])


def collision_orders(coll):
    out = []
    for e in sorted({r["e"] for r in coll}):
        rs = [r for r in coll if r["e"] == e]
        for q, label in (("err_e", "restitution"), ("err_tc", "contact time")):
            pts = [r for r in rs if r[q] > 1e-12]
            s = slopes(pts, "dt_s", q)
            note = f"{len(pts)} of {len(rs)} points" + ("" if len(pts) == len(rs) else " (the others exact to 1e-12)")
            if e == 1.0 and q == "err_e":
                note += "; no damping: the error changes sign with the phase of the contact on the step grid"
            out.append({"study": "collision", "quantity": f"{label}, e = {e:g}", "order_dt": s["slope_x"],
                        "slope_wall": s["slope_wall"], "slope_cpu": s["slope_cpu"], "cpu_vs_steps": cpu_vs_steps(rs),
                        "points": len(pts), "note": note})
    return out


def shear_orders(shear):
    out = []
    rs = [r for r in shear if not r["reference"]]
    for q in ("mu", "p", "nu", "omega"):
        resolved = [r for r in rs if r["err_" + q] > NOISE_FACTOR * r["noise_" + q]]
        p_all = slope([r["dt_s"] for r in rs], [r["err_" + q] for r in rs])
        note = (f"{len(resolved)} of {len(rs)} errors above {NOISE_FACTOR:g}x noise"
                + (f" (dt = t_c/{', t_c/'.join(str(r['dt_fraction']) for r in resolved)})" if resolved else ""))
        s = slopes(resolved, "dt_s", "err_" + q) if len(resolved) >= 2 else {}
        if not s:
            note += "; noise-limited: no order measurable" + (f" (slope over all points {p_all:.2f})" if p_all is not None else "")
        out.append({"study": "shear", "quantity": {"omega": "surface omega profile"}.get(q, f"band-centre {q}"),
                    "order_dt": s.get("slope_x"), "slope_wall": s.get("slope_wall"), "slope_cpu": s.get("slope_cpu"),
                    "cpu_vs_steps": cpu_vs_steps(shear), "points": len(resolved), "note": note})
    return out


def averaging_orders(avg):
    out = []
    use = [r for r in avg if r["n_blocks"] >= MIN_BLOCKS]
    for q in ("mu", "p", "nu"):
        s = slopes(use, "window_degrees", "rel_se_" + q)
        out.append({"study": "averaging", "quantity": f"stderr of band-centre {q}", "order_dt": None,
                    "slope_window": s["slope_x"], "slope_wall": s["slope_wall"], "slope_cpu": s["slope_cpu"],
                    "cpu_vs_steps": cpu_vs_steps(avg), "points": len(use),
                    "note": f"{len(use)} of {len(avg)} windows (>= {MIN_BLOCKS} blocks); expected slope vs window -0.5"})
    return out


def orders(coll, shear, avg):
    return collision_orders(coll) + shear_orders(shear) + averaging_orders(avg)


def f3(x, spec=".3g"):
    if x is None or x == "":
        return "-"
    if isinstance(x, float) and not math.isfinite(x):
        return "nan"
    return format(x, spec)


# --------------------------------------------------------------------------- report

TIME_NOTE = ("Time: CPU seconds of the stepping (run.json phase_seconds_over_ranks, every part but output, "
             "mean over ranks, times the ranks); start-up, output and the shared packing are not in it.")


def md_collision(coll):
    L = ["## (a) Head-on collision (inputs/verify_collision.toml)", "",
         f"Errors from the pair of inputs/verify_collision.toml; time of the same collision run "
         f"{ARRAY_SIDE ** 3} times at once (runs/collision_array{ARRAY_SIDE}.toml, {2 * ARRAY_SIDE ** 3} spheres, one rank; "
         f"its copies give the same e and t_c to {max(r['copies_spread'] for r in coll):.0e}). Whole array runs took "
         f"{min(r['run_wall_s'] for r in coll):.2f}-{max(r['run_wall_s'] for r in coll):.2f} s (run.json wall_seconds), "
         "mostly fixed costs; the CPU seconds below are of the stepping only.", "",
         "| e | dt | steps | cpu s | run wall s | t_c exact (s) | t_c measured (s) | contact-time error | e measured | restitution error |",
         "|---|---|---|---|---|---|---|---|---|---|"]
    for r in coll:
        L.append(f"| {r['e']:g} | t_c/{r['dt_fraction']} | {r['steps']} | {r['cpu_s']:.4f} | {r['run_wall_s']:.2f} | "
                 f"{r['t_c_s']:.5e} | {r['t_c_meas_s']:.5e} | {r['signed_err_tc']:+.2e} | {r['e_meas']:.6f} | "
                 f"{r['signed_err_e']:+.2e} |")
    return L


def md_shear(shear, sel, settle):
    L = ["", "## (b) Split-bottom shear (demo cell), error against the finest run", "",
         f"Packing (runs/packing/prepared.h5, shared by every run of (b) and (c)): settled by the scene's criterion "
         f"(mean kinetic energy per particle below preparation.settle_ke_fraction = {f3(settle.get('settle_ke_fraction'))} "
         f"x m g d) after {settle.get('simulated_s', math.nan):.3f} s of simulated time ({settle.get('steps')} steps; the "
         f"scene's cap preparation.settle_max = {f3(settle.get('settle_max_s'))} s), {settle.get('cpu_s', math.nan):.1f} CPU s.",
         f"Band centre (sbdem's, from the finest run): r = {1e3 * sel['band_r_m']:.1f} mm, "
         f"z = {1e3 * sel['band_z_m']:.1f} mm. Surface profile: row z = {1e3 * sel['surface_z_m']:.1f} mm, "
         f"r = {', '.join(f'{1e3 * x:.1f}' for x in sel['surface_r_m'])} mm; reference omega/Omega = "
         f"{', '.join(f'{x:.3f}' for x in sel['profile_ref'])}.",
         "Noise: the combined standard error of the run and the reference (same units as the error).", "",
         "| dt | steps | cpu s | mu | err mu (noise) | p (Pa) | err p (noise) | nu | err nu (noise) | err omega/Omega rms (noise) |",
         "|---|---|---|---|---|---|---|---|---|---|"]
    for r in shear:
        def en(q):
            return "-" if r["reference"] else f"{r['err_' + q]:.2e} ({r['noise_' + q]:.1e})"
        L.append(f"| t_c/{r['dt_fraction']}{' (reference)' if r['reference'] else ''} | {r['steps']} | {r['cpu_s']:.1f} | "
                 f"{r['mu']:.4f} ± {r['mu_stderr']:.4f} | {en('mu')} | {r['p']:.2f} ± {r['p_stderr']:.2f} | {en('p')} | "
                 f"{r['nu']:.4f} ± {r['nu_stderr']:.4f} | {en('nu')} | {en('omega')} |")
    return L


def md_averaging(avg, sel):
    L = ["", "## (c) Averaging length (demo cell, dt = t_c/50)", "",
         f"Band centre of the longest window: r = {1e3 * sel['band_r_m']:.1f} mm, z = {1e3 * sel['band_z_m']:.1f} mm.", "",
         "| window (deg) | samples | blocks | steps | cpu s | mu | rel. stderr mu | p (Pa) | rel. stderr p | nu | rel. stderr nu |",
         "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in avg:
        L.append(f"| {r['window_degrees']:g} | {r['n_samples']} | {r['n_blocks']} | {r['steps']} | {r['cpu_s']:.1f} | "
                 f"{r['mu']:.4f} | {r['rel_se_mu']:.2e} | {r['p']:.2f} | {r['rel_se_p']:.2e} | {r['nu']:.4f} | "
                 f"{r['rel_se_nu']:.2e} |")
    return L


def md_orders(ords):
    L = ["", "## Convergence orders", "",
         "Order: least-squares slope of log(error) against log(dt) ((a), (b)); (c): slope of log(stderr) against "
         "log(window). Slopes against the stepping's wall and CPU time: log(error) against log(seconds); on a machine "
         "shared with other work they are noisy (and the CPU time counts MPI's busy waiting). CPU s vs steps: slope of "
         "log(CPU s) against log(steps) over the runs of the row's study (about 1 when the stepping is timed).", "",
         "| study | quantity | order in dt | slope vs window | slope vs wall time | slope vs CPU time | CPU s vs steps | note |",
         "|---|---|---|---|---|---|---|---|"]
    for o in ords:
        L.append(f"| {o['study']} | {o['quantity']} | {f3(o.get('order_dt'), '.2f')} | {f3(o.get('slope_window'), '.2f')} | "
                 f"{f3(o.get('slope_wall'), '.2f')} | {f3(o.get('slope_cpu'), '.2f')} | {f3(o.get('cpu_vs_steps'), '.2f')} | "
                 f"{o['note']} |")
    return L


def write_markdown(path, mode, res, total_wall):
    L = [f"# Work-precision study ({mode})", "",
         f"Generated by tools/work_precision{' --short' if mode == 'short' else ''}; wall time of all sbdem processes "
         f"{total_wall:.0f} s (start-up included). Errors are relative unless stated. {TIME_NOTE}", ""]
    L += md_collision(res["coll"]) + md_shear(res["shear"], res["sel_b"], res["settle"])
    L += md_averaging(res["avg"], res["sel_c"]) + md_orders(res["ords"])
    with open(path, "w") as f:
        f.write("\n".join(L) + "\n")


# --------------------------------------------------------------------------- tables

RUN_KEYS = ["study", "run", "e", "dt_fraction", "dt_s", "steps", "particles", "wall_s", "cpu_s", "window_degrees",
            "n_samples"]
CSV_FIELDS = RUN_KEYS + ["quantity", "value", "stderr", "reference_value", "error", "noise",
                         "ranks", "run_wall_s", "process_cpu_s"]


def csv_rows(coll, shear, avg):
    """work_precision.csv: one row per run and quantity (wall_s, cpu_s: the stepping)."""
    def base(r):
        return {k: r.get(k, "") for k in RUN_KEYS + ["ranks", "run_wall_s", "process_cpu_s"]}
    rows = []
    for r in coll:
        rows.append({**base(r), "quantity": "restitution", "value": r["e_meas"], "reference_value": r["e"],
                     "error": r["signed_err_e"]})
        rows.append({**base(r), "quantity": "contact_time_s", "value": r["t_c_meas_s"], "reference_value": r["t_c_s"],
                     "error": r["signed_err_tc"]})
    ref = shear[-1]
    for r in shear:
        blank = r["reference"]
        for q in ("mu", "p", "nu"):
            rows.append({**base(r), "quantity": q, "value": r[q], "stderr": r[q + "_stderr"], "reference_value": ref[q],
                         "error": "" if blank else r["err_" + q], "noise": "" if blank else r["noise_" + q]})
        rows.append({**base(r), "quantity": "omega_surface_rms", "value": r["omega_surface_mean"],
                     "error": "" if blank else r["err_omega"], "noise": "" if blank else r["noise_omega"]})
    for r in avg:
        for q in ("mu", "p", "nu"):
            rows.append({**base(r), "quantity": q, "value": r[q], "stderr": r[q + "_stderr"], "error": r["rel_se_" + q]})
    return rows


EVR_FIELDS = ["cell", "quantity", "axis", "value", "cpu_seconds", "measured_error", "stated_error", "replicas"]


def error_vs_runtime_rows(coll, shear, avg):
    """error_vs_runtime.csv: measured_error against the closed form (a) or the finest run (b),
    stated_error the run's own relative standard error (NAME_stderr / |NAME|)."""
    rows = []
    for r in coll:
        for q, err in (("restitution", "err_e"), ("contact_time", "err_tc")):
            rows.append({"cell": f"verify_collision_e{r['e']:g}", "quantity": q, "axis": "dt_fraction",
                         "value": r["dt_fraction"], "cpu_seconds": r["cpu_s"], "measured_error": r[err]})
    for r in shear:
        for q in ("mu", "p", "nu", "omega"):
            stated = r["omega_stderr_rms"] if q == "omega" else r[q + "_stderr"] / abs(r[q])
            rows.append({"cell": "demo", "quantity": "omega_surface_rms" if q == "omega" else q, "axis": "dt_fraction",
                         "value": r["dt_fraction"], "cpu_seconds": r["cpu_s"], "stated_error": stated,
                         "measured_error": "" if r["reference"] else r["err_" + q]})
    for r in avg:
        for q in ("mu", "p", "nu"):
            rows.append({"cell": "demo", "quantity": q, "axis": "window_degrees", "value": r["window_degrees"],
                         "cpu_seconds": r["cpu_s"], "stated_error": r["rel_se_" + q]})
    return [{"measured_error": "", "stated_error": "", "replicas": 1, **row} for row in rows]


def write_table(path, keys, rows):
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        for row in rows:
            w.writerow({k: row.get(k, "") for k in keys})


ORDER_KEYS = ["study", "quantity", "order_dt", "slope_window", "slope_wall", "slope_cpu", "cpu_vs_steps", "points", "note"]


# --------------------------------------------------------------------------- plots

CPU_LABEL = "CPU seconds of the stepping"


def plot_collision_column(ax_time, ax_dt, coll, q, title):
    for e in sorted({r["e"] for r in coll}):
        rs = [r for r in coll if r["e"] == e and r[q] > 1e-14]
        if not rs:
            continue
        ax_time.loglog([r["cpu_s"] for r in rs], [r[q] for r in rs], "o-", label=f"e = {e:g}")
        ax_dt.loglog([r["dt_s"] / r["t_c_s"] for r in rs], [r[q] for r in rs], "o-", label=f"e = {e:g}")
        for r in rs:
            ax_time.annotate(f"/{r['dt_fraction']}", (r["cpu_s"], r[q]), fontsize=7, textcoords="offset points",
                             xytext=(3, 3))
    ax_time.set(title=title, xlabel=f"{CPU_LABEL} of {ARRAY_SIDE ** 3} such collisions", ylabel="relative error")
    ax_dt.set(xlabel="dt / t_c", ylabel="relative error")
    fine = max(c["dt_fraction"] for c in coll)
    x = np.array([1.0 / fine, 1.0 / min(c["dt_fraction"] for c in coll)])
    at_fine = [r[q] for r in coll if r["dt_fraction"] == fine and r[q] > 1e-14]
    y0 = float(np.exp(np.mean(np.log(at_fine)))) if at_fine else 1e-6
    for p, ls in ((1, ":"), (2, "--")):
        ax_dt.loglog(x, y0 * (x / x[0]) ** p, "k" + ls, lw=0.8, label=f"order {p}")
    for ax in (ax_time, ax_dt):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)


def plot_collision(path, coll):
    fig, axes = plt.subplots(2, 2, figsize=(10, 8))
    for col, (q, title) in enumerate((("err_e", "restitution error |e_meas/e - 1|"),
                                       ("err_tc", "contact-time error |t_c,meas/t_c - 1|"))):
        plot_collision_column(axes[0, col], axes[1, col], coll, q, title)
    fig.suptitle("(a) head-on collision: error against the closed forms of SPEC 2")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_shear(path, shear):
    rs = [r for r in shear if not r["reference"]]
    fig, axes = plt.subplots(1, 2, figsize=(12, 5))
    for ax, xkey, xlabel in ((axes[0], "cpu_s", f"{CPU_LABEL} (shear phase)"), (axes[1], "dt_s", "dt (s)")):
        for q, label, c in (("mu", "band-centre mu", "C0"), ("p", "band-centre p", "C1"),
                            ("nu", "band-centre nu", "C2"), ("omega", "surface omega/Omega (rms)", "C3")):
            ax.loglog([r[xkey] for r in rs], [max(r["err_" + q], 1e-12) for r in rs], "o-", color=c, label=label)
            ax.loglog([r[xkey] for r in rs], [r["noise_" + q] for r in rs], ":", color=c, lw=1)
        for r in rs:
            ax.annotate(f"t_c/{r['dt_fraction']}", (r[xkey], r["err_mu"]), fontsize=7,
                        textcoords="offset points", xytext=(3, 3))
        ax.set(xlabel=xlabel, ylabel="error against the finest run")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"(b) split-bottom shear (demo cell): error against the finest run (t_c/{shear[-1]['dt_fraction']}); "
                 "dotted: noise (combined standard error)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_averaging(path, avg):
    fig, axes = plt.subplots(1, 2, figsize=(12, 5))
    for ax, xkey, xlabel in ((axes[0], "cpu_s", f"{CPU_LABEL} (shear phase)"),
                             (axes[1], "window_degrees", "averaging window (degrees of rotation)")):
        for q, c in (("mu", "C0"), ("p", "C1"), ("nu", "C2")):
            ax.loglog([r[xkey] for r in avg], [r["rel_se_" + q] for r in avg], "o-", color=c,
                      label=f"band-centre {q}")
        for r in avg:
            ax.annotate(f"{r['window_degrees']:g} deg", (r[xkey], r["rel_se_mu"]), fontsize=7,
                        textcoords="offset points", xytext=(3, 3))
        ax.set(xlabel=xlabel, ylabel="relative standard error")
        ax.grid(True, which="both", alpha=0.3)
    w = np.array([min(r["window_degrees"] for r in avg), max(r["window_degrees"] for r in avg)])
    y0 = avg[0]["rel_se_mu"] if avg[0]["rel_se_mu"] > 0 else 1e-2
    axes[1].loglog(w, y0 * (w / w[0]) ** -0.5, "k--", lw=0.8, label="window^-1/2")
    for ax in axes:
        ax.legend(fontsize=8)
    fig.suptitle("(c) demo cell, dt = t_c/50: standard error of the band-centre fields against CPU time")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# --------------------------------------------------------------------------- main

def parse_args():
    ap = argparse.ArgumentParser(prog="tools/work_precision",
                                 description="Work-precision study: error against CPU time (issues 7, 26).")
    ap.add_argument("--short", action="store_true", help="fewer dt values and shorter runs (about a minute)")
    ap.add_argument("--out", help="output directory (default out/work_precision[_short])")
    ap.add_argument("--bin", default=paths.sbdem_bin())
    ap.add_argument("--mpirun", default=paths.mpirun_bin())
    ap.add_argument("--ranks", type=int, default=2, help="ranks of the shear runs (default 2)")
    ap.add_argument("--reuse", action="store_true", help="skip runs already done with the same command")
    ap.add_argument("--analyse-only", action="store_true", help="only analyse the runs already in DIR/runs")
    args = ap.parse_args()
    args.out = args.out or os.path.join("out", "work_precision" + ("_short" if args.short else ""))
    if not args.analyse_only and not os.access(args.bin, os.X_OK):
        ap.exit(2, f"tools/work_precision: no sbdem executable at {args.bin} (build it, or give --bin / SBDEM_BIN)\n")
    if args.ranks < 1:
        ap.exit(2, "tools/work_precision: --ranks must be >= 1\n")
    args.bin, args.mpirun = os.path.abspath(args.bin), os.path.abspath(args.mpirun)
    return args


def run_studies(runner, cfg, ranks):
    res = {}
    print("(a) collision")
    res["coll"] = study_collision(runner, cfg)
    print("(b) split-bottom shear: prepared packing (settled by the scene's criterion)")
    packing, res["settle"] = prepare_packing(runner, ranks)
    res["shear"], res["sel_b"] = study_shear(runner, cfg, packing, ranks)
    print("(c) averaging length")
    res["avg"], res["sel_c"] = study_averaging(runner, cfg, packing, ranks)
    res["ords"] = orders(res["coll"], res["shear"], res["avg"])
    return res


def write_outputs(out, mode, res, total_wall):
    coll, shear, avg = res["coll"], res["shear"], res["avg"]
    write_markdown(os.path.join(out, "work_precision.md"), mode, res, total_wall)
    write_table(os.path.join(out, "work_precision.csv"), CSV_FIELDS, csv_rows(coll, shear, avg))
    write_table(os.path.join(out, "error_vs_runtime.csv"), EVR_FIELDS, error_vs_runtime_rows(coll, shear, avg))
    write_table(os.path.join(out, "orders.csv"), ORDER_KEYS, res["ords"])
    plot_collision(os.path.join(out, "collision.png"), coll)
    plot_shear(os.path.join(out, "shear.png"), shear)
    plot_averaging(os.path.join(out, "averaging.png"), avg)


def print_orders(ords):
    print("measured convergence orders:")
    for o in ords:
        main_fig = o.get("order_dt") if o["study"] != "averaging" else o.get("slope_window")
        what = "order in dt" if o["study"] != "averaging" else "slope vs window"
        print(f"  {o['study']:<9} {o['quantity']:<34} {what} {f3(main_fig, '.2f'):>6}   "
              f"vs CPU {f3(o.get('slope_cpu'), '.2f'):>6}   CPU vs steps {f3(o.get('cpu_vs_steps'), '.2f'):>5}   "
              f"({o['note']})")


def main():
    args = parse_args()
    mode = "short" if args.short else "full"
    os.makedirs(args.out, exist_ok=True)
    runner = Runner(args)
    t0 = time.monotonic()
    print(f"tools/work_precision ({mode}): outputs in {args.out}")
    res = run_studies(runner, CONFIG[mode], args.ranks)
    write_outputs(args.out, mode, res, runner.total_wall)
    print()
    print(open(os.path.join(args.out, "work_precision.md")).read())
    print_orders(res["ords"])
    print(f"\ntools/work_precision: done in {time.monotonic() - t0:.0f} s; {args.out}/work_precision.md, "
          f"work_precision.csv, error_vs_runtime.csv, orders.csv, collision.png, shear.png, averaging.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
