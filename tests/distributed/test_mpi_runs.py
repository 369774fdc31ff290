#!/usr/bin/env python3
"""Distributed runs (mpirun) against the single process, bit for bit (distributed/decomposition.h).

usage: test_mpi_runs.py MATPOINT SOURCE_DIR CASE    (ctest registers one test per CASE)

Each case runs the scene on one process (1 thread, the reference), then under `mpirun -np N` for
the rank counts it names, and requires every dataset of every frame of particles.h5 and every
column of stats.csv but the wall time to be the same bits (scripts/compare_runs.py). Exits 77 (ctest:
skipped) where there is no mpirun or matpoint was built without MPI.

Cases:
  cross_2d   jelly, sand (plastic state, kept stress) and weakly compressible water collide across
             the ranks' borders past a collider; N = 1, 2, 3, 4, and 2 ranks x 2 threads
  flip_2d    the same scene with FLIP (the old grid velocities travel with the halo); N = 2, 3
  mesh_3d    a jelly block on a mesh collider (meshes/torus.obj), 3D; N = 2, 4
  swap_2d    two blocks swap ends of a strip, never repartitioned: on 2 ranks every particle
             migrates; on 4, three ranks hold no particles while the blocks cross the middle
  failure    a blow-up on 3 ranks: exit 3 within seconds, one line naming the rank, step and the
             particle the single process names, the frames before it readable and identical; a
             projection liquid on 2 ranks refused (exit 2, one line naming the body, nothing written)
  disks_2d   scenes/colliding_disks_2d.json to t = 0.25 s on 2 ranks: a wall leaves particles within an
             ulp of a half cell, where the sort's block and the batched transfers' stencil once
             disagreed (a stencil outside its block's window; NaN at step 153 on 2 ranks)
  resume     a 2-rank run killed (SIGKILL of one rank) at a random moment, resumed on 3 ranks:
             the whole cache the single process's
"""
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time

MATPOINT, SOURCE, CASE = sys.argv[1], sys.argv[2], sys.argv[3]
SCENES = os.path.join(SOURCE, "tests", "distributed")
COMPARE = os.path.join(SOURCE, "scripts", "compare_runs.py")
ENV = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
           OMPI_MCA_rmaps_base_oversubscribe="1")
WORK = tempfile.mkdtemp(prefix=f"matpoint_mpi_{CASE}_")


def fail(why):
    print(f"FAILED ({CASE}): {why}")
    sys.exit(1)


def run(args, np=None, threads=1, timeout=300, expect=0):
    """matpoint ARGS, under mpirun -np NP where given; returns (stdout, stderr)."""
    cmd = [MATPOINT] + args + ["--threads", str(threads)]
    if np is not None:
        cmd = ["mpirun", "-np", str(np)] + cmd
    p = subprocess.run(cmd, env=ENV, capture_output=True, text=True, timeout=timeout)
    if expect is not None and p.returncode != expect:
        fail(f"{' '.join(cmd)}: exit {p.returncode}, expected {expect}\n{p.stdout}\n{p.stderr}")
    return p.stdout, p.stderr, p.returncode


def scene(name):
    return os.path.join(SCENES, name + ".json")


def out(name):
    return os.path.join(WORK, name)


def same(a, b, stats=True):
    p = subprocess.run(["/usr/bin/python3", COMPARE, a, b] + (["--stats"] if stats else []), capture_output=True, text=True)
    if p.returncode != 0:
        fail(p.stdout + p.stderr)
    print(f"  {os.path.basename(b)}: identical to {os.path.basename(a)}")


def summary_count(text, what):
    m = re.search(r"(\d+) " + what, text)
    if not m:
        fail(f"no '{what}' in the run summary:\n{text}")
    return int(m.group(1))


def against_single(name, ranks, extra=(), hybrid=False, path=None):
    path = path or scene(name)
    ref = out(name + "_single")
    run(["run", path, "--out", ref, "--force", "--quiet"] + list(extra))
    outputs = {}
    for n in ranks:
        o = out(f"{name}_np{n}")
        outputs[n], _, _ = run(["run", path, "--out", o, "--force", "--quiet"] + list(extra), np=n)
        same(ref, o)
    if hybrid:
        o = out(f"{name}_np2_threads2")
        run(["run", path, "--out", o, "--force", "--quiet"] + list(extra), np=2, threads=2)
        same(ref, o)
    return outputs


def particles_of(summary):
    return int(re.search(r"frames of (\d+) particles", summary).group(1))


def case_swap():
    outputs = against_single("swap_blocks_2d", [2, 3, 4])
    n = particles_of(outputs[2])
    migrations = summary_count(outputs[2], "particle migrations")
    print(f"  2 ranks: {migrations} migrations of {n} particles")
    if migrations < n:
        fail(f"on 2 ranks every particle must migrate once at least: {migrations} migrations of {n} particles")
    empty = summary_count(outputs[4], "rank-steps without particles")
    print(f"  4 ranks: {empty} rank-steps without particles")
    if empty == 0:
        fail("on 4 ranks some rank must hold no particles while the blocks cross the middle")
    if summary_count(outputs[4], "repartitions") != 0:
        fail("solver.rebalance 1e9: no repartition expected")


def case_failure():
    blowup = os.path.join(WORK, "blowup.json")
    with open(blowup, "w") as f:  # fixed dt 20x the sound-speed limit (as tests/app's blow-up test)
        f.write('{"dim": 2, "domain": {"min": [0, 0], "max": [0.5, 0.5]}, "dx": 0.025, "gravity": [0, -9.81],'
                ' "end_time": 1.0, "frame_rate": 100, "solver": {"dt": 2e-3},'
                ' "bodies": [{"name": "slab", "velocity": [0, -2],'
                ' "material": {"model": "neo_hookean", "density": 1000, "youngs_modulus": 1e7, "poisson_ratio": 0.3},'
                ' "shape": {"type": "box", "min": [0.1, 0.1], "max": [0.4, 0.2]}}]}')
    ref, dist = out("blowup_single"), out("blowup_np3")
    _, err1, _ = run(["run", blowup, "--out", ref, "--force", "--quiet"], expect=3)
    t0 = time.time()
    _, err3, _ = run(["run", blowup, "--out", dist, "--force", "--quiet"], np=3, expect=3)
    took = time.time() - t0
    lines = [l for l in err3.splitlines() if l.startswith("matpoint:")]
    print(f"  single: {err1.strip()}\n  3 ranks ({took:.1f} s): {' | '.join(lines)}")
    if len(lines) != 1:
        fail(f"expected one matpoint line, got {len(lines)}:\n{err3}")
    m1 = re.search(r"step (\d+), t=\S+ s, particle (\d+)", err1)
    m3 = re.search(r"rank (\d+): step (\d+), t=\S+ s, particle (\d+)", lines[0])
    if not m1 or not m3:
        fail(f"the failure must name the rank, step and particle:\n{err1}\n{lines[0]}")
    if (m1.group(1), m1.group(2)) != (m3.group(2), m3.group(3)):
        fail(f"the single process failed at step {m1.group(1)} on particle {m1.group(2)}, 3 ranks at step "
             f"{m3.group(2)} on particle {m3.group(3)}")
    same(ref, dist)  # the frames written before the failure
    # A projection liquid is not distributed yet: refused on rank 0, one line naming the body, exit 2.
    refused = out("projection_np2")
    _, err, _ = run(["run", os.path.join(SOURCE, "scenes", "dam_break_2d_projection.json"), "--out", refused, "--quiet"],
                    np=2, expect=2)
    lines = [l for l in err.splitlines() if l.startswith("matpoint:")]
    print(f"  projection liquid on 2 ranks: {' | '.join(lines)}")
    if len(lines) != 1 or "body \"" not in lines[0] or "not distributed" not in lines[0]:
        fail(f"expected one line naming the body:\n{err}")
    if os.path.exists(os.path.join(refused, "particles.h5")):
        fail("a refused scene must write nothing")


def case_resume():
    name = "bodies_cross_2d"
    extra = ["--set", "/dx=0.01", "--set", "/end_time=0.6"]
    ref = out("resume_single")
    run(["run", scene(name), "--out", ref, "--force", "--quiet", "--checkpoint-every", "1"] + extra)
    dist = out("resume_np2")
    cmd = ["mpirun", "-np", "2", MATPOINT, "run", scene(name), "--out", dist, "--force", "--quiet",
           "--checkpoint-every", "1", "--threads", "1"] + extra
    job = subprocess.Popen(cmd, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    # A random moment after the first checkpoint (or, rarely, before it: then resume starts over).
    checkpoint = os.path.join(dist, "checkpoint.h5")
    t0 = time.time()
    while not os.path.exists(checkpoint) and job.poll() is None and time.time() - t0 < 60:
        time.sleep(0.01)
    delay = random.uniform(0.0, 1.0)
    time.sleep(delay)
    if job.poll() is not None:
        fail(f"the run ended before it could be killed ({delay:.2f} s after its first checkpoint); make it longer")
    ranks = subprocess.run(["pgrep", "-P", str(job.pid)], capture_output=True, text=True).stdout.split()
    victim = [r for r in ranks if "matpoint" in open(f"/proc/{r}/cmdline").read()][0]
    os.kill(int(victim), signal.SIGKILL)
    t_kill = time.time()
    try:
        job.wait(timeout=30)
    except subprocess.TimeoutExpired:
        job.kill()
        fail("the job was still running 30 s after one of its ranks was killed")
    print(f"  killed rank process {victim} {delay:.2f} s after the first checkpoint; the job ended "
          f"{time.time() - t_kill:.1f} s later with exit {job.returncode}")
    if job.returncode == 0:
        fail("a job with a killed rank must not exit 0")
    stdout, err, _ = run(["resume", dist], np=3)
    print("  resumed on 3 ranks: " + next((l for l in err.splitlines() if "resuming" in l), "(quiet)"))
    same(ref, dist)


CASES = {
    "cross_2d": lambda: against_single("bodies_cross_2d", [1, 2, 3, 4], hybrid=True),
    "flip_2d": lambda: against_single("bodies_cross_2d", [2, 3], extra=["--set", "/solver/transfer=flip"]),
    "mesh_3d": lambda: against_single("mesh_collider_3d", [2, 4]),
    "swap_2d": case_swap,
    "disks_2d": lambda: against_single("colliding_disks_2d", [2], extra=["--set", "/end_time=0.25"],
                                       path=os.path.join(SOURCE, "scenes", "colliding_disks_2d.json")),
    "failure": case_failure,
    "resume": case_resume,
}


def main():
    if CASE not in CASES:
        sys.exit(f"unknown case {CASE}; known: {', '.join(CASES)}")
    if not shutil.which("mpirun"):
        print("skipped: no mpirun (Debian: openmpi-bin)")
        sys.exit(77)
    version = subprocess.run([MATPOINT, "--version"], capture_output=True, text=True).stdout
    if "distributed runs: MPI" not in version:
        print(f"skipped: {version.strip()}")
        sys.exit(77)
    print(f"{CASE} (work in {WORK})")
    CASES[CASE]()
    shutil.rmtree(WORK, ignore_errors=True)
    print("passed")


if __name__ == "__main__":
    main()
