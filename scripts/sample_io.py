"""Reading and writing a sample saved by `crackle sample` (packing.csv and packing.json,
docs/outputs.md), for the scripts that derive one sample from another (flip_sample.py,
trim_sample.py): one place for the files' columns and for the refusals that keep a user's
samples from being overwritten."""
import csv
import json
import os
import sys

COLUMNS = ["id", "x", "y", "z", "radius"]


def read(tool, src, dst):
    """The rows of SRC's packing.csv and its packing.json; exits with one line if DST is SRC or
    already holds a sample."""
    if os.path.abspath(src) == os.path.abspath(dst):
        sys.exit(f"{tool}: OUT_DIR must differ from SAMPLE_DIR")
    if os.path.exists(os.path.join(dst, "packing.csv")):
        sys.exit(f"{tool}: {dst} already holds a sample; choose another OUT_DIR")
    with open(os.path.join(src, "packing.json")) as f:
        meta = json.load(f)
    with open(os.path.join(src, "packing.csv")) as f:
        rows = list(csv.DictReader(f))
    return rows, meta


def write(dst, rows, meta):
    """Writes ROWS (lists in COLUMNS' order) and META as a sample in DST."""
    os.makedirs(dst, exist_ok=True)
    with open(os.path.join(dst, "packing.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        w.writerows(rows)
    with open(os.path.join(dst, "packing.json"), "w") as f:
        json.dump(meta, f, indent=2)
