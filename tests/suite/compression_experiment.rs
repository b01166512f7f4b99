//! The compression experiment on a tiny sample at a higher strain rate (model.md §6–§8):
//! the stress rises linearly with the modulus of the implicit solution of the same sample,
//! beams break, bursts are maximal runs of breaks closer than `t_c`, the break log and the
//! burst table agree (sizes sum to the broken-beam count, energies add up), fragments
//! partition the grains, the closed-form strain of the ramped loading is where the top layer
//! is, and 1 and 2 threads — and the engine's AVX2 and baseline loops — give the same bits.

use crackle::analysis::lsq::fit_line;
use crackle::compression::NoObserver;
use crackle::experiment::{RunResult, analyze, prepare};
use crackle::sample::{Packing, sediment};
use crackle::{Config, Overrides};
use std::sync::OnceLock;

/// Narrow size distribution in a small cylinder (≈ 1 000 grains), loaded 2.8× faster than
/// the paper (the top layer moves at ≈ 10⁻⁴ of the wave speed), up to a strain of 0.006.
/// Beams on every Delaunay edge: the elastic curve is then the beam network's, a line; the
/// default near-neighbour network (`bonds.max_length_ratio = 1.2`) leaves a larger share of
/// the load to the Hertz contacts, which stiffen as they close (a line explains that curve
/// only to 2.2 % of its range).
pub fn tiny_config(threads: usize) -> Config {
    let text = tiny!(
        "preset = \"small\"\n",
        "\
        [bonds]\nmax_length_ratio = 0.0\n\
        [compression]\nstrain_per_step = 5e-7\nmax_strain = 0.006\nrecord_every = 10\n"
    );
    Config::resolve(
        Some(("tiny.toml", text)),
        &Overrides {
            threads: Some(threads),
            ..Default::default()
        },
    )
    .unwrap()
}

pub fn tiny_packing() -> &'static Packing {
    static P: OnceLock<Packing> = OnceLock::new();
    P.get_or_init(|| sediment(&tiny_config(0), &mut crackle::progress::Silent).0)
}

fn run(threads: usize) -> RunResult {
    run_with(threads, crackle::engine::Simd::best())
}

/// The tiny run on `threads` threads with the hot loops' `simd` instances.
fn run_with(threads: usize, simd: crackle::engine::Simd) -> RunResult {
    let config = tiny_config(threads);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let packing = tiny_packing();
        let mut c = prepare(packing, &config).unwrap();
        c.engine.set_simd(simd);
        let record = c
            .run(&mut crackle::progress::Silent, &mut NoObserver)
            .unwrap();
        // The strain of the ramp-then-constant loading, in closed form, is where the top
        // layer actually is.
        assert!(c.schedule.ramp_steps > 0 && c.step_count() > c.schedule.ramp_steps);
        assert!(
            (c.measured_strain() - c.strain()).abs() < 1e-9 * c.strain(),
            "measured {} against {}",
            c.measured_strain(),
            c.strain()
        );
        analyze(record, 0.0)
    })
}

fn two_runs() -> &'static (RunResult, RunResult) {
    static R: OnceLock<(RunResult, RunResult)> = OnceLock::new();
    R.get_or_init(|| (run(1), run(2)))
}

#[test]
fn stress_rises_linearly_then_beams_break() {
    let (r, _) = two_runs();
    let s = &r.summary;
    assert!(s.particles > 500, "{} grains", s.particles);
    // The fitted modulus is the network's: the implicit quasi-static solution of the same
    // sample (model.md §9) within 1 % (0.2 % measured; the run is loaded 2.8× faster than
    // the paper, and the fit spans 10–50 % of σ_c, where the first beams have broken).
    let implicit = {
        let c = prepare(tiny_packing(), &tiny_config(0)).unwrap();
        crackle::implicit::solve_compression(&c, 1e-4)
            .unwrap()
            .modulus_pa
    };
    assert!(
        (s.youngs_modulus_pa - implicit).abs() < 0.01 * implicit,
        "modulus {} Pa against the implicit {implicit} Pa",
        s.youngs_modulus_pa
    );
    // Linear before the first break: a straight line explains σ to 2 % of its range.
    let first = r.record.breaks[0].step;
    let elastic: Vec<_> = r
        .record
        .curve
        .iter()
        .filter(|p| p.step < first && p.strain > 0.2 * s.first_break_strain)
        .collect();
    assert!(
        elastic.len() >= 10,
        "{} points before the first break",
        elastic.len()
    );
    let x: Vec<f64> = elastic.iter().map(|p| p.strain).collect();
    let y: Vec<f64> = elastic.iter().map(|p| p.stress_pa).collect();
    let fit = fit_line(&x, &y, None).unwrap();
    assert!(fit.slope > 0.0);
    let range =
        y.iter().cloned().fold(f64::MIN, f64::max) - y.iter().cloned().fold(f64::MAX, f64::min);
    let worst = x
        .iter()
        .zip(&y)
        .map(|(x, y)| (y - fit.intercept - fit.slope * x).abs())
        .fold(0.0, f64::max);
    assert!(
        worst < 0.02 * range,
        "deviation {worst} Pa of a range {range} Pa"
    );
    assert!(s.broken_beams > 10, "{} beams broke", s.broken_beams);
    assert!(s.first_break_strain > 0.0 && s.first_break_strain < s.peak_strain);
    // The peak is the curve's largest stress, at or above the elastic branch's.
    let curve_max = r
        .record
        .curve
        .iter()
        .map(|p| p.stress_pa)
        .fold(f64::MIN, f64::max);
    assert_eq!(s.peak_stress_pa, curve_max);
    assert!(s.peak_stress_pa >= y.iter().cloned().fold(f64::MIN, f64::max));
}

#[test]
fn bursts_are_maximal_runs_under_tc_and_agree_with_the_break_log() {
    let (r, _) = two_runs();
    let tc = r.summary.tc_steps;
    let breaks = &r.record.breaks;
    assert!(breaks.windows(2).all(|w| w[0].step <= w[1].step));
    let mut next = 0;
    for b in &r.bursts {
        assert_eq!(b.first_break, next, "bursts must tile the break log");
        let members = &breaks[b.first_break..b.first_break + b.size];
        assert!(
            members
                .windows(2)
                .all(|w| ((w[1].step - w[0].step) as f64) < tc)
        );
        assert_eq!(b.first_step, members[0].step);
        assert_eq!(b.last_step, members[b.size - 1].step);
        let energy: f64 = members.iter().map(|m| m.energy_j).sum();
        assert!((b.energy_j - energy).abs() <= 1e-12 * energy);
        next += b.size;
    }
    assert_eq!(
        next,
        breaks.len(),
        "burst sizes must sum to the broken beams"
    );
    assert_eq!(r.summary.broken_beams, breaks.len());
    for w in r.bursts.windows(2) {
        assert!((w[1].first_step - w[0].last_step) as f64 >= tc);
        let wait = (w[1].first_step - w[0].last_step) as f64 * r.summary.dt_secs;
        assert!((w[0].waiting_time_s - wait).abs() <= 1e-12 * wait);
    }
    let total: f64 = r.bursts.iter().map(|b| b.energy_j).sum();
    assert!((total - r.summary.released_energy_j).abs() <= 1e-9 * total);
    // Every broken beam is broken in the network, and only those.
    let c = &r.record;
    let mut seen = std::collections::HashSet::new();
    for b in &c.breaks {
        assert!(seen.insert(b.beam), "beam {} broke twice", b.beam);
        assert!(b.energy_j > 0.0);
    }
}

#[test]
fn fragments_partition_the_grains() {
    let (r, _) = two_runs();
    let f = &r.fragments;
    let n = r.summary.particles;
    assert_eq!(f.of_grain.len(), n);
    assert_eq!(f.list.iter().map(|x| x.particles).sum::<usize>(), n);
    let mut count = vec![0; f.list.len()];
    for &g in &f.of_grain {
        count[g] += 1;
    }
    for (k, frag) in f.list.iter().enumerate() {
        assert_eq!(frag.id, k);
        assert_eq!(count[k], frag.particles);
    }
    assert!(f.list.windows(2).all(|w| w[0].mass_kg >= w[1].mass_kg));
    let fractions: f64 = f.list.iter().map(|x| x.mass_fraction).sum();
    assert!((fractions - 1.0).abs() < 1e-12);
}

/// The bits of a run's stress–strain curve and break energies.
fn bits(r: &RunResult) -> Vec<u64> {
    r.record
        .curve
        .iter()
        .flat_map(|p| [p.stress_pa, p.kinetic_energy_j, p.damage])
        .chain(r.record.breaks.iter().map(|b| b.energy_j))
        .map(f64::to_bits)
        .collect()
}

/// Contacts, clamped layers and breaking included: the engine's AVX2 loops (the beam pass four
/// beams at a time) and its baseline ones (one at a time) give the same run.
#[test]
fn avx2_and_baseline_loops_give_identical_runs() {
    let (a, _) = two_runs();
    if !crackle::engine::Simd::best().avx2() {
        eprintln!("this CPU has no AVX2: both runs took the baseline loops");
    }
    let b = run_with(1, crackle::engine::Simd::baseline());
    assert!(!a.record.breaks.is_empty());
    assert!(
        bits(a) == bits(&b),
        "the AVX2 and the baseline loops differ"
    );
    assert_eq!(a.record.stop, b.record.stop);
}

#[test]
fn one_and_two_threads_give_identical_runs() {
    let (a, b) = two_runs();
    assert_eq!(a.record.breaks.len(), b.record.breaks.len());
    assert!(bits(a) == bits(b), "1 and 2 threads differ");
    assert_eq!(a.record.stop, b.record.stop);
}

/// `compression.local_damping_cutoff = f`: local damping acts while `σ ≥ f σ_c` and not after.
/// Beside a run damped throughout, the run with a cutoff takes bit-identical steps up to the
/// first step that begins with the stress below `f σ_c`, and differs from the next one on
/// (the damping, which removes kinetic energy, is off); a cutoff never reached changes
/// nothing.
#[test]
fn local_damping_lets_go_below_its_cutoff() {
    let mut always = tiny_config(1);
    always.compression.local_damping = 0.3;
    // Long enough past the peak for the stress to fall.
    always.compression.max_strain = 0.012;
    let mut cut = always.clone();
    cut.compression.local_damping_cutoff = 0.95;
    let packing = tiny_packing();
    let mut a = prepare(packing, &always).unwrap();
    let mut b = prepare(packing, &cut).unwrap();
    let mut let_go = None;
    for step in 0..40_000u64 {
        let below = b.stress() < 0.95 * b.peak.0;
        a.step();
        b.step();
        match let_go {
            None if below => let_go = Some(step),
            None => assert_eq!(
                a.engine.motion().pos,
                b.engine.motion().pos,
                "step {step}: damped alike while σ ≥ f σ_c"
            ),
            Some(_) => {}
        }
        if let_go.is_some_and(|s| step > s + 20) {
            break;
        }
    }
    let s = let_go.expect("the stress fell below 0.95 σ_c");
    assert!(s > 100, "not at the start ({s})");
    assert_ne!(
        a.engine.motion().pos,
        b.engine.motion().pos,
        "undamped after step {s}"
    );
    assert!(
        b.kinetic_energy() > a.kinetic_energy(),
        "without the damping the failure keeps more kinetic energy: {} against {}",
        b.kinetic_energy(),
        a.kinetic_energy()
    );
}

/// `compression.top_layer_slides`: the top layer, kicked sideways, is a rigid body that the
/// sample drags back by Newton's law. With no damping anywhere, the horizontal momentum of
/// everything above the fixed bottom layer changes only by the impulse the bottom layer
/// gives it (to within a step's impulse); with the layer clamped (its velocity held) the same kick breaks that balance by
/// far more, so the test tells a sliding layer from a clamped one (and a wrong sign or mass
/// from a right one).
/// The tiny sample held at its strain with no damping anywhere, `set` applied to its
/// configuration, and its top layer kicked sideways at 0.05 m/s.
fn kicked_sideways(set: impl Fn(&mut Config)) -> crackle::compression::Compression {
    let mut config = tiny_config(1);
    set(&mut config);
    config.compression.strain_per_step = 0.0;
    config.compression.beam_damping_ratio = 0.0;
    config.compression.contact_damping_dt = 0.0;
    let mut c = prepare(tiny_packing(), &config).unwrap();
    for &i in &c.top.clone() {
        c.engine
            .set_prescribed_velocity(i as usize, nalgebra::Vector3::new(0.05, 0.0, 0.0));
    }
    c
}

#[test]
fn a_sliding_top_layer_conserves_the_lateral_momentum() {
    fn imbalance(slides: bool, steps: u32) -> (f64, f64, f64) {
        let mut c = kicked_sideways(|config| config.compression.top_layer_slides = slides);
        let above: Vec<usize> = (0..c.roles.len())
            .filter(|&i| c.roles[i] != crackle::compression::Role::Bottom)
            .collect();
        let momentum = |c: &crackle::compression::Compression| -> f64 {
            above
                .iter()
                .map(|&i| c.engine.bodies().mass[i] * c.engine.velocity(i).x)
                .sum()
        };
        let p0 = momentum(&c);
        let top_mass: f64 = c
            .top
            .iter()
            .map(|&i| c.engine.bodies().mass[i as usize])
            .sum();
        let mut impulse = 0.0;
        for _ in 0..steps {
            c.step();
            // The force the sample exerts on the bottom layer; the layer pushes back.
            impulse -= c
                .bottom
                .iter()
                .map(|&i| c.engine.forces()[i as usize].x)
                .sum::<f64>()
                * c.engine.dt();
        }
        let top_now = top_mass * c.engine.velocity(c.top[0] as usize).x;
        (
            (momentum(&c) - p0 - impulse).abs() / p0,
            top_now / p0,
            impulse / p0,
        )
    }
    let (sliding, top_left, impulse) = imbalance(true, 3000);
    assert!(
        top_left < 0.95,
        "the sample drags the layer back: it keeps {top_left} of its momentum"
    );
    // Gear's corrector hands a grain the change of its acceleration over several steps, the
    // layer's Euler step at once: the two books differ by about a step's impulse (measured:
    // 8.5e-4 of the kick after one step, at most 8e-3 over 3 000), not by a drift.
    assert!(
        sliding < 1e-2,
        "sliding layer: momentum off its balance by {sliding} of the kick (bottom impulse {impulse})"
    );
    let (clamped, _, _) = imbalance(false, 3000);
    assert!(
        clamped > 0.05,
        "a clamped layer keeps its velocity whatever the sample does: imbalance {clamped}"
    );
}

/// The sliding layer's velocity (or each layer grain's, with frictionless platens) is part of
/// the state a checkpoint keeps: a run restored from the state at step 2 000 goes on bit for
/// bit as the run that was never stopped.
#[test]
fn a_sliding_top_layer_resumes_bit_for_bit() {
    for (grain_by_grain, turns) in [(false, false), (true, false), (false, true)] {
        resumes_bit_for_bit(grain_by_grain, turns, 0.0);
    }
    // Sticking and slipping on platens with friction: the state is the grains' velocities.
    resumes_bit_for_bit(true, false, 0.05);
}

/// The layer slides as one body (`top_layer_slides`), turning too (`top_layer_tilts`), or
/// grain by grain (`frictionless_platens`).
fn resumes_bit_for_bit(grain_by_grain: bool, turns: bool, platen_friction: f64) {
    let mut config = tiny_config(1);
    config.compression.platen_friction = platen_friction;
    config.compression.top_layer_slides = !grain_by_grain;
    config.compression.frictionless_platens = grain_by_grain;
    config.compression.top_layer_tilts = turns;
    let mut a = prepare(tiny_packing(), &config).unwrap();
    for _ in 0..2000 {
        a.step();
    }
    let state = a.state();
    // The checkpoint written from the running compression, borrowed, is the one of its copy.
    let owned = crackle::checkpoint::Checkpoint {
        crackle_version: "0.1.0".into(),
        config_toml: config.to_toml(),
        packing: tiny_packing().clone(),
        state: state.clone(),
        frames: Some(7),
    };
    let borrowed = crackle::checkpoint::CheckpointView {
        state: a.state_view(),
        ..owned.view()
    };
    let written = crackle::checkpoint::write(&borrowed, Vec::new()).unwrap();
    assert_eq!(written, crackle::checkpoint::encode(&owned));
    assert_eq!(crackle::checkpoint::decode(&written).unwrap(), owned);
    let mut b = prepare(tiny_packing(), &config).unwrap();
    b.restore(state).unwrap();
    for _ in 0..2000 {
        a.step();
        b.step();
    }
    let top = a.top[0] as usize;
    let sliding = a
        .top
        .iter()
        .chain(&a.bottom)
        .filter(|&&i| a.engine.velocity(i as usize).xy().norm() > 0.0);
    assert!(sliding.count() > 0, "the layer has moved sideways");
    if turns {
        assert!(
            a.engine.motion().w0[top].norm() > 0.0,
            "the layer has turned"
        );
    }
    assert_eq!(a.engine.motion().pos, b.engine.motion().pos);
    assert_eq!(a.engine.motion().x1, b.engine.motion().x1);
    assert_eq!(a.engine.motion().w0, b.engine.motion().w0);
}

/// `compression.top_layer_tilts`: the top layer is a rigid body that turns under the moment
/// of the sample. Held at its strain with no damping anywhere and the layer set turning about
/// a horizontal axis through its centre of mass `C`, the angular momentum about `C` of
/// everything above the bottom layer (`Σ m (r − C) × v + I ω`, the layer's grains included)
/// changes only by the moment the bottom layer exerts (the force that holds the layer's
/// centre in place acts at `C`; the bottom's is the reaction to the sample's forces and
/// moments on it), to second order in the step (the trapezoidal impulse); a
/// clamped layer, whose motion is
/// held whatever the sample does, breaks that balance by far more. And the layer stays rigid:
/// its grains keep their distances, and all turn by the same rotation.
#[test]
fn a_turning_top_layer_keeps_the_angular_momentum_balance_and_stays_rigid() {
    use nalgebra::Vector3;
    fn run(turns: bool) -> (f64, f64, f64, f64) {
        let mut config = tiny_config(1);
        config.compression.top_layer_tilts = turns;
        config.compression.strain_per_step = 0.0;
        config.compression.beam_damping_ratio = 0.0;
        config.compression.contact_damping_dt = 0.0;
        let mut c = prepare(tiny_packing(), &config).unwrap();
        let b = c.engine.bodies();
        let top: Vec<usize> = c.top.iter().map(|&i| i as usize).collect();
        let mtot: f64 = top.iter().map(|&i| b.mass[i]).sum();
        let centre = top
            .iter()
            .map(|&i| b.mass[i] * b.motion.pos[i])
            .sum::<Vector3<f64>>()
            / mtot;
        // The layer's rim at 0.05 m/s about x.
        let omega = Vector3::new(0.05 / (0.5 * c.diameter_m), 0.0, 0.0);
        for &i in &top {
            let d = c.engine.bodies().motion.pos[i] - centre;
            c.engine.set_prescribed_velocity(i, omega.cross(&d));
            c.engine.set_prescribed_angular_velocity(i, omega);
        }
        let above: Vec<usize> = (0..c.roles.len())
            .filter(|&i| c.roles[i] != crackle::compression::Role::Bottom)
            .collect();
        let momentum = |c: &crackle::compression::Compression| -> Vector3<f64> {
            let b = c.engine.bodies();
            above
                .iter()
                .map(|&i| {
                    b.mass[i] * (b.motion.pos[i] - centre).cross(&c.engine.velocity(i))
                        + b.inertia[i] * b.motion.w0[i]
                })
                .sum()
        };
        let l0 = momentum(&c);
        let q0: Vec<_> = top.iter().map(|&i| c.engine.motion().q[i]).collect();
        let p0: Vec<_> = top.iter().map(|&i| c.engine.motion().pos[i]).collect();
        // The moment the bottom layer exerts on the rest, about `C`.
        let bottom_moment = |c: &crackle::compression::Compression| -> Vector3<f64> {
            let (f, m, pos) = (
                c.engine.forces(),
                c.engine.moments(),
                &c.engine.motion().pos,
            );
            -c.bottom
                .iter()
                .map(|&i| {
                    let i = i as usize;
                    (pos[i] - centre).cross(&f[i]) + m[i]
                })
                .sum::<Vector3<f64>>()
        };
        let mut impulse = Vector3::zeros();
        let mut imbalance: f64 = 0.0;
        let mut before = bottom_moment(&c);
        for step in 1..=3000 {
            c.step();
            // The trapezoidal rule over the step: the books then agree to second order in
            // the step, not to one step's impulse.
            let after = bottom_moment(&c);
            impulse += 0.5 * (before + after) * c.engine.dt();
            before = after;
            if step % 100 == 0 {
                imbalance = imbalance.max((momentum(&c) - l0 - impulse).norm() / l0.norm());
            }
        }
        let turned = c.engine.motion().w0[top[0]].x / omega.x;
        let (pos, q) = (&c.engine.motion().pos, &c.engine.motion().q);
        let mut stretch: f64 = 0.0;
        for k in 1..top.len() {
            let before = (p0[k] - p0[0]).norm();
            let after = (pos[top[k]] - pos[top[0]]).norm();
            stretch = stretch.max((after - before).abs() / before);
        }
        let rotation = |k: usize| q[top[k]] * q0[k].inverse();
        let spread = (1..top.len())
            .map(|k| rotation(k).angle_to(&rotation(0)))
            .fold(0.0, f64::max);
        (imbalance, turned, stretch, spread / rotation(0).angle())
    }
    let (imbalance, turned, stretch, spread) = run(true);
    assert!(
        turned < 0.95,
        "the sample holds the layer back: it keeps {turned} of its spin"
    );
    // The books agree and do not drift (measured 2026-12-24 with the trapezoidal impulse: at
    // most 8.7e-3 of the kick over 3 000 steps and over 6 000 with the paper's beam, 4.6e-3
    // with the Euler–Bernoulli element; with one moment a step, as before, 5.5e-2 and 3.4e-2,
    // a step's impulse; clamped, 353 after 3 000 and 1 414 after 6 000).
    assert!(
        imbalance < 2e-2,
        "turning layer: angular momentum off its balance by up to {imbalance} of the kick"
    );
    assert!(
        stretch < 1e-9,
        "the layer's grains moved apart by {stretch}"
    );
    assert!(spread < 1e-9, "the layer's grains turned apart by {spread}");
    let (clamped, _, _, _) = run(false);
    assert!(
        clamped > 0.05,
        "a clamped layer keeps its motion whatever the sample does: imbalance {clamped}"
    );
}

/// `compression.frictionless_platens`: nothing outside the sample pushes it sideways, so with
/// no damping anywhere the horizontal momentum of all its grains, both layers' included, stays
/// what a kick of the top layer gave it (to within a step's impulse, as for the sliding layer
/// above); with the layers clamped, the bottom layer's reaction takes it away.
#[test]
fn frictionless_platens_conserve_the_lateral_momentum() {
    fn kept(frictionless: bool) -> f64 {
        let mut c = kicked_sideways(|config| {
            config.compression.frictionless_platens = frictionless;
        });
        let momentum = |c: &crackle::compression::Compression| -> f64 {
            (0..c.roles.len())
                .map(|i| c.engine.bodies().mass[i] * c.engine.velocity(i).x)
                .sum()
        };
        let p0 = momentum(&c);
        for _ in 0..3000 {
            c.step();
        }
        (momentum(&c) - p0) / p0
    }
    let frictionless = kept(true);
    assert!(
        frictionless.abs() < 1e-2,
        "frictionless platens: the momentum changed by {frictionless} of the kick"
    );
    let clamped = kept(false);
    assert!(
        clamped.abs() > 0.05,
        "clamped layers take momentum out of the sample: changed by {clamped}"
    );
}

/// `compression.platen_grains_turn`: a frictionless platen's force on a sphere passes through
/// its centre, so with the layer grains free to turn nothing outside the sample exerts a
/// moment about the load axis (the platens' forces are vertical, their moments about the
/// axis zero). The sample's angular momentum about the axis, `Σ m (r × v)_z + I ω_z` over all
/// its grains, then stays what a twist of the top layer gave it (to within a step's impulse,
/// as the momentum above); with the layer grains' orientations held, the beams' moments on
/// them are taken up by the platens and the angular momentum leaks away.
#[test]
fn turning_platen_grains_conserve_the_spin_about_the_axis() {
    fn kept(turn: bool) -> f64 {
        let mut c = kicked_sideways(|config| {
            config.compression.frictionless_platens = true;
            config.compression.platen_grains_turn = turn;
        });
        let axis = nalgebra::Vector3::z();
        for &i in &c.top.clone() {
            let r = c.engine.bodies().motion.pos[i as usize];
            let v = axis.cross(&nalgebra::Vector3::new(r.x, r.y, 0.0)) * 200.0;
            c.engine.set_prescribed_velocity(i as usize, v);
        }
        let spin = |c: &crackle::compression::Compression| -> f64 {
            let b = c.engine.bodies();
            (0..c.roles.len())
                .map(|i| {
                    b.mass[i] * b.motion.pos[i].cross(&c.engine.velocity(i)).z
                        + b.inertia[i] * b.motion.w0[i].z
                })
                .sum()
        };
        let l0 = spin(&c);
        for _ in 0..3000 {
            c.step();
        }
        (spin(&c) - l0) / l0
    }
    let turning = kept(true);
    assert!(
        turning.abs() < 1e-2,
        "turning platen grains: the angular momentum changed by {turning} of the twist"
    );
    let held = kept(false);
    assert!(
        held.abs() > 0.05,
        "held orientations take angular momentum out of the sample: changed by {held}"
    );
}

/// Frictionless platens let the layers spread with the sample. Compressed elastically (to
/// `ε = 0.002`, before the first break), an elastic cylinder between frictionless platens
/// expands sideways uniformly, `u_r = ν ε r` at every height; between rigid clamps its ends
/// cannot expand, and the sample bulges into a barrel. Measured by the radial strain (the
/// least-squares slope of `u_r` on `r`) of three sets of grains: the layers', that of the free
/// grains in the quarters of the height next to the layers ("ends") and at mid-height (the
/// quarter about the middle). Clamped, the layers' is zero. Frictionless, the layers spread,
/// but less than the sample: their grains move down together, so a layer is not compressed
/// itself and expands only as the sample drags it. And the barrel is flatter: the ends'
/// strain is a larger share of the middle's than between clamps.
#[test]
fn frictionless_platens_let_the_layers_spread_with_the_sample() {
    let [layers, ends, middle] = radial_strains(true, 0.0);
    assert!(
        middle > 0.0 && layers > 0.0 && layers < middle,
        "frictionless: the layers' radial strain {layers:e}, the middle's {middle:e}"
    );
    let [clamped, clamped_ends, clamped_middle] = radial_strains(false, 0.0);
    assert!(
        clamped == 0.0 && clamped_middle > 0.0,
        "clamped: the layers' radial strain {clamped:e}, the middle's {clamped_middle:e}"
    );
    // Measured on the tiny sample: 0.90 frictionless, 0.83 clamped (each set about its own
    // centre, its mean sideways shift taken out).
    assert!(
        ends / middle > clamped_ends / clamped_middle,
        "the barrel: the ends expand {} of the middle frictionless, {} clamped",
        ends / middle,
        clamped_ends / clamped_middle
    );
}

/// Platens with Coulomb friction (`compression.platen_friction = μ_p`) hold the layers
/// between the clamp and the shim: the layers spread less than on frictionless platens, the
/// more so the higher `μ_p`; with a friction no force can overcome, only the grains that the
/// sample pulls off their platen (which no friction holds) move, and the layers hardly spread.
#[test]
fn platens_with_friction_hold_the_layers_between_the_clamp_and_the_shim() {
    let [frictionless, _, _] = radial_strains(true, 0.0);
    let [low, _, _] = radial_strains(true, 0.1);
    let [high, _, _] = radial_strains(true, 1.0);
    let [stuck, _, _] = radial_strains(true, 1.0e12);
    // Measured: 1.29e-4 frictionless, 1.8e-5 at μ_p = 0.1, −2.7e-10 at 1 and −5e-15 at 1e12
    // (the layers' grains stuck but for a few that the sample pulls off their platen).
    assert!(
        frictionless > low && low > 0.0 && low > 1e3 * high.abs().max(stuck.abs()),
        "the layers' radial strain: frictionless {frictionless:e}, μ_p = 0.1 {low:e}, 1 \
         {high:e}, 1e12 {stuck:e}"
    );
    assert!(
        stuck.abs() < 1e-3 * frictionless,
        "stuck platens: the layers spread by {stuck:e} (frictionless {frictionless:e})"
    );
}

/// The radial strains of the layers, the ends and the middle of the tiny sample compressed
/// elastically to `ε = 0.002` (`implicit::radial_strain` of each set of grains, the fit the
/// implicit check's lateral expansion uses: the least-squares slope of `u_r` on `r` about the
/// set's centre, its mean sideways shift taken out):
/// clamped, or on platens that let the layer grains slide with friction `mu`.
fn radial_strains(sliding: bool, mu: f64) -> [f64; 3] {
    {
        use crackle::compression::Role;
        let mut config = tiny_config(1);
        config.compression.frictionless_platens = sliding;
        config.compression.platen_friction = mu;
        let mut c = prepare(tiny_packing(), &config).unwrap();
        while c.strain() < 0.002 {
            let broke = c.step();
            assert!(broke.is_empty(), "a beam broke before ε = 0.002");
        }
        let p0 = &c.initial_positions;
        let (z_lo, z_hi) = p0
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.z), b.max(p.z))
            });
        let (mid, eighth) = (0.5 * (z_lo + z_hi), 0.125 * (z_hi - z_lo));
        let u: Vec<_> = c
            .engine
            .motion()
            .pos
            .iter()
            .zip(p0)
            .map(|(p, q)| p - q)
            .collect();
        let slope = |keep: &dyn Fn(usize) -> bool| {
            let members: Vec<usize> = (0..p0.len()).filter(|&i| keep(i)).collect();
            crackle::implicit::radial_strain(p0, &u, &members)
        };
        let free = |i: usize| c.roles[i] == Role::Free;
        [
            slope(&|i| !free(i)),
            slope(&|i| free(i) && (p0[i].z - mid).abs() > 2.0 * eighth),
            slope(&|i| free(i) && (p0[i].z - mid).abs() < eighth),
        ]
    }
}

/// The working memory an ended run frees (`Engine::release_working_memory`) is rebuilt by the
/// next step: a run released at step 1 500 and again at step 9 000, while beams break,
/// goes on bit for bit as the run that never released it.
#[test]
fn released_working_memory_is_rebuilt_bit_for_bit() {
    let config = tiny_config(1);
    let mut a = prepare(tiny_packing(), &config).unwrap();
    let mut b = prepare(tiny_packing(), &config).unwrap();
    for step in 0..11_000 {
        if step == 1500 || step == 9000 {
            b.engine.release_working_memory();
        }
        assert_eq!(a.step(), b.step(), "the breaks of step {step}");
    }
    assert!(a.broken > 0, "beams broke in the released stretch");
    assert_eq!(a.engine.motion().pos, b.engine.motion().pos);
    assert_eq!(a.engine.motion().x1, b.engine.motion().x1);
    assert_eq!(a.engine.forces(), b.engine.forces());
}

/// `compression.rotational_inertia_scaling`: the finest grains' moments of inertia are raised
/// until no beam's rotation outpaces the fastest translation, so the step grows by exactly the
/// ratio of the two limits (`crackle timestep`), no mass and no inertia is lowered, and the
/// elastic response — a static property — is the same: the stress at the same strain before
/// the first break agrees within the start-up wave's wiggle.
#[test]
fn rotational_inertia_scaling_lengthens_the_step_and_keeps_the_elastic_response() {
    use crackle::engine::timestep::channel_limits;
    // The per-beam rule, whose limits the scaling equalises, at the step the engine's own
    // default takes (the tiny sample's every-edge network is at the edge of that rule's
    // stability at the compression's default fraction: docs/performance.md).
    let mut plain = tiny_config(1);
    plain.compression.dt_rule = crackle::engine::DtRule::Beam;
    plain.compression.dt_fraction = crackle::engine::DEFAULT_DT_FRACTION;
    let mut scaled = plain.clone();
    scaled.compression.rotational_inertia_scaling = true;
    let mut a = prepare(tiny_packing(), &plain).unwrap();
    let mut b = prepare(tiny_packing(), &scaled).unwrap();
    let limits = channel_limits(a.engine.bodies(), a.engine.net());
    let omega = |name: &str| limits.iter().find(|l| l.channel == name).unwrap().omega_max;
    let translation = omega("axial").max(omega("shear"));
    let expected = (omega("rotation") / translation).max(1.0);
    assert!(
        expected > 1.2,
        "rotation limits the tiny sample's step ({expected})"
    );
    let ratio = b.engine.dt() / a.engine.dt();
    assert!(
        (ratio - expected).abs() < 1e-9 * expected,
        "step grew by {ratio}, the limits say {expected}"
    );
    assert_eq!(a.engine.bodies().mass, b.engine.bodies().mass);
    let (ia, ib) = (&a.engine.bodies().inertia, &b.engine.bodies().inertia);
    assert!(ia.iter().zip(ib).all(|(x, y)| y >= x), "no inertia lowered");
    assert!(ia.iter().zip(ib).any(|(x, y)| y > x), "some inertia raised");
    // The same strain per step: both reach ε = 0.002 (before the first break) on the same step.
    let stress_at = |c: &mut crackle::compression::Compression| {
        while c.strain() < 0.002 {
            let broke = c.step();
            assert!(broke.is_empty(), "a beam broke before ε = 0.002");
        }
        c.stress()
    };
    let (sa, sb) = (stress_at(&mut a), stress_at(&mut b));
    assert!(
        (sa - sb).abs() < 0.02 * sa,
        "elastic stress {sa} Pa without, {sb} Pa with the scaling"
    );
}
