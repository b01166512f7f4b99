"""When and where a crackle run's damage gathers into its final band. First, all breaks by
tenth of the peak strain, with the share of them inside the final damage band's slab (to be
read against the slab's share of the mass, `band_slab_mass_fraction`). Then how the largest
burst (the failure event) unfolds in space: its breaks in the order they happened, cut into
ten successive parts, each with the share of its breaks inside the slab, the mean distance of its breaks from the band's plane, the
centroid's height and distance from the axis, and the parts' spread in height; and the first
100 breaks' spread, with the time they took and how far an elastic wave runs in it.

A band that grows as a front from a nucleus starts compact (a small spread, the first 100
breaks within a few diameters of each other) and moves; a collapse of a region has every part
spread over it.

Usage: python3 scripts/burst_front.py RUN_DIR [RUN_DIR ...]
Reads RUN_DIR/breaks.csv, RUN_DIR/bursts.csv, RUN_DIR/grains.csv and RUN_DIR/summary.json
(docs/outputs.md); the band must have been found (two residues).
"""
import csv
import json
import math
import sys


def spread(points):
    n = len(points)
    c = [sum(p[i] for p in points) / n for i in range(3)]
    return c, math.sqrt(sum(sum((p[i] - c[i]) ** 2 for i in range(3)) for p in points) / n)


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    for run in sys.argv[1:]:
        with open(run + "/summary.json") as f:
            s = json.load(f)
        if s.get("band_normal") is None:
            print(f"{run}: no band (one residue)")
            continue
        normal, centre = s["band_normal"], s["band_centre"]
        with open(run + "/grains.csv") as f:
            grains = list(csv.DictReader(f))
        pos = {int(g["id"]): [float(g[k]) for k in ("x", "y", "z")] for g in grains}
        d_mean = 2 * sum(float(g["radius"]) for g in grains) / len(grains)
        half = 0.5 * s["band_width_diameters"] * d_mean
        with open(run + "/bursts.csv") as f:
            big = max(csv.DictReader(f), key=lambda b: int(b["size"]))
        with open(run + "/breaks.csv") as f:
            rows = [r for r in csv.DictReader(f) if r["burst"] == big["id"]]
        # Midpoints at the grains' initial positions, where the band is measured.
        mids = [
            [(pos[int(r["grain_a"])][i] + pos[int(r["grain_b"])][i]) / 2 for i in range(3)]
            for r in rows
        ]
        h, rad = s["height_m"], s["diameter_m"] / 2
        with open(run + "/breaks.csv") as f:
            every = list(csv.DictReader(f))
        bins = {}
        for r in every:
            a, b = pos[int(r["grain_a"])], pos[int(r["grain_b"])]
            d = abs(sum(((a[i] + b[i]) / 2 - centre[i]) * normal[i] for i in range(3)))
            k = min(int(10 * float(r["strain"]) / s["peak_strain"]), 15)
            t = bins.setdefault(k, [0, 0])
            t[0] += 1
            t[1] += d < half
        steps = int(big["last_step"]) - int(big["first_step"])
        print(
            f"{run}: largest burst {big['size']} breaks over {steps} steps; band "
            f"{s['band_angle_deg']:.0f} deg, slab mass share {s['band_slab_mass_fraction']:.2f}"
        )
        print(
            "  breaks by ε/ε_c, share in the slab (count): "
            + ", ".join(f"{k / 10:.1f}: {v[1] / v[0]:.2f} ({v[0]})" for k, v in sorted(bins.items()))
        )
        c, sd = spread(mids[:100])
        first_steps = int(rows[min(99, len(rows) - 1)]["step"]) - int(rows[0]["step"])
        # How far an elastic wave runs in that time, in mean diameters.
        wave = first_steps / s["wave_crossing_steps"] * 0.5 * s["diameter_m"] / d_mean
        print(
            f"  first 100 breaks: over {first_steps} steps (a wave runs {wave:.1f} d), spread "
            f"{sd / d_mean:.1f} d, centroid z/H {c[2] / h:.2f}, r/R "
            f"{math.hypot(c[0], c[1]) / rad:.2f}"
        )
        print("  part | in slab | mean |distance| to plane (d) | z/H | r/R | sd z/H")
        n = len(mids)
        for k in range(10):
            part = mids[k * n // 10 : (k + 1) * n // 10]
            dist = [abs(sum((p[i] - centre[i]) * normal[i] for i in range(3))) for p in part]
            c, _ = spread(part)
            mz = c[2]
            sz = math.sqrt(sum((p[2] - mz) ** 2 for p in part) / len(part))
            inside = sum(d < half for d in dist) / len(part)
            print(
                f"  {k + 1:2d} | {inside:.2f} | {sum(dist) / len(dist) / d_mean:.1f} | "
                f"{mz / h:.2f} | {math.hypot(c[0], c[1]) / rad:.2f} | {sz / h:.2f}"
            )


if __name__ == "__main__":
    main()
