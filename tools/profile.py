#!/usr/bin/python3
"""Angular-velocity profile at the free surface of a split-bottom run, from particles.h5.

Usage: tools/profile.py RUN_DIR [--snapshots K] [--depth D_M]

Takes the last K snapshots (default: those after 30 degrees of rotation, at most 20), the
free particles within D_M (default 4 mean diameters) of the free surface, bins them by
radius, and writes RUN_DIR/profile.csv (r, omega/Omega, count) and RUN_DIR/profile.png. It
also fits omega/Omega = (1 + erf((r - R_c)/W))/2 and prints the band centre R_c and width W
(the error-function profile of split-bottom shear bands).
"""
import argparse
import json
import math
import os
import sys

import h5py
import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from scipy.optimize import curve_fit  # noqa: E402
from scipy.special import erf  # noqa: E402


def load(run_dir):
    with open(os.path.join(run_dir, "run.json")) as f:
        run = json.load(f)
    omega = run["parameters"]["omega_rad_s"]
    f = h5py.File(os.path.join(run_dir, "particles.h5"), "r")
    return run, omega, f["particles/all"]


def surface_profile(P, omega, t_shear_start, snapshots, depth, n_bins):
    times = P["position/time"][:]
    phi = np.degrees(omega * (times - t_shear_start))
    chosen = [k for k in range(len(times)) if phi[k] >= 30.0][-snapshots:]
    if not chosen:
        chosen = list(range(len(times)))[-min(snapshots, 3):]
    r_all, w_all = [], []
    for k in chosen:
        x = P["position/value"][k]
        v = P["velocity/value"][k]
        r = np.hypot(x[:, 0], x[:, 1])
        th = np.arctan2(x[:, 1], x[:, 0])
        v_theta = -np.sin(th) * v[:, 0] + np.cos(th) * v[:, 1]
        top = np.percentile(x[:, 2], 99)
        sel = (x[:, 2] > top - depth) & (x[:, 2] < top)
        r_all.append(r[sel])
        w_all.append(v_theta[sel] / r[sel] / omega)
    r, w = np.concatenate(r_all), np.concatenate(w_all)
    edges = np.linspace(r.min(), r.max(), n_bins + 1)
    idx = np.clip(np.digitize(r, edges) - 1, 0, n_bins - 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    mean = np.array([w[idx == b].mean() if np.any(idx == b) else np.nan for b in range(n_bins)])
    count = np.array([np.sum(idx == b) for b in range(n_bins)])
    return centres, mean, count, len(chosen)


def fit_band(r, w):
    ok = np.isfinite(w)
    model = lambda rr, rc, width: 0.5 * (1.0 + erf((rr - rc) / width))  # noqa: E731
    p, cov = curve_fit(model, r[ok], w[ok], p0=[np.median(r[ok]), 0.005], maxfev=20000)
    return p, np.sqrt(np.diag(cov)), model


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run_dir")
    ap.add_argument("--snapshots", type=int, default=20)
    ap.add_argument("--depth", type=float, default=None)
    ap.add_argument("--bins", type=int, default=20)
    a = ap.parse_args()
    try:
        run, omega, P = load(a.run_dir)
    except (OSError, KeyError) as e:
        sys.exit(f"profile.py: cannot read the run in {a.run_dir}: {e}")
    if omega <= 0:
        sys.exit("profile.py: the run has no rotation (omega = 0)")
    d = 2.0 * run["parameters"]["radius_mean_m"]
    depth = a.depth if a.depth else 4.0 * d
    settle = run.get("protocol", {}).get("settle", {})
    t0 = settle.get("simulated_s", 0.0)
    r, w, n, used = surface_profile(P, omega, t0, a.snapshots, depth, a.bins)
    (rc, width), (drc, dwidth), model = fit_band(r, w)
    np.savetxt(os.path.join(a.run_dir, "profile.csv"), np.c_[r, w, n], delimiter=",",
               header="r_m,omega_over_Omega,count", comments="")
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(r * 1e3, w, "o", label=f"surface layer, {used} snapshots")
    rr = np.linspace(r.min(), r.max(), 200)
    ax.plot(rr * 1e3, model(rr, rc, width), "-", label=f"erf fit: R_c = {rc*1e3:.1f} mm, W = {width*1e3:.1f} mm")
    ax.set_xlabel("r [mm]")
    ax.set_ylabel(r"$\omega / \Omega$")
    ax.set_title("angular velocity at the free surface")
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(a.run_dir, "profile.png"), dpi=120)
    print(f"band centre R_c = {rc*1e3:.2f} +- {drc*1e3:.2f} mm, width W = {width*1e3:.2f} +- {dwidth*1e3:.2f} mm "
          f"({width/d:.1f} mean diameters); snapshots used: {used}")


if __name__ == "__main__":
    main()
