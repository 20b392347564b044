#!/usr/bin/python3
"""Do the stated standard errors of fields.h5 cover the spread of independent seeds?

    tools/seed_coverage.py RUN_DIR... [--fields p,mu,nu] [--min-strain 1] [--json OUT]

Each RUN_DIR is one run of the same scene with another [scene] seed (another packing). For
every bin valid in all runs and every field, seed s is compared with the mean of the others:
z = (x_s - mean_others) / sqrt(e_s^2 + sum_{t != s} e_t^2 / (N-1)^2), with e the stated
NAME_stderr. If the errors are right, |z| <= 1 in 68.3 % of the cases and the seeds' variance
over the mean stated variance is 1. Bins are split by the strain the band centre sees over
the averaging window (gammadot x window length): a time average can only see the
fluctuations of a flowing bin; in static bins the packing-to-packing (quenched) disorder is
beyond any time error, which the static figures show.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import h5py
import numpy as np


def load(run: Path):
    with h5py.File(run / "fields.h5", "r") as f:
        fields = {k: np.array(v, dtype=float) for k, v in f["fields"].items() if k != "valid"}
        valid = np.array(f["fields/valid"]) != 0
        window = float(f.attrs["window_end_s"]) - float(f.attrs["window_start_s"])
        samples = int(f.attrs["n_samples"])
    return fields, valid, window, samples


def coverage(runs, names, min_strain):
    loaded = [load(r) for r in runs]
    n = len(loaded)
    valid = np.logical_and.reduce([v for _, v, _, _ in loaded])
    window = np.mean([w for _, _, w, _ in loaded])
    gammadot = np.mean([f["gammadot"] for f, _, _, _ in loaded], axis=0)
    strain = gammadot * window
    groups = {"flowing": valid & (strain > min_strain), "static": valid & (strain <= min_strain)}
    out = {"runs": [str(r) for r in runs], "window_s": window,
           "samples": [s for _, _, _, s in loaded], "min_strain": min_strain, "fields": {}}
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
    a = ap.parse_args(argv)
    if len(a.runs) < 3:
        print("seed_coverage: need at least 3 runs", file=sys.stderr)
        return 2
    res = coverage(a.runs, a.fields.split(","), a.min_strain)
    print(f"{len(a.runs)} seeds, window {res['window_s']:.3f} s, samples {res['samples']}")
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
