#!/usr/bin/python3
"""Do the stated standard errors of fields.h5 cover the spread of independent seeds?

    tools/seed_coverage.py RUN_DIR... [--fields p,mu,nu] [--min-strain 1] [--json OUT]
                           [--hydrostatic]

Each RUN_DIR is one run of the same scene with another [scene] seed (another packing). For
every bin valid in all runs and every field, seed s is compared with the mean of the others:
z = (x_s - mean_others) / sqrt(e_s^2 + sum_{t != s} e_t^2 / (N-1)^2), with e the stated
NAME_stderr. If the errors are right, |z| <= 1 in 68.3 % of the cases and the seeds' variance
over the mean stated variance is 1. Bins are split by the strain the band centre sees over
the averaging window (gammadot x window length): a time average can only see the
fluctuations of a flowing bin; in static bins the packing-to-packing (quenched) disorder is
beyond any time error, which the static figures show.

--hydrostatic also reports p with each seed's own bed height taken out: seeds of the same
particle count settle to slightly different heights (quenched), and the weight above a bin
changes p by rho g dH (rho the bin's mass density, H the mean height of the free surface over
the inner columns from below_surface_fraction), which no time error can cover.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sbdem_tools.fields import Run  # noqa: E402


def load(run: Path):
    fr = Run(run)
    if not fr.ok:
        sys.exit(f"tools/seed_coverage.py: {run}: {fr.error}")
    fields = {k: np.nan_to_num(np.asarray(v, dtype=float)) for k, v in fr.fields.items() if v.ndim >= 2}
    valid = fr.valid
    window = float(fr.attrs["window_end_s"]) - float(fr.attrs["window_start_s"])
    samples = int(fr.attrs["n_samples"])
    dz = float(np.diff(fr.z_edges)[0])
    if "below_surface_fraction" in fields:  # mean surface height over the inner columns
        fields["_bed_height"] = float((fields["below_surface_fraction"][1:-1] * dz).sum(axis=1).mean())
    try:
        g = json.loads((run / "run.json").read_text())["parameters"].get("g_m_s2", 9.81)
    except (OSError, KeyError, ValueError):
        g = 9.81
    fields["_g"] = float(g)
    return fields, valid, window, samples


def hydrostatic_p(loaded):
    """p of each seed with rho g (H_s - mean H) taken out (H: the seed's bed height)."""
    H = np.array([f["_bed_height"] for f, _, _, _ in loaded])
    rho = np.mean([f["density"] for f, _, _, _ in loaded], axis=0)
    for (f, _, _, _), h in zip(loaded, H):
        f["p_hydrostatic"] = f["p"] - rho * f["_g"] * (h - H.mean())
        f["p_hydrostatic_stderr"] = f["p_stderr"]
    return H


def coverage(runs, names, min_strain, hydrostatic=False):
    loaded = [load(r) for r in runs]
    n = len(loaded)
    heights = None
    if hydrostatic and all("_bed_height" in f for f, _, _, _ in loaded):
        heights = hydrostatic_p(loaded)
        names = list(names) + ["p_hydrostatic"]
    valid = np.logical_and.reduce([v for _, v, _, _ in loaded])
    window = np.mean([w for _, _, w, _ in loaded])
    gammadot = np.mean([f["gammadot"] for f, _, _, _ in loaded], axis=0)
    strain = gammadot * window
    groups = {"flowing": valid & (strain > min_strain), "static": valid & (strain <= min_strain)}
    out = {"runs": [str(r) for r in runs], "window_s": window,
           "samples": [s for _, _, _, s in loaded], "min_strain": min_strain, "fields": {},
           "bed_heights_m": heights.tolist() if heights is not None else None}
    for name in names:
        x = np.array([f[name] for f, _, _, _ in loaded])
        e = np.array([f[name + "_stderr"] for f, _, _, _ in loaded])
        res = {}
        for label, mask in groups.items():
            if not mask.any():
                res[label] = {"bins": 0}
                continue
            xs, es = x[:, mask], e[:, mask]
            zs, zero_err = [], 0
            for s in range(n):
                others = [t for t in range(n) if t != s]
                mean_o = xs[others].mean(axis=0)
                var = es[s] ** 2 + (es[others] ** 2).sum(axis=0) / (n - 1) ** 2
                zero_err += int((es[s] == 0).sum())
                ok = var > 0
                zs.append(np.abs(xs[s][ok] - mean_o[ok]) / np.sqrt(var[ok]))
            z = np.concatenate(zs)
            spread = xs.var(axis=0, ddof=1)
            stated = (es ** 2).mean(axis=0)
            ratio = spread[stated > 0] / stated[stated > 0]
            res[label] = {"bins": int(mask.sum()), "cases": int(z.size),
                          "coverage": float((z <= 1.0).mean()) if z.size else math.nan,
                          "variance_ratio_median": float(np.median(ratio)) if ratio.size else math.nan,
                          "variance_ratio_mean": float(ratio.mean()) if ratio.size else math.nan,
                          "zero_errors": zero_err}
        out["fields"][name] = res
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--fields", default="p,mu,nu,angular_velocity")
    ap.add_argument("--min-strain", type=float, default=1.0)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--hydrostatic", action="store_true",
                    help="also p with each seed's own bed height taken out (rho g dH)")
    a = ap.parse_args(argv)
    if len(a.runs) < 3:
        print("seed_coverage: need at least 3 runs", file=sys.stderr)
        return 2
    res = coverage(a.runs, a.fields.split(","), a.min_strain, a.hydrostatic)
    print(f"{len(a.runs)} seeds, window {res['window_s']:.3f} s, samples {res['samples']}")
    if res["bed_heights_m"]:
        h = np.array(res["bed_heights_m"]) * 1e3
        print(f"bed heights {h.mean():.3f} +- {h.std(ddof=1):.3f} mm over the seeds")
    print(f"{'field':18s} {'bins':>12s} {'coverage':>9s} {'var ratio (median, mean)':>26s}")
    for name, groups in res["fields"].items():
        for label, g in groups.items():
            if g["bins"] == 0:
                print(f"{name:18s} {label:>7s} {0:4d}")
                continue
            print(f"{name:18s} {label:>7s} {g['bins']:4d} {g['coverage']:9.3f} "
                  f"{g['variance_ratio_median']:12.2f} {g['variance_ratio_mean']:12.2f}"
                  + (f"  ({g['zero_errors']} zero errors)" if g["zero_errors"] else ""))
    if a.json:
        a.json.write_text(json.dumps(res, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
