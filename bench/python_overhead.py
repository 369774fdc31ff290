"""The Python module's cost per step against the CLI's: the same scene stepped by `matpoint run`
(C++ alone, its stepping time over one frame), by sim.advance_to (the loop in C++, the GIL released and taken back once per step for
Ctrl-C and the progress callback) and by a Python loop of sim.step(), at two sizes, alternating.

    PYTHONPATH=build/python /usr/bin/python3 bench/python_overhead.py [--rounds 3]

Prints microseconds per step and the difference to the CLI's.
"""
import argparse
import json
import os
import re
import subprocess
import tempfile
import time

import matpoint

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")


def scene(ppc, dx):
    return {"dim": 2, "domain": {"min": [0, 0], "max": [0.5, 0.5]}, "dx": dx, "gravity": [0, -9.81], "end_time": 10,
            "solver": {"dt": 1e-4},
            "bodies": [{"name": "jelly", "material": "jelly", "particles_per_cell": ppc,
                        "shape": {"type": "box", "min": [0.15, 0.1], "max": [0.35, 0.3]}}]}


def cli_us_per_step(path, steps, work):
    """`matpoint run` over `steps` steps in one frame: its closing line's steps and seconds
    (the frames' stepping only, as advance_to)."""
    with open(path) as f:
        s = json.load(f)
    s["end_time"], s["frame_rate"] = steps * 1e-4, 1.0 / (steps * 1e-4)
    one = os.path.join(work, "one.json")
    with open(one, "w") as f:
        json.dump(s, f)
    out = subprocess.run([os.path.join(ROOT, "build", "matpoint"), "run", one, "--threads", "1", "--quiet", "--force",
                          "--out", os.path.join(work, "run")], capture_output=True, text=True, check=True).stdout
    m = re.search(r"frames of (\d+) particles .* ([0-9.e+-]+) particle-steps/s", out)
    if not m:
        raise SystemExit("could not read the run's closing line:\n" + out)
    return 1e6 * int(m.group(1)) / float(m.group(2))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--steps", type=int, default=400)
    a = ap.parse_args()
    work = tempfile.mkdtemp()
    for ppc, dx in ((1, 0.025), (4, 0.005)):
        s = scene(ppc, dx)
        path = os.path.join(work, "s.json")
        with open(path, "w") as f:
            json.dump(s, f)
        n = len(matpoint.Simulation(s, threads=1))
        rows = {"cli": [], "advance_to": [], "step": []}
        for _ in range(a.rounds):
            rows["cli"].append(cli_us_per_step(path, a.steps, work))
            sim = matpoint.Simulation(s, threads=1)
            sim.advance_to(10 * 1e-4)
            t0 = time.perf_counter()
            taken = sim.advance_to(sim.time + a.steps * 1e-4)["steps"]
            rows["advance_to"].append(1e6 * (time.perf_counter() - t0) / taken)
            sim = matpoint.Simulation(s, threads=1)
            for _ in range(10):
                sim.step()
            t0 = time.perf_counter()
            for _ in range(a.steps):
                sim.step()
            rows["step"].append(1e6 * (time.perf_counter() - t0) / a.steps)
        best = {k: min(v) for k, v in rows.items()}
        print("%6d particles: CLI %.1f us/step, advance_to %.1f (%+.1f), step() loop %.1f (%+.1f)  [best of %d]" % (
            n, best["cli"], best["advance_to"], best["advance_to"] - best["cli"], best["step"], best["step"] - best["cli"],
            a.rounds))


if __name__ == "__main__":
    main()
