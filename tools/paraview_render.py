"""Opens a run's particles.xdmf in ParaView, checks it against particles.h5, renders a PNG.

Run by ParaView's own Python, not by python3:
    pvpython tools/paraview_render.py --xdmf RUN/particles.xdmf --expect EXPECT.npz [--png OUT.png]
Normally through tools/paraview_check RUN_DIR [PNG], which writes EXPECT.npz from
particles.h5 (with h5py) and runs this under its own Xvfb when there is no display (Debian's
ParaView is built for X only: --force-offscreen-rendering aborts without an X server).

Readers: both XDMFReader ("XDMF Reader", the XDMF 2 reader) and Xdmf3ReaderS (the XDMF 3
reader, which pvpython's OpenDataFile and the GUI pick for *.xdmf) must pass every check.
(ParaView 5.11's Xdmf3 readers read 0 points from HyperSlab DataItems, which the sidecar
used until it referred to the per-snapshot views /xdmf/NAME_T, virtual datasets of
particles.h5, with plain HDF DataItems.) The reader OpenDataFile picks is printed.

Checks, for each reader (each failure is printed as "FAIL: ..." and the exit code is 1):
  - the time steps are the H5MD snapshot times (count and values);
  - at the first and the last step: N points and N polyvertex cells, N = rows of particles.h5;
  - point arrays velocity (3), angular_velocity (3), radius (1), id (1), and species (1) and
    mass (1) when particles.h5 has them;
  - at the first and the last step, position, velocity, radius and id equal the H5MD rows of
    that snapshot exactly (so the time series steps through the right rows).
Then at the last step: speed = mag(velocity) (Calculator), spheres of the particles' radii
(Glyph scaled by radius), coloured by speed, written to the PNG.
"""
import argparse
import sys

import numpy as np
from paraview import servermanager
from paraview.simple import (Calculator, ColorBy, CreateView, Delete, GetColorTransferFunction,
                             GetScalarBar, GetSources, Glyph, OpenDataFile, Render, SaveScreenshot,
                             Show, XDMFReader, Xdmf3ReaderS)
from vtkmodules.numpy_interface import dataset_adapter as dsa

failures = []


def fail(msg):
    failures.append(msg)
    print("FAIL: " + msg, flush=True)


def ok(msg):
    print("ok:   " + msg, flush=True)


def fetch(source, t):
    source.UpdatePipeline(t)
    data = servermanager.Fetch(source)
    if data.IsA("vtkMultiBlockDataSet"):  # a reader may wrap the grid; ours is one grid
        data = data.GetBlock(0)
    return dsa.WrapDataObject(data)


def check_step(reader, t, label, exp, k, n):
    """label: "READER first" or "READER last"."""
    d = fetch(reader, t)
    npts, ncells = d.GetNumberOfPoints(), d.GetNumberOfCells()
    if npts != n or ncells != n:
        fail(f"{label} step (t = {t:.6g} s): {npts} points, {ncells} cells; "
             f"particles.h5 has {n} rows")
        return None
    ok(f"{label} step (t = {t:.6g} s): {npts} points, {ncells} cells (particles.h5: {n} rows)")
    pd = d.GetPointData()
    arrays = {pd.GetArrayName(i): pd.GetArray(i).GetNumberOfComponents()
              for i in range(pd.GetNumberOfArrays())}
    want = {"velocity": 3, "angular_velocity": 3, "radius": 1, "id": 1}
    want.update({a: 1 for a in ("species", "mass") if f"{a}_{k}" in exp})
    for name, ncomp in want.items():
        if name not in arrays:
            fail(f"{label} step: point array '{name}' missing (arrays: {sorted(arrays)})")
        elif arrays[name] != ncomp:
            fail(f"{label} step: point array '{name}' has {arrays[name]} components, "
                 f"expected {ncomp}")
    if label.endswith(" first"):
        ok(f"{label.split()[0]}: point arrays: " + ", ".join(f"{a} ({c})" for a, c in sorted(arrays.items())))
    worst = {}
    pairs = [("position", np.asarray(d.Points))] + [
        (a, np.asarray(d.PointData[a])) for a in ("velocity", "radius", "id", "species", "mass")
        if a in arrays and f"{a}_{k}" in exp]
    for name, got in pairs:
        ref = exp[f"{name}_{k}"]
        if got.shape != ref.shape and got.size == ref.size:
            got = got.reshape(ref.shape)
        if got.shape != ref.shape:
            fail(f"{label} step: {name} has shape {got.shape}, particles.h5 {ref.shape}")
            continue
        worst[name] = float(np.max(np.abs(got.astype(np.float64) - ref.astype(np.float64))))
    bad = {a: v for a, v in worst.items() if v != 0.0}
    if bad:
        fail(f"{label} step: values differ from particles.h5 snapshot {k}: max |diff| {bad}")
    else:
        ok(f"{label} step: {', '.join(n for n, _ in pairs)} equal particles.h5 snapshot {k} exactly")
    return d


def check_reader(name, reader, exp, times, n):
    """Time steps, first and last step of one reader; the last step's data (None: failed)."""
    reader.UpdatePipelineInformation()
    steps = np.array(reader.TimestepValues, dtype=np.float64).ravel()
    last = len(times) - 1
    if len(steps) != len(times):
        fail(f"{name}: {len(steps)} time steps, particles.h5 has {len(times)} snapshots")
    elif np.max(np.abs(steps - times)) > 1e-12 * max(1.0, float(np.max(np.abs(times)))):
        fail(f"{name}: time values {steps} differ from particles.h5 {times}")
    else:
        ok(f"{name}: {len(steps)} time steps, t = {steps[0]:.6g} .. {steps[-1]:.6g} s "
           f"(= particles.h5 time)")
    check_step(reader, float(times[0]), name + " first", exp, 0, n)
    return check_step(reader, float(times[last]), name + " last", exp, last, n)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--xdmf", required=True)
    ap.add_argument("--expect", required=True, help="npz written by tools/paraview_check")
    ap.add_argument("--png", help="output picture (omit: checks only, no rendering)")
    ap.add_argument("--size", default="1400x1000")
    args = ap.parse_args()
    exp = np.load(args.expect)
    n, times = int(exp["n"]), exp["times"]
    last = len(times) - 1

    reader = XDMFReader(FileNames=[args.xdmf])
    d = check_reader("XDMFReader", reader, exp, times, n)
    reader3 = Xdmf3ReaderS(FileName=[args.xdmf])
    d3 = check_reader("Xdmf3ReaderS", reader3, exp, times, n)
    Delete(reader3)
    try:
        default = OpenDataFile(args.xdmf)
        print(f"info: OpenDataFile (the GUI's and pvpython's default) picks "
              f"{default.GetXMLName()}", flush=True)
        Delete(default)
    except Exception as ex:  # noqa: BLE001 - information only
        print(f"info: OpenDataFile failed: {ex}", flush=True)

    if d is None or d3 is None or failures:
        print(f"{len(failures)} check(s) failed", flush=True)
        return 1

    calc = Calculator(Input=reader, ResultArrayName="speed", Function="mag(velocity)")
    c = fetch(calc, float(times[last]))
    speed = np.asarray(c.PointData["speed"])
    vel = np.asarray(c.PointData["velocity"])
    if np.max(np.abs(speed - np.linalg.norm(vel, axis=1))) > 1e-12 * max(1e-30, float(speed.max())):
        fail("Calculator speed differs from |velocity|")
        return 1
    pos = np.asarray(c.Points)
    r = np.hypot(pos[:, 0], pos[:, 1])
    z = pos[:, 2]
    top = z > np.quantile(z, 0.8)  # the upper fifth of the packing
    edges = np.quantile(r[top], [0.0, 1 / 3, 2 / 3, 1.0])
    parts = []
    for a, b in zip(edges[:-1], edges[1:]):
        m = top & (r >= a) & (r <= b)
        parts.append(f"r {a * 1e3:.1f}-{b * 1e3:.1f} mm: {np.median(speed[m]) * 1e3:.3g} mm/s")
    ok(f"speed = mag(velocity) at t = {times[last]:.6g} s: min {speed.min() * 1e3:.3g}, median "
       f"{np.median(speed) * 1e3:.3g}, max {speed.max() * 1e3:.3g} mm/s; median of the upper "
       f"fifth by radius: " + "; ".join(parts))
    if not args.png:
        return 0

    width, height = (int(v) for v in args.size.split("x"))
    view = CreateView("RenderView")
    view.ViewSize = [width, height]
    view.ViewTime = float(times[last])
    view.OrientationAxesVisibility = 1
    view.Background = [1.0, 1.0, 1.0]
    try:  # ParaView >= 5.10 uses a palette unless told otherwise
        view.UseColorPaletteForBackground = 0
    except AttributeError:
        pass
    glyph = Glyph(Input=calc, GlyphType="Sphere")
    glyph.ScaleArray = ["POINTS", "radius"]
    glyph.ScaleFactor = 2.0  # the unit-diameter sphere source scaled to the particle radius
    glyph.OrientationArray = ["POINTS", "No orientation array"]
    glyph.GlyphMode = "All Points"
    glyph.GlyphType.ThetaResolution = 12
    glyph.GlyphType.PhiResolution = 8
    glyph.UpdatePipeline(float(times[last]))
    ng = glyph.GetDataInformation().GetNumberOfPoints()
    disp = Show(glyph, view)
    ColorBy(disp, ("POINTS", "speed"))
    lut = GetColorTransferFunction("speed")
    lut.ApplyPreset("Viridis (matplotlib)", True)
    top_colour = float(np.quantile(speed, 0.995))  # a few fast surface particles saturate
    lut.RescaleTransferFunction(0.0, top_colour)
    lut.AutomaticRescaleRangeMode = "Never"
    disp.SetScalarBarVisibility(view, True)
    sb = GetScalarBar(lut, view)
    sb.Title = "speed (m/s)"
    sb.ComponentTitle = ""
    sb.TitleColor = sb.LabelColor = [0.0, 0.0, 0.0]
    Render(view)  # the first Render resets the camera: place it afterwards
    # From above, tilted 50 degrees from the axis side, the outward radial direction of the
    # wedge's mean azimuth pointing up in the picture: the rotating outer part at the top.
    cx, cy = float(np.mean(pos[:, 0])), float(np.mean(pos[:, 1]))
    cz = float(np.mean(z))
    radial = np.array([cx, cy]) / max(1e-30, float(np.hypot(cx, cy)))
    tilt = np.radians(50.0)
    span = float(max(np.ptp(pos[:, 0]), np.ptp(pos[:, 1])))
    view.CameraFocalPoint = [cx, cy, cz]
    view.CameraPosition = [cx - np.sin(tilt) * 3 * span * radial[0],
                           cy - np.sin(tilt) * 3 * span * radial[1], cz + np.cos(tilt) * 3 * span]
    view.CameraViewUp = [float(radial[0]), float(radial[1]), 0.0]
    view.ResetCamera(False)
    Render(view)
    SaveScreenshot(args.png, view, ImageResolution=[width, height])
    ok(f"rendered {n} spheres ({ng} glyph points) coloured by speed (0 .. {top_colour:.3g} m/s, "
       f"the 99.5th percentile) at t = {times[last]:.6g} s -> {args.png}")
    # Delete the proxies while the X connection is still up: left to the interpreter's exit,
    # the render window's teardown fails with "X Error ... GLXBadContext" and exit code 1.
    for proxy in list(GetSources().values()):
        Delete(proxy)
    Delete(view)
    return 0


if __name__ == "__main__":
    sys.exit(main())
