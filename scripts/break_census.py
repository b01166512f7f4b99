"""Where and how a crackle run's beams broke before the peak: the breaks before the strain of
the peak stress, by tenth of the sample's height (bottom to top), the share of them on beams
within 30° of horizontal (at the grains' initial positions; 0.5 for beams of random
orientation), the share of all breaks dominated by the stretching term of paper Eq. 8, and
where all the breaks lie against the final fragments: inside one of the two residues (both
grains in the same residue: a crack the residue kept), or elsewhere (in the band, at a
residue's face, in the small fragments), before and after the peak.

Usage: python3 scripts/break_census.py RUN_DIR
Reads RUN_DIR/breaks.csv, RUN_DIR/grains.csv and RUN_DIR/summary.json (docs/outputs.md).
"""
import csv
import json
import math
import sys


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    run = sys.argv[1]
    with open(run + "/summary.json") as f:
        s = json.load(f)
    peak, height = s["peak_strain"], s["height_m"]
    with open(run + "/grains.csv") as f:
        grains = list(csv.DictReader(f))
    pos = {int(r["id"]): (float(r["x"]), float(r["y"]), float(r["z"])) for r in grains}
    # The residues: the two fragments of largest mass (∝ Σ R³, one density).
    mass = {}
    for r in grains:
        mass[int(r["fragment"])] = mass.get(int(r["fragment"]), 0.0) + float(r["radius"]) ** 3
    residues = sorted(mass, key=mass.get, reverse=True)[:2]
    fragment = {int(r["id"]): int(r["fragment"]) for r in grains}
    inside = {"before": 0, "after": 0}
    elsewhere = {"before": 0, "after": 0}
    tenths, horizontal = [0] * 10, [0] * 10
    stretching = total = 0
    with open(run + "/breaks.csv") as f:
        for r in csv.DictReader(f):
            total += 1
            stretching += r["dominant"] == "stretching"
            when = "before" if float(r["strain"]) < peak else "after"
            fa, fb = fragment[int(r["grain_a"])], fragment[int(r["grain_b"])]
            (inside if fa == fb and fa in residues else elsewhere)[when] += 1
            if when == "after":
                continue
            a, b = pos[int(r["grain_a"])], pos[int(r["grain_b"])]
            k = min(9, max(0, int((a[2] + b[2]) / 2 / height * 10)))
            tenths[k] += 1
            d = [b[i] - a[i] for i in range(3)]
            if abs(d[2]) / math.sqrt(sum(x * x for x in d)) < 0.5:
                horizontal[k] += 1
    before = max(1, sum(tenths))
    print(f"{run}: breaks before the peak (ε < {peak:.5f}) by tenth of the height, bottom to top:")
    print("  " + ", ".join(map(str, tenths)))
    print(f"  on beams within 30° of horizontal: {sum(horizontal) / before:.2f}")
    print(f"  stretching-dominated, of all {total} breaks: {stretching / max(1, total):.2f}")
    n = max(1, total)
    print(
        f"  of all breaks, inside a residue: {inside['before'] / n:.2f} before the peak, "
        f"{inside['after'] / n:.2f} after; elsewhere: {elsewhere['before'] / n:.2f} before, "
        f"{elsewhere['after'] / n:.2f} after"
    )


if __name__ == "__main__":
    main()
