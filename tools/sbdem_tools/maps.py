"""Maps of the toroidal averages of a run, from fields.h5.

Usage: tools/fields.py RUN_DIR [--out PNG]

Reads RUN_DIR/fields.h5 (SPEC section 7) and writes RUN_DIR/fields.png (or PNG): maps over
(r, z) of the angular velocity, the shear rate gammadot, the pressure p, the friction
mu = tau/p and the volume fraction nu, drawn on the bin edges, with invalid bins (valid = 0)
left blank. Prints the values at the band centre that sbdem found (run.json beside the file,
errors.band_centre: the valid bin of largest gammadot at mid-height, defined once in
src/averaging/band_centre.cpp), with their standard errors. fields.h5 is read by
sbdem_tools.fields (the one reader of the Python tools).
Exit status: 0 on success, 1 when the file is missing or not a fields file.
"""
import argparse
import os
import sys
from pathlib import Path

import numpy as np

try:
    import matplotlib
    from .fields import Run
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
    """The run of fields file path (sbdem_tools.fields.Run), with the fields the maps need."""
    path = Path(path)
    run = Run(path.parent, fields_file=path.name)
    if not run.ok:
        fail(f"{path}: {run.error}")
    for name in [m[0] for m in MAPS] + ["I"]:
        if run.get(name) is None:
            fail(f"{path}: not a fields file, /fields/{name} is missing")
    return run


def draw(run, out_png):
    r_mm, z_mm = 1e3 * run.r_edges, 1e3 * run.z_edges
    span = (z_mm[-1] - z_mm[0]) / max(r_mm[-1] - r_mm[0], 1e-12)
    panel_w = 6.0
    panel_h = float(np.clip(panel_w * span, 1.8, 6.0)) + 0.8
    fig, axes = plt.subplots(3, 2, figsize=(2 * panel_w, 3 * panel_h), constrained_layout=True)
    axes = axes.ravel()
    for ax, (name, unit, title) in zip(axes, MAPS):
        data = np.ma.masked_where(~run.valid, run.get(name))
        mesh = ax.pcolormesh(r_mm, z_mm, data.T, shading="flat", cmap="viridis")
        fig.colorbar(mesh, ax=ax, label=f"{name} [{unit}]")
        ax.set_title(f"{title} [{unit}]", fontsize=10)
        ax.set_xlabel("r [mm]")
        ax.set_ylabel("z [mm]")
    for ax in axes[len(MAPS):]:
        ax.axis("off")
    samples = run.attrs.get("n_samples", "?")
    t0, t1 = run.attrs.get("window_start_s"), run.attrs.get("window_end_s")
    window = f", window {t0:.4g} s to {t1:.4g} s" if t0 is not None and t1 is not None else ""
    fig.suptitle(f"toroidal averages: {samples} samples{window} (blank: invalid bins)", fontsize=11)
    fig.savefig(out_png, dpi=110)
    plt.close(fig)


def report(run):
    where = run.band_centre()
    if where is None:
        print("tools/fields.py: run.json beside the file has no band centre of this grid",
              file=sys.stderr)
        return
    i, k = where
    print(f"band centre at mid-height: r = {1e3 * run.r[i]:.2f} mm, z = {1e3 * run.z[k]:.2f} mm "
          f"(bin {i}, {k})")
    for name, unit in (("mu", "1"), ("p", "Pa"), ("gammadot", "1/s"), ("I", "1")):
        value = run.get(name)[i, k]
        err = run.stderr(name)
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
    run = load(path)
    out_png = args.out or os.path.join(run_dir, "fields.png")
    draw(run, out_png)
    print(f"tools/fields.py: wrote {out_png} ({run.valid.sum()} of {run.valid.size} bins valid)")
    report(run)


if __name__ == "__main__":
    main()
