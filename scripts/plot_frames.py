#!/usr/bin/python3
"""Quick look at a particle cache: scatter plots of a few frames, coloured by material.

usage: scripts/plot_frames.py OUT_DIR [--frames 0,10,20] [--png FILE]
Needs python3-h5py and python3-matplotlib (Debian). 3D caches are shown projected on x-y.
"""
import argparse
import os

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out_dir")
    ap.add_argument("--frames", default=None, help="comma-separated frame indices (default: 4 evenly spaced)")
    ap.add_argument("--png", default=None)
    a = ap.parse_args()
    with h5py.File(os.path.join(a.out_dir, "particles.h5"), "r") as f:
        names = sorted(f["frames"].keys())
        if a.frames:
            picks = [names[int(k)] for k in a.frames.split(",")]
        else:
            n = len(names)
            picks = [names[min(n - 1, round(k * (n - 1) / 3))] for k in range(4)]
        fig, axes = plt.subplots(1, len(picks), figsize=(4 * len(picks), 3.2), squeeze=False)
        for ax, name in zip(axes[0], picks):
            g = f["frames"][name]
            x = g["position"][...]
            ax.scatter(x[:, 0], x[:, 1], s=0.3, c=g["material"][...], cmap="coolwarm", vmin=0, vmax=2)
            ax.set_title(f"t = {g.attrs['time']:.3f} s")
            ax.set_aspect("equal")
        fig.tight_layout()
        png = a.png or os.path.join(a.out_dir, "frames.png")
        fig.savefig(png, dpi=110)
        print(png)


if __name__ == "__main__":
    main()
