//! The bonded sample for other codes: a LAMMPS data file (`crackle export`) and VTK polydata.

use crate::sample::Packing;

/// The bonded sample as a LAMMPS data file for `atom_style bpm/sphere` (SI units): one atom
/// type, one bond type; `Atoms` rows are `atom-ID molecule-ID atom-type diameter density x y z`,
/// `Bonds` rows `bond-ID bond-type atom1 atom2` (ids from 1). Only intact beams are listed.
pub fn lammps_data(
    packing: &Packing,
    net: &crate::bonds::network::BeamNetwork,
    density: f64,
) -> String {
    let mut s = String::with_capacity(packing.len() * 120 + net.len() * 40);
    let half = 0.5 * packing.diameter_m;
    let r_max = packing.radii.iter().cloned().fold(0.0, f64::max);
    let intact: Vec<usize> = (0..net.len()).filter(|&k| net.intact[k]).collect();
    s.push_str("crackle bonded sample (atom_style bpm/sphere, SI units)\n\n");
    s.push_str(&format!(
        "{} atoms\n{} bonds\n1 atom types\n1 bond types\n\n",
        packing.len(),
        intact.len()
    ));
    s.push_str(&format!(
        "{} {} xlo xhi\n{} {} ylo yhi\n{} {} zlo zhi\n\n",
        -half - r_max,
        half + r_max,
        -half - r_max,
        half + r_max,
        -r_max,
        packing.height_m + r_max
    ));
    s.push_str("Atoms # bpm/sphere\n\n");
    for (i, (p, r)) in packing.positions.iter().zip(&packing.radii).enumerate() {
        s.push_str(&format!(
            "{} 1 1 {} {} {} {} {}\n",
            i + 1,
            2.0 * r,
            density,
            p.x,
            p.y,
            p.z
        ));
    }
    s.push_str("\nBonds\n\n");
    for (id, &k) in intact.iter().enumerate() {
        s.push_str(&format!("{} 1 {} {}\n", id + 1, net.a[k] + 1, net.b[k] + 1));
    }
    s
}

/// The bonded sample as a legacy VTK poly-data file for ParaView: grain centres as points
/// with their radius, beams as lines.
pub fn vtk_polydata(packing: &Packing, net: &crate::bonds::network::BeamNetwork) -> String {
    let mut s = String::with_capacity(packing.len() * 80 + net.len() * 24);
    let intact: Vec<usize> = (0..net.len()).filter(|&k| net.intact[k]).collect();
    s.push_str(
        "# vtk DataFile Version 3.0\ncrackle bonded sample (SI units)\nASCII\nDATASET POLYDATA\n",
    );
    s.push_str(&format!("POINTS {} double\n", packing.len()));
    for p in &packing.positions {
        s.push_str(&format!("{} {} {}\n", p.x, p.y, p.z));
    }
    s.push_str(&format!("LINES {} {}\n", intact.len(), 3 * intact.len()));
    for &k in &intact {
        s.push_str(&format!("2 {} {}\n", net.a[k], net.b[k]));
    }
    s.push_str(&format!(
        "POINT_DATA {}\nSCALARS radius double 1\nLOOKUP_TABLE default\n",
        packing.len()
    ));
    for r in &packing.radii {
        s.push_str(&format!("{r}\n"));
    }
    s
}
