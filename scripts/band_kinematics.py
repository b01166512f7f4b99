"""How the two residues of a crackle run moved against each other across their band: whether
the band slid (a shear band: the faces' relative motion along the plane) or closed (a
compactive band: the faces pressed together across it), and how far its grains were pushed
out of the sample's side.

Usage: python3 scripts/band_kinematics.py RUN_DIR [RUN_DIR ...]

Reads grains.csv (initial positions, radii, roles, fragments), grains_end.csv (positions at
the run's end) and summary.json (the band's plane, `band_normal` and `band_centre`) of each
directory; a run without two residues or without grains_end.csv (runs before it was written)
is skipped with a note. Each residue's face is, as in the band's measure (docs/model-choices.md,
"How the band is measured"), the 5 % of its grains nearest the other residue across the plane;
the faces' mean displacements give the relative motion `du` of the upper residue's face against
the lower one's, split into its part along the plane's normal (`closing` > 0: the faces came
together by that much, the band compacted; < 0: it opened) and along the plane (`slip`, and
of it the part down the dip; `dilatancy` = atan(−closing/slip), negative for a compacting
band). `dH` is the top layer's descent, `ε_end H0`; two rigid residues each held by its clamped
layer could only move straight down against each other, `closing = dH sin θ`, `slip = dH cos
θ` for a plane at θ to the load (printed as `axial`). `out` is the mean
outward radial displacement of the band's grains (those outside the residues between the two
faces), against the residues' faces' mean: the material squeezed out of the side.

The positions are those at the run's last step, and a run that stops when the stress has
dropped (`compression.stop_stress_fraction`) stops inside the failure's dynamic collapse, its grains
still moving (`kinetic_energy_j` of stress_strain.csv's last rows near its largest): the
residues then still carry part of their elastic shortening, and these are the motions up to
that moment, not those of a sample come to rest.
"""
import csv, json, math, os, sys


def mean(v):
    return [sum(c) / len(v) for c in zip(*v)] if v else [math.nan] * 3


def sub(a, b):
    return [x - y for x, y in zip(a, b)]


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def contact_overlaps(band, p0, u, frag, radius):
    """Median and 90th percentile of overlap / R_eff over the touching pairs of `band` grains in
    different fragments, at the end positions `p0 + u`."""
    x = {i: [a + b for a, b in zip(p0[i], u[i])] for i in band}
    h = 2.0 * max((radius[i] for i in band), default=1.0)
    cells = {}
    for i in band:
        cells.setdefault(tuple(math.floor(c / h) for c in x[i]), []).append(i)
    rel = []
    for (cx, cy, cz), ids in cells.items():
        near = [j for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)
                for j in cells.get((cx + dx, cy + dy, cz + dz), [])]
        for i in ids:
            for j in near:
                if j <= i or frag[i] == frag[j]:
                    continue
                ov = radius[i] + radius[j] - math.dist(x[i], x[j])
                if ov > 0:
                    rel.append(ov * (radius[i] + radius[j]) / (radius[i] * radius[j]))
    if not rel:
        return math.nan, math.nan
    rel.sort()
    return rel[len(rel) // 2], rel[min(len(rel) - 1, (9 * len(rel)) // 10)]


def kinematics(run):
    s = json.load(open(os.path.join(run, 'summary.json')))
    end_path = os.path.join(run, 'grains_end.csv')
    if not os.path.exists(end_path):
        return None, 'no grains_end.csv'
    # The residues from fragments.csv (a run split at its cut by residue_bridges.py keeps the
    # unsplit fractions in its summary).
    fr = list(csv.DictReader(open(os.path.join(run, 'fragments.csv'))))
    if s.get('band_normal') is None or len(fr) < 2 or float(fr[1]['mass_fraction']) < 0.15:
        return None, 'no two residues'
    n, c = s['band_normal'], s['band_centre']
    g = list(csv.DictReader(open(os.path.join(run, 'grains.csv'))))
    e = list(csv.DictReader(open(end_path)))
    assert len(g) == len(e) and all(a['id'] == b['id'] for a, b in zip(g, e)), 'not the same grains'
    p0 = [[float(r['x']), float(r['y']), float(r['z'])] for r in g]
    u = [sub([float(r['x']), float(r['y']), float(r['z'])], p) for r, p in zip(e, p0)]
    frag = [int(r['fragment']) for r in g]
    side = [dot(sub(p, c), n) for p in p0]
    res = {k: [i for i in range(len(g)) if frag[i] == k] for k in (0, 1)}
    # Orient the normal upwards: residue B is the upper one, A the lower.
    if n[2] < 0:
        n = [-x for x in n]
        side = [-x for x in side]
    a, b = (0, 1) if sum(side[i] for i in res[0]) < sum(side[i] for i in res[1]) else (1, 0)
    face_a = sorted(res[a], key=lambda i: -side[i])[: max(1, len(res[a]) // 20)]
    face_b = sorted(res[b], key=lambda i: side[i])[: max(1, len(res[b]) // 20)]
    du = sub(mean([u[i] for i in face_b]), mean([u[i] for i in face_a]))
    closing = -dot(du, n)
    t = [x + closing * y for x, y in zip(du, n)]
    slip = math.sqrt(dot(t, t))
    # Down the dip: the steepest descent within the plane.
    dip = [n[2] * y for y in n]
    dip[2] -= 1.0
    dn = math.sqrt(dot(dip, dip))
    slip_dip = dot(t, dip) / dn if dn > 0 else math.nan
    # The band's grains: outside the residues, between the two faces' mean positions.
    lo = sum(side[i] for i in face_a) / len(face_a)
    hi = sum(side[i] for i in face_b) / len(face_b)
    band = [i for i in range(len(g)) if frag[i] > 1 and lo <= side[i] <= hi]

    def radial_out(i):
        r = math.hypot(p0[i][0], p0[i][1])
        return (u[i][0] * p0[i][0] + u[i][1] * p0[i][1]) / r if r > 0 else 0.0

    out_band = sum(map(radial_out, band)) / len(band) if band else math.nan
    faces = face_a + face_b
    out_faces = sum(map(radial_out, faces)) / len(faces)
    dh = s['final_strain'] * s['height_m']
    return dict(overlap=contact_overlaps(band, p0, u, frag, [float(r['radius']) for r in g]),
                angle=s['band_angle_deg'], dh=dh, closing=closing, slip=slip,
                slip_dip=slip_dip, band_grains=len(band), out_band=out_band,
                out_faces=out_faces), None


print('run  angle  dH_um  closing/dH  slip/dH  slip_down_dip/dH  dilatancy_deg  axial_closing/dH  axial_slip/dH  band_grains  out_band/dH  out_faces/dH  overlap_median  overlap_p90')
for run in sys.argv[1:]:
    k, why = kinematics(run)
    if k is None:
        print(f'{run}  skipped: {why}')
        continue
    dh = k['dh']
    psi = math.degrees(math.atan2(-k['closing'], k['slip']))
    print(f"{run}  {k['angle']:.1f}  {dh * 1e6:.1f}  {k['closing'] / dh:.3f}  {k['slip'] / dh:.3f}  "
          f"{k['slip_dip'] / dh:.3f}  {psi:.1f}  {math.sin(math.radians(k['angle'])):.3f}  "
          f"{math.cos(math.radians(k['angle'])):.3f}  {k['band_grains']}  {k['out_band'] / dh:.3f}  "
          f"{k['out_faces'] / dh:.3f}  {k['overlap'][0]:.4f}  {k['overlap'][1]:.4f}")
