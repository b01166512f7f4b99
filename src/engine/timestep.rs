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
use crate::bonds::network::BeamNetwork;

/// The squared frequencies' numerators of beam `k` and the lighter grain's mass and moment of
/// inertia: `[axial, shear, bending, torsion]` stiffnesses (N/m for the first two, N·m for
/// the last two), `m`, `I_g`.
fn stiffnesses(bodies: &Bodies, net: &BeamNetwork, k: usize) -> ([f64; 4], f64, f64) {
    let (a, b) = (net.a[k] as usize, net.b[k] as usize);
    let s = &net.section[k];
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
pub(super) fn max_frequency(bodies: &Bodies, net: &BeamNetwork) -> f64 {
    (0..net.len())
        .map(|k| {
            let ([axial, shear, bending, torsion], m, i) = stiffnesses(bodies, net, k);
            let translation = axial.max(shear) / m;
            let rotation = (bending + torsion) / i;
            translation.max(rotation).sqrt()
        })
        .fold(0.0, f64::max)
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
