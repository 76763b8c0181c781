"""pvbatch check_output.py FILE.xmf EXPECTED.json DIMENSION TIMES PNG

Opens a sphark output the way a ParaView user does (the .xmf next to the .h5) and checks,
for every snapshot: the time values, the number of points (= the particles in the HDF5
snapshot, read independently with h5py into EXPECTED.json by expected.py: h5py's HDF5 and
ParaView's own must not meet in one process), the point-data fields and their value ranges.
Renders the last snapshot coloured by density into PNG (unless "-"). Exit 1 on failure.
"""
import json
import sys
from paraview.simple import (ColorBy, CreateView, GetActiveViewOrCreate, OpenDataFile, Render, ResetCamera,
                             SaveScreenshot, Show)

xmf, h5, dim, times, png = sys.argv[1], sys.argv[2], int(sys.argv[3]), [float(t) for t in sys.argv[4].split(",")], sys.argv[5]
FIELDS = ["density", "id", "internal_energy", "mass", "pressure", "velocity"]


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


reader = OpenDataFile(xmf)
if reader is None:
    fail("ParaView cannot open " + xmf)
tv = list(reader.TimestepValues)
if len(tv) != len(times) or any(abs(a - b) > 1e-12 for a, b in zip(tv, times)):
    fail("time values %s, expected %s" % (tv, times))
snaps = json.load(open(h5))
for k, t in enumerate(tv):
    reader.UpdatePipeline(t)
    info = reader.GetDataInformation()
    n = snaps[k]["n"]
    if info.GetNumberOfPoints() != n:
        fail("t = %g: %d points, the snapshot has %d particles" % (t, info.GetNumberOfPoints(), n))
    keys = sorted(reader.PointData.keys())
    if keys != FIELDS:
        fail("t = %g: fields %s, expected %s" % (t, keys, FIELDS))
    for name in ["density", "pressure", "internal_energy"]:
        lo, hi = reader.PointData[name].GetRange()
        flo, fhi = snaps[k][name]
        if abs(lo - flo) > 1e-12 * abs(hi) or abs(hi - fhi) > 1e-12 * abs(hi):
            fail("t = %g: %s range [%g, %g], the file [%g, %g]" % (t, name, lo, hi, flo, fhi))
    if reader.PointData["velocity"].GetNumberOfComponents() != dim:
        fail("velocity has %d components in ParaView, expected %d" % (reader.PointData["velocity"].GetNumberOfComponents(), dim))
    # Geometry: ParaView's points are the particle positions (x, y, 0 padded).
    b = info.GetBounds()
    for d in range(dim):
        plo, phi = snaps[k]["position"][d]
        if abs(b[2 * d] - plo) > 1e-12 or abs(b[2 * d + 1] - phi) > 1e-12:
            fail("t = %g: bounds %s, positions on axis %d in [%g, %g]" % (t, b, d, plo, phi))
    print("t = %-5g %6d points, fields %s, density in [%.4g, %.4g]" % (t, n, ",".join(keys), *reader.PointData["density"].GetRange()))

if png != "-":
    view = CreateView("RenderView")
    view.ViewSize = [1200, 240]
    view.OrientationAxesVisibility = 0
    reader.UpdatePipeline(tv[-1])
    view.ViewTime = tv[-1]
    disp = Show(reader, view)
    disp.SetRepresentationType("Points")
    disp.PointSize = 4
    ColorBy(disp, ("POINTS", "density"))
    disp.RescaleTransferFunctionToDataRange(True, False)
    disp.SetScalarBarVisibility(view, True)
    ResetCamera(view)
    if dim == 2:  # the strip of the 2D shock tube: fill the image
        view.CameraParallelProjection = 1
        view.CameraParallelScale = 0.2
    Render(view)
    SaveScreenshot(png, view, ImageResolution=[1200, 240])
    print("rendered", png)
print("PASS: ParaView reads %s: %d snapshots" % (xmf, len(tv)))
