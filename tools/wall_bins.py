#!/usr/bin/python3
"""The bins of a split-bottom run's fields at the glued walls, the bottom and the free surface.

    tools/wall_bins.py RUN_DIR [--all]

For each bin of the bottom row, the first and last radial columns and the rows around the free
surface (--all: every bin) prints its centre, nu, sigma_zz over the weight of the free
particles above its centre (g sum m over the free particles of its radial column whose centre
is higher, per unit area, from the last snapshot of particles.h5), its valid flag and, where
fields.h5 has them, its open and material fractions. A bin whose fields mean what their names
say has sigma_zz / weight near 1 (less at the cylinder walls, which carry part of the weight)
and nu near the bulk value; fields.h5 of sbdem 0.1 normalised by the whole bin and marked the
wall and surface bins valid, which this table makes visible.
"""
import argparse
import sys
from pathlib import Path

import h5py
import numpy as np

from sbdem_tools.fields import Run  # noqa: E402


def column_weight(run: Path, r_edges, z, wedge, g, density):
    with h5py.File(run / "particles.h5", "r") as f:
        p = f["particles/all"]
        x = np.array(p["position/value"][-1])
        rad = np.array(p["radius/value"][-1])
        species = np.array(p["species/value"][-1]) if "species" in p else None
    if species is None:  # older files: the motion flag is in the checkpoint, rows by id
        with h5py.File(run / "checkpoint.h5", "r") as c:
            species = np.zeros(len(x), int)
            species[np.array(c["particles/id"])] = np.array(c["particles/motion"])
    mass = density * 4.0 / 3.0 * np.pi * rad ** 3
    free = species == 0
    R = np.hypot(x[:, 0], x[:, 1])
    W = np.zeros((len(r_edges) - 1, len(z)))
    for i in range(len(r_edges) - 1):
        sel = free & (R >= r_edges[i]) & (R < r_edges[i + 1])
        area = 0.5 * wedge * (r_edges[i + 1] ** 2 - r_edges[i] ** 2)
        for k in range(len(z)):
            W[i, k] = g * mass[sel & (x[:, 2] > z[k])].sum() / area
    return W


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--all", action="store_true")
    ap.add_argument("--g", type=float, default=9.81, help="gravity of the run, m/s^2 (default 9.81)")
    a = ap.parse_args(argv)
    run = Run(a.run_dir)
    if not run.ok:
        sys.exit(f"tools/wall_bins.py: {a.run_dir}: {run.error}")
    F = {k: np.nan_to_num(np.asarray(v, dtype=float)) for k, v in run.fields.items() if v.ndim >= 2}
    r, z, r_edges = run.r, run.z, run.r_edges
    wedge = np.radians(float(run.attrs["sector_degrees"]))
    density = float(run.attrs["density_kg_m3"])
    samples = int(run.attrs["n_samples"])
    W = column_weight(a.run_dir, r_edges, z, wedge, a.g, density)
    valid = run.valid
    nr, nz = len(r), len(z)
    filled = [k for k in range(nz) if F["n_particles"][:, k].max() > 0 or valid[:, k].any()]
    top = max(filled) if filled else nz - 1
    szz = F["stress"][:, :, 2, 2] if F["stress"].ndim == 4 else F["stress"][:, :, 8]
    rows = []
    for i in range(nr):
        for k in range(nz):
            where = ("bottom" if k == 0 else "inner" if i == 0 else "outer" if i == nr - 1
                     else "surface" if k >= top - 1 else "interior")
            if k > top + 1 or (where == "interior" and not a.all):
                continue
            rows.append((where, i, k))
    print(f"{a.run_dir}: {samples} samples, {int(valid.sum())} valid bins of {nr * nz}")
    print(f"{'where':9s} {'i':>2s} {'k':>2s} {'r mm':>6s} {'z mm':>6s} {'nu':>6s} {'szz/W':>6s} "
          f"{'valid':>5s} {'open':>5s} {'mat':>5s} {'bulk':>5s}")
    for where, i, k in sorted(rows, key=lambda t: ("bottom inner outer surface interior".split().index(t[0]), t[1], t[2])):
        ratio = szz[i, k] / W[i, k] if W[i, k] > 0 and valid[i, k] else float("nan")
        frac = lambda n: F[n][i, k] if n in F else float("nan")  # noqa: E731
        print(f"{where:9s} {i:2d} {k:2d} {r[i]*1e3:6.1f} {z[k]*1e3:6.1f} {F['nu'][i, k]:6.3f} {ratio:6.2f} "
              f"{int(valid[i, k]):5d} {frac('open_fraction'):5.2f} {frac('material_fraction'):5.2f} "
              f"{frac('bulk_fraction'):5.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
