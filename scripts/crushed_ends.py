"""How far a crackle run crushed each end of its sample: the share of the grains of the top
(and bottom) tenth of the sample's height, by their initial positions, that end in fragments
of less than 1 % of the sample's mass (docs/model-choices.md, "top crushed" from Question 27
on). A sample split into two pieces leaves its ends in them (≈ 0); an end ground into small
fragments gives a share near 1.

Usage: python3 scripts/crushed_ends.py RUN_DIR [RUN_DIR ...]
Reads RUN_DIR/grains.csv and RUN_DIR/fragments.csv (docs/outputs.md).
"""
import csv
import sys

# A fragment under this share of the mass counts as debris.
DEBRIS_MASS_FRACTION = 0.01
# The slice of the height, from each end, whose grains are counted.
END_SLICE = 0.1


def crushed_ends(run):
    with open(run + "/fragments.csv") as f:
        mass = {int(r["id"]): float(r["mass_fraction"]) for r in csv.DictReader(f)}
    with open(run + "/grains.csv") as f:
        grains = [(float(r["z"]), int(r["fragment"])) for r in csv.DictReader(f)]
    lo = min(z for z, _ in grains)
    hi = max(z for z, _ in grains)
    cut = END_SLICE * (hi - lo)

    def share(sel):
        return sum(mass.get(frag, 0.0) < DEBRIS_MASS_FRACTION for frag in sel) / len(sel)

    top = [frag for z, frag in grains if z > hi - cut]
    bottom = [frag for z, frag in grains if z < lo + cut]
    return share(top), share(bottom)


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    for run in sys.argv[1:]:
        top, bottom = crushed_ends(run)
        print(f"{run}: top crushed {top:.2f}, bottom crushed {bottom:.2f}")


if __name__ == "__main__":
    main()
