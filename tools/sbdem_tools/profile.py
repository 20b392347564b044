"""Angular-velocity profile at the free surface of a split-bottom run, from fields.h5.

Usage: tools/profile.py RUN_DIR

Reads the surface profile that the run averaged over every sample of its window
(fields.h5 /surface: the mass-weighted mean v_theta / r of the free particles whose centre
lies within 1.5 mean diameters of the free surface above them, glued particles left out,
in radial bins a quarter of the field grid's dr wide, with its blocking standard error),
writes RUN_DIR/profile.csv (r, omega/Omega, its standard error, layer mass),
RUN_DIR/profile.png and RUN_DIR/profile.json (the fit, the bed height, the split radius and
the prediction below), and fits omega/Omega = (1 + erf((r - R_c)/W))/2 weighted by the errors:
the band centre R_c and width W of the split-bottom shear band at the surface, with their
1-sigma errors (scaled up by sqrt(chi2_red) when the scatter exceeds the stated errors).
A fit with fewer than 4 surface bins inside the band (|r - R_c| <= W) or fewer than 4 degrees
of freedom is flagged: a warning on stderr, "NOT RELIABLE" on the plot and the line printed,
"fit_reliable": false with the reason in profile.json (fewer than 4 bins in all: refused).
Time averages over the whole window, not a few snapshots: the coherent rocking of the
static region (about 11 Hz in the demo) averages out instead of aliasing into the picture.

Against the split radius R_s: the bed height H is the mean over the radial columns of the
height below the time-averaged free surface (the sum over a column of below_surface_fraction
times dz), and Fenistein, van de Meent and van Hecke's scaling (PRL 92, 094301, 2004),
(R_s - R_c)/R_s = 1 - (1 - (H/R_s)^(5/2))^(2/5), gives the band centre that experiments
predict for that H; its W/d is to compare with their W growing as H^(2/3).
"""
import argparse
import json
import math
import os
import sys

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from scipy.optimize import curve_fit  # noqa: E402
from scipy.special import erf  # noqa: E402

from .fields import Run  # noqa: E402


def load(run_dir):
    with open(os.path.join(run_dir, "run.json")) as f:
        run = json.load(f)
    omega = run["parameters"]["omega_rad_s"]
    fields = Run(run_dir)
    if not fields.ok:
        raise ValueError(fields.error)
    if not fields.surface:
        raise KeyError("fields.h5 has no /surface profile (written by an older sbdem)")
    return run, omega, fields, int(fields.attrs["n_samples"])


def bed_height(fields):
    """Mean height below the time-averaged free surface over the radial columns [m]."""
    below = fields.fields.get("below_surface_fraction")
    if below is None:
        return math.nan
    dz = np.diff(fields.z_edges)
    per_column = np.nansum(np.nan_to_num(below) * dz[None, :], axis=1)
    return float(np.mean(per_column))


def fenistein_rc(h, r_split):
    """Band centre at the surface from the scaling of Fenistein, van de Meent and van Hecke."""
    if not (h > 0 and r_split > 0 and h < r_split):
        return math.nan
    return r_split * (1.0 - (h / r_split) ** 2.5) ** 0.4


def model(r, rc, width):
    return 0.5 * (1.0 + erf((r - rc) / width))


def fit_band(r, w, e):
    """Weighted erf fit; errors scaled by sqrt(chi2_red) when the scatter exceeds them. A bin whose
    error is flagged (NaN: the blocking found no plateau, or too few independent samples) weighs
    as the largest stated error of the profile; with none stated, every bin weighs the same."""
    stated = np.isfinite(e) & (e > 0)
    if not stated.any():  # the errors from the scatter alone
        p, cov = curve_fit(model, r, w, p0=[np.median(r), 0.005], maxfev=20000)
        return p, np.sqrt(np.diag(cov)), math.nan
    e = np.where(stated, e, e[stated].max())
    floor = max(1e-3, 0.1 * float(np.median(e[e > 0]))) if np.any(e > 0) else 1e-3
    sigma = np.maximum(e, floor)
    p, cov = curve_fit(model, r, w, p0=[np.median(r), 0.005], sigma=sigma, absolute_sigma=True,
                       maxfev=20000)
    chi2 = float(np.sum(((w - model(r, *p)) / sigma) ** 2) / max(1, len(r) - 2))
    err = np.sqrt(np.diag(cov)) * math.sqrt(max(1.0, chi2))
    return p, err, chi2


# A fit of the band is trusted only with MIN_BAND_BINS surface bins inside the band
# (|r - R_c| <= W, where omega/Omega goes from 0.08 to 0.92) and MIN_DOF degrees of freedom
# (bins - 2 parameters): fewer bins across the band than that cannot tell its width from the
# bin spacing, and a chi-square of two or three degrees of freedom cannot scale the errors.
MIN_BAND_BINS = 4
MIN_DOF = 4


def fit_quality(r, rc, width):
    """(reliable, band bins, degrees of freedom, warning or None) of an erf fit to bins r."""
    band = int(np.sum(np.abs(r - rc) <= abs(width)))
    dof = int(r.size) - 2
    why = []
    if band < MIN_BAND_BINS:
        why.append(f"only {band} surface bin(s) inside the band |r - R_c| <= W (at least {MIN_BAND_BINS} needed)")
    if dof < MIN_DOF:
        why.append(f"only {dof} degree(s) of freedom ({r.size} bins, 2 parameters; at least {MIN_DOF} needed)")
    if not why:
        return True, band, dof, None
    return False, band, dof, ("the band fit is not reliable: " + "; ".join(why)
                              + ": W and its error say little (finer surface bins or a wider band needed)")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run_dir")
    a = ap.parse_args()
    try:
        run, omega, fields, samples = load(a.run_dir)
        prof = fields.surface
    except (OSError, KeyError, ValueError) as e:
        sys.exit(f"profile.py: cannot read the surface profile of {a.run_dir}: {e}")
    if omega <= 0:
        sys.exit("profile.py: the run has no rotation (omega = 0)")
    d = 2.0 * run["parameters"]["radius_mean_m"]
    ok = prof["valid"] > 0
    r, w = prof["r"][ok], prof["angular_velocity"][ok] / omega
    e = prof["angular_velocity_stderr"][ok] / omega
    if r.size < 4:
        sys.exit(f"profile.py: only {r.size} surface bins with particles ({samples} samples)")
    (rc, width), (drc, dwidth), chi2 = fit_band(r, w, e)
    width = abs(width)  # the model is the same for -W
    reliable, band_bins, dof, warning = fit_quality(r, rc, width)
    if warning:
        print(f"profile.py: WARNING: {a.run_dir}: {warning}", file=sys.stderr)
    np.savetxt(os.path.join(a.run_dir, "profile.csv"), np.c_[r, w, e, prof["mass"][ok]], delimiter=",",
               header="r_m,omega_over_Omega,omega_over_Omega_stderr,layer_mass_kg", comments="")
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.errorbar(r * 1e3, w, yerr=e, fmt="o", ms=3, label=f"surface layer, {samples} samples")
    rr = np.linspace(r.min(), r.max(), 200)
    ax.plot(rr * 1e3, model(rr, rc, width), "-",
            label=f"erf fit: R_c = {rc*1e3:.1f} ± {drc*1e3:.1f} mm, W = {width*1e3:.1f} ± {dwidth*1e3:.1f} mm"
            + ("" if reliable else f"\nNOT RELIABLE: {band_bins} bins in the band, {dof} dof"))
    ax.set_xlabel("r [mm]")
    ax.set_ylabel(r"$\omega / \Omega$")
    ax.set_title("angular velocity at the free surface (time average)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(a.run_dir, "profile.png"), dpi=120)
    r_split = fields.scene_number("geometry", "r_split")
    h = bed_height(fields)
    rc_fvh = fenistein_rc(h, r_split)
    summary = {"R_c_m": rc, "R_c_stderr_m": drc, "W_m": width, "W_stderr_m": dwidth,
               "W_over_mean_diameter": width / d, "chi2_red": chi2, "samples": samples,
               "surface_bins": int(r.size), "band_bins": band_bins, "degrees_of_freedom": dof,
               "fit_reliable": reliable, "fit_warning": warning,
               "fit_rule": f"reliable with at least {MIN_BAND_BINS} surface bins within |r - R_c| <= W "
                           f"and at least {MIN_DOF} degrees of freedom",
               "bed_height_m": h, "r_split_m": r_split,
               "R_c_over_r_split": rc / r_split,
               "R_c_fenistein_m": rc_fvh,
               "fenistein_law": "(R_s - R_c)/R_s = 1 - (1 - (H/R_s)^(5/2))^(2/5), "
                                "Fenistein, van de Meent, van Hecke, PRL 92, 094301 (2004)"}
    with open(os.path.join(a.run_dir, "profile.json"), "w") as f:
        json.dump(summary, f, indent=2)
        f.write("\n")
    print(f"band centre R_c = {rc*1e3:.2f} +- {drc*1e3:.2f} mm, width W = {width*1e3:.2f} +- {dwidth*1e3:.2f} mm "
          f"({width/d:.1f} mean diameters); chi2_red {chi2:.2f}; {samples} samples; {band_bins} bins in the band"
          + ("" if reliable else " -- NOT RELIABLE (see the warning)"))
    print(f"split radius R_s = {r_split*1e3:.2f} mm, bed height H = {h*1e3:.2f} mm: "
          f"R_c/R_s = {rc/r_split:.4f}; Fenistein-van Hecke scaling R_c = {rc_fvh*1e3:.2f} mm "
          f"(measured - predicted = {(rc - rc_fvh)*1e3:+.2f} mm)")


if __name__ == "__main__":
    main()
