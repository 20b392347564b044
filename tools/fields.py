#!/usr/bin/python3
"""Maps of the toroidal averages of a run, from fields.h5.

Usage: tools/fields.py RUN_DIR [--out PNG]

Reads RUN_DIR/fields.h5 (SPEC section 7) and writes RUN_DIR/fields.png (or PNG): maps over
(r, z) of the angular velocity, the shear rate gammadot, the pressure p, the friction
mu = tau/p and the volume fraction nu, drawn on the bin edges, with invalid bins (valid = 0)
left blank. Prints the values at the band centre: at mid-height of the filled region, the
valid bin of largest gammadot (r, z, mu, p, gammadot, I, with standard errors).
Exit status: 0 on success, 1 when the file is missing or not a fields file.
"""
import argparse
import os
import sys

import numpy as np

try:
    import h5py
    import matplotlib
except ImportError as err:  # pragma: no cover - depends on the machine
    sys.exit(f"tools/fields.py: needs numpy, h5py and matplotlib ({err}); run it with /usr/bin/python3")

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

# (field, colour-bar label, title)
MAPS = [
    ("angular_velocity", "rad/s", "angular velocity v_theta / r"),
    ("gammadot", "1/s", "shear rate gammadot"),
    ("p", "Pa", "pressure p"),
    ("mu", "1", "friction mu = tau / p"),
    ("nu", "1", "volume fraction nu"),
]


def fail(message):
    print(f"tools/fields.py: {message}", file=sys.stderr)
    sys.exit(1)


def load(path):
    """Grid edges and centres (m), the needed fields, the valid mask and the root attributes."""
    needed = [m[0] for m in MAPS] + ["I"]
    try:
        with h5py.File(path, "r") as f:
            grid = {k: f["grid"][k][()] for k in ("r", "z", "r_edges", "z_edges")}
            fields = {}
            for name in needed:
                fields[name] = f["fields"][name][()]
                if name + "_stderr" in f["fields"]:
                    fields[name + "_stderr"] = f["fields"][name + "_stderr"][()]
            valid = f["fields"]["valid"][()].astype(bool)
            attrs = {k: f.attrs[k] for k in f.attrs}
    except OSError as err:
        fail(f"{path}: cannot read it as HDF5 ({err})")
    except KeyError as err:
        fail(f"{path}: not a fields file, {err} is missing")
    nr, nz = len(grid["r"]), len(grid["z"])
    if valid.shape != (nr, nz):
        fail(f"{path}: /fields/valid has shape {valid.shape}, the grid is ({nr}, {nz})")
    return grid, fields, valid, attrs


def draw(grid, fields, valid, attrs, out_png):
    r_mm, z_mm = 1e3 * grid["r_edges"], 1e3 * grid["z_edges"]
    span = (z_mm[-1] - z_mm[0]) / max(r_mm[-1] - r_mm[0], 1e-12)
    panel_w = 6.0
    panel_h = float(np.clip(panel_w * span, 1.8, 6.0)) + 0.8
    fig, axes = plt.subplots(3, 2, figsize=(2 * panel_w, 3 * panel_h), constrained_layout=True)
    axes = axes.ravel()
    for ax, (name, unit, title) in zip(axes, MAPS):
        data = np.ma.masked_where(~valid, fields[name])
        mesh = ax.pcolormesh(r_mm, z_mm, data.T, shading="flat", cmap="viridis")
        fig.colorbar(mesh, ax=ax, label=f"{name} [{unit}]")
        ax.set_title(f"{title} [{unit}]", fontsize=10)
        ax.set_xlabel("r [mm]")
        ax.set_ylabel("z [mm]")
    for ax in axes[len(MAPS):]:
        ax.axis("off")
    samples = attrs.get("n_samples", "?")
    t0, t1 = attrs.get("window_start_s"), attrs.get("window_end_s")
    window = f", window {t0:.4g} s to {t1:.4g} s" if t0 is not None and t1 is not None else ""
    fig.suptitle(f"toroidal averages: {samples} samples{window} (blank: invalid bins)", fontsize=11)
    fig.savefig(out_png, dpi=110)
    plt.close(fig)


def band_centre(grid, fields, valid):
    """(i, k) of the largest gammadot among the valid bins of the mid-height row, or None."""
    rows = np.nonzero(valid.any(axis=0))[0]
    if rows.size == 0:
        return None
    top = grid["z_edges"][rows.max() + 1]
    k = int(np.argmin(np.abs(grid["z"] - 0.5 * top)))
    candidates = np.nonzero(valid[:, k])[0]
    if candidates.size == 0:
        return None
    i = int(candidates[np.argmax(fields["gammadot"][candidates, k])])
    return i, k


def report(grid, fields, valid):
    where = band_centre(grid, fields, valid)
    if where is None:
        print("tools/fields.py: no valid bins at mid-height; no band centre to report", file=sys.stderr)
        return
    i, k = where
    print(f"band centre at mid-height: r = {1e3 * grid['r'][i]:.2f} mm, z = {1e3 * grid['z'][k]:.2f} mm "
          f"(bin {i}, {k})")
    for name, unit in (("mu", "1"), ("p", "Pa"), ("gammadot", "1/s"), ("I", "1")):
        value = fields[name][i, k]
        err = fields.get(name + "_stderr")
        err_text = f" +- {err[i, k]:.3g}" if err is not None else ""
        print(f"  {name:9s} = {value:.6g}{err_text} {unit}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", help="run output directory holding fields.h5 (or the file itself)")
    parser.add_argument("--out", help="picture to write (default RUN_DIR/fields.png)")
    args = parser.parse_args()
    if os.path.isdir(args.run_dir):
        path, run_dir = os.path.join(args.run_dir, "fields.h5"), args.run_dir
    else:
        path, run_dir = args.run_dir, os.path.dirname(args.run_dir) or "."
    if not os.path.isfile(path):
        fail(f"{path} does not exist (was the scene run with an [averaging] section?)")
    grid, fields, valid, attrs = load(path)
    out_png = args.out or os.path.join(run_dir, "fields.png")
    draw(grid, fields, valid, attrs, out_png)
    print(f"tools/fields.py: wrote {out_png} ({valid.sum()} of {valid.size} bins valid)")
    report(grid, fields, valid)


if __name__ == "__main__":
    main()
