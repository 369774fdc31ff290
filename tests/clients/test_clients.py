"""The real clients open a matpoint run: Debian's Blender (tools/blender/matpoint_blender.py) and
ParaView's pvpython (the XDMF sidecar, the .pvd export, tools/paraview/open_cache.py).

    /usr/bin/python3 tests/clients/test_clients.py MATPOINT_BINARY SOURCE_DIR blender|paraview

Both run one small 3D run (the default scene at dx = 0.05 to t = 0.25 s: water and jelly, 7
frames) into a temporary folder, with the exports each client reads, then start the client on it
(blender_check.py, paraview_check.py hold the checks) and print what it measured. Exit 77 (a skip
in ctest) where the client is not installed; scripts/test installs them.
"""
import json
import os
import shutil
import subprocess
import sys
import tempfile

import h5py
import numpy as np

BINARY, SOURCE, CASE = sys.argv[1], sys.argv[2], sys.argv[3]
HERE = os.path.dirname(os.path.abspath(__file__))


def run(args, **kw):
    p = subprocess.run(args, capture_output=True, text=True, **kw)
    if p.returncode != 0:
        sys.exit("%s: exit %d\n%s\n%s" % (" ".join(args), p.returncode, p.stdout[-4000:], p.stderr[-4000:]))
    return p


def small_run(work):
    out = os.path.join(work, "run")
    run([BINARY, "run", os.path.join(SOURCE, "scenes", "default.json"), "--out", out, "--quiet",
         "--set", "/dx=0.05", "--set", "/end_time=0.25"])
    return out


def checked(p):
    lines = [l for l in p.stdout.splitlines() if l.startswith("MATPOINT_CHECK ")]
    if not lines:
        sys.exit("no MATPOINT_CHECK line:\n" + p.stdout[-4000:] + p.stderr[-4000:])
    return json.loads(lines[-1][len("MATPOINT_CHECK "):])


def case_blender(work):
    blender = shutil.which("blender")
    if not blender:
        print("blender is not installed (apt-get install blender; scripts/test installs it)")
        sys.exit(77)
    out = small_run(work)
    run([BINARY, "export", out, "--format", "obj", "--out", os.path.join(out, "surface_obj")])
    run([BINARY, "export", out, "--format", "vdb", "--out", os.path.join(out, "surface_vdb")])
    p = run([blender, "-b", "--factory-startup", "--python-exit-code", "1",
             "--python", os.path.join(SOURCE, "tools", "blender", "matpoint_blender.py"),
             "--python", os.path.join(HERE, "blender_check.py"), "--", out])
    r = checked(p)
    print("Blender %s imported %d particles x %d frames: import %.3f s, %.1f ms per frame change; "
          "surface faces %s" % (r["blender"], r["particles"], r["frames"], r["import_seconds"],
                               1e3 * r["seconds_per_frame"], r["surface_faces"]))


def case_paraview(work):
    pvpython = shutil.which("pvpython")
    if not pvpython:
        print("pvpython is not installed (apt-get install python3-paraview; scripts/test installs it)")
        sys.exit(77)
    out = small_run(work)
    run([BINARY, "export", out, "--format", "vtk", "--out", os.path.join(out, "vtk")])
    reference = {"frames": {}}
    with h5py.File(os.path.join(out, "particles.h5"), "r") as f:
        names = sorted(f["frames"].keys())
        reference["times"] = [float(f["frames"][k].attrs["time"]) for k in names]
        reference["count"] = int(f["frames"][names[0]]["id"].shape[0])
        for k in (0, len(names) - 1):
            g = f["frames"][names[k]]
            reference["frames"][str(k)] = {"position_sum": [float(s) for s in np.sum(g["position"][()], axis=0)],
                                           "J_sum": float(np.sum(g["J"][()]))}
    ref_file = os.path.join(work, "reference.json")
    with open(ref_file, "w") as f:
        json.dump(reference, f)
    command = [pvpython, os.path.join(HERE, "paraview_check.py"), out, ref_file]
    server = None
    env = dict(os.environ)
    if not env.get("DISPLAY"):
        if not shutil.which("Xvfb"):
            print("Xvfb is not installed (apt-get install xvfb; scripts/test installs it)")
            sys.exit(77)
        server, env["DISPLAY"] = virtual_display()
    try:
        r = checked(run(command, env=env))
    finally:
        if server:
            server.terminate()
            server.wait()
    print("ParaView %s: %d points x %d frames, arrays %s" % (r["paraview"], r["points"], r["frames"], r["arrays"]))


def virtual_display():
    """An Xvfb server on a free display, once it accepts connections (-displayfd: it writes its
    display number when ready). -noreset: pvpython opens and closes a first connection to test
    OpenGL, and a server that resets when its last client leaves refuses the render window's
    connection in that gap ("bad X server connection", abort: 1 of 8 runs without it, 0 of 12 with)."""
    r, w = os.pipe()
    server = subprocess.Popen(["Xvfb", "-displayfd", str(w), "-screen", "0", "1024x768x24", "-nolisten", "tcp", "-noreset"],
                              pass_fds=(w,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(w)
    number = b""
    while not number.endswith(b"\n"):
        chunk = os.read(r, 16)
        if not chunk:
            sys.exit("Xvfb exited before it took a display (exit %s)" % server.wait())
        number += chunk
    os.close(r)
    return server, ":" + number.decode().strip()


work = tempfile.mkdtemp(prefix="matpoint_clients_")
try:
    {"blender": case_blender, "paraview": case_paraview}[CASE](work)
finally:
    shutil.rmtree(work, ignore_errors=True)
