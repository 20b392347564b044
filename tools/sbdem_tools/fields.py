"""Reading a run's toroidal averages (fields.h5) and its run.json.

fields.h5 (SPEC section 7): /grid/{r, z, r_edges, z_edges}; /fields/NAME of shape (nr, nz)
scalars, (nr, nz, 3) vectors, (nr, nz, 3, 3) tensors (a flat (nr, nz, 9) is accepted too),
NAME_stderr beside them; /fields/valid (uint8); root attributes with the scene and numbers.

Integrity: a fields.h5 that carries the root attributes checksum_crc32 (an unsigned integer
holding a zlib CRC-32) and checksum_method is verified on reading (fields_checksum: the CRC-32
chained over every integer or floating-point dataset in sorted order of its path without the
leading slash, each its path as UTF-8 bytes and then its values as little-endian bytes in C
order; string datasets skipped). A mismatch makes the run unreadable, with "fields.h5 checksum
mismatch: the file is corrupt" naming the file; files without the attribute read as before.
"""
from __future__ import annotations

import json
import math
import re
import tomllib
import zlib
from pathlib import Path

import h5py
import numpy as np

# The field names are the file's own (Run.get reads /fields/NAME as written): no list of them
# is kept here (issue 29: a copy of sbdem's field list, SCALARS, was unused and went stale).


def fields_checksum(h5file):
    """The CRC-32 (an int) of an open h5py.File or a path, as the writer defines it: zlib.crc32
    chained from 0 over the integer and floating-point datasets in sorted() order of their
    paths (no leading slash), each its path in UTF-8, then its values little-endian, C order."""
    if not isinstance(h5file, h5py.File):
        with h5py.File(h5file, "r") as f:
            return fields_checksum(f)
    names = []
    h5file.visititems(lambda name, obj: names.append(name)
                      if isinstance(obj, h5py.Dataset) and obj.dtype.kind in "iuf" else None)
    crc = 0
    for name in sorted(names):
        ds = h5file[name]
        crc = zlib.crc32(name.encode("utf-8"), crc)
        if ds.shape is None:  # a null dataspace holds no values
            continue
        values = np.ascontiguousarray(ds[()]).astype(ds.dtype.newbyteorder("<"))
        crc = zlib.crc32(values.tobytes(), crc)
    return crc


def checksum_problem(h5file, path):
    """None when the open file h5file has no checksum or it matches; else what is wrong, naming
    the file `path`."""
    if "checksum_crc32" not in h5file.attrs:
        return None
    method = h5file.attrs.get("checksum_method", "")
    method = method.decode(errors="replace") if isinstance(method, bytes) else str(method)
    if method and "crc32" not in re.sub(r"[^a-z0-9]", "", method.lower()):
        return f"{path}: fields.h5 checksum method '{method}' is not known to these tools (CRC-32 expected)"
    stored = int(np.asarray(h5file.attrs["checksum_crc32"]).reshape(-1)[0])
    actual = fields_checksum(h5file)
    if stored != actual:
        return (f"{path}: fields.h5 checksum mismatch: the file is corrupt (stored CRC-32 {stored:#010x}, "
                f"its data give {actual:#010x})")
    return None


class Run:
    """One run directory: run.json numbers and the fields of fields.h5 (None if absent)."""

    def __init__(self, directory, name=None, fields_file="fields.h5"):
        self.dir = Path(directory)
        self.name = name or self.dir.name
        self.run_json = _read_json(self.dir / "run.json") or {}
        self.point = _read_json(self.dir / "point.json") or {}
        self.fields = {}
        self.attrs = {}
        self.r = self.z = self.r_edges = self.z_edges = None
        self.valid = None
        self.surface = {}  # /surface: the time-averaged free-surface profile per radial column
        self.error = None
        self.corrupt = False  # fields.h5 fails its checksum
        path = self.dir / fields_file
        self.path = path
        if not path.exists():
            self.error = "no fields.h5"
            return
        try:
            with h5py.File(path, "r") as f:
                self.error = checksum_problem(f, path)
                if self.error:
                    self.corrupt = True
                    return
                g = f["grid"]
                self.r = np.asarray(g["r"], dtype=float)
                self.z = np.asarray(g["z"], dtype=float)
                self.r_edges = np.asarray(g["r_edges"], dtype=float) if "r_edges" in g else _edges(self.r)
                self.z_edges = np.asarray(g["z_edges"], dtype=float) if "z_edges" in g else _edges(self.z)
                for name, ds in f["fields"].items():
                    if ds.attrs.get("CLASS") in (b"DIMENSION_SCALE", "DIMENSION_SCALE"):
                        continue  # the coordinates r, z, component (for xarray), not fields
                    a = np.asarray(ds)  # NaN in invalid bins (valid == 0), 0 before issue 17
                    if a.ndim == 3 and a.shape[2] == 9:
                        a = a.reshape(a.shape[0], a.shape[1], 3, 3)
                    self.fields[name] = a
                if "surface" in f:
                    self.surface = {k: np.asarray(v, dtype=float) for k, v in f["surface"].items()}
                for k, v in f.attrs.items():
                    if isinstance(v, bytes):
                        v = v.decode(errors="replace")
                    elif isinstance(v, np.generic):
                        v = v.item()
                    self.attrs[k] = v
        except (OSError, KeyError) as e:
            self.error = f"fields.h5 unreadable: {e}"
            self.fields = {}
            return
        nr, nz = len(self.r), len(self.z)
        v = self.fields.pop("valid", None)
        self.valid = (np.asarray(v) != 0) if v is not None else np.ones((nr, nz), bool)
        if self.valid.shape != (nr, nz):
            self.error = f"fields.h5: valid has shape {self.valid.shape}, the grid is ({nr}, {nz})"

    @property
    def ok(self):
        return self.error is None

    # ------------------------------------------------------------ global numbers
    def param(self, key, default=math.nan):
        """A global number: run.json's parameters, else fields.h5's attributes, else derived from
        the scene text (run.json "scene" or the fields.h5 attribute "scene")."""
        p = self.run_json.get("parameters", {})
        if key in p:
            return float(p[key])
        if key in self.attrs:
            try:
                return float(self.attrs[key])
            except (TypeError, ValueError):
                pass
        v = self._from_scene(key)
        return default if v is None else v

    @property
    def scene(self):
        """The scene as run (run.json "scene" or the fields.h5 attribute), parsed; {} if absent."""
        if not hasattr(self, "_scene"):
            self._scene = {}
            text = self.run_json.get("scene") or self.attrs.get("scene")
            if isinstance(text, str):
                try:
                    self._scene = tomllib.loads(text)
                except ValueError:
                    pass
        return self._scene

    def scene_number(self, section, key, default=math.nan):
        """[section] key of the scene as run, as a float (default if absent)."""
        try:
            return float(self.scene.get(section, {}).get(key, default))
        except (TypeError, ValueError):
            return default

    def _from_scene(self, key):
        sc = self.scene
        try:
            if key == "rotation_hz":
                return float(sc.get("geometry", {}).get("rotation_hz", 0.01))
            if key == "gravity_m_s2" and sc:
                g = sc.get("gravity", {}).get("g", 9.81)
                return float(math.hypot(*g)) if isinstance(g, list) else float(g)
            if key == "k_n_N_m" and sc:
                return float(sc.get("material", {}).get("stiffness", 100.0))
            if key == "radius_mean_m" and sc:
                return float(sc.get("particles", {}).get("radius_mean", 1.1e-3))
            if key == "density_kg_m3" and sc:
                return float(sc.get("material", {}).get("density", 2000.0))
        except (TypeError, ValueError):
            return None
        return None

    @property
    def omega(self):
        w = self.param("omega_rad_s")
        if not math.isfinite(w):
            hz = self.param("rotation_hz")
            w = 2 * math.pi * hz if math.isfinite(hz) else math.nan
        return w

    @property
    def rotation_hz(self):
        return self.omega / (2 * math.pi)

    @property
    def g(self):
        return self.param("gravity_m_s2")

    @property
    def k_n(self):
        k = self.param("k_n_N_m")
        return k if math.isfinite(k) else self.param("stiffness_N_m")

    @property
    def kappa(self):
        k = self.param("kappa")
        if math.isfinite(k):
            return k
        d = self.diameter
        m = self.param("mass_mean_kg")
        if not math.isfinite(m):
            m = self.param("density_kg_m3") * math.pi / 6 * d ** 3  # the mean particle
        return m * self.g / (self.k_n * d)

    @property
    def diameter(self):
        d = 2 * self.param("radius_mean_m")
        return d if math.isfinite(d) else self.param("diameter_mean_m")

    # ------------------------------------------------------------ fields
    def has(self, name):
        return name in self.fields

    def get(self, name):
        """A scalar field (nr, nz); NaN where invalid. Some derived ones are computed when absent."""
        if name in self.fields:
            a = np.asarray(self.fields[name], dtype=float)
        elif name == "mu" and self.has("tau") and self.has("p"):
            with np.errstate(divide="ignore", invalid="ignore"):
                a = self.get("tau") / self.get("p")
        elif name == "p_star" and self.has("p"):
            a = self.get("p") * self.diameter / self.k_n
        elif name == "I" and self.has("gammadot") and self.has("p"):
            rho = self.param("density_kg_m3")
            with np.errstate(divide="ignore", invalid="ignore"):
                a = self.get("gammadot") * self.diameter / np.sqrt(self.get("p") / rho)
        else:
            return None
        if a.ndim != 2:
            return None
        a = a.copy()
        a[~self.valid] = np.nan
        return a

    def band_centre(self):
        """(i, k) of the band centre bin as sbdem found it, or None. The band centre is defined
        once, in C++ (src/averaging/band_centre.cpp: the valid bin of largest gammadot in the
        row nearest half the top of the valid region), and written to run.json
        (errors.band_centre: r_m, z_m, the bin's centre); this reads it back, it does not
        compute it again."""
        b = (self.run_json.get("errors") or {}).get("band_centre") or {}
        if not b.get("found") or self.r is None or len(self.r) == 0 or len(self.z) == 0:
            return None
        i = int(np.argmin(np.abs(self.r - b["r_m"])))
        k = int(np.argmin(np.abs(self.z - b["z_m"])))
        scale = max(abs(self.r_edges[-1]), abs(self.z_edges[-1]), 1e-300)
        if abs(self.r[i] - b["r_m"]) > 1e-9 * scale or abs(self.z[k] - b["z_m"]) > 1e-9 * scale:
            return None  # run.json is not of this fields.h5
        return i, k

    def stderr(self, name):
        a = self.fields.get(name + "_stderr")
        if a is None or np.ndim(a) != 2:
            return None
        a = np.asarray(a, dtype=float).copy()
        a[~self.valid] = np.nan
        return a

    def time_stderr(self, name):
        """The time standard error of a field (of one run: its NAME_stderr)."""
        return self.stderr(name)

    def gammadot_c(self, mode):
        f = self.rotation_hz
        return (10.0 if mode == "quasistatic" else 1.0) * f


def _edges(c):
    c = np.asarray(c, dtype=float)
    if len(c) < 2:
        return np.array([c[0] - 0.5, c[0] + 0.5]) if len(c) else np.array([0.0, 1.0])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])


def _read_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def find_runs(root):
    """Run directories of a sweep output root, in the sweep's point order when sweep.json says it
    (directories starting with '_' are the sweep's own: preparations, Slurm logs). A root that
    is itself a run directory is one run."""
    root = Path(root)
    if (root / "run.json").exists() or (root / "fields.h5").exists():
        return [root]
    sw = _read_json(root / "sweep.json")
    names = []
    if sw and isinstance(sw.get("points"), list):
        names = [n for n in sw["points"] if (root / n).is_dir()]
    others = sorted(d.name for d in root.iterdir()
                    if d.is_dir() and not d.name.startswith(("_", ".")) and d.name not in names
                    and ((d / "run.json").exists() or (d / "fields.h5").exists() or (d / "point.json").exists()))
    return [root / n for n in names + others]


# ---------------------------------------------------------------------------- replicas

FEW_REPLICAS = 10  # below this many replicas their spread is too uncertain to stand alone


def ensemble_error(x, e):
    """Per bin (axis 0: the N replicas) the mean, the ensemble error and the time error of the
    mean. Spread error s = std(x, ddof=1)/sqrt(N), time error t = sqrt(sum e_i^2)/N (e_i the
    replicas' own time errors; None: no time error). Rule: the ensemble error is max(s, t) for
    N < FEW_REPLICAS (a spread from few replicas can come out far too small by chance; the time
    noise is part of the spread, so t is a floor), s from FEW_REPLICAS replicas on."""
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    mean = x.mean(axis=0)
    spread = x.std(axis=0, ddof=1) / math.sqrt(n)
    if e is None:
        return mean, spread, None
    t = np.sqrt((np.asarray(e, dtype=float) ** 2).sum(axis=0)) / n
    return mean, (np.fmax(spread, t) if n < FEW_REPLICAS else spread), t


def _nearest(ref, other):
    """Index into other of the bin centre nearest each of ref, and whether it is within half a
    bin of it."""
    ref, other = np.asarray(ref, dtype=float), np.asarray(other, dtype=float)
    idx = np.abs(other[None, :] - ref[:, None]).argmin(axis=1)
    half = 0.5 * float(np.min(np.diff(ref))) if len(ref) > 1 else np.inf
    return idx, np.abs(other[idx] - ref) <= half * (1 + 1e-9)


class Ensemble(Run):
    """Replicas of one point (independent packings: other seeds) as one run: every scalar field
    the per-bin mean over the replicas, NAME_stderr its ensemble error (ensemble_error's rule),
    NAME_time_stderr the time error of the mean. Bins are matched to the first replica's grid by
    their centres (grids can differ by the bed height each packing settles to); a bin is valid
    where it is valid and matched in every replica. Numbers (g, k_n, ...) are the first's."""

    def __init__(self, name, runs):
        ref = runs[0]
        self.dir, self.name, self.members = ref.dir, name, list(runs)
        self.run_json, self.point, self.attrs = ref.run_json, ref.point, ref.attrs
        self.r, self.z, self.r_edges, self.z_edges = ref.r, ref.z, ref.r_edges, ref.z_edges
        self.path, self.surface, self.error, self.corrupt = ref.path, {}, None, False
        maps = [(_nearest(ref.r, m.r), _nearest(ref.z, m.z)) for m in runs]
        self.valid = np.logical_and.reduce([m.valid[ir][:, iz] & okr[:, None] & okz[None, :]
                                            for m, ((ir, okr), (iz, okz)) in zip(runs, maps)])
        names = [k for k, a in ref.fields.items() if np.ndim(a) == 2 and not k.endswith(("_stderr", "_neff"))
                 and "_stderr_" not in k and all(k in m.fields for m in runs)]
        self.fields = {}
        for k in names:
            x = [np.asarray(m.fields[k], dtype=float)[ir][:, iz] for m, ((ir, _), (iz, _)) in zip(runs, maps)]
            have_e = all(k + "_stderr" in m.fields for m in runs)
            e = [np.asarray(m.fields[k + "_stderr"], dtype=float)[ir][:, iz]
                 for m, ((ir, _), (iz, _)) in zip(runs, maps)] if have_e else None
            self.fields[k], err, t = ensemble_error(x, e)
            self.fields[k + "_stderr"] = err
            if t is not None:
                self.fields[k + "_time_stderr"] = t

    @property
    def replicas(self):
        return len(self.members)

    def time_stderr(self, name):
        a = self.fields.get(name + "_time_stderr")
        if a is None:
            return None
        a = np.asarray(a, dtype=float).copy()
        a[~self.valid] = np.nan
        return a
