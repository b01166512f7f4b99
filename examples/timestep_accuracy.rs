//! How large a time step the Gear predictor–corrector of the bonded dynamics stands
//! (model.md §5; docs/performance.md, "How large a step the Gear scheme stands"): for each
//! `dt_fraction` (Δt as a fraction of `2/ω_max`, the stability limit of the stiffest beam
//! channel over its lightest grain), the frequency error and the amplitude change per period of one beam's axial
//! oscillation (known answer `ω = √(k/m)`), and the energy drift of an undamped cluster of
//! 40 bonded grains of the `small` sample over 10⁴ steps.
//!
//! ```sh
//! cargo run --release --example timestep_accuracy
//! ```

use crackle::bonds::network::BeamNetwork;
use crackle::engine::{Bodies, Engine, EngineParams};
use crackle::{Preset, sample::sediment};
use nalgebra::Vector3;

/// One beam along x between a fixed grain and a free one displaced along it: the measured
/// angular frequency over `√(k/m)`, and the amplitude ratio per period.
fn axial(dt_fraction: f64) -> (f64, f64, f64) {
    let r = 1e-4;
    let pos = vec![Vector3::zeros(), Vector3::new(2.0 * r, 0.0, 0.0)];
    let rad = vec![r, r];
    let net = BeamNetwork::from_edges(&pos, &rad, &[(0, 1)], 6e9, 0.2);
    let k = net.section(0).axial_stiffness();
    let mut bodies = Bodies::at_rest(&pos, &rad, 3000.0);
    bodies.fixed[0] = true;
    bodies.motion.pos[1].x += 1e-7;
    let params = EngineParams {
        breaking: false,
        dt_fraction,
        ..EngineParams::default()
    };
    let mut e = Engine::new(bodies, net, params);
    let omega = (k / e.bodies().mass[1]).sqrt();
    // Turning points: where the velocity changes sign.
    let mut turns: Vec<(f64, f64)> = Vec::new();
    let mut last = e.velocity(1).x;
    for step in 1..=200_000u64 {
        e.step();
        let v = e.velocity(1).x;
        if v.signum() != last.signum() && v != 0.0 {
            turns.push((
                step as f64 * e.dt(),
                (e.bodies().motion.pos[1].x - 2.0 * r).abs(),
            ));
            if turns.len() == 41 {
                break;
            }
        }
        last = v;
    }
    let periods = (turns.len() - 1) as f64 / 2.0;
    let measured = 2.0 * std::f64::consts::PI * periods / (turns[turns.len() - 1].0 - turns[0].0);
    let per_period = (turns[turns.len() - 1].1 / turns[0].1).powf(1.0 / periods);
    (omega * e.dt(), measured / omega, per_period)
}

/// The relative energy drift of an undamped 40-grain cluster of `sample` over 10⁴ steps.
fn cluster_drift(packing: &crackle::sample::Packing, dt_fraction: f64) -> f64 {
    let centre = Vector3::new(0.0, 0.0, 0.5 * packing.height_m);
    let idx = packing.nearest(&centre, 40);
    let pos: Vec<Vector3<f64>> = idx.iter().map(|&i| packing.positions[i]).collect();
    let rad: Vec<f64> = idx.iter().map(|&i| packing.radii[i]).collect();
    let net = BeamNetwork::delaunay(&pos, &rad, 6e9, 0.2).expect("the cluster's Delaunay");
    let params = EngineParams {
        breaking: false,
        dt_fraction,
        ..EngineParams::default()
    };
    let mut e = Engine::new(Bodies::at_rest(&pos, &rad, 3000.0), net, params);
    let v0 = 1e-4 * (6e9f64 / 3000.0).sqrt();
    for i in 0..pos.len() {
        // A deterministic, momentum-free pattern of velocities.
        let s = (i as f64 * 2.399).sin();
        let c = (i as f64 * 1.618).cos();
        e.set_velocity(i, Vector3::new(s, c, s * c) * v0);
    }
    let total_m: f64 = e.bodies().mass.iter().sum();
    let p: Vector3<f64> = (0..pos.len())
        .map(|i| e.velocity(i) * e.bodies().mass[i])
        .sum();
    for i in 0..pos.len() {
        let v = e.velocity(i) - p / total_m;
        e.set_velocity(i, v);
    }
    let e0 = e.kinetic_energy() + e.elastic_energy();
    for _ in 0..10_000 {
        e.step();
    }
    (e.kinetic_energy() + e.elastic_energy() - e0) / e0
}

fn main() {
    let config = Preset::Small.config();
    let (packing, _) = sediment(&config, &mut crackle::progress::Silent);
    println!(
        "dt_fraction  ω_axial·Δt  ω_measured/ω  amplitude per period  cluster energy drift (10⁴ steps)"
    );
    for f in [0.05, 0.1, 0.2, 0.3, 0.4, 0.5] {
        let (wdt, ratio, amp) = axial(f);
        let drift = cluster_drift(&packing, f);
        println!("{f:>11}  {wdt:>10.4}  {ratio:>12.6}  {amp:>20.6}  {drift:>+12.3e}");
    }
}
