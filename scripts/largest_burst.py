"""Where a crackle run's largest burst (the failure event) starts and how far it spreads: the
mean height and radial distance of the midpoints of its first 5 % of breaks and of all of them,
and their spread in height, at the positions the breaks were logged at.

A band that forms by a front running across the sample starts at one place and stays thin; a
collapse of a whole region spreads over it at once. For a uniform spread over the full height
the standard deviation is 0.29 H.

Usage: python3 scripts/largest_burst.py RUN_DIR [RUN_DIR ...]
Reads RUN_DIR/breaks.csv, RUN_DIR/bursts.csv and RUN_DIR/summary.json (docs/outputs.md).
"""
import csv
import json
import math
import sys


def stats(points, height, radius):
    n = len(points)
    z = [p[2] / height for p in points]
    mz = sum(z) / n
    sz = math.sqrt(sum((x - mz) ** 2 for x in z) / n)
    cx = sum(p[0] for p in points) / n
    cy = sum(p[1] for p in points) / n
    return mz, sz, math.hypot(cx, cy) / radius


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    print("run | largest burst | at ε/ε_c | first 5 %: z/H, sd, r/R of the centroid | all: z/H, sd, r/R")
    for run in sys.argv[1:]:
        with open(run + "/summary.json") as f:
            s = json.load(f)
        with open(run + "/bursts.csv") as f:
            big = max(csv.DictReader(f), key=lambda b: int(b["size"]))
        with open(run + "/breaks.csv") as f:
            pts = [
                (float(r["x"]), float(r["y"]), float(r["z"]))
                for r in csv.DictReader(f)
                if r["burst"] == big["id"]
            ]
        h, rad = s["height_m"], s["diameter_m"] / 2
        first = stats(pts[: max(10, len(pts) // 20)], h, rad)
        whole = stats(pts, h, rad)
        print(
            f"{run} | {big['size']} | {float(big['strain']) / s['peak_strain']:.3f} | "
            f"{first[0]:.2f}, {first[1]:.2f}, {first[2]:.2f} | {whole[0]:.2f}, {whole[1]:.2f}, {whole[2]:.2f}"
        )


if __name__ == "__main__":
    main()
