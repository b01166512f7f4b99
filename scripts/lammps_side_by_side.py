#!/usr/bin/env python3
"""LAMMPS BPM on the bonded network crackle exports, timed step for step (docs/performance.md,
"Against LAMMPS").

    crackle export --sample DIR --preset paper --lammps paper.data
    LD_LIBRARY_PATH=/path/with/libmpi.so.12 python3 scripts/lammps_side_by_side.py paper.data \
        --dt 1.437e-9 --steps 200

Runs LAMMPS (PyPI `lammps`, one core) on the data file: `atom_style bpm/sphere`, SI units,
`bond_style bpm/rotational break no smooth no` on every beam, `pair_style zero` (LAMMPS then
times the bonds alone, where crackle's step also does the contacts and the clamped layers),
`fix nve/bpm/sphere`, the top layer (the grains within 2 R_max of the top, as crackle clamps
them) moved down at `--speed` m/s so that the bonds are loaded. Prints one JSON line: the
steps, the bonds, the wall time of the run, LAMMPS' own `Bond` and `Pair` times from its
timing breakdown, and ns per bond-step for the bond kernel and for the whole step.

The bond coefficients are one set for every bond (LAMMPS' `bond_coeff` is per bond type); they
set the stiffness, not the cost, so the timing is that of crackle's network whatever they are.
"""

import argparse
import json
import os
import re
import sys
import tempfile
import time


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("data", help="LAMMPS data file written by `crackle export --lammps`")
    ap.add_argument("--dt", type=float, required=True, help="time step, s (crackle's)")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument(
        "--rebuild-every",
        type=int,
        default=0,
        help="rebuild LAMMPS' neighbour lists every N steps whatever the motion (0: when needed)",
    )
    ap.add_argument("--speed", type=float, default=0.06, help="top layer's speed, m/s")
    # E_b S / l0 of two touching R_min = 10 µm grains (E_b = 6 GPa, S = π R²/2): the stiffest
    # bonds of crackle's network, so that the step is as far inside LAMMPS' stability limit.
    ap.add_argument("--k", type=float, default=4.7e4, help="axial and shear bond stiffness, N/m")
    args = ap.parse_args()
    try:
        from lammps import lammps
    except ImportError as e:
        sys.exit(f"lammps_side_by_side: cannot import lammps ({e}): pip install lammps")

    # Rows: atom-ID molecule-ID atom-type diameter density x y z.
    text = open(args.data).read()
    atoms = re.search(r"Atoms # bpm/sphere\n\n(.*?)\n\n", text, re.S).group(1).splitlines()
    rows = [list(map(float, line.split())) for line in atoms]
    r_max = max(r[3] for r in rows) / 2
    z_top = max(r[7] + r[3] / 2 for r in rows)
    n_bonds = int(re.search(r"(\d+) bonds", text).group(1))

    log = tempfile.NamedTemporaryFile(suffix=".lammps", delete=False).name
    lmp = lammps(cmdargs=["-log", log, "-screen", "none"])
    k = args.k
    # Bending and torsion, N m / rad: k r² for the smallest grains, so that their rotation is
    # as stable at this step as their translation.
    kb = k * (min(r[3] for r in rows) / 2) ** 2
    neigh = (
        f"neigh_modify every {args.rebuild_every} delay 0 check no"
        if args.rebuild_every > 0
        else "neigh_modify every 1 delay 0 check yes"
    )
    commands = f"""
units si
atom_style bpm/sphere
boundary f f f
comm_modify vel yes
special_bonds lj 0 1 1 coul 1 1 1
read_data {args.data}
pair_style zero {2 * r_max}
pair_coeff * *
bond_style bpm/rotational break no smooth no
bond_coeff 1 {k} {k} {kb} {kb} 1e30 1e30 1e30 1e30 0 0 0 0
neighbor {0.2 * r_max} bin
{neigh}
region top block INF INF INF INF {z_top - 2 * r_max} INF
group top region top
group free subtract all top
fix move top move linear 0 0 {-args.speed}
fix step free nve/bpm/sphere
timestep {args.dt}
thermo {max(args.steps // 4, 1)}
run 0
"""
    for c in commands.strip().splitlines():
        lmp.command(c)
    t = time.perf_counter()
    lmp.command(f"run {args.steps}")
    wall = time.perf_counter() - t
    lmp.close()
    out = open(log).read()
    os.unlink(log)
    # The breakdown of the last run: "Bond    | min | avg | max | %varavg | %total".
    last = out.rsplit("MPI task timing breakdown", 1)[-1]

    def part(name):
        m = re.search(rf"^{name}\s*\|\s*([\d.e+-]+)", last, re.M)
        return float(m.group(1)) if m else float("nan")

    bond, pair = part("Bond"), part("Pair")
    print(
        json.dumps(
            {
                "steps": args.steps,
                "atoms": len(rows),
                "bonds": n_bonds,
                "wall_secs": wall,
                "bond_secs": bond,
                "pair_secs": pair,
                "ns_per_bond_step_bond_kernel": bond * 1e9 / (args.steps * n_bonds),
                "ns_per_bond_step_all": wall * 1e9 / (args.steps * n_bonds),
            }
        )
    )


if __name__ == "__main__":
    main()
