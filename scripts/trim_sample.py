"""Cut a sample saved by `crackle sample` flat at both ends, as a core is cut from a block: keep
the grains that lie wholly between `k R_max` above the container's floor and `k R_max` below the
sediment's top, and shift them down so that the lowest cut is z = 0. Both ends are then cuts
through the same bulk, with neither the floor's fines and wall-ordered layers nor the loose
free surface (docs/model-choices.md, Question 24). The sample is `2 k R_max` shorter; the
grains kept keep their radii and order, renumbered 0, 1, 2, … as a sample's ids must be.

Usage: python3 scripts/trim_sample.py SAMPLE_DIR K OUT_DIR
then:  crackle run --preset paper --sample OUT_DIR --seed S ...
Reads SAMPLE_DIR/packing.csv and packing.json (docs/outputs.md); writes the same two files into
OUT_DIR, packing.json with its height, its grain count and "trimmed_rmax": K (R_max the
largest grain's radius; the other statistics there stay the uncut packing's). Refuses to write
into SAMPLE_DIR or over an existing sample.
"""
import sys

import sample_io


def main():
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    src, dst = sys.argv[1], sys.argv[3]
    try:
        k = float(sys.argv[2])
    except ValueError:
        sys.exit(f"trim_sample: K must be a number of R_max, not {sys.argv[2]!r}")
    if not 0 < k < 10:
        sys.exit("trim_sample: K must lie in (0, 10) R_max")
    rows, meta = sample_io.read("trim_sample", src, dst)
    r_max = max(float(r["radius"]) for r in rows)
    lo, hi = k * r_max, meta["height_m"] - k * r_max
    kept = [
        r
        for r in rows
        if float(r["z"]) - float(r["radius"]) >= lo and float(r["z"]) + float(r["radius"]) <= hi
    ]
    meta["height_m"] = hi - lo
    meta["particles"] = len(kept)
    meta["trimmed_rmax"] = k
    sample_io.write(
        dst,
        ([i, r["x"], r["y"], repr(float(r["z"]) - lo), r["radius"]] for i, r in enumerate(kept)),
        meta,
    )
    print(f"{len(kept)} of {len(rows)} grains kept between {lo:.6g} and {hi:.6g} m -> {dst}")


if __name__ == "__main__":
    main()
