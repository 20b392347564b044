#!/usr/bin/python3
"""The scaling behind `sbdem info`'s expected errors (issue 26, item 5).

    validation/error_coverage/scaling.py [--replicas RUN_DIR...]... [--single RUN_DIR...]
                                         [--json OUT]

Model: the 1-sigma error of the band centre's time average is
    relative error of mu (and p) = C / sqrt(W N),   error of nu = C_nu / sqrt(W N),
W the averaging window in degrees of rotation, N the particles per bin at the band centre as
`sbdem info` estimates it from the scene: fill_fraction x Theta x r_split x dr x dz / V_p
(Theta the wedge, dr the grid's radial bin size, dz the one asked for, V_p the mean particle
volume). A correlation time of a fixed strain (a fixed rotation angle in the band) gives the
W^-1/2; the variance of one sample of a bin's mu falls as 1/N. It holds while samples are
closer than the correlation time (about 1-3 degrees in the band).

Each --replicas group (independent seeds of one scene and window) gives C from the seeds'
spread of the band centre's mu, p and nu: the truth, quenched disorder included. Every
seed's values are read from fields.h5 at the group's most common band-centre bin
(errors.band_centre of run.json): the mid-height row follows the top of the valid region,
which differs between packings, and p changes by rho g dz from one row to the next. Each
--single run gives C from its own stated errors (errors.band_centre mu_stderr, ...; skipped
where null). Default singles: validation/paper_reference and
validation/paper_sweep/*. The fit is the geometric mean over the sources (one point each),
with the spread of ln C as its scatter.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import tomllib
from pathlib import Path

import h5py

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent


def particles_per_bin(scene):
    """N at the band centre as `sbdem info` estimates it (src/app/report.cpp)."""
    g, p, a = scene["geometry"], scene["particles"], scene["averaging"]
    ratio = p.get("radius_ratio", 2.0)
    a_min = 2.0 * p["radius_mean"] / (1.0 + ratio)
    a_max = ratio * a_min
    a3 = (a_max ** 4 - a_min ** 4) / (4.0 * (a_max - a_min)) if a_max > a_min else a_min ** 3
    v_p = 4.0 / 3.0 * math.pi * a3
    extent = g["r_outer"] - g["r_inner"]
    dr = extent / max(1, round(extent / a["dr"]))
    theta = math.radians(g["sector_degrees"])
    fill = scene.get("preparation", {}).get("fill_fraction", 0.6)
    return fill * theta * g["r_split"] * dr * a["dz"] / v_p


def window_degrees(run, scene):
    with h5py.File(run / "fields.h5", "r") as f:
        w = float(f.attrs["window_end_s"]) - float(f.attrs["window_start_s"])
        n = int(f.attrs["n_samples"])
    interval = w / (n - 1) if n > 1 else 0.0
    return (w + interval) * scene["geometry"]["rotation_hz"] * 360.0


def read(run):
    j = json.loads((run / "run.json").read_text())
    scene = tomllib.loads(j["scene_as_run"])
    return j["errors"]["band_centre"], scene


def bin_values(run, where):
    """mu, p, nu of a run's fields.h5 at the bin nearest (r, z), or None if that bin is invalid."""
    with h5py.File(run / "fields.h5", "r") as f:
        i = int(abs(f["grid/r"][()] - where[0]).argmin())
        k = int(abs(f["grid/z"][()] - where[1]).argmin())
        if not f["fields/valid"][i, k]:
            return None
        return {name: float(f["fields/" + name][i, k]) for name in ("mu", "p", "nu")}


def c_values(rel_mu, rel_p, abs_nu, w, n):
    k = math.sqrt(w * n)
    return {"mu": rel_mu * k if rel_mu is not None else None,
            "p": rel_p * k if rel_p is not None else None,
            "nu": abs_nu * k if abs_nu is not None else None}


def replica_source(runs):
    bands, scenes = zip(*(read(r) for r in runs))
    w = sum(window_degrees(r, s) for r, s in zip(runs, scenes)) / len(runs)
    n = particles_per_bin(scenes[0])

    # The band centre is the bin of largest shear rate in the mid-height row, and the row
    # follows the top of the valid region, which differs between packings (p changes by
    # rho g dz from one row to the next): every seed's values are taken at the group's most
    # common band-centre bin (the nearest bin centre of each seed's grid).
    where = [(round(b["r_m"], 5), round(b["z_m"], 4)) for b in bands if b.get("found")]
    common = max(set(where), key=where.count)
    values = [bin_values(r, common) for r in runs]

    def spread(key):
        x = [v[key] for v in values if v is not None]
        m = sum(x) / len(x)
        return math.sqrt(sum((v - m) ** 2 for v in x) / (len(x) - 1)), m

    (smu, mu), (sp, p), (snu, nu) = spread("mu"), spread("p"), spread("nu")
    return {"source": f"{len(runs)} seeds at the bin r {common[0]:.4g} m, z {common[1]:.3g} m: "
            + ", ".join(str(r) for r in runs), "kind": "replica spread",
            "window_degrees": w, "particles_per_bin": n, "mu": mu, "rel_error_mu": smu / mu,
            "p_Pa": p, "rel_error_p": sp / p, "nu": nu, "error_nu": snu,
            "C": c_values(smu / mu, sp / p, snu, w, n)}


def single_source(run):
    b, scene = read(run)
    w, n = window_degrees(run, scene), particles_per_bin(scene)

    def rel(e, v):
        return e / v if e is not None and v else None

    rmu, rp = rel(b.get("mu_stderr"), b.get("mu")), rel(b.get("p_stderr_Pa"), b.get("p_Pa"))
    return {"source": str(run), "kind": "stated error", "window_degrees": w, "particles_per_bin": n,
            "mu": b["mu"], "rel_error_mu": rmu, "p_Pa": b["p_Pa"], "rel_error_p": rp,
            "nu": b["nu"], "error_nu": b.get("nu_stderr"), "C": c_values(rmu, rp, b.get("nu_stderr"), w, n)}


def fit(sources, key):
    c = [s["C"][key] for s in sources if s["C"][key]]
    if not c:
        return None
    logs = [math.log(v) for v in c]
    m = sum(logs) / len(logs)
    sd = math.sqrt(sum((v - m) ** 2 for v in logs) / (len(logs) - 1)) if len(logs) > 1 else math.nan
    return {"C": math.exp(m), "scatter_factor": math.exp(sd), "min": min(c), "max": max(c), "points": len(c)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--replicas", nargs="+", type=Path, action="append", default=[],
                    help="one group of independent seeds (repeat for more groups)")
    ap.add_argument("--single", nargs="+", type=Path,
                    default=[ROOT / "validation/paper_reference"] + sorted(
                        d.parent for d in (ROOT / "validation/paper_sweep").glob("*/run.json")
                        if (d.parent / "fields.h5").exists()))
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    sources = [replica_source(g) for g in a.replicas] + [single_source(r) for r in a.single]
    out = {"model": "relative error of band-centre mu and p = C / sqrt(W N), error of nu = C_nu / sqrt(W N); "
                    "W window in degrees, N particles per bin from the scene (fill_fraction Theta r_split dr dz / V_p)",
           "sources": sources, "fit": {k: fit(sources, k) for k in ("mu", "p", "nu")}}
    for s in sources:
        c = s["C"]
        f = lambda v: f"{v:.3f}" if v else "  n/a"  # noqa: E731
        print(f"{s['kind']:14s} W {s['window_degrees']:6.1f} deg N {s['particles_per_bin']:6.1f}  "
              f"C_mu {f(c['mu'])} C_p {f(c['p'])} C_nu {f(c['nu'])}  {s['source'][:70]}")
    for k, v in out["fit"].items():
        if v:
            print(f"fit C_{k} = {v['C']:.3f} (scatter x{v['scatter_factor']:.2f}, {v['min']:.3f}-{v['max']:.3f}, "
                  f"{v['points']} sources)")
    if a.json:
        a.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
