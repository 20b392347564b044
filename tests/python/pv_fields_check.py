"""pvpython pv_fields_check.py FIELDS.xdmf EXPECTED.json: both of ParaView's XDMF readers open
the (r, z) maps: nr x nz cells spanning the bin edges with r along x and z along y, every
expected cell array, and nu cell by cell (NaN where the bin is invalid) at the bin's centre.
Exit 1 with a message on the first mismatch. Run by check_fields_h5.py."""
import json
import math
import sys

from paraview import servermanager
from paraview.simple import XDMFReader, Xdmf3ReaderS

xdmf, exp = sys.argv[1], json.load(open(sys.argv[2]))
nr, nz = exp["nr"], exp["nz"]


def fail(msg):
    print("pv_fields_check: FAIL: " + msg)
    sys.exit(1)


for name, reader in (("XDMFReader", XDMFReader(FileNames=[xdmf])), ("Xdmf3ReaderS", Xdmf3ReaderS(FileName=[xdmf]))):
    reader.UpdatePipeline()
    d = servermanager.Fetch(reader)
    if d.GetNumberOfCells() != nr * nz:
        fail(f"{name}: {d.GetNumberOfCells()} cells, expected {nr * nz}")
    b = d.GetBounds()
    want = (exp["r_edges"][0], exp["r_edges"][-1], exp["z_edges"][0], exp["z_edges"][-1])
    if any(abs(b[i] - want[i]) > 1e-12 for i in range(4)):
        fail(f"{name}: bounds {b[:4]}, expected r along x and z along y {want}")
    cd = d.GetCellData()
    arrays = sorted(cd.GetArrayName(i) for i in range(cd.GetNumberOfArrays()))
    if arrays != sorted(exp["arrays"]):
        fail(f"{name}: cell arrays {arrays}")
    nu = cd.GetArray("nu")
    for c in range(nr * nz):
        i, k = divmod(c, nz)
        cell = d.GetCell(c)
        pts = [d.GetPoint(cell.GetPointId(j)) for j in range(cell.GetNumberOfPoints())]
        cx, cy = sum(p[0] for p in pts) / len(pts), sum(p[1] for p in pts) / len(pts)
        rc = 0.5 * (exp["r_edges"][i] + exp["r_edges"][i + 1])
        zc = 0.5 * (exp["z_edges"][k] + exp["z_edges"][k + 1])
        if abs(cx - rc) > 1e-12 or abs(cy - zc) > 1e-12:
            fail(f"{name}: cell {c} centred at ({cx}, {cy}), bin ({i}, {k}) at ({rc}, {zc})")
        got, want_nu = nu.GetValue(c), exp["nu"][c]
        if (want_nu is None) != math.isnan(got) or (want_nu is not None and got != want_nu):
            fail(f"{name}: nu of cell {c} is {got}, fields.h5 has {want_nu}")
    print(f"ParaView {name}: {nr * nz} cells, r along x, z along y, {len(arrays)} cell arrays, nu cell by cell")
