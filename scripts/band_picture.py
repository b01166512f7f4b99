"""The reassembled sample of a crackle run (paper Fig. 4): every grain at its initial position,
coloured by fragment (largest residue red, second blue, everything else yellow), seen across
the band's strike (an inclined band shows edge-on), along it, and as a central slice six mean
diameters thick; the band's plane and width from summary.json drawn as lines.

Usage: python3 scripts/band_picture.py RUN_DIR [OUT.png [TITLE]]   (needs numpy and matplotlib)
Reads RUN_DIR/grains.csv and RUN_DIR/summary.json (docs/outputs.md); writes OUT.png
(default RUN_DIR/band.png).
"""
import csv
import json
import sys

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    run = sys.argv[1]
    out = sys.argv[2] if len(sys.argv) > 2 else run + "/band.png"
    title = sys.argv[3] if len(sys.argv) > 3 else run
    with open(run + "/grains.csv") as f:
        rows = list(csv.DictReader(f))
    with open(run + "/summary.json") as f:
        s = json.load(f)
    p = np.array([[float(r["x"]), float(r["y"]), float(r["z"])] for r in rows])
    rad = np.array([float(r["radius"]) for r in rows])
    frag = np.array([int(r["fragment"]) for r in rows])
    normal = np.array(s.get("band_normal") or [np.nan] * 3, dtype=float)
    has_band = np.all(np.isfinite(normal))
    # Horizontal direction across the strike, and the strike itself.
    across = np.array([normal[0], normal[1], 0.0]) if has_band else np.array([1.0, 0, 0])
    if np.linalg.norm(across) < 1e-9:
        across = np.array([1.0, 0, 0])
    across /= np.linalg.norm(across)
    strike = np.cross([0, 0, 1.0], across)
    colour = np.where(frag == 0, "tab:red", np.where(frag == 1, "tab:blue", "gold"))
    size = (rad / rad.mean()) ** 2
    fig, ax = plt.subplots(1, 3, figsize=(15, 8))
    views = [(across, strike, "across the strike (band edge-on)"), (strike, across, "along the strike")]
    for k, (u, depth_dir, view_title) in enumerate(views):
        order = np.argsort(p @ depth_dir)
        ax[k].scatter((p @ u)[order] * 1e3, p[order, 2] * 1e3, s=size[order] * 6, c=colour[order], linewidths=0)
        ax[k].set_title(view_title)
    depth = p @ strike
    mid = np.abs(depth - np.median(depth)) < 6 * rad.mean()
    ax[2].scatter((p @ across)[mid] * 1e3, p[mid, 2] * 1e3, s=size[mid] * 12, c=colour[mid], linewidths=0)
    ax[2].set_title("central slice, 6 mean diameters thick")
    for a in ax:
        a.set_aspect("equal")
        a.set_xlabel("mm")
        a.set_ylabel("z, mm")
    if has_band and abs(normal[2]) > 1e-6:
        centre = np.array(s["band_centre"], dtype=float)
        width = s["band_width_diameters"] * 2 * rad.mean()
        nh, nz = normal @ across, normal[2]
        u = np.linspace((p @ across).min(), (p @ across).max(), 2)
        for off in (-width / 2, 0, width / 2):
            z = (normal @ centre + off - nh * u) / nz
            for a in (ax[0], ax[2]):
                a.plot(u * 1e3, z * 1e3, "k--" if off else "k-", lw=1)
    angle = s.get("band_angle_deg")
    band = f"band {angle:.0f}° to the load, {s['band_width_diameters']:.1f} d wide" if has_band else "no band"
    fig.suptitle(
        f"{title}: residues {s['largest_fragment_mass_fraction']:.2f} / "
        f"{s['second_fragment_mass_fraction']:.2f}, {band}, stop {s['stop_reason']}"
    )
    fig.savefig(out, dpi=70)
    print(out)


if __name__ == "__main__":
    main()
