"""The orientation of each residue's own face across the band of a crackle run, beside the plane
between the residues that `crackle analyze` measures (docs/model-choices.md, "How the band is
measured"; Question 51).

Usage: python3 scripts/band_faces.py RUN_DIR [RUN_DIR ...]      (needs numpy)

Reads grains.csv (the grains at their initial positions, radii, fragments: the reassembled
sample of the paper's Fig. 4) and summary.json (`band_normal`, `band_centre`,
`band_width_diameters`, `band_angle_deg`, `diameter_m`). A residue's face is its grains that
have a grain of another fragment within 1.2 times their contact distance, leaving out those
within a diameter of the cylinder's side and those further from the plane between the residues
than half the band's width and four diameters (so that a crack inside a residue is not taken
for its face); the face's plane is the least-squares one through them, fitted again after
dropping the grains more than two diameters off the first fit. Prints each face's angle to the
load axis (`asin |n_z|`: 0° along the load, 90° across it, the convention of the band's
measure), the upper and the lower residue's, their mean, and the plane between the residues.

Checked on cuts of a real packing by known planes (faces at 30°, 45°, 60°, 75°, and a wedge
with faces at 45° and 60°, a slab of seven diameters between them): each face given back
within 0.4°. Parallel planar faces give the plane between the residues the faces' angle
(that measure's own test, `analysis::fragments`); where the two readings differ, the faces are
not one plane.
"""
import csv
import json
import math
import os
import sys

import numpy as np


def face_plane(grains, rad, frag, k, radius_cyl, window):
    """Unit normal (n_z >= 0) of the least-squares plane of residue `k`'s face and the number of
    its grains; `window` = (normal, centre, half-width) of the slab around the plane between the
    residues inside which the face is looked for. (None, count) with fewer than 20 grains."""
    h = 2.4 * rad.max()
    cells = {}
    for i, c in enumerate(map(tuple, np.floor(grains / h).astype(int))):
        cells.setdefault(c, []).append(i)
    wn, wc, wh = window
    left_out = np.hypot(grains[:, 0], grains[:, 1]) > radius_cyl - 2 * rad.mean()
    left_out |= np.abs((grains - wc) @ wn) > wh
    face = []
    for i in np.where((frag == k) & ~left_out)[0]:
        c = np.floor(grains[i] / h).astype(int)
        near = [j for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)
                for j in cells.get((c[0] + dx, c[1] + dy, c[2] + dz), [])]
        near = np.array([j for j in near if frag[j] != k], dtype=int)
        if len(near) and np.any(np.linalg.norm(grains[near] - grains[i], axis=1)
                                < 1.2 * (rad[near] + rad[i])):
            face.append(i)
    pts = grains[face]
    if len(pts) < 20:
        return None, len(pts)
    for _ in range(2):
        centre = pts.mean(axis=0)
        n = np.linalg.svd(pts - centre)[2][2]
        keep = np.abs((pts - centre) @ n) < 4 * rad.mean()
        pts = pts[keep] if keep.sum() >= 20 else pts
    return (n if n[2] >= 0 else -n), len(pts)


def plane_angle(n):
    return math.degrees(math.asin(min(1.0, abs(float(n[2])))))


def faces(run):
    """(upper face's angle, lower face's, the plane between the residues) of a run, or a reason."""
    s = json.load(open(os.path.join(run, 'summary.json')))
    if s.get('band_normal') is None:
        return None, 'no plane between two residues in summary.json'
    g = list(csv.DictReader(open(os.path.join(run, 'grains.csv'))))
    grains = np.array([[float(r['x']), float(r['y']), float(r['z'])] for r in g])
    rad = np.array([float(r['radius']) for r in g])
    frag = np.array([int(r['fragment']) for r in g])
    d = 2 * rad.mean()
    window = (np.array(s['band_normal']), np.array(s['band_centre']),
              (s['band_width_diameters'] / 2 + 4) * d)
    out = []
    for k in (0, 1):
        n, count = face_plane(grains, rad, frag, k, s['diameter_m'] / 2, window)
        if n is None:
            return None, f'residue {k}: {count} face grains, too few'
        out.append(plane_angle(n))
    upper = 0 if grains[frag == 0, 2].mean() > grains[frag == 1, 2].mean() else 1
    return (out[upper], out[1 - upper], s['band_angle_deg']), None


def main(argv):
    if not argv:
        sys.exit(__doc__)
    print('run  upper_face_deg  lower_face_deg  faces_mean_deg  plane_between_residues_deg')
    for run in argv:
        k, why = faces(run)
        if k is None:
            print(f'{run}  skipped: {why}')
            continue
        up, low, plane = k
        print(f'{run}  {up:.1f}  {low:.1f}  {(up + low) / 2:.1f}  {plane:.1f}')


if __name__ == '__main__':
    main(sys.argv[1:])
