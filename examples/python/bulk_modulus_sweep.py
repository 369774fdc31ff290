"""A parameter sweep: the 2D dam break with the water's bulk modulus from 0.25 to 25 MPa, the surge
front x(t) of each against Martin & Moyce's (1952) measurements, plotted into one picture.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/bulk_modulus_sweep.py [--dx 0.01] [--out sweep.png]

The front is the largest x of the water particles on the floor (y < 2 dx), in units of the column
width a = 0.2 m against the time in units of sqrt(a / g); stiffer water takes smaller steps (sound
speed sqrt(K / rho)), so the run time grows as sqrt(K). The printed table gives both.
"""
import argparse
import os
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import matpoint  # noqa: E402

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
A, G = 0.2, 9.81
# Martin & Moyce 1952, n^2 = 2: front Z = x / a against T = t sqrt(2 g / a), their Table 2 (the
# whole table from ../shared/reference where it is present, else its first ten rows).
REFERENCE = os.path.join(ROOT, "..", "shared", "reference", "dam_break_martin_moyce_1952.csv")
MARTIN_MOYCE = [(0.41, 1.11), (0.84, 1.22), (1.19, 1.44), (1.43, 1.67), (1.63, 1.89), (1.83, 2.11),
                (1.98, 2.33), (2.20, 2.56), (2.32, 2.78), (2.51, 3.00)]


def front(sim):
    p = sim.particles
    x, dx = p["position"], sim.dx
    on_floor = x[:, 1] < 2 * dx
    return float(x[on_floor, 0].max()) if on_floor.any() else 0.0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dx", type=float, default=0.01)
    ap.add_argument("--end", type=float, default=0.35, help="end time [s]")
    ap.add_argument("--moduli", default="2.5e5,2.5e6,2.5e7", help="bulk moduli [Pa], comma separated")
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--out", default="bulk_modulus_sweep.png")
    a = ap.parse_args()
    scene = os.path.join(ROOT, "scenes", "dam_break_2d.json")
    fig, ax = plt.subplots(figsize=(7, 4.5))
    print("bulk modulus [Pa]  steps  run time [s]  front at t = %.2f s [m]" % a.end)
    for K in [float(k) for k in a.moduli.split(",")]:
        water = {"model": "volumetric_fluid", "density": 1000, "bulk_modulus": K}
        sim = matpoint.Simulation(scene, set={"/dx": a.dx, "/bodies/0/material": water}, threads=a.threads)
        times, fronts = [0.0], [front(sim)]
        start = time.perf_counter()
        steps = 0
        for t in np.arange(0.01, a.end + 1e-9, 0.01):
            steps += sim.advance_to(float(t))["steps"]
            times.append(sim.time)
            fronts.append(front(sim))
        took = time.perf_counter() - start
        print("%17.3g  %5d  %12.2f  %.4f" % (K, steps, took, fronts[-1]))
        T = np.array(times) * np.sqrt(2 * G / A)
        ax.plot(T, np.array(fronts) / A, label="K = %.3g Pa (%d steps, %.1f s)" % (K, steps, took))
    ref = np.loadtxt(REFERENCE, delimiter=",", comments="#", skiprows=5) if os.path.exists(REFERENCE) else np.array(MARTIN_MOYCE)
    ref = ref[ref[:, 0] <= a.end * np.sqrt(2 * G / A)]
    ax.plot(ref[:, 0], ref[:, 1], "ko", label="Martin & Moyce 1952")
    ax.set_xlabel("T = t sqrt(2g/a)")
    ax.set_ylabel("front Z = x / a")
    ax.set_title("dam break, dx = %g m: front against bulk modulus" % a.dx)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(a.out, dpi=120)
    print("picture: " + a.out)


if __name__ == "__main__":
    main()
