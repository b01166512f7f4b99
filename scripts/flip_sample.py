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
import sys

import sample_io


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    src, dst = sys.argv[1], sys.argv[2]
    rows, meta = sample_io.read("flip_sample", src, dst)
    height = meta["height_m"]
    meta["flipped_z"] = True
    sample_io.write(
        dst,
        ([r["id"], r["x"], r["y"], repr(height - float(r["z"])), r["radius"]] for r in rows),
        meta,
    )
    print(f"{len(rows)} grains mirrored in z (H0 = {height} m) -> {dst}")


if __name__ == "__main__":
    main()
