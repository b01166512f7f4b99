//! Maximum-likelihood power-law fits (model.md §8, references.md test 9): samples drawn from
//! the discrete model `p(Δ) ∝ Δ^{−ξ} exp(−λ Δ^c)` on `1..=x_max` with known parameters are
//! recovered within two standard errors in at least 90 % of repeats, the reported standard
//! error matches the spread of the repeated estimates within 25 %, the pure-power-law errors
//! agree with the known values for n = 200 (≈ 0.044 / 0.092 / 0.17 / 0.35 for
//! ξ = 1.6 / 2.2 / 3.0 / 4.3), and the likelihood-ratio test does not ask for a cutoff where
//! there is none but finds one where there is.

use crackle::analysis::powerlaw::{Cutoff, Domain, fit, likelihood_ratio};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

const X_MAX: u64 = 10_000;

/// `n` sizes drawn by inverting the model's CDF on `1..=X_MAX`.
fn draw(rng: &mut Pcg64, n: usize, xi: f64, lambda: f64, c: f64) -> Vec<f64> {
    let w: Vec<f64> = (1..=X_MAX)
        .map(|x| (-xi * (x as f64).ln() - lambda * (x as f64).powf(c)).exp())
        .collect();
    let total: f64 = w.iter().sum();
    let mut cdf = Vec::with_capacity(w.len());
    let mut acc = 0.0;
    for v in w {
        acc += v / total;
        cdf.push(acc);
    }
    (0..n)
        .map(|_| {
            let u: f64 = rng.random();
            (cdf.partition_point(|&f| f < u).min(cdf.len() - 1) + 1) as f64
        })
        .collect()
}

struct Summary {
    coverage: f64,
    mean_se: f64,
    spread: f64,
}

fn repeat(xi: f64, lambda: f64, c: f64, n: usize, repeats: usize, cutoff: Cutoff) -> Summary {
    let mut rng = Pcg64::seed_from_u64(1000 + (xi * 10.0) as u64 + n as u64);
    let domain = Domain::Discrete {
        x_min: 1,
        x_max: X_MAX,
    };
    let fits: Vec<_> = (0..repeats)
        .map(|_| fit(&draw(&mut rng, n, xi, lambda, c), domain, cutoff).unwrap())
        .collect();
    let inside = fits
        .iter()
        .filter(|f| (f.exponent - xi).abs() <= 2.0 * f.exponent_se)
        .count();
    let mean = fits.iter().map(|f| f.exponent).sum::<f64>() / repeats as f64;
    let spread = (fits
        .iter()
        .map(|f| (f.exponent - mean).powi(2))
        .sum::<f64>()
        / (repeats - 1) as f64)
        .sqrt();
    Summary {
        coverage: inside as f64 / repeats as f64,
        mean_se: fits.iter().map(|f| f.exponent_se).sum::<f64>() / repeats as f64,
        spread,
    }
}

#[test]
fn pure_power_laws_are_recovered_with_honest_errors() {
    for (xi, known_se) in [(1.6, 0.044), (2.2, 0.092), (3.0, 0.17), (4.3, 0.35)] {
        for n in [200, 20_000] {
            let s = repeat(xi, 0.0, 1.0, n, 100, Cutoff::None);
            assert!(
                s.coverage >= 0.9,
                "ξ = {xi}, n = {n}: coverage {}",
                s.coverage
            );
            assert!(
                (s.mean_se / s.spread - 1.0).abs() <= 0.25,
                "ξ = {xi}, n = {n}: error {} against spread {}",
                s.mean_se,
                s.spread
            );
            if n == 200 {
                assert!(
                    (s.mean_se / known_se - 1.0).abs() < 0.15,
                    "ξ = {xi}: error {} against the known {known_se}",
                    s.mean_se
                );
            }
        }
    }
}

#[test]
fn exponents_under_a_cutoff_are_recovered() {
    // Δ* = 200 with c = 1, and Δ* = 50 with c = 0.5, the cutoff held at its true value (as in
    // the 200-event windows).
    for (lambda, c) in [(1.0 / 200.0, 1.0), ((1.0f64 / 50.0).sqrt(), 0.5)] {
        for xi in [1.6, 2.2, 3.0, 4.3] {
            for n in [200, 20_000] {
                let s = repeat(xi, lambda, c, n, 60, Cutoff::Fixed { lambda, c });
                assert!(
                    s.coverage >= 0.9,
                    "fixed cutoff ξ = {xi} n = {n}: {}",
                    s.coverage
                );
                assert!((s.mean_se / s.spread - 1.0).abs() <= 0.25);
            }
        }
    }
    // All of ξ, λ and c fitted (c profiled), exponential cutoff Δ* = 200, n = 20 000.
    let fitted = Cutoff::Fitted {
        c_min: 0.25,
        c_max: 3.0,
    };
    for xi in [1.6, 2.2] {
        let s = repeat(xi, 1.0 / 200.0, 1.0, 20_000, 60, fitted);
        assert!(
            s.coverage >= 0.9,
            "fitted cutoff ξ = {xi}: coverage {}",
            s.coverage
        );
        assert!(
            (s.mean_se / s.spread - 1.0).abs() <= 0.25,
            "fitted cutoff ξ = {xi}: error {} against spread {}",
            s.mean_se,
            s.spread
        );
    }
}

#[test]
fn the_likelihood_ratio_asks_for_a_cutoff_only_when_there_is_one() {
    let mut rng = Pcg64::seed_from_u64(7);
    let domain = Domain::Discrete {
        x_min: 1,
        x_max: X_MAX,
    };
    let fitted = Cutoff::Fitted {
        c_min: 0.25,
        c_max: 3.0,
    };
    let mut rejected = 0;
    for _ in 0..20 {
        let data = draw(&mut rng, 2000, 2.2, 0.0, 1.0);
        let (pure, cut) = (
            fit(&data, domain, Cutoff::None).unwrap(),
            fit(&data, domain, fitted).unwrap(),
        );
        let (_, p) = likelihood_ratio(&pure, &cut);
        if p < 0.05 {
            rejected += 1;
        }
        assert!(cut.log_likelihood >= pure.log_likelihood - 1e-6);
    }
    assert!(
        rejected <= 3,
        "a pure power law was rejected {rejected} times in 20"
    );
    let data = draw(&mut rng, 2000, 1.6, 1.0 / 100.0, 1.0);
    let (pure, cut) = (
        fit(&data, domain, Cutoff::None).unwrap(),
        fit(&data, domain, fitted).unwrap(),
    );
    let (_, p) = likelihood_ratio(&pure, &cut);
    assert!(p < 1e-6, "a cutoff at 100 was not found: p = {p}");
    assert!(
        (cut.cutoff / 100.0 - 1.0).abs() < 0.5,
        "cutoff {}",
        cut.cutoff
    );
    assert!(cut.ks < pure.ks);
}

/// The fragment-mass fit finds where the power law starts: masses drawn from
/// `p(m) ∝ m^{−2.1}` on `[10⁻³, 1]` (400 of them) plus 200 lighter ones spread evenly in
/// `ln m` over `[10⁻⁵, 10⁻³]` (a range sparser than the power law, as the lightest fragments
/// of a few grains are). From the lightest mass the exponent comes out far below 2.1; with the
/// lower bound chosen by the Kolmogorov–Smirnov distance it is recovered within two standard
/// errors, from a lower bound at or above 10⁻³.
#[test]
fn the_fragment_fit_starts_where_the_power_law_does() {
    use crackle::analysis::crackling::fit_fragment_masses;
    let mut rng = Pcg64::seed_from_u64(2013);
    let tau: f64 = 2.1;
    let (lo, hi) = (1e-3f64, 1.0f64);
    let mut masses: Vec<f64> = (0..400)
        .map(|_| {
            // Inverse CDF of m^{−τ} on [lo, hi].
            let u: f64 = rng.random();
            let a = lo.powf(1.0 - tau);
            let b = hi.powf(1.0 - tau);
            (a + u * (b - a)).powf(1.0 / (1.0 - tau))
        })
        .collect();
    masses.extend((0..200).map(|_| {
        let u: f64 = rng.random();
        (1e-5f64.ln() + u * (lo.ln() - 1e-5f64.ln())).exp()
    }));
    let naive = fit(
        &masses,
        Domain::Continuous {
            x_min: 1e-5,
            x_max: hi,
        },
        Cutoff::None,
    )
    .unwrap();
    assert!(
        naive.exponent < 1.6,
        "from the lightest: {}",
        naive.exponent
    );
    let f = fit_fragment_masses(&masses).unwrap();
    assert!(
        (f.exponent - tau).abs() <= 2.0 * f.exponent_se.max(0.05),
        "τ {} ± {} from m_min {}",
        f.exponent,
        f.exponent_se,
        f.x_min
    );
    assert!(f.x_min >= 0.9e-3, "m_min {}", f.x_min);
}
