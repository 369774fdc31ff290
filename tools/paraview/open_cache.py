"""Open a matpoint run in ParaView: the particles coloured by speed (or another attribute), saved as
a picture and/or a state file that the ParaView GUI opens (File > Load State).

    pvpython tools/paraview/open_cache.py out/default --picture default.png
    pvpython tools/paraview/open_cache.py out/default/ply/particles.pvd --color-by material --state default.pvsm
    pvpython tools/paraview/open_cache.py out/default --frame 12 --size 1280x720 --picture f12.png

RUN is a run folder (its particles.xdmf), an .xdmf file, or the .pvd series `matpoint export RUN
--format vtk` writes. --frame K picks the frame (negative from the end; default the last).
Without a display, run it under xvfb-run (Debian's ParaView renders through X).
"""
import argparse
import os
import sys

from paraview import simple as pv

ATTRIBUTES = ("speed", "material", "body", "J", "mass", "plastic")


def data_file(path):
    """The file to open for a run folder (particles.xdmf) or a file given as is."""
    if os.path.isdir(path):
        xdmf = os.path.join(path, "particles.xdmf")
        if not os.path.exists(xdmf):
            raise SystemExit("open_cache.py: %s: no particles.xdmf (a matpoint run folder?)" % path)
        return xdmf
    if not os.path.exists(path):
        raise SystemExit("open_cache.py: %s: no such file" % path)
    return path


def open_cache(path):
    """The reader of a run's particles (XDMF or .pvd), with a 'speed' array (|velocity|) added.
    Returns (reader, source with speed, the time steps)."""
    path = data_file(path)
    if path.endswith(".pvd"):
        reader = pv.PVDReader(FileName=path)
    else:
        reader = pv.XDMFReader(FileNames=[path])
    reader.UpdatePipelineInformation()
    times = list(reader.TimestepValues) if reader.TimestepValues is not None else []
    if not isinstance(times, list):
        times = [times]
    speed = pv.Calculator(Input=reader, ResultArrayName="speed", Function="mag(velocity)")
    return reader, speed, times


def frame_time(times, k):
    if not times:
        return 0.0
    if not -len(times) <= k < len(times):
        raise SystemExit("open_cache.py: --frame %d: the run has frames 0..%d" % (k, len(times) - 1))
    return times[k]


def show(source, times, color_by="speed", frame=-1, size=(1280, 720)):
    """Shows `source` at frame `frame` coloured by `color_by` in a new render view; returns the view."""
    t = frame_time(times, frame)
    view = pv.CreateView("RenderView")
    view.ViewSize = list(size)
    view.ViewTime = t
    view.OrientationAxesVisibility = 0
    display = pv.Show(source, view)
    display.SetRepresentationType("Points")
    display.PointSize = 3
    source.UpdatePipeline(t)
    arrays = source.PointData.keys()
    if color_by not in arrays:
        raise SystemExit("open_cache.py: --color-by %s: the run has %s" % (color_by, ", ".join(arrays)))
    pv.ColorBy(display, ("POINTS", color_by))
    display.RescaleTransferFunctionToDataRange(True, False)
    display.SetScalarBarVisibility(view, True)
    lut = pv.GetColorTransferFunction(color_by)
    lut.ApplyPreset("Viridis (matplotlib)" if color_by in ("speed", "J", "plastic", "mass") else "Rainbow Uniform", True)
    bounds = source.GetDataInformation().GetBounds()
    if bounds[5] > bounds[4]:  # 3D: from azimuth 35, elevation 25 degrees, as `matpoint render`
        camera = view.GetActiveCamera()
        camera.Azimuth(35)
        camera.Elevation(25)
    view.ResetCamera()
    pv.Render(view)
    return view


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("run", help="run folder, .xdmf or .pvd")
    p.add_argument("--color-by", default="speed", choices=ATTRIBUTES)
    p.add_argument("--frame", type=int, default=-1)
    p.add_argument("--size", default="1280x720")
    p.add_argument("--picture", help="PNG file to save")
    p.add_argument("--state", help="ParaView state file (.pvsm) to save")
    a = p.parse_args(argv)
    try:
        size = tuple(int(v) for v in a.size.lower().split("x"))
        assert len(size) == 2 and min(size) > 0
    except (ValueError, AssertionError):
        raise SystemExit("open_cache.py: --size %s: expected WxH, e.g. 1280x720" % a.size)
    _, source, times = open_cache(a.run)
    view = show(source, times, a.color_by, a.frame, size)
    if a.picture:
        pv.SaveScreenshot(a.picture, view, ImageResolution=list(size))
        print("picture: %s" % a.picture)
    if a.state:
        pv.SaveState(a.state)
        print("state: %s" % a.state)
    if not a.picture and not a.state:
        print("%s: %d frames, arrays %s (nothing saved: pass --picture or --state)" % (
            data_file(a.run), len(times), ", ".join(source.PointData.keys())))
    # The view goes before the interpreter does: left to pvpython's exit, its GL context is torn
    # down after the X connection and the process aborts (GLXBadContext under xvfb-run).
    pv.Delete(view)
    del view
    return 0


if __name__ == "__main__":
    sys.exit(main())
