#!/usr/bin/python3
"""fields.h5 and fields.xdmf of a run, for the array tools and ParaView (issue 17).

Usage: check_fields_h5.py RUN_DIR

Always (h5py): root Conventions; /grid/* with units; every dataset of /fields whose leading
dimensions are (nr, nz) with units, long_name, _FillValue NaN, dimension scales r, z
(component, component2 for vectors and tensors), NaN exactly in the bins where valid is 0;
/fields/r and /fields/z equal /grid/r and /grid/z. fields.xdmf: well-formed XML, every HDF
DataItem names an existing dataset of the shape it declares, one cell attribute per grid
dataset. Where installed (else "skipped"): xarray.open_dataset(group="fields") with the
engines h5netcdf and netcdf4 (coordinates r, z, component; .sel; the same values, NaN and
all; cell_methods, the run's metadata on the group) and group="surface" (on r, with units), and ParaView's pvpython with both XDMF readers (cells, bounds, cell centres and values
against h5py). Exit 0 when every check that could run passed.
"""
import importlib.util
import json
import math
import os
import shutil
import subprocess
import sys
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np
from checklist import check, summary, text

HERE = Path(__file__).resolve().parent


def scale_names(ds):
    """Names of the dimension scales attached to each axis of ds."""
    return [[text(s.attrs.get("NAME", b"")).split("\0")[0] or s.name.split("/")[-1] for s in dim.values()]
            for dim in ds.dims]


def grid_datasets(f):
    nr, nz = len(f["grid/r"]), len(f["grid/z"])
    out = {}
    for name, ds in f["fields"].items():
        if ds.attrs.get("CLASS") is not None and text(ds.attrs["CLASS"]) == "DIMENSION_SCALE":
            continue
        if ds.ndim >= 2 and ds.shape[:2] == (nr, nz):
            out[name] = ds
    return out


def check_h5(path):
    with h5py.File(path, "r") as f:
        check(text(f.attrs.get("Conventions", "")).startswith("CF-"), "root attribute Conventions (CF-...)")
        for k in ("r", "z", "r_edges", "z_edges"):
            check(text(f["grid"][k].attrs.get("units", "")) == "m", f"/grid/{k} has units m")
        r, z = f["grid/r"][()], f["grid/z"][()]
        check(np.array_equal(f["fields/r"][()], r) and np.array_equal(f["fields/z"][()], z),
              "/fields/r, /fields/z equal /grid/r, /grid/z")
        comps = [text(c) for c in f["fields/component"][()]]
        check(comps == ["r", "theta", "z"], f"/fields/component is r, theta, z (got {comps})")
        valid = f["fields/valid"][()]
        check(0 < valid.sum() < valid.size, f"some bins valid, some not ({valid.sum()} of {valid.size})")
        fields = grid_datasets(f)
        check(len(fields) > 20, f"{len(fields)} grid datasets in /fields")
        for name, ds in fields.items():
            a = ds[()]
            want = ["r", "z"] + ["component", "component2"][: ds.ndim - 2]
            check([s[0] if s else None for s in scale_names(ds)] == want, f"{name}: dimension scales {want}")
            check("units" in ds.attrs and "long_name" in ds.attrs and "unit" in ds.attrs,
                  f"{name}: units, long_name and unit")
            if ds.dtype.kind != "f":
                continue
            fv = ds.attrs.get("_FillValue")
            check(fv is not None and np.isnan(fv), f"{name}: _FillValue NaN")
            bad = valid == 0
            if name in ("material_fraction", "open_fraction", "below_surface_fraction",
                        "bulk_fraction"):
                # the bin's own volume fractions, defined in every bin (why it is invalid)
                check(bool(np.all(np.isfinite(a))), f"{name}: finite in every bin")
                continue
            check(bool(np.all(np.isnan(a[bad]))), f"{name}: NaN in every invalid bin")
            if name.endswith(("_stderr", "_stderr_time", "_stderr_space", "_neff")):
                # an error that cannot be trusted is NaN (flagged), never 0 or a small number
                ok = a[~bad]
                check(bool(np.all(np.isnan(ok) | (np.isfinite(ok) & (ok >= 0)))),
                      f"{name}: a finite non-negative error or NaN (flagged) in every valid bin")
                if name.endswith(("_stderr", "_stderr_time", "_stderr_space")):
                    check(not bool(np.any(ok == 0.0)), f"{name}: no zero stated error")
                continue
            check(bool(np.all(np.isfinite(a[~bad]))), f"{name}: finite in every valid bin")
        check(text(f["fields/density"].attrs["units"]) == "kg m-3", "density units kg m-3 (CF spelling)")
        check(text(f["fields/gammadot"].attrs["units"]) == "s-1", "gammadot units s-1")
        return {name: ds[()] for name, ds in fields.items()}, r, z, valid, f["grid/r_edges"][()], f["grid/z_edges"][()]


def check_xdmf(run, fields, r, z):
    path = run / "fields.xdmf"
    if not check(path.exists(), "fields.xdmf beside fields.h5"):
        return
    root = ET.parse(path).getroot()  # raises on malformed XML
    grid = root.find("Domain/Grid")
    topo = grid.find("Topology")
    dims = [int(x) for x in topo.get("Dimensions").split()]
    check(dims == [len(r) + 1, len(z) + 1], f"mesh nodes {dims} = (nr + 1, nz + 1)")
    names = []
    with h5py.File(run / "fields.h5", "r") as f:
        for item in grid.iter("DataItem"):
            if item.get("Format") != "HDF":
                continue
            file, _, dset = item.text.strip().partition(":")
            check(file == "fields.h5", f"DataItem names fields.h5 ({item.text})")
            if check(dset in f, f"DataItem {dset} exists in fields.h5"):
                shape = [int(x) for x in item.get("Dimensions").split()]
                check(int(np.prod(shape)) == f[dset].size and shape[:2] == list(f[dset].shape[:2]),
                      f"{dset}: declared {shape}, stored {f[dset].shape}")
        names = [a.get("Name") for a in grid.findall("Attribute")]
    check(sorted(names) == sorted(fields), "one cell attribute per grid dataset (valid included)")
    print(f"fields.xdmf: well-formed, {len(names)} cell attributes on a {dims[0]} x {dims[1]} node mesh")


def check_xarray(run, fields, r, z):
    if importlib.util.find_spec("xarray") is None:
        print("xarray: skipped (not installed; Debian: python3-xarray)")
        return
    import xarray as xr
    for engine, module in (("h5netcdf", "h5netcdf"), ("netcdf4", "netCDF4")):
        if importlib.util.find_spec(module) is None:
            print(f"xarray engine {engine}: skipped ({module} not installed)")
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with xr.open_dataset(run / "fields.h5", group="fields", engine=engine) as ds:
                check(list(ds["stress"].dims) == ["r", "z", "component", "component2"], f"{engine}: stress dims")
                check(np.array_equal(ds["r"].values, r) and np.array_equal(ds["z"].values, z), f"{engine}: r, z coordinates")
                for name, a in fields.items():
                    check(np.array_equal(ds[name].values, a, equal_nan=True), f"{engine}: {name} equals h5py's")
                i, k = len(r) // 2, len(z) // 3
                v = float(ds["velocity"].sel(component="theta").sel(r=r[i], z=z[k]))
                check(v == fields["velocity"][i, k, 1] or (math.isnan(v) and math.isnan(fields["velocity"][i, k, 1])),
                      f"{engine}: .sel(r=, z=, component='theta')")
                check(ds["nu"].attrs.get("units") == "1", f"{engine}: nu units")
                check(ds["density"].attrs.get("cell_methods") == "time: mean"
                      and ds["density"].attrs.get("ancillary_variables")
                      == "density_stderr density_stderr_time density_stderr_space density_neff",
                      f"{engine}: density cell_methods and ancillary_variables")
                check("cell_methods" not in ds["density_stderr"].attrs, f"{engine}: no CF method claimed for a stderr")
                check("cell_methods" not in ds["density_stderr_space"].attrs,
                      f"{engine}: no CF method claimed for a spatial stderr")
                check(isinstance(ds.attrs.get("scene"), str) and "sbdem_version" in ds.attrs
                      and "gravity_m_s2" in ds.attrs and "omega_rad_s" in ds.attrs,
                      f"{engine}: the run's metadata on the fields group")
                kept = ("material_fraction", "open_fraction", "below_surface_fraction", "bulk_fraction")
                check(all(n in ds["valid"].attrs["description"] for n in kept), f"{engine}: valid names the fields it keeps")
            with xr.open_dataset(run / "fields.h5", group="surface", engine=engine) as sf:
                av = sf["angular_velocity"]
                check(list(av.dims) == ["r"] and av.attrs.get("units") == "rad s-1"
                      and isinstance(av.attrs.get("long_name"), str), f"{engine}: /surface on r with str units")
                check(sf["r_edges"].attrs.get("units") == "m" and len(sf["r_edges"]) == len(sf["r"]) + 1,
                      f"{engine}: /surface r_edges")
                check("sbdem_version" in sf.attrs, f"{engine}: the run's metadata on the surface group")
            with xr.open_dataset(run / "fields.h5", group="grid", engine=engine) as g:
                check(g["r_edges"].attrs.get("units") == "m", f"{engine}: /grid opens with units")
            print(f"xarray engine {engine}: opened groups fields ({len(fields)} fields), surface and grid, .sel works")


def check_paraview(run, fields, r_edges, z_edges):
    pv = os.environ.get("PVPYTHON") or shutil.which("pvpython")
    if not pv:
        print("ParaView: skipped (pvpython not found; Debian: python3-paraview)")
        return
    exp = run / "pv_expected.json"
    nu = fields["nu"]
    exp.write_text(json.dumps({"r_edges": list(r_edges), "z_edges": list(z_edges),
                               "nu": [None if math.isnan(x) else x for x in nu.ravel()],
                               "nr": nu.shape[0], "nz": nu.shape[1], "arrays": sorted(fields)}))
    p = subprocess.run([pv, str(HERE / "pv_fields_check.py"), str(run / "fields.xdmf"), str(exp)],
                       capture_output=True, text=True, timeout=300)
    out = (p.stdout + p.stderr).strip()
    print("\n".join(l for l in out.splitlines() if l.strip()))
    check(p.returncode == 0, "ParaView opens fields.xdmf with both readers and sees the fields")


def main():
    run = Path(sys.argv[1])
    fields, r, z, valid, re_, ze = check_h5(run / "fields.h5")
    print(f"fields.h5: {len(fields)} grid datasets of ({len(r)}, {len(z)}), {int(valid.sum())} valid bins: CF attributes, "
          "scales, NaN fill")
    check_xdmf(run, fields, r, z)
    check_xarray(run, fields, r, z)
    check_paraview(run, fields, re_, ze)
    return summary("check_fields_h5")


if __name__ == "__main__":
    sys.exit(main())
