#!/usr/bin/python3
"""Do the stated standard errors of fields.h5 cover the spread of independent seeds?

    tools/seed_coverage.py RUN_DIR... [--fields p,mu,nu] [--min-strain 1] [--json OUT]
                           [--hydrostatic] [--min-stated 3] [--error stderr]

Each RUN_DIR is one run of the same scene with another [scene] seed (another packing). For
every bin valid in all runs and every field, the cases (seed, bin) split into those whose
NAME_stderr is stated (finite and > 0) and those flagged (NaN: the blocking found no plateau,
or the window holds fewer than 32 independent samples; see fields.h5's 'errors' attribute).
Among the stated ones:

  * per bin with at least --min-stated stated seeds: the variance of those seeds' values over
    their mean stated variance ("var ratio": 1 if the errors are right; the median and mean
    over the bins are printed), and z = (x_s - mean_others) / sqrt(e_s^2 + sum e_t^2 /
    (m-1)^2) over those m seeds (|z| <= 1 in 68.3 % of the cases if the errors are right:
    "coverage");
  * per stated case, against all the other seeds whether stated or not:
    z' = (x_s - mean_others) / sqrt(e_s^2 + var_others / (N-1)), the others' mean judged by
    their own spread; "case var ratio" is the mean of z'^2 (1 if right).

Bins are split by the strain the band centre sees over the averaging window (gammadot x
window length): a time average can only see the fluctuations of a flowing bin; in static
bins the packing-to-packing (quenched) disorder is beyond any time error, which the static
figures show. "stated" is the fraction of the group's cases with a stated error, "all-stated
bins" the bins whose error is stated in every seed.

--error picks the error judged: NAME_stderr (the default: the stated error), or since issue 26's
sub-sectors NAME_stderr_time (blocking of the time series alone) or NAME_stderr_space (the
jackknife over the wedge's azimuthal sub-sectors alone), so one set of runs compares them.

--hydrostatic also reports p with each seed's own bed height taken out: seeds of the same
particle count settle to slightly different heights (quenched), and the weight above a bin
changes p by rho g dH (rho the bin's mass density, H the height of the free surface over the
bin's own column from below_surface_fraction, dH its difference from the seeds' mean), which
no time error can cover. It prints the bed heights' spread and, per group, the median
correlation over the bins of p with the column's height.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from sbdem_tools.fields import Run  # noqa: E402


def nearest(ref, other):
    """Index into other of the bin centre nearest each of ref, and whether it is within half a bin."""
    idx = np.abs(other[None, :] - ref[:, None]).argmin(axis=1)
    half = 0.5 * float(np.min(np.diff(ref))) if len(ref) > 1 else np.inf
    return idx, np.abs(other[idx] - ref) <= half * (1 + 1e-9)


def load(run: Path, grid=None):
    """The fields of a run on the grid (r, z) of the first run: seeds settle to slightly
    different bed heights, so their grids can differ by a row; each bin is matched to the
    nearest centre within half a bin (else it is invalid)."""
    fr = Run(run)
    if not fr.ok:
        sys.exit(f"tools/seed_coverage.py: {run}: {fr.error}")
    fields = {k: np.asarray(v, dtype=float) for k, v in fr.fields.items() if v.ndim >= 2}
    valid = fr.valid
    if grid is not None:
        (ir, okr), (iz, okz) = nearest(grid[0], fr.r), nearest(grid[1], fr.z)
        fields = {k: v[ir][:, iz] for k, v in fields.items()}
        valid = valid[ir][:, iz] & okr[:, None] & okz[None, :]
    window = float(fr.attrs["window_end_s"]) - float(fr.attrs["window_start_s"])
    samples = int(fr.attrs["n_samples"])
    if "below_surface_fraction" in fr.fields:  # the free surface's height over each column
        column = (np.nan_to_num(np.asarray(fr.fields["below_surface_fraction"], dtype=float))
                  * np.diff(fr.z_edges)[None, :]).sum(axis=1)
        if grid is not None:
            column = column[ir]
        fields["_column_height"] = column
        fields["_bed_height"] = float(column[1:-1].mean())  # over the inner columns
    try:
        g = json.loads((run / "run.json").read_text())["parameters"].get("g_m_s2", 9.81)
    except (OSError, KeyError, ValueError):
        g = 9.81
    fields["_g"] = float(g)
    return fields, valid, window, samples, (fr.r, fr.z)


def hydrostatic_p(loaded, error="stderr"):
    """p of each seed with rho g (H_s - mean H) taken out (H: the free surface over the bin's
    column in seed s). Returns the seeds' bed heights and the column heights (S, nr)."""
    H = np.array([f["_bed_height"] for f, _, _, _ in loaded])
    cols = np.array([f["_column_height"] for f, _, _, _ in loaded])
    rho = np.nanmean([f["density"] for f, _, _, _ in loaded], axis=0)
    for (f, _, _, _), col in zip(loaded, cols):
        dH = (col - cols.mean(axis=0))[:, None]
        f["p_hydrostatic"] = f["p"] - rho * f["_g"] * dH
        f["p_hydrostatic_" + error] = f["p_" + error]
    return H, cols


def stated_mask(e):
    return np.isfinite(e) & (e > 0)


def group_figures(xs, es, min_stated):
    """xs, es: (N seeds, bins) values and stated errors (NaN: flagged) of one group."""
    n, nb = xs.shape
    ok = stated_mask(es)
    zero = int(((es == 0) & np.isfinite(xs)).sum())
    ratios, zs = [], []
    for b in range(nb):
        idx = np.where(ok[:, b])[0]
        if idx.size < min_stated:
            continue
        x, e = xs[idx, b], es[idx, b]
        ratios.append(x.var(ddof=1) / (e ** 2).mean())
        m = idx.size
        for s in range(m):
            o = np.arange(m) != s
            var = e[s] ** 2 + (e[o] ** 2).sum() / (m - 1) ** 2
            zs.append(abs(x[s] - x[o].mean()) / math.sqrt(var))
    case_z2 = []
    for b in range(nb):
        for s in np.where(ok[:, b])[0]:
            o = np.arange(n) != s
            var = es[s, b] ** 2 + xs[o, b].var(ddof=1) / (n - 1)
            case_z2.append((xs[s, b] - xs[o, b].mean()) ** 2 / var)
    ratios, zs, case_z2 = np.array(ratios), np.array(zs), np.array(case_z2)
    nan = math.nan
    return {"bins": int(nb), "cases": int(n * nb), "stated_fraction": float(ok.mean()),
            "all_stated_bins": int(ok.all(axis=0).sum()),
            "bins_in_ratio": int(ratios.size),
            "coverage": float((zs <= 1.0).mean()) if zs.size else nan,
            "variance_ratio_median": float(np.median(ratios)) if ratios.size else nan,
            "variance_ratio_mean": float(ratios.mean()) if ratios.size else nan,
            "case_variance_ratio": float(case_z2.mean()) if case_z2.size else nan,
            "case_coverage": float((case_z2 <= 1.0).mean()) if case_z2.size else nan,
            "stated_cases": int(ok.sum()), "zero_errors": zero}


def coverage(runs, names, min_strain, hydrostatic=False, min_stated=3, error="stderr"):
    first = load(runs[0])
    loaded = [first[:4]] + [load(r, first[4])[:4] for r in runs[1:]]
    heights = columns = None
    if hydrostatic and all("_bed_height" in f for f, _, _, _ in loaded):
        heights, columns = hydrostatic_p(loaded, error)
        names = list(names) + ["p_hydrostatic"]
    valid = np.logical_and.reduce([v for _, v, _, _ in loaded])
    window = np.mean([w for _, _, w, _ in loaded])
    gammadot = np.nanmean([f["gammadot"] for f, _, _, _ in loaded], axis=0)
    strain = np.nan_to_num(gammadot) * window
    groups = {"flowing": valid & (strain > min_strain), "static": valid & (strain <= min_strain)}
    out = {"runs": [str(r) for r in runs], "window_s": window,
           "samples": [s for _, _, _, s in loaded], "min_strain": min_strain,
           "min_stated": min_stated, "error": error, "fields": {},
           "bed_heights_m": heights.tolist() if heights is not None else None,
           "rule": "stated = NAME_stderr finite and > 0 (NaN: flagged by the blocking); var ratio per bin "
                   f"over the seeds with a stated error (at least {min_stated}); case var ratio = mean "
                   "z'^2 of every stated case against the other seeds' mean and spread"}
    if heights is not None:
        p = np.array([f["p"] for f, _, _, _ in loaded])
        corr = {}
        for label, mask in groups.items():
            cs = [np.corrcoef(columns[:, i], p[:, i, k])[0, 1] for i, k in zip(*np.where(mask))]
            corr[label] = float(np.nanmedian(cs)) if cs else math.nan
        out["bed_height_spread_m"] = float(heights.std(ddof=1))
        out["p_column_height_correlation_median"] = corr
    for name in names:
        x = np.array([f[name] for f, _, _, _ in loaded])
        e = np.array([f[name + "_" + error] for f, _, _, _ in loaded])
        out["fields"][name] = {label: (group_figures(x[:, mask], e[:, mask], min_stated) if mask.any()
                                       else {"bins": 0})
                               for label, mask in groups.items()}
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--fields", default="p,mu,nu,angular_velocity")
    ap.add_argument("--min-strain", type=float, default=1.0)
    ap.add_argument("--min-stated", type=int, default=3,
                    help="seeds with a stated error a bin needs to enter the var ratio (default 3)")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--error", default="stderr", choices=["stderr", "stderr_time", "stderr_space"],
                    help="the error judged: NAME_stderr (default), NAME_stderr_time or NAME_stderr_space")
    ap.add_argument("--hydrostatic", action="store_true",
                    help="also p with each seed's own bed height taken out (rho g dH)")
    a = ap.parse_args(argv)
    if len(a.runs) < 3:
        print("seed_coverage: need at least 3 runs", file=sys.stderr)
        return 2
    res = coverage(a.runs, a.fields.split(","), a.min_strain, a.hydrostatic, max(3, a.min_stated),
                   a.error)
    print(f"{len(a.runs)} seeds, window {res['window_s']:.3f} s, samples {res['samples']}, "
          f"error NAME_{a.error}")
    if res["bed_heights_m"]:
        h = np.array(res["bed_heights_m"]) * 1e3
        c = res["p_column_height_correlation_median"]
        print(f"bed heights {h.mean():.3f} +- {h.std(ddof=1):.3f} mm over the seeds; correlation of p with "
              f"its column's height over the seeds (median over bins): flowing {c['flowing']:.2f}, "
              f"static {c['static']:.2f}")
    print(f"{'field':18s} {'bins':>12s} {'stated':>7s} {'all':>4s} {'used':>4s} {'coverage':>9s} "
          f"{'var ratio (median, mean)':>25s} {'case ratio':>11s}")
    for name, groups in res["fields"].items():
        for label, g in groups.items():
            if g["bins"] == 0:
                print(f"{name:18s} {label:>7s} {0:4d}")
                continue
            print(f"{name:18s} {label:>7s} {g['bins']:4d} {g['stated_fraction']:7.2f} {g['all_stated_bins']:4d} "
                  f"{g['bins_in_ratio']:4d} {g['coverage']:9.3f} {g['variance_ratio_median']:12.2f} "
                  f"{g['variance_ratio_mean']:12.2f} {g['case_variance_ratio']:11.2f}"
                  + (f"  ({g['zero_errors']} zero errors)" if g["zero_errors"] else ""))
    if a.json:
        a.json.write_text(json.dumps(res, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
