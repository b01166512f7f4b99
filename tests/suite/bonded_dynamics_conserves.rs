//! The bonded network's dynamics keeps the conservation laws (references.md, test 6) and
//! breaks beams exactly when the criterion says (test 7):
//! - a free cluster of 40 bonded grains, undamped, set vibrating at the default time step:
//!   with Gear the total energy (kinetic, rotational, beam) drifts by less than 1e-5 over 10⁴
//!   steps; with velocity Verlet it oscillates within 1e-3 and does not grow; for both, linear
//!   momentum stays at zero to round-off; angular momentum changes by less than 1e-6 of the
//!   scale `Σ m |r − c| |v| + I |ω|`;
//! - the cluster spun rigidly feels no beam force beyond the centrifugal stretch: after
//!   2 000 steps the stored energy is below 1e-7 of the kinetic energy (a beam resisting the
//!   rotation itself would store ≈ 1e-3 of it);
//! - a beam pulled at constant speed breaks on the first step at which `ε > ε_th`, not before;
//! - 1 and 2 threads give the same bits.

use crate::common;

use crackle::bonds::network::BeamNetwork;
use crackle::engine::{Bodies, Engine, EngineParams, Integrator};
use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};

/// About 40 grains of the `small` sample around a point in its bulk, bonded by Delaunay
/// beams, with small random velocities and spins of zero total momentum.
fn cluster(params: EngineParams, seed: u64) -> Engine {
    let (packing, _, config) = common::small();
    let centre = Vector3::new(0.0, 0.0, 0.5 * packing.height_m);
    let idx = packing.nearest(&centre, 40);
    let pos: Vec<Vector3<f64>> = idx.iter().map(|&i| packing.positions[i]).collect();
    let rad: Vec<f64> = idx.iter().map(|&i| packing.radii[i]).collect();
    let m = &config.material;
    let net = BeamNetwork::delaunay(&pos, &rad, m.beam_youngs_modulus_pa, m.beam_poisson).unwrap();
    let bodies = Bodies::at_rest(&pos, &rad, m.density_kg_m3);
    let mut e = Engine::new(bodies, net, params);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    // Speeds well inside the elastic range: 1e-4 of the bar wave speed √(E/ρ).
    let v0 = 1e-4 * (m.beam_youngs_modulus_pa / m.density_kg_m3).sqrt();
    let n = pos.len();
    let mut v: Vec<Vector3<f64>> = (0..n)
        .map(|_| {
            Vector3::new(
                rng.random::<f64>() - 0.5,
                rng.random::<f64>() - 0.5,
                rng.random::<f64>() - 0.5,
            ) * v0
        })
        .collect();
    let total_m: f64 = e.bodies().mass.iter().sum();
    let p: Vector3<f64> = (0..n).map(|i| v[i] * e.bodies().mass[i]).sum();
    for vi in &mut v {
        *vi -= p / total_m;
    }
    for (i, vi) in v.iter().enumerate() {
        e.set_velocity(i, *vi);
    }
    e
}

fn momenta(e: &Engine) -> (Vector3<f64>, Vector3<f64>, f64, f64) {
    let b = &e.bodies();
    let n = b.len();
    let total_m: f64 = b.mass.iter().sum();
    let c: Vector3<f64> = (0..n)
        .map(|i| b.motion.pos[i] * b.mass[i])
        .sum::<Vector3<f64>>()
        / total_m;
    let p: Vector3<f64> = (0..n).map(|i| e.velocity(i) * b.mass[i]).sum();
    let l: Vector3<f64> = (0..n)
        .map(|i| {
            (b.motion.pos[i] - c).cross(&(e.velocity(i) * b.mass[i]))
                + b.motion.w0[i] * b.inertia[i]
        })
        .sum();
    let p_scale: f64 = (0..n).map(|i| e.velocity(i).norm() * b.mass[i]).sum();
    let l_scale: f64 = (0..n)
        .map(|i| {
            (b.motion.pos[i] - c).norm() * e.velocity(i).norm() * b.mass[i]
                + b.motion.w0[i].norm() * b.inertia[i]
        })
        .sum();
    (p, l, p_scale, l_scale)
}

#[test]
fn undamped_cluster_conserves_energy_and_momentum() {
    for integrator in [Integrator::Gear, Integrator::Verlet] {
        undamped_cluster(integrator);
    }
}

fn undamped_cluster(integrator: Integrator) {
    let params = EngineParams {
        breaking: false,
        integrator,
        ..EngineParams::default()
    };
    let mut e = cluster(params, 1);
    let e0 = e.kinetic_energy() + e.elastic_energy();
    let (_, l0, p_scale, l_scale) = momenta(&e);
    let mut worst_l: f64 = 0.0;
    // Largest energy error in the first and in the second half of the run.
    let mut halves = [0.0f64; 2];
    for k in 0..10_000 {
        e.step();
        let (p, l, _, _) = momenta(&e);
        assert!(p.norm() < 1e-12 * p_scale, "linear momentum {p:?}");
        worst_l = worst_l.max((l - l0).norm() / l_scale);
        let err = (e.kinetic_energy() + e.elastic_energy() - e0).abs() / e0;
        halves[k / 5_000] = halves[k / 5_000].max(err);
    }
    let e1 = e.kinetic_energy() + e.elastic_energy();
    let drift = (e1 - e0).abs() / e0;
    match integrator {
        Integrator::Gear => assert!(drift < 1e-5, "Gear: energy drift {drift:e} over 10⁴ steps"),
        // Verlet's energy oscillates about the true value by O((ω Δt)²) without drifting.
        Integrator::Verlet => {
            assert!(
                halves[0].max(halves[1]) < 1e-3,
                "Verlet: energy error {halves:?}"
            );
            assert!(
                halves[1] < 1.5 * halves[0],
                "Verlet: energy error grows {halves:?}"
            );
        }
    }
    assert!(
        worst_l < 1e-6,
        "{integrator:?}: angular momentum {worst_l:e} of its scale"
    );
    // The cluster did vibrate: energy went back and forth between the beams and the grains.
    assert!(e.elastic_energy() > 1e-3 * e0);
}

#[test]
fn rigid_spin_feels_no_beam_force() {
    let mut e = cluster(EngineParams::default(), 2);
    let n = e.bodies().len();
    let total_m: f64 = e.bodies().mass.iter().sum();
    let c: Vector3<f64> = (0..n)
        .map(|i| e.bodies().motion.pos[i] * e.bodies().mass[i])
        .sum::<Vector3<f64>>()
        / total_m;
    // 200 rad/s: over the run the cluster turns by ≈ 1e-3 rad. Beams that resisted rotation
    // itself would store ≈ (EI/L) θ² per beam, ≈ 1e-3 of the kinetic energy; what a correct
    // element stores is the centrifugal stretch, ≈ (m ω² r)²/k per beam, ≈ 1e-9 of it.
    let omega = Vector3::new(0.3, -0.5, 0.8).normalize() * 200.0;
    for i in 0..n {
        let v = omega.cross(&(e.bodies().motion.pos[i] - c));
        e.set_velocity(i, v);
        e.set_angular_velocity(i, omega);
    }
    let k0 = e.kinetic_energy();
    for _ in 0..2_000 {
        assert!(e.step().is_empty(), "a beam broke under rigid rotation");
    }
    let elastic = e.elastic_energy();
    assert!(
        elastic < 1e-7 * k0,
        "stored {elastic:e} J against kinetic {k0:e} J"
    );
}

#[test]
fn a_pulled_beam_breaks_on_the_first_step_past_the_threshold() {
    let r = 1e-5;
    let pos = [Vector3::zeros(), Vector3::new(2.0 * r, 0.0, 0.0)];
    let rad = [r, r];
    let net = BeamNetwork::from_edges(&pos, &rad, &[(0, 1)], 6e9, 0.2);
    let mut e = Engine::new(
        Bodies::at_rest(&pos, &rad, 3000.0),
        net,
        EngineParams::default(),
    );
    e.set_fixed(0, true);
    e.set_fixed(1, true);
    let l0 = 2.0 * r;
    // Pull so that the strain threshold falls half-way between two steps: step n has
    // ε = n v Δt / l0, and ε_th l0 / (v Δt) = 40.5.
    let v = 0.003 * l0 / (40.5 * e.dt());
    e.set_velocity(1, Vector3::new(v, 0.0, 0.0));
    let mut broke_at = None;
    for _ in 0..100 {
        let breaks = e.step();
        if let Some(b) = breaks.first() {
            broke_at = Some(b.step);
            assert_eq!(b.beam, 0);
            assert_eq!(b.dominant, crackle::bonds::beam::Dominant::Stretching);
            // The stored energy is that of the stretched beam: ½ k Δl².
            let s = &e.net().section(0);
            let dl = 41.0 * v * e.dt();
            let want = 0.5 * s.axial_stiffness() * dl * dl;
            assert!(
                (b.energy_j - want).abs() < 1e-6 * want,
                "{} vs {want}",
                b.energy_j
            );
            break;
        }
    }
    assert_eq!(
        broke_at,
        Some(41),
        "must break at the first step with ε > ε_th"
    );
    assert!(!e.net().intact[0]);
    e.step();
    assert!(e.forces()[1].norm() == 0.0, "a broken beam exerts nothing");
}

/// A cluster kicked hard enough to break beams, stepped 500 times on `threads` threads; the
/// bits of the final positions and the breaks.
fn kicked_trajectory(threads: usize) -> (Vec<u64>, Vec<crackle::engine::BeamBreak>) {
    kicked_trajectory_with(threads, crackle::engine::Simd::best())
}

/// [`kicked_trajectory`] with the hot loops' `simd` instances.
fn kicked_trajectory_with(
    threads: usize,
    simd: crackle::engine::Simd,
) -> (Vec<u64>, Vec<crackle::engine::BeamBreak>) {
    let params = EngineParams {
        beam_damping_ratio: 0.05,
        simd,
        ..EngineParams::default()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut e = cluster(params, 3);
        // Strong enough to break some beams.
        for i in 0..e.bodies().len() {
            let v = e.velocity(i) * 200.0;
            e.set_velocity(i, v);
        }
        let mut breaks = Vec::new();
        for _ in 0..500 {
            breaks.extend(e.step());
        }
        let bits: Vec<u64> = e
            .bodies()
            .motion
            .pos
            .iter()
            .flat_map(|p| [p.x, p.y, p.z])
            .map(f64::to_bits)
            .collect();
        (bits, breaks)
    })
}

#[test]
fn one_and_two_threads_give_identical_trajectories() {
    let (a, breaks_a) = kicked_trajectory(1);
    let (b, breaks_b) = kicked_trajectory(2);
    assert!(
        !breaks_a.is_empty(),
        "no beam broke: the test would not exercise breaking"
    );
    assert!(a == b, "trajectories differ between 1 and 2 threads");
    assert_eq!(breaks_a, breaks_b);
}

/// The hot loops' AVX2 instances (the beam pass four beams at a time, engine/lanes.rs) do the
/// same operations in the same order as the baseline ones, so the trajectories are the same
/// bits. (Where the CPU lacks AVX2 both runs take the
/// baseline path and the test checks nothing more than determinism.)
#[test]
fn avx2_and_baseline_loops_give_identical_trajectories() {
    let (a, breaks_a) = kicked_trajectory(1);
    let (b, breaks_b) = kicked_trajectory_with(1, crackle::engine::Simd::baseline());
    if !crackle::engine::Simd::best().avx2() {
        eprintln!("this CPU has no AVX2: both runs took the baseline loops");
    }
    assert!(!breaks_a.is_empty());
    assert!(
        a == b,
        "trajectories differ between the AVX2 and the baseline loops"
    );
    assert_eq!(breaks_a, breaks_b);
}

/// Cantilever first mode (references.md, test 3): a chain of 20 touching grains on 20 beams,
/// the first grain clamped, released from its static deflection under a tip load, swings at
/// the first eigenfrequency of the chain (`K φ = ω² M φ`, lumped masses and rotational
/// inertias) within 1 %; and that frequency is the continuum's
/// `f1 = (1.8751²/2π) √(EI/(μ L⁴))` (`μ = m/l0`) to within the chain's discreteness: each
/// grain's mass sits at its centre, half a spacing beyond the middle of its beam, which for
/// 20 grains lowers `f1` by ≈ (20/20.5)², i.e. 4.8 %; measured against that, within 3 %.
#[test]
fn cantilever_first_mode() {
    for integrator in [Integrator::Gear, Integrator::Verlet] {
        cantilever(integrator);
    }
}

fn cantilever(integrator: Integrator) {
    use crackle::bonds::beam::BeamSection;
    let n = 20;
    let r = 1e-5;
    let l0 = 2.0 * r;
    let pos: Vec<Vector3<f64>> = (0..=n)
        .map(|i| Vector3::new(i as f64 * l0, 0.0, 0.0))
        .collect();
    let rad = vec![r; n + 1];
    let edges: Vec<(u32, u32)> = (0..n as u32).map(|i| (i, i + 1)).collect();
    let net = BeamNetwork::from_edges(&pos, &rad, &edges, 6e9, 0.2);
    let section: BeamSection = net.section(0);
    let params = EngineParams {
        breaking: false,
        integrator,
        ..EngineParams::default()
    };
    let mut bodies = Bodies::at_rest(&pos, &rad, 3000.0);
    bodies.fixed[0] = true;

    // Static deflection under a small tip load, from the linear stiffness matrix.
    let kf = common::clamped_chain_stiffness(&section, n);
    let free = kf.nrows();
    let mut f = nalgebra::DVector::<f64>::zeros(free);
    let ei = section.youngs * section.inertia;
    let length = n as f64 * l0;
    let tip = 1e-4 * l0; // deflection well inside the linear range
    f[free - 6 + 1] = tip * 3.0 * ei / length.powi(3);
    let u = kf.clone().lu().solve(&f).unwrap();
    for g in 1..=n {
        let o = 6 * (g - 1);
        bodies.motion.pos[g] += Vector3::new(u[o], u[o + 1], u[o + 2]);
        bodies.motion.q[g] =
            nalgebra::UnitQuaternion::from_scaled_axis(Vector3::new(u[o + 3], u[o + 4], u[o + 5]));
    }
    let mut e = Engine::new(bodies, net, params);

    // The chain's own first mode: M^{-1/2} K M^{-1/2} with lumped masses and inertias.
    let mass: Vec<f64> = (0..free)
        .map(|d| {
            if d % 6 < 3 {
                e.bodies().mass[1]
            } else {
                e.bodies().inertia[1]
            }
        })
        .collect();
    let scaled =
        nalgebra::DMatrix::from_fn(free, free, |i, j| kf[(i, j)] / (mass[i] * mass[j]).sqrt());
    let omega2 = scaled
        .symmetric_eigen()
        .eigenvalues
        .iter()
        .cloned()
        .fold(f64::INFINITY, f64::min);
    let f_chain = omega2.sqrt() / (2.0 * std::f64::consts::PI);
    let mu = e.bodies().mass[1] / l0;
    let f1 = 1.8751f64.powi(2) / (2.0 * std::f64::consts::PI) * (ei / (mu * length.powi(4))).sqrt();
    let steps = (3.5 / f1 / e.dt()) as usize;
    let mut crossings = Vec::new();
    let mut prev = e.bodies().motion.pos[n].y;
    for s in 0..steps {
        e.step();
        let y = e.bodies().motion.pos[n].y;
        if prev < 0.0 && y >= 0.0 {
            // Upward zero crossing, interpolated within the step.
            crossings.push((s as f64 + prev / (prev - y)) * e.dt());
        }
        prev = y;
    }
    assert!(crossings.len() >= 3, "{} crossings", crossings.len());
    let period = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    let measured = 1.0 / period;
    assert!(
        (measured / f_chain - 1.0).abs() < 0.01,
        "f1 {measured:.1} Hz vs the chain's {f_chain:.1} Hz"
    );
    let continuum = f1 * (n as f64 / (n as f64 + 0.5)).powi(2);
    assert!(
        (measured / continuum - 1.0).abs() < 0.03,
        "f1 {measured:.1} Hz vs {continuum:.1} Hz (continuum {f1:.1} Hz)"
    );
}

/// Two grains of radius `r` bonded by one beam along x, grain 0 fixed; grain 1 displaced by
/// `x0` along the beam and released. Returns the engine and the beam's axial stiffness.
fn axial_oscillator(params: EngineParams, x0: f64) -> (Engine, f64) {
    let r = 1e-4;
    let pos = vec![Vector3::zeros(), Vector3::new(2.0 * r, 0.0, 0.0)];
    let rad = vec![r, r];
    let net = BeamNetwork::from_edges(&pos, &rad, &[(0, 1)], 6e9, 0.2);
    let k = net.section(0).axial_stiffness();
    let mut bodies = Bodies::at_rest(&pos, &rad, 3000.0);
    bodies.fixed[0] = true;
    bodies.motion.pos[1].x += x0;
    (Engine::new(bodies, net, params), k)
}

/// The grain's successive turning points (largest |x − x_eq| between zero crossings of the
/// velocity) over `steps` steps.
fn turning_points(e: &mut Engine, steps: usize) -> Vec<f64> {
    let eq = 2e-4;
    let mut peaks = Vec::new();
    let mut last_v = e.velocity(1).x;
    for _ in 0..steps {
        e.step();
        let v = e.velocity(1).x;
        if v.signum() != last_v.signum() && v != 0.0 {
            peaks.push((e.bodies().motion.pos[1].x - eq).abs());
        }
        last_v = v;
    }
    peaks
}

/// Cundall's local damping on a linear oscillator: out from the equilibrium the restoring
/// force is `(1 + α) k x`, back towards it `(1 − α) k x`, so each half cycle keeps
/// `(1 − α)/(1 + α)` of the energy: the amplitude falls by `√((1 − α)/(1 + α))` per half
/// cycle, whatever the frequency.
#[test]
fn local_damping_removes_its_fraction_per_half_cycle() {
    for alpha in [0.1, 0.3] {
        let params = EngineParams {
            breaking: false,
            local_damping: alpha,
            ..EngineParams::default()
        };
        let (mut e, _) = axial_oscillator(params, 1e-7);
        let peaks = turning_points(&mut e, 20_000);
        assert!(peaks.len() >= 6, "{} turning points", peaks.len());
        let expect = ((1.0 - alpha) / (1.0 + alpha)).sqrt();
        for w in peaks.windows(2).take(5) {
            let ratio = w[1] / w[0];
            assert!(
                (ratio - expect).abs() < 0.01 * expect,
                "α = {alpha}: half-cycle amplitude ratio {ratio}, expected {expect}"
            );
        }
    }
}

/// The beams' Kelvin–Voigt viscosity `k (Δl + A Δl̇)` on a linear oscillator of mass `m`:
/// `m ẍ + k A ẋ + k x = 0`, damping ratio `ζ = ω A / 2` with `ω = √(k/m)`, so successive
/// turning points (half a period apart) keep `exp(−π ζ/√(1 − ζ²))` of the amplitude.
#[test]
fn beam_viscosity_damps_as_kelvin_voigt() {
    let a_dt = 2.0;
    let params = EngineParams {
        breaking: false,
        beam_viscosity_dt: a_dt,
        beam_damping_rotation: false,
        ..EngineParams::default()
    };
    let (mut e, k) = axial_oscillator(params, 1e-7);
    let omega = (k / e.bodies().mass[1]).sqrt();
    let zeta = 0.5 * omega * a_dt * e.dt();
    assert!(zeta > 0.01 && zeta < 0.2, "ζ = {zeta}");
    let peaks = turning_points(&mut e, 20_000);
    assert!(peaks.len() >= 6, "{} turning points", peaks.len());
    let expect = (-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
    for w in peaks.windows(2).take(5) {
        let ratio = w[1] / w[0];
        assert!(
            (ratio - expect).abs() < 0.01 * expect,
            "half-period amplitude ratio {ratio}, expected {expect} (ζ = {zeta})"
        );
    }
}

/// What sets the time step (`crackle timestep`): for one beam between two equal grains the
/// channels' frequencies are the closed forms of two masses on a spring (`ω² = 2k/m`, the
/// reduced mass `m/2`) with the beam's `k = E S / l0`, `12 E I / l0³`, `4 E I / l0` and
/// `G I_t / l0`, `S = π R²/2` (paper: `1/S = 1/(π R_i²) + 1/(π R_j²)`), `I = S²/(4π)`,
/// `I_t = 2I`; the engine's step is `0.1 · 2/ω` of the larger of the translational and
/// rotational limits; and the free pair, set oscillating along the beam, swings with the
/// axial frequency (half-periods timed from the zero crossings of the stretch rate).
#[test]
fn channel_frequencies_are_the_beams_closed_forms_and_the_axial_one_is_observed() {
    use crackle::engine::timestep::channel_limits;
    let (r, e_b, nu, rho) = (1e-5, 6e9, 0.2, 3000.0);
    let pos = [Vector3::zeros(), Vector3::new(2.0 * r, 0.0, 0.0)];
    let rad = [r, r];
    let net = BeamNetwork::from_edges(&pos, &rad, &[(0, 1)], e_b, nu);
    let bodies = Bodies::at_rest(&pos, &rad, rho);
    let l0 = 2.0 * r;
    let s = std::f64::consts::PI * r * r / 2.0;
    let i_b = s * s / (4.0 * std::f64::consts::PI);
    let g = e_b / (2.0 * (1.0 + nu));
    let m = rho * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let i_g = 0.4 * m * r * r;
    let want = [
        ("axial", (2.0 * e_b * s / l0 / m).sqrt()),
        ("shear", (2.0 * 12.0 * e_b * i_b / l0.powi(3) / m).sqrt()),
        ("bending", (2.0 * 4.0 * e_b * i_b / l0 / i_g).sqrt()),
        ("torsion", (2.0 * g * 2.0 * i_b / l0 / i_g).sqrt()),
        (
            "rotation",
            ((2.0 * 4.0 * e_b * i_b / l0 + 2.0 * g * 2.0 * i_b / l0) / i_g).sqrt(),
        ),
    ];
    let limits = channel_limits(&bodies, &net);
    for ((name, omega), l) in want.iter().zip(&limits) {
        assert_eq!(*name, l.channel);
        assert!(
            (l.omega_max - omega).abs() < 1e-12 * omega,
            "{name}: {} against {omega}",
            l.omega_max
        );
        assert_eq!(l.radius_m, r);
        assert_eq!(l.beams_within_half, 1);
    }
    let fastest = want[0].1.max(want[1].1).max(want[4].1);
    let mut e = Engine::new(bodies, net, EngineParams::default());
    assert!((e.dt() - 0.1 * 2.0 / fastest).abs() < 1e-12 * e.dt());
    // The free pair in axial oscillation.
    let v = 1e-4;
    e.set_velocity(0, Vector3::new(-v, 0.0, 0.0));
    e.set_velocity(1, Vector3::new(v, 0.0, 0.0));
    let mut crossings = Vec::new();
    let mut last = 2.0 * v;
    for n in 1..=4000u32 {
        e.step();
        let rate = e.velocity(1).x - e.velocity(0).x;
        if rate.signum() != last.signum() {
            // Linear interpolation of the crossing within the step.
            crossings.push(f64::from(n) - 1.0 + last / (last - rate));
        }
        last = rate;
    }
    assert!(crossings.len() >= 6, "{} crossings", crossings.len());
    let half = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    let observed = std::f64::consts::PI / (half * e.dt());
    assert!(
        (observed - want[0].1).abs() < 2e-3 * want[0].1,
        "observed {observed} rad/s against 2k/m: {}",
        want[0].1
    );
}
