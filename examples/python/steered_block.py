"""A block steered by a script: a paddle (a stiff elastic block) is driven around a circle through a
water tank by setting its particles' velocity before every step, and the water answers through the
grid. The script sums the impulse it gives the paddle (what holding it on its path takes against
the water) and saves frames as .npz (position, velocity, body, id).

    PYTHONPATH=build/python /usr/bin/python3 examples/python/steered_block.py [--end 1.0] [--out steered]

matpoint counts the work done through the writable views (its energy check would otherwise call
the push a blow-up) and takes the new speeds into the next dt.
"""
import argparse
import math
import os

import numpy as np

import matpoint

SCENE = {
    "dim": 2,
    "domain": {"min": [0, 0], "max": [1.0, 0.6]},
    "dx": 0.01,
    "gravity": [0, -9.81],
    "end_time": 1.0,
    "frame_rate": 30,
    "bodies": [
        {"name": "water", "material": "water_fast", "particles_per_cell": 4, "initial_state": "hydrostatic",
         "shape": {"type": "box", "min": [0, 0], "max": [1.0, 0.3]}},
        {"name": "paddle", "material": {"model": "neo_hookean", "density": 1000, "youngs_modulus": 2e6, "poisson_ratio": 0.3},
         "particles_per_cell": 4, "shape": {"type": "box", "min": [0.45, 0.2], "max": [0.55, 0.3]}},
    ],
}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--end", type=float, default=1.0)
    ap.add_argument("--radius", type=float, default=0.1, help="radius of the paddle's circle [m]")
    ap.add_argument("--period", type=float, default=1.0, help="one turn [s]")
    ap.add_argument("--out", default="steered")
    ap.add_argument("--threads", type=int, default=0)
    a = ap.parse_args()
    sim = matpoint.Simulation(SCENE, threads=a.threads)
    paddle = sim.bodies.index("paddle")
    omega = 2 * math.pi / a.period
    os.makedirs(a.out, exist_ok=True)
    frame, next_frame = 0, 0.0
    impulse = np.zeros(2)
    while sim.time < a.end - 1e-12:
        p = sim.particles
        mine = p["body"] == paddle
        t = sim.time
        # The paddle's velocity on a circle of `radius` about its start (centre below it).
        target = a.radius * omega * np.array([math.cos(omega * t), -math.sin(omega * t)])
        v = p["velocity"]
        m = p["mass"][mine]
        impulse += ((target - v[mine]) * m[:, None]).sum(axis=0)  # what the script adds
        v[mine] = target
        del p, v  # views are read again after each step
        sim.step()
        if sim.time >= next_frame - 1e-12:
            q = sim.particles
            np.savez(os.path.join(a.out, "frame_%04d.npz" % frame), time=sim.time, position=q["position"],
                     velocity=q["velocity"], body=q["body"], id=q["id"])
            print("t = %.3f s  paddle at %s  impulse given %s N s" % (
                sim.time, np.round(q["position"][q["body"] == paddle].mean(axis=0), 3), np.round(impulse, 4)))
            frame += 1
            next_frame += 1.0 / 30
    print("%d frames in %s/ (frame_NNNN.npz: position, velocity, body, id)" % (frame, a.out))


if __name__ == "__main__":
    main()
