//! Fragments and the damage band (paper §IV, model.md §8).
//!
//! A fragment is a connected component of the grains over the intact beams: a single grain
//! whose beams all broke (or that never had one) is a fragment too. Fragments are listed by
//! decreasing mass; the first two are the "residues".
//!
//! The damage band is the material outside the two residues, taken at the grains' initial
//! positions (the reassembled sample of the paper's Fig. 4). Its plane is the principal plane
//! of the mass-weighted positions: the normal `n` is the eigenvector of the smallest
//! eigenvalue `λ_min` of their covariance. The band's angle to the load axis `z` is
//! `asin |n_z|` (0° for a vertical band, 90° for a horizontal one) and its width is that of a
//! uniform slab with the same spread, `w = √(12 λ_min)`, reported in mean grain diameters.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use serde::Serialize;

use crate::bonds::network::BeamNetwork;

/// One fragment.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fragment {
    /// Rank by mass, from 0 (the largest).
    pub id: usize,
    /// Grains in it.
    pub particles: usize,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Mass over the sample's mass.
    pub mass_fraction: f64,
    /// Centre of mass at the grains' initial positions, m.
    pub centre: [f64; 3],
}

/// The fragments of a network, and each grain's fragment id.
#[derive(Debug, Clone, PartialEq)]
pub struct Fragments {
    /// By decreasing mass (ties by smallest grain index).
    pub list: Vec<Fragment>,
    /// Fragment id of each grain.
    pub of_grain: Vec<usize>,
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[i as usize];
        parent[i as usize] = parent[p as usize];
        i = p;
    }
    i
}

/// Connected components of the grains over the intact beams of `net`, with masses `mass`
/// (kg) and positions `pos` (m) for the centres.
pub fn fragments(net: &BeamNetwork, mass: &[f64], pos: &[Vector3<f64>]) -> Fragments {
    let n = mass.len();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    for k in 0..net.len() {
        if !net.intact[k] {
            continue;
        }
        let (ra, rb) = (find(&mut parent, net.a[k]), find(&mut parent, net.b[k]));
        if ra != rb {
            // The smaller index as root: the result does not depend on the beam order.
            let (lo, hi) = (ra.min(rb), ra.max(rb));
            parent[hi as usize] = lo;
        }
    }
    let root: Vec<u32> = (0..n as u32).map(|i| find(&mut parent, i)).collect();
    // Components in order of their smallest grain (the root), then sorted by mass.
    let mut slot = vec![usize::MAX; n];
    let mut comps: Vec<(usize, f64, Vector3<f64>)> = Vec::new();
    for i in 0..n {
        let r = root[i] as usize;
        if slot[r] == usize::MAX {
            slot[r] = comps.len();
            comps.push((0, 0.0, Vector3::zeros()));
        }
        let c = &mut comps[slot[r]];
        c.0 += 1;
        c.1 += mass[i];
        c.2 += pos[i] * mass[i];
    }
    let mut order: Vec<usize> = (0..comps.len()).collect();
    order.sort_by(|&a, &b| comps[b].1.total_cmp(&comps[a].1).then(a.cmp(&b)));
    let mut rank = vec![0; comps.len()];
    for (r, &c) in order.iter().enumerate() {
        rank[c] = r;
    }
    let total: f64 = mass.iter().sum();
    let list = order
        .iter()
        .enumerate()
        .map(|(r, &c)| {
            let (particles, m, mp) = comps[c];
            let centre = mp / m;
            Fragment {
                id: r,
                particles,
                mass_kg: m,
                mass_fraction: m / total,
                centre: [centre.x, centre.y, centre.z],
            }
        })
        .collect();
    let of_grain = (0..n).map(|i| rank[slot[root[i] as usize]]).collect();
    Fragments { list, of_grain }
}

/// Orientation and width of the damage band.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Band {
    /// Angle between the band's plane and the load axis, degrees (0 = vertical).
    pub angle_deg: f64,
    /// Width `√(12 λ_min)`, m.
    pub width_m: f64,
    /// Width in mean grain diameters.
    pub width_diameters: f64,
    /// Unit normal of the band's plane (sign chosen with `n_z ≥ 0`).
    pub normal: [f64; 3],
    /// Mass-weighted centre of the band material, m.
    pub centre: [f64; 3],
    /// Grains in the band (outside the two residues).
    pub particles: usize,
}

/// The damage band: the grains outside the two largest fragments, at positions `pos`, with
/// masses `mass` and radii `radius`. `None` with fewer than four such grains or only one
/// fragment.
pub fn damage_band(
    frags: &Fragments,
    pos: &[Vector3<f64>],
    mass: &[f64],
    radius: &[f64],
) -> Option<Band> {
    let members: Vec<usize> = (0..pos.len()).filter(|&i| frags.of_grain[i] >= 2).collect();
    if members.len() < 4 || frags.list.len() < 2 {
        return None;
    }
    let m_total: f64 = members.iter().map(|&i| mass[i]).sum();
    let centre = members
        .iter()
        .map(|&i| pos[i] * mass[i])
        .sum::<Vector3<f64>>()
        / m_total;
    let cov = members
        .iter()
        .map(|&i| {
            let d = pos[i] - centre;
            d * d.transpose() * mass[i]
        })
        .sum::<Matrix3<f64>>()
        / m_total;
    let eig = SymmetricEigen::new(cov);
    let k = (0..3)
        .min_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]))
        .unwrap_or(0);
    let mut normal: Vector3<f64> = eig.eigenvectors.column(k).into_owned();
    if normal.z < 0.0 {
        normal = -normal;
    }
    let width = (12.0 * eig.eigenvalues[k].max(0.0)).sqrt();
    let mean_d = 2.0 * radius.iter().sum::<f64>() / radius.len() as f64;
    Some(Band {
        angle_deg: normal.z.abs().min(1.0).asin().to_degrees(),
        width_m: width,
        width_diameters: width / mean_d,
        normal: [normal.x, normal.y, normal.z],
        centre: [centre.x, centre.y, centre.z],
        particles: members.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn components_follow_intact_beams() {
        // 0-1-2 chain, 3-4 pair (beam broken), 5 alone.
        let pos: Vec<Vector3<f64>> = (0..6).map(|i| Vector3::new(i as f64, 0.0, 0.0)).collect();
        let radii = vec![0.5; 6];
        let mut net = BeamNetwork::from_edges(&pos, &radii, &[(0, 1), (1, 2), (3, 4)], 1e9, 0.2);
        net.intact[2] = false;
        let mass = [1.0, 1.0, 1.0, 2.0, 0.5, 0.25];
        let f = fragments(&net, &mass, &pos);
        assert_eq!(f.list.len(), 4);
        assert_eq!(f.list[0].particles, 3);
        assert_eq!(f.list[0].mass_kg, 3.0);
        assert_eq!(f.list[0].centre, [1.0, 0.0, 0.0]);
        assert_eq!(f.list[1].mass_kg, 2.0);
        assert_eq!(f.of_grain, vec![0, 0, 0, 1, 2, 3]);
        let total: f64 = f.list.iter().map(|x| x.mass_fraction).sum();
        assert!((total - 1.0).abs() < 1e-15);
    }

    #[test]
    fn a_tilted_slab_gives_its_angle_and_width() {
        // Grains filling a slab of width 2 whose normal makes 60° with z: the band's plane is
        // at 90° − 60° = 30° to the load axis.
        let normal = Vector3::new(60f64.to_radians().sin(), 0.0, 60f64.to_radians().cos());
        let u = Vector3::new(0.0, 1.0, 0.0);
        let v = normal.cross(&u);
        let mut pos = Vec::new();
        for a in -20..=20 {
            for b in -20..=20 {
                for c in 0..=40 {
                    let t = -1.0 + 2.0 * c as f64 / 40.0;
                    pos.push(u * a as f64 + v * b as f64 + normal * t);
                }
            }
        }
        let n = pos.len();
        let frags = Fragments {
            list: (0..3)
                .map(|id| Fragment {
                    id,
                    particles: 1,
                    mass_kg: 1.0,
                    mass_fraction: 0.0,
                    centre: [0.0; 3],
                })
                .collect(),
            of_grain: vec![2; n],
        };
        let band = damage_band(&frags, &pos, &vec![1.0; n], &vec![0.1; n]).unwrap();
        assert!((band.angle_deg - 30.0).abs() < 1e-6, "{}", band.angle_deg);
        // Uniform on [-1, 1] sampled at 41 points: variance 0.35 → width √(12·0.35) ≈ 2.05.
        let var: f64 = (0..=40)
            .map(|c| (-1.0 + 2.0 * c as f64 / 40.0_f64).powi(2))
            .sum::<f64>()
            / 41.0;
        assert!((band.width_m - (12.0 * var).sqrt()).abs() < 1e-9);
        assert!((band.width_diameters - band.width_m / 0.2).abs() < 1e-9);
    }
}
