"""Run by pvpython (under xvfb-run without a display) from tests/clients/test_clients.py:

    pvpython tests/clients/paraview_check.py RUN TIMES_JSON

Opens RUN/particles.xdmf and RUN/vtk/particles.pvd with tools/paraview/open_cache.py and checks
each against the cache: the frame times, the point count and the arrays at the first and last
frame, and their values (position, J) against RUN/reference.json; then saves a picture and a state
file through the script's command line and checks them. Prints "MATPOINT_CHECK {json}"; a failed
check raises (non-zero exit).
"""
import json
import os
import sys

from paraview import servermanager as sm
from paraview import simple as pv
from vtkmodules.numpy_interface import dataset_adapter as dsa
from vtkmodules.vtkIOImage import vtkPNGReader

run, reference_file = sys.argv[1], sys.argv[2]
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools", "paraview"))
import open_cache  # noqa: E402

with open(reference_file) as f:
    reference = json.load(f)  # times, count, and per checked frame: sums of position and J
times = reference["times"]
found = {}


def check(path, expected_arrays):
    reader, speed, got = open_cache.open_cache(path)
    assert len(got) == len(times) and all(abs(a - b) < 1e-9 for a, b in zip(got, times)), (path, got, times)
    for k in (0, len(times) - 1):
        speed.UpdatePipeline(got[k])
        info = speed.GetDataInformation()
        assert info.GetNumberOfPoints() == reference["count"], (path, k, info.GetNumberOfPoints())
        arrays = set(speed.PointData.keys())
        assert expected_arrays <= arrays, (path, sorted(arrays))
        data = dsa.WrapDataObject(sm.Fetch(speed))
        points = data.Points
        if not hasattr(points, "shape"):  # a composite dataset: its one block
            points = points.Arrays[0]
        ref = reference["frames"][str(k)]
        total = [float(points[:, a].sum()) for a in range(points.shape[1])]
        assert all(abs(a - b) <= 1e-6 * max(1.0, abs(b)) for a, b in zip(total, ref["position_sum"])), (path, k, total, ref)
        J = data.PointData["J"]
        if not hasattr(J, "sum"):
            J = J.Arrays[0]
        assert abs(float(J.sum()) - ref["J_sum"]) <= 1e-6 * abs(ref["J_sum"]), (path, k)
        found.setdefault(os.path.basename(path), sorted(arrays))
    pv.Delete(speed)
    pv.Delete(reader)


check(os.path.join(run, "particles.xdmf"), {"velocity", "J", "material", "body", "id", "speed"})
check(os.path.join(run, "vtk", "particles.pvd"), {"velocity", "J", "material", "body", "id", "speed"})

picture, state = os.path.join(run, "paraview.png"), os.path.join(run, "paraview.pvsm")
assert open_cache.main([run, "--color-by", "speed", "--picture", picture, "--state", state, "--size", "320x240"]) == 0
png = vtkPNGReader()
png.SetFileName(picture)
png.Update()
image = png.GetOutput()
assert image.GetDimensions()[:2] == (320, 240), image.GetDimensions()
scalars = dsa.WrapDataObject(image).PointData[0]
assert float(scalars.max()) - float(scalars.min()) > 50  # particles drawn, not a blank picture
with open(state) as f:
    text = f.read()
assert "particles.xdmf" in text and "speed" in text

print("MATPOINT_CHECK " + json.dumps({"arrays": found, "frames": len(times), "points": reference["count"],
                                      "paraview": pv.GetParaViewVersion().__str__()}))
