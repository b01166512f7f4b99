//! The crackling-noise statistics of a burst catalogue (model.md §8) on a synthetic catalogue
//! with known answers: 4 000 sizes from a pure power law with ξ = 2.2 on `1..=10⁵`, energies
//! `E = Δ^{1.15}` times log-normal noise, strains rising uniformly, positions uniform in the
//! paper's cylinder. The all-event ξ, every 200-event window's ξ, ν_E, the moving average and
//! the consecutive-burst distance come out as they must; no cutoff is asked for.

use crackle::analysis::crackling::{BurstRecord, StatsParams, crackling_stats};
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use rand_pcg::Pcg64;

const D0: f64 = 438.57e-5;
const H0: f64 = 1008.71e-5;

fn catalogue(n: usize) -> Vec<BurstRecord> {
    let mut rng = Pcg64::seed_from_u64(11);
    let x_max = 100_000u64;
    let w: Vec<f64> = (1..=x_max).map(|x| (x as f64).powf(-2.2)).collect();
    let total: f64 = w.iter().sum();
    let mut cdf = Vec::new();
    let mut acc = 0.0;
    for v in w {
        acc += v / total;
        cdf.push(acc);
    }
    let noise = Normal::<f64>::new(0.0, 0.3).unwrap();
    (0..n)
        .map(|i| {
            let u: f64 = rng.random();
            let size = cdf.partition_point(|&f| f < u).min(cdf.len() - 1) + 1;
            let position = loop {
                let (x, y): (f64, f64) = (rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5);
                if x * x + y * y <= 0.25 {
                    break [x * D0, y * D0, rng.random::<f64>() * H0];
                }
            };
            BurstRecord {
                size,
                strain: 1e-3 + 1e-2 * i as f64 / n as f64,
                energy_j: 1e-9 * (size as f64).powf(1.15) * noise.sample(&mut rng).exp(),
                duration_s: 1e-9 * size as f64,
                waiting_time_s: if i + 1 < n { 1e-8 } else { f64::NAN },
                position,
            }
        })
        .collect()
}

/// The statistics' parameters of both tests: the paper's windows and strain bins.
fn params() -> StatsParams {
    StatsParams {
        window: 200,
        strain_bin: 0.0005,
        moving_average: 50,
        beams: 100_000,
        diameter_m: D0,
        powder_grains: 4,
    }
}

#[test]
fn a_known_catalogue_gives_its_exponents() {
    let bursts = catalogue(4000);
    let params = params();
    let s = crackling_stats(&bursts, &[], &params);
    let pure = s.all_pure.unwrap();
    assert!(
        (pure.exponent - 2.2).abs() <= 2.0 * pure.exponent_se,
        "ξ = {} ± {}",
        pure.exponent,
        pure.exponent_se
    );
    assert!(
        s.lr_p_value > 0.01,
        "a cutoff was asked for: p = {}",
        s.lr_p_value
    );
    let summary = s.summary();
    assert!(
        (summary.xi_all - 2.2).abs() <= 3.0 * summary.xi_all_se,
        "{} ± {}",
        summary.xi_all,
        summary.xi_all_se
    );
    assert_eq!(s.window_cutoff, "pure_power_law");
    assert_eq!(s.windows.len(), 20);
    let inside = s
        .windows
        .iter()
        .filter(|w| (w.xi - 2.2).abs() <= 2.0 * w.xi_se)
        .count();
    assert!(inside >= 17, "{inside} of 20 windows within two errors");
    // 20 strain bins of 0.0005 over the strains 0.001–0.011.
    assert_eq!(s.strain_bins.len(), 20);
    assert_eq!(s.strain_bins.iter().map(|w| w.events).sum::<usize>(), 4000);
    assert!(
        (s.nu_energy - 1.15).abs() < 0.05,
        "ν_E = {} ± {}",
        s.nu_energy,
        s.nu_energy_se
    );
    assert!(
        (s.nu_duration - 1.0).abs() < 1e-6,
        "ν_T = {}",
        s.nu_duration
    );
    let first50 = bursts[..50].iter().map(|b| b.size as f64).sum::<f64>() / 50.0;
    assert!(s.moving_average_size[48].is_nan());
    assert!((s.moving_average_size[49] - first50).abs() < 1e-9);
    // Independent uniform points in the cylinder: ⟨|Δr|²⟩ = 2 Var per axis summed,
    // = 2 (D0²/16 + D0²/16 + H0²/12).
    let expect = (2.0 * (D0 * D0 / 8.0 + H0 * H0 / 12.0)).sqrt() / D0;
    for w in &s.windows {
        assert!(
            (w.mean_distance_d0 / expect - 1.0).abs() < 0.15,
            "{}",
            w.mean_distance_d0
        );
        assert!((w.mean_waiting_time_s - 1e-8).abs() < 1e-20);
    }
}

/// A burst's energy is the sum of its beams' energies. Beam energies of wide spread (log-normal,
/// σ = 1 in `ln e`, about the spread of one-beam bursts in a `paper` run), summed over each
/// burst's Δ beams, give an average energy of exactly `Δ⟨e⟩`: ν_E = 1. The mean of `ln E`
/// reads 1.18–1.19 on catalogues drawn like this one (its spread narrows as Δ grows); the
/// paper's average energy must read 1.
#[test]
fn energies_summed_over_the_beams_of_a_burst_give_nu_one() {
    let mut rng = Pcg64::seed_from_u64(5);
    let beam = Normal::<f64>::new(0.0, 1.0).unwrap();
    let bursts: Vec<BurstRecord> = catalogue(4000)
        .into_iter()
        .map(|b| BurstRecord {
            energy_j: 1e-9
                * (0..b.size)
                    .map(|_| beam.sample(&mut rng).exp())
                    .sum::<f64>(),
            ..b
        })
        .collect();
    let params = params();
    let s = crackling_stats(&bursts, &[], &params);
    assert!(
        (s.nu_energy - 1.0).abs() < 0.05,
        "ν_E = {} ± {}",
        s.nu_energy,
        s.nu_energy_se
    );
}
