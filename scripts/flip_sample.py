"""Mirror a sample saved by `crackle sample` in its height, z -> H0 - z, so that the end the
sediment grew to (its rough free surface) becomes the bottom, held fixed during compression,
and the container's flat floor the top, which moves: a run of the mirrored sample tells what
in a failure follows the packing and what follows the loading (docs/model-choices.md,
Question 23). The mirror of a packing is as valid a packing (no force in the compression
depends on the handedness), and the grains keep their ids and radii.

Usage: python3 scripts/flip_sample.py SAMPLE_DIR OUT_DIR
then:  crackle run --preset paper --sample OUT_DIR --seed S ...
Reads SAMPLE_DIR/packing.csv and packing.json (docs/outputs.md); writes the same two files into
OUT_DIR, packing.json with "flipped_z": true added. Refuses to write into SAMPLE_DIR or over an
existing sample.
"""
import csv
import json
import os
import sys


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    src, dst = sys.argv[1], sys.argv[2]
    if os.path.abspath(src) == os.path.abspath(dst):
        sys.exit("flip_sample: OUT_DIR must differ from SAMPLE_DIR")
    if os.path.exists(os.path.join(dst, "packing.csv")):
        sys.exit(f"flip_sample: {dst} already holds a sample; choose another OUT_DIR")
    with open(os.path.join(src, "packing.json")) as f:
        meta = json.load(f)
    height = meta["height_m"]
    with open(os.path.join(src, "packing.csv")) as f:
        rows = list(csv.DictReader(f))
    os.makedirs(dst, exist_ok=True)
    with open(os.path.join(dst, "packing.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["id", "x", "y", "z", "radius"])
        for r in rows:
            w.writerow([r["id"], r["x"], r["y"], repr(height - float(r["z"])), r["radius"]])
    meta["flipped_z"] = True
    with open(os.path.join(dst, "packing.json"), "w") as f:
        json.dump(meta, f, indent=2)
    print(f"{len(rows)} grains mirrored in z (H0 = {height} m) -> {dst}")


if __name__ == "__main__":
    main()
