#!/usr/bin/python3
"""particles.h5 of a run for H5MD readers (issue 17).

Usage: check_particles_h5.py RUN_DIR [REFERENCE_RUN_DIR]

h5py (always): H5MD 1.1 with /h5md/modules/units (1.0, SI); unit attributes readable as str
(variable length); position, velocity, angular_velocity and species (0 free, 1 glued static,
2 glued rotating) per snapshot; radius and id stored once, with their own step and time; mass
time-independent; /parameters/scene is run.json's scene_as_run (a continued run's:
/parameters/continued_at_STEP/scene); /h5md/author is run.json's
author; particles.xdmf names existing datasets, one grid per snapshot. For a split-bottom run
that settles and glues: all free at the first snapshot, some of each glued kind at the last.
With REFERENCE_RUN_DIR (the same run uninterrupted): RUN_DIR's file is one series (steps
increasing) holding every reference snapshot bit for bit (plus the restart step's).
MDAnalysis (where installed, else "skipped"): its H5MD reader takes the time and velocity
units; it has no SI metre for lengths (MDAnalysis 2.4: Angstrom, nm, pm, fm), so with "m"
added to its table it reads every frame with convert_units=False: positions, velocities and
times as h5py reads them (positions in float32, MDAnalysis' precision).
"""
import importlib.util
import json
import sys
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np
from checklist import check, summary, text


def check_h5(run):
    rj = json.loads((run / "run.json").read_text())
    with h5py.File(run / "particles.h5", "r") as f:
        check(list(f["h5md"].attrs["version"]) == [1, 1], "H5MD version 1.1")
        u = f["h5md/modules/units"]
        check(list(u.attrs["version"]) == [1, 0] and text(u.attrs["system"]) == "SI", "/h5md/modules/units 1.0, SI")
        check(text(f["h5md/author"].attrs["name"]) == rj["author"], "/h5md/author is run.json's author")
        a = f["particles/all"]
        t, n = a["position/value"].shape[:2]
        units = {"position": "m", "velocity": "m s-1", "angular_velocity": "rad s-1", "radius": "m"}
        for e, want in units.items():
            got = a[e + "/value"].attrs.get("unit")
            check(isinstance(got, str) and got == want, f"{e}/value@unit is the str {want!r} (got {got!r})")
        check(a["position/time"].attrs.get("unit") == "s", "position/time@unit 's'")
        check(a["mass"].shape == (n,) and a["mass"].attrs.get("unit") == "kg", "mass: (N), kg")
        check(bool(np.all(a["mass"][()] > 0)), "mass > 0")
        for e in ("velocity", "angular_velocity", "species"):
            check(a[e + "/value"].shape[:2] == (t, n), f"{e}: one row per snapshot")
        for e in ("radius", "id"):
            check(a[e + "/value"].shape == (1, n) and a[e + "/step"].shape == (1,), f"{e}: stored once")
        check(bool(np.array_equal(a["id/value"][0], np.arange(n))), "row n is id n")
        sp = a["species/value"][()]
        check(set(np.unique(sp)) <= {0, 1, 2}, "species in {0, 1, 2}")
        scene = text(f["parameters/scene"][()])
        if "restarted_from" in rj:  # the continued run's parameters beside the first run's
            cont = f"parameters/continued_at_{rj['restarted_from']['step']}"
            check(cont in f and text(f[cont + "/scene"][()]) == rj["scene_as_run"],
                  f"/{cont}/scene is run.json's scene_as_run")
        else:
            check(scene == rj["scene_as_run"], "/parameters/scene is run.json's scene_as_run")
        check("sbdem_version" in f["parameters"] and "command_line" in f["parameters"], "/parameters: version, command line")
        steps = list(a["position/step"][()])
        check(steps == sorted(set(steps)), "snapshot steps increasing")
        if "split_bottom" in scene and rj.get("protocol", {}).get("packing"):
            check(bool(np.all(sp[0] == 0)), "first snapshot (settling): all free")
            check(bool(np.any(sp[-1] == 1)) and bool(np.any(sp[-1] == 2)) and bool(np.any(sp[-1] == 0)),
                  "last snapshot: free, glued static and glued rotating particles")
            glued = rj["protocol"]["packing"]
            n_rot = int(np.sum(sp[-1] == 2))
            check(n_rot == glued["glued_outer"] + glued["glued_bottom_rotating"],
                  f"species 2 count {n_rot} = run.json's glued rotating particles")
        print(f"particles.h5: {t} snapshots of {n} particles; species at the last: "
              f"{dict(zip(*np.unique(sp[-1], return_counts=True)))}")
        names = set()
        f.visit(names.add)
    root = ET.parse(run / "particles.xdmf").getroot()
    grids = root.find("Domain/Grid").findall("Grid")
    check(len(grids) == t, f"particles.xdmf: {len(grids)} grids for {t} snapshots")
    for item in root.iter("DataItem"):
        if item.get("Format") == "HDF":
            file, _, dset = item.text.strip().partition(":")
            check(file == "particles.h5" and dset.lstrip("/") in names, f"particles.xdmf names {item.text}")
    return t, n


def check_series(run, ref):
    with h5py.File(run / "particles.h5", "r") as fa, h5py.File(ref / "particles.h5", "r") as fb:
        a, b = fa["particles/all"], fb["particles/all"]
        sa, sb = list(a["position/step"][()]), list(b["position/step"][()])
        check(set(sb) <= set(sa), f"the continued series holds every reference step (missing {sorted(set(sb) - set(sa))})")
        extra = sorted(set(sa) - set(sb))
        check(len(extra) <= 1, f"at most the restart step added ({extra})")
        same = all(a[k + "/value"][sa.index(s)].tobytes() == b[k + "/value"][i].tobytes()
                   for i, s in enumerate(sb) if s in sa for k in ("position", "velocity", "angular_velocity", "species"))
        check(same, "every reference snapshot bit for bit in the continued series")
        check(a["radius/value"][()].tobytes() == b["radius/value"][()].tobytes() and
              a["mass"][()].tobytes() == b["mass"][()].tobytes(), "radius and mass as the reference's")
        print(f"one series across the restart: {len(sa)} snapshots, the uninterrupted run's {len(sb)} bit for bit"
              + (f" and the restart step {extra[0]}" if extra else ""))


def check_mdanalysis(run, t, n):
    if importlib.util.find_spec("MDAnalysis") is None:
        print("MDAnalysis: skipped (not installed; Debian: python3-mdanalysis)")
        return
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        from MDAnalysis.coordinates.H5MD import H5MDReader
    table = H5MDReader._unit_translation
    with h5py.File(run / "particles.h5", "r") as f:
        a = f["particles/all"]
        check(a["position/time"].attrs["unit"] in table["time"], "MDAnalysis knows the time unit")
        check(a["velocity/value"].attrs["unit"] in table["velocity"], "MDAnalysis knows the velocity unit")
        known_m = a["position/value"].attrs["unit"] in table["length"]
        x, v, tt = a["position/value"][()], a["velocity/value"][()], a["position/time"][()]
    if not known_m:
        try:
            H5MDReader(str(run / "particles.h5"))
            check(False, "MDAnalysis opened a file with lengths in m although its table lacks m")
        except RuntimeError as e:
            check("length unit 'm'" in str(e), f"MDAnalysis stops only at the SI metre: {e}")
        table["length"]["m"] = "m"  # MDAnalysis 2.4 has no SI metre; its reader works with it
    r = H5MDReader(str(run / "particles.h5"), convert_units=False)
    check(r.n_atoms == n and r.n_frames == t, f"MDAnalysis: {r.n_atoms} atoms, {r.n_frames} frames")
    check(r.units["time"] == "s" and r.units["velocity"] == "m/s", f"MDAnalysis units {r.units}")
    worst = 0.0
    for k, ts in enumerate(r):
        check(ts.time == tt[k], f"frame {k}: time {ts.time} vs {tt[k]}")
        worst = max(worst, float(np.max(np.abs(ts.positions - x[k].astype(np.float32)))),
                    float(np.max(np.abs(ts.velocities - v[k].astype(np.float32)))))
    check(worst == 0.0, f"MDAnalysis positions and velocities equal h5py's (as float32): max |diff| {worst}")
    r.close()
    print(f"MDAnalysis H5MDReader: {n} atoms, {t} frames, time and velocity units read; lengths in m need "
          f"'m' in its unit table ({'present' if known_m else 'added: MDAnalysis 2.4 lacks the SI metre'})")


def main():
    run = Path(sys.argv[1])
    t, n = check_h5(run)
    if len(sys.argv) > 2:
        check_series(run, Path(sys.argv[2]))
    check_mdanalysis(run, t, n)
    return summary("check_particles_h5")


if __name__ == "__main__":
    sys.exit(main())
