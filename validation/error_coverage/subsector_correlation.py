#!/usr/bin/python3
"""Are the averager's error sub-sectors independent enough for the jackknife over them?

    validation/error_coverage/subsector_correlation.py RUN_DIR... [--min-strain 1] [--json OUT]

Reads each run's checkpoint.h5 (the sub-sector sums, averaging_subsector_NAME, issue 26) and
fields.h5 (valid bins, gammadot, the window). Per flowing bin (gammadot x window > min-strain)
and sub-sector k: nu_k (solid volume), p_k (trace of the contact stress moment / 3) and mu_k
(deviator of the contact stress moment over its mean), each up to the normaliser the
sub-sectors share (the full wedge's material volume / K). Their deviations from the bin's
mean over the sub-sectors give the correlation of neighbouring sub-sectors (lag 1 around the
periodic wedge, and lag 2), pooled over bins and runs: 0 for independent sub-sectors (then
the jackknife's variance is right; rho1 > 0 makes it too small by about 1 + 2 rho1 over the
K - 1 neighbours' pairs, rho1 < 0 too large).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import h5py
import numpy as np


def deviator_norm(t):
    """sigma_dev of the symmetric part of (..., 3, 3) tensors, and their mean."""
    s = 0.5 * (t + np.swapaxes(t, -1, -2))
    m = np.trace(s, axis1=-2, axis2=-1) / 3.0
    ev = np.linalg.eigvalsh(s)
    d = np.sqrt(((ev[..., 0] - ev[..., 1]) ** 2 + (ev[..., 1] - ev[..., 2]) ** 2
                 + (ev[..., 2] - ev[..., 0]) ** 2) / 6.0)
    return d, m


def run_values(run: Path, min_strain: float):
    with h5py.File(run / "checkpoint.h5", "r") as c:
        x = c["extra"]
        k = int(x["averaging_error_subsectors"][0])
        nr, nz = int(x["averaging_nr"][0]), int(x["averaging_nz"][0])
        vol = x["averaging_subsector_volume"][:].reshape(k, nr, nz)
        con = x["averaging_subsector_contact"][:].reshape(k, nr, nz, 3, 3)
    with h5py.File(run / "fields.h5", "r") as f:
        g = f["fields"]
        valid = g["valid"][:].astype(bool)
        gd = np.nan_to_num(g["gammadot"][:])
        window = float(f.attrs["window_end_s"]) - float(f.attrs["window_start_s"])
    if valid.shape != (nr, nz):
        sys.exit(f"{run}: fields.h5 and checkpoint.h5 grids differ")
    flowing = valid & (gd * window > min_strain)
    tau, p = deviator_norm(con[:, flowing])
    return k, {"nu": vol[:, flowing], "p": p, "mu": tau / p}


def lag_correlation(values, lag):
    """Pooled correlation of the deviations of sub-sectors lag apart (periodic)."""
    num = den = 0.0
    for v in values:  # (K, bins)
        d = v - v.mean(axis=0, keepdims=True)
        num += float((d * np.roll(d, lag, axis=0)).sum())
        den += float((d * d).sum())
    return num / den if den > 0 else float("nan")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--min-strain", type=float, default=1.0)
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    per = [run_values(r, a.min_strain) for r in a.runs]
    ks = {k for k, _ in per}
    if len(ks) != 1:
        sys.exit(f"runs of different sub-sector counts: {sorted(ks)}")
    k = ks.pop()
    out = {"runs": [str(r) for r in a.runs], "subsectors": k, "min_strain": a.min_strain,
           "flowing_bins": [int(v["nu"].shape[1]) for _, v in per], "correlation": {}}
    # For K sub-sectors, independent deviations about their own mean correlate by -1/(K-1).
    out["independent_expectation"] = -1.0 / (k - 1)
    for name in ("mu", "nu", "p"):
        vals = [v[name] for _, v in per]
        out["correlation"][name] = {"lag1": lag_correlation(vals, 1), "lag2": lag_correlation(vals, 2)}
    print(f"{len(a.runs)} runs, K = {k}, flowing bins {out['flowing_bins']}; independent sub-sectors "
          f"give {out['independent_expectation']:.3f} at every lag")
    for name, c in out["correlation"].items():
        print(f"  {name:3s} lag 1 {c['lag1']:+.3f}  lag 2 {c['lag2']:+.3f}")
    if a.json:
        a.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
