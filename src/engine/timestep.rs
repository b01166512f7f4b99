//! What sets the time step: the highest natural frequency of the bonded sample, channel by
//! channel (issue "fewer steps per strain").
//!
//! For each beam, each end is taken against the other end held fixed (the stiffest a grain
//! can be held by one beam): axial `ω² = 2 k_a / m` (`k_a = E S / l0`, paper Eq. 3), shear
//! `ω² = 2 · 12 E I / l0³ / m`, bending `ω² = 2 · 4 E I / l0 / I_g`, torsion
//! `ω² = 2 G I_t / l0 / I_g`, with `m`, `I_g` the mass and moment of inertia of the lighter
//! grain. The engine's step is `dt_fraction · 2 / ω_max` with `ω_max` the largest over the
//! beams of the translational (axial or shear) and rotational (bending plus torsion) limits;
//! the report says which channel and which grain size set it.

use super::Bodies;
use crate::bonds::beam::stiffness_matrix;
use crate::bonds::network::BeamNetwork;

/// The squared frequencies' numerators of beam `k` and the lighter grain's mass and moment of
/// inertia: `[axial, shear, bending, torsion]` stiffnesses (N/m for the first two, N·m for
/// the last two), `m`, `I_g`.
fn stiffnesses(bodies: &Bodies, net: &BeamNetwork, k: usize) -> ([f64; 4], f64, f64) {
    let (a, b) = (net.a[k] as usize, net.b[k] as usize);
    let s = &net.section(k);
    let m = bodies.mass[a].min(bodies.mass[b]);
    let i = bodies.inertia[a].min(bodies.inertia[b]);
    let l = s.l0;
    let ei = s.youngs * s.inertia;
    (
        [
            2.0 * s.axial_stiffness(),
            2.0 * 12.0 * ei / l.powi(3),
            2.0 * 4.0 * ei / l,
            2.0 * s.torsion_stiffness(),
        ],
        m,
        i,
    )
}

/// The highest frequency the engine's step must resolve, rad/s.
pub fn max_frequency(bodies: &Bodies, net: &BeamNetwork) -> f64 {
    (0..net.len())
        .map(|k| {
            let ([axial, shear, bending, torsion], m, i) = stiffnesses(bodies, net, k);
            let translation = axial.max(shear) / m;
            let rotation = (bending + torsion) / i;
            translation.max(rotation).sqrt()
        })
        .fold(0.0, f64::max)
}

/// A bound on the highest frequency of the whole bonded network, rad/s: Gershgorin's circle
/// theorem on the mass-normalised stiffness `M^{-1/2} K M^{-1/2}` (`K` the assembled linear
/// stiffness of the intact beams, [`stiffness_matrix`], `M` each grain's mass and moment of
/// inertia), `ω_max² ≤ max_row Σ_col |K_rc| / √(M_r M_c)`, the absolute values taken beam by
/// beam (a looser bound, still a bound). Unlike [`max_frequency`], which takes each beam alone
/// against a fixed other end, it sees a grain held by many beams at once; it is an upper bound
/// on the true `ω_max` of the network, so a step that is stable for a single oscillator of
/// this frequency is stable for the network's linear modes.
pub fn gershgorin_frequency(bodies: &Bodies, net: &BeamNetwork) -> f64 {
    let n = bodies.len();
    let mut rows = vec![[0.0f64; 6]; n];
    for k in 0..net.len() {
        if !net.intact[k] {
            continue;
        }
        let (a, b) = (net.a[k] as usize, net.b[k] as usize);
        let axis = (bodies.motion.pos[b] - bodies.motion.pos[a]).normalize();
        let ke = stiffness_matrix(&net.section(k), &axis);
        let root = |g: usize, dof: usize| {
            if dof < 3 {
                bodies.mass[g].sqrt()
            } else {
                bodies.inertia[g].sqrt()
            }
        };
        let scale: [f64; 12] = std::array::from_fn(|r| root(if r < 6 { a } else { b }, r % 6));
        for r in 0..12 {
            let sum: f64 = (0..12).map(|c| ke[(r, c)].abs() / scale[c]).sum::<f64>() / scale[r];
            rows[if r < 6 { a } else { b }][r % 6] += sum;
        }
    }
    // Over every grain, the clamped layers' too (a bound either way, and the same before and
    // after the layers are fixed).
    rows.iter()
        .flat_map(|r| r.iter().copied())
        .fold(0.0, f64::max)
        .sqrt()
}

/// Rotational inertia scaling (`compression.rotational_inertia_scaling`): raises the moment
/// of inertia of every grain whose rotation on one of its beams (bending plus torsion, the
/// engine's rotational limit) is faster than the fastest translation (axial or shear) of any
/// beam, to the value that makes the two equal, so that the translational channels set the
/// step. A standard DEM device (scaled rotational inertia): it slows the spin of the finest
/// grains and leaves every static state, and the masses, as they were. Returns how many
/// grains it changed; no inertia is lowered.
pub fn scale_rotational_inertia(bodies: &mut Bodies, net: &BeamNetwork) -> usize {
    let translation = (0..net.len())
        .map(|k| {
            let (st, m, _) = stiffnesses(bodies, net, k);
            st[0].max(st[1]) / m
        })
        .fold(0.0, f64::max);
    if translation <= 0.0 {
        return 0;
    }
    let mut need = vec![0.0f64; bodies.mass.len()];
    for k in 0..net.len() {
        let (st, _, _) = stiffnesses(bodies, net, k);
        let inertia = (st[2] + st[3]) / translation;
        for g in [net.a[k] as usize, net.b[k] as usize] {
            need[g] = need[g].max(inertia);
        }
    }
    let mut changed = 0;
    for (i, n) in bodies.inertia.iter_mut().zip(need) {
        if n > *i {
            *i = n;
            changed += 1;
        }
    }
    changed
}

/// One channel's highest frequency over the beams.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ChannelLimit {
    /// `axial`, `shear`, `bending`, `torsion`, or `rotation` (bending and torsion together,
    /// as the engine bounds a grain's rotation).
    pub channel: &'static str,
    /// The largest `ω` over the beams, rad/s.
    pub omega_max: f64,
    /// `2 / ω_max`, the stability limit of this channel alone, s.
    pub dt_limit_s: f64,
    /// The radius of the lighter grain of the beam that sets it, m.
    pub radius_m: f64,
    /// Beams whose own `ω` in this channel is at least half of `ω_max`, of all beams.
    pub beams_within_half: usize,
}

/// Every channel's limit, in the order axial, shear, bending, torsion, rotation.
pub fn channel_limits(bodies: &Bodies, net: &BeamNetwork) -> Vec<ChannelLimit> {
    const NAMES: [&str; 5] = ["axial", "shear", "bending", "torsion", "rotation"];
    let omegas: Vec<([f64; 5], f64)> = (0..net.len())
        .map(|k| {
            let (st, m, i) = stiffnesses(bodies, net, k);
            let w = [
                (st[0] / m).sqrt(),
                (st[1] / m).sqrt(),
                (st[2] / i).sqrt(),
                (st[3] / i).sqrt(),
                ((st[2] + st[3]) / i).sqrt(),
            ];
            let (a, b) = (net.a[k] as usize, net.b[k] as usize);
            let r = if bodies.mass[a] <= bodies.mass[b] {
                bodies.radius[a]
            } else {
                bodies.radius[b]
            };
            (w, r)
        })
        .collect();
    NAMES
        .iter()
        .enumerate()
        .map(|(c, &channel)| {
            let (omega_max, radius_m) = omegas
                .iter()
                .map(|(w, r)| (w[c], *r))
                .fold((0.0, f64::NAN), |acc, x| if x.0 > acc.0 { x } else { acc });
            ChannelLimit {
                channel,
                omega_max,
                dt_limit_s: if omega_max > 0.0 {
                    2.0 / omega_max
                } else {
                    f64::INFINITY
                },
                radius_m,
                beams_within_half: omegas
                    .iter()
                    .filter(|(w, _)| w[c] >= 0.5 * omega_max)
                    .count(),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, Vector3};

    /// A cluster of 27 grains of radii over 1–2.2 units on a jittered cubic lattice, bonded
    /// between every pair closer than 1.9 lattice spacings (face and edge neighbours: up to 18
    /// beams a grain), and the true highest frequency of its free linear modes, from the
    /// eigenvalues of `M^{-1/2} K M^{-1/2}` with `K` assembled from the same element matrices.
    fn cluster() -> (Bodies, BeamNetwork, f64) {
        let r = 1e-5;
        let spacing = 3.0 * r;
        let mut pos = Vec::new();
        let mut radius = Vec::new();
        for (n, (i, j, k)) in (0..27).map(|n| (n % 3, (n / 3) % 3, n / 9)).enumerate() {
            // Fixed pseudo-random jitter and sizes (a hash of the index): reproducible.
            let h = |s: usize| ((n * 2654435761 + s * 40503) % 1000) as f64 / 1000.0;
            pos.push(Vector3::new(
                (i as f64 + 0.1 * h(1)) * spacing,
                (j as f64 + 0.1 * h(2)) * spacing,
                (k as f64 + 0.1 * h(3)) * spacing,
            ));
            radius.push(r * (1.0 + 1.2 * h(4)));
        }
        let mut edges = Vec::new();
        for a in 0..27u32 {
            for b in a + 1..27 {
                if (pos[a as usize] - pos[b as usize]).norm() < 1.9 * spacing {
                    edges.push((a, b));
                }
            }
        }
        let bodies = Bodies::at_rest(&pos, &radius, 3000.0);
        let net = BeamNetwork::from_edges(&pos, &radius, &edges, 6e9, 0.2);
        let n = 6 * pos.len();
        let mut k = DMatrix::<f64>::zeros(n, n);
        for e in 0..net.len() {
            let (a, b) = (net.a[e] as usize, net.b[e] as usize);
            let ke = stiffness_matrix(&net.section(e), &(pos[b] - pos[a]).normalize());
            let dof = |r: usize| if r < 6 { 6 * a + r } else { 6 * b + r - 6 };
            for r in 0..12 {
                for c in 0..12 {
                    k[(dof(r), dof(c))] += ke[(r, c)];
                }
            }
        }
        let root = |d: usize| {
            let g = d / 6;
            if d % 6 < 3 {
                bodies.mass[g].sqrt()
            } else {
                bodies.inertia[g].sqrt()
            }
        };
        let d = DMatrix::from_fn(n, n, |r, c| k[(r, c)] / (root(r) * root(c)));
        let top = d.symmetric_eigenvalues().max();
        (bodies, net, top.sqrt())
    }

    #[test]
    fn the_network_bound_is_above_the_true_highest_frequency() {
        let (bodies, net, omega_true) = cluster();
        let bound = gershgorin_frequency(&bodies, &net);
        let beam = max_frequency(&bodies, &net);
        // A bound, by Gershgorin's theorem: never below the truth.
        assert!(bound >= omega_true, "{bound} < {omega_true}");
        // And a useful one on a grain held by many beams: within 1.5× of the truth, where
        // the single-beam estimate falls below it (the grains move faster than any one beam
        // with a fixed other end allows).
        assert!(bound < 1.5 * omega_true, "{bound} vs {omega_true}");
        assert!(beam < omega_true, "{beam} vs {omega_true}");
    }
}
