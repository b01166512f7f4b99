"""How firmly the largest fragment of a crackle run holds its top and bottom together: the
minimum number of intact beams whose removal separates the top clamped layer's grains from
the bottom one's (unit capacities, max-flow), and where those beams are.

Usage: crackle export --sample SAMPLE_DIR --config RUN_DIR/config.toml --vtk NET.vtk
       python3 scripts/residue_bridges.py NET.vtk RUN_DIR     (needs networkx)

The network of the VTK file must be the run's (same packing, same [bonds]): beam k of its
LINES is beam k of breaks.csv."""
import csv, sys, networkx as nx
vtk, run = sys.argv[1], sys.argv[2]
lines = open(vtk).read().split('\n')
i = [k for k, l in enumerate(lines) if l.startswith('LINES')][0]
n = int(lines[i].split()[1])
edges = [tuple(map(int, lines[i + 1 + k].split()[1:3])) for k in range(n)]
broken = {int(r['beam']) for r in csv.DictReader(open(run + '/breaks.csv'))}
g = list(csv.DictReader(open(run + '/grains.csv')))
frag = [int(r['fragment']) for r in g]
role = [r['role'] for r in g]
z = [float(r['z']) for r in g]
G = nx.Graph()
for k, (a, b) in enumerate(edges):
    if k not in broken and frag[a] == 0 and frag[b] == 0:
        G.add_edge(a, b, capacity=1.0)
S, T = 'S', 'T'
for v in list(G.nodes):
    if role[v] == 'top':
        G.add_edge(S, v, capacity=1e9)
    elif role[v] == 'bottom':
        G.add_edge(v, T, capacity=1e9)
if S not in G or T not in G:
    print(run, 'largest fragment does not hold both layers'); sys.exit()
cut, (left, right) = nx.minimum_cut(G, S, T)
cut_edges = [(a, b) for a in left for b in G[a] if b in right and a not in (S, T) and b not in (S, T)]
zs = sorted((z[a] + z[b]) / 2 for a, b in cut_edges)
vol = [float(r['radius']) ** 3 for r in g]
total = sum(vol)
sides = sorted((sum(vol[v] for v in side if v not in (S, T)) / total for side in (left, right)), reverse=True)
print(f"{run}: split at the cut, the largest fragment is {sides[0]:.3f} + {sides[1]:.3f} of the mass")
print(f"{run}: fragment 0 holds {sum(1 for f in frag if f == 0)} grains; min cut top|bottom = {int(cut)} beams, at z = {zs[0]*1e3:.2f}…{zs[-1]*1e3:.2f} mm; the smaller side has {min(len(left), len(right)) - 1} grains")

# With a third argument OUT_DIR: a copy of the run in which the largest fragment is split at
# the cut (the larger side fragment 0, the other 1, the old fragments 1, 2, … shifted by one),
# for `crackle analyze OUT_DIR` to measure the band between the two pieces. The copy is
# marked as such in OUT_DIR/SPLIT.txt; the run's own files are not touched.
if len(sys.argv) > 3:
    import os, shutil
    out = sys.argv[3]
    if os.path.exists(out):
        sys.exit(f"{out} exists: choose a new directory")
    shutil.copytree(run, out)
    small = min((left, right), key=lambda side: sum(vol[v] for v in side if v not in (S, T)))
    small = {v for v in small if v not in (S, T)}
    rows = list(csv.DictReader(open(run + '/fragments.csv')))
    header = list(rows[0].keys())
    density_mass = float(rows[0]['mass_kg']) / sum(vol[v] for v in range(len(g)) if frag[v] == 0)
    def piece(members):
        m = sum(vol[v] for v in members) * density_mass
        cx = sum(float(g[v]['x']) * vol[v] for v in members) / sum(vol[v] for v in members)
        cy = sum(float(g[v]['y']) * vol[v] for v in members) / sum(vol[v] for v in members)
        cz = sum(float(g[v]['z']) * vol[v] for v in members) / sum(vol[v] for v in members)
        return {'particles': len(members), 'mass_kg': m, 'x': cx, 'y': cy, 'z': cz}
    big_members = [v for v in range(len(g)) if frag[v] == 0 and v not in small]
    pieces = [piece(big_members), piece(sorted(small))]
    total_mass = float(rows[0]['mass_kg']) / float(rows[0]['mass_fraction'])
    new_rows = []
    for k, p in enumerate(pieces):
        new_rows.append({'id': k, 'particles': p['particles'], 'mass_kg': repr(p['mass_kg']),
                         'mass_fraction': repr(p['mass_kg'] / total_mass),
                         'x': repr(p['x']), 'y': repr(p['y']), 'z': repr(p['z'])})
    for r in rows[1:]:
        r = dict(r); r['id'] = int(r['id']) + 1; new_rows.append(r)
    with open(out + '/fragments.csv', 'w', newline='') as f:
        w = csv.DictWriter(f, fieldnames=header, lineterminator='\n'); w.writeheader(); w.writerows(new_rows)
    gh = list(g[0].keys())
    for v, r in enumerate(g):
        f0 = frag[v]
        r['fragment'] = (1 if v in small else 0) if f0 == 0 else f0 + 1
    with open(out + '/grains.csv', 'w', newline='') as f:
        w = csv.DictWriter(f, fieldnames=gh, lineterminator='\n'); w.writeheader(); w.writerows(g)
    open(out + '/SPLIT.txt', 'w').write(f"{run} with its largest fragment split at a cut of {int(cut)} beam(s) (scripts/residue_bridges.py)\n")
    print(f"wrote {out}: run `crackle analyze {out}`")
