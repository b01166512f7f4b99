//! The grain radii follow the paper's truncated log-normal read as a density in R
//! (model.md §1): `p(R) ∝ exp(-(ln R − ln R̄)²/(2σ²))` on `[R_min, R_max]`.
//!
//! Known answers: the Kolmogorov–Smirnov distance of n draws to the analytic CDF stays below
//! the 1 % critical value `1.628/√n`; the sample mean lies within 4 standard errors of the
//! closed-form `⟨R⟩`; and reading the formula as a density in `ln R` instead (which has
//! `⟨R⟩ < 6.3 R_min`) is rejected by the same test.

use crackle::sample::radii::RadiusDistribution;
use rand::SeedableRng;

fn ks(sorted: &[f64], cdf: impl Fn(f64) -> f64) -> f64 {
    let n = sorted.len() as f64;
    sorted.iter().enumerate().fold(0.0f64, |d, (i, &r)| {
        let f = cdf(r);
        d.max((f - i as f64 / n).abs())
            .max(((i + 1) as f64 / n - f).abs())
    })
}

#[test]
fn drawn_radii_pass_ks_against_the_analytic_density() {
    let dist = RadiusDistribution::new(1.0, 20.0, 5.0, 0.7);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
    let n = 20_000;
    let mut r: Vec<f64> = (0..n).map(|_| dist.sample(&mut rng)).collect();
    r.sort_by(f64::total_cmp);
    let d = ks(&r, |x| dist.cdf(x));
    assert!(d < 1.628 / (n as f64).sqrt(), "KS distance {d}");

    let mean = r.iter().sum::<f64>() / n as f64;
    let var = r.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let expected = dist.moment(1.0);
    assert!(
        (mean - expected).abs() < 4.0 * (var / n as f64).sqrt(),
        "<R> {mean} vs {expected}"
    );
    // The paper's ⟨R⟩ ≈ 8.9 R_min is only reachable with the density-in-R reading.
    assert!(expected > 8.0 && expected < 9.0, "<R> = {expected}");
}

#[test]
fn the_density_in_ln_r_reading_is_distinguishable() {
    // Draws of ln R ~ N(ln 5, 0.7²) truncated: the other reading of the paper's formula.
    let dist = RadiusDistribution::new(1.0, 20.0, 5.0, 0.7);
    let other = rand_distr::LogNormal::new(5f64.ln(), 0.7).unwrap();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(12);
    let mut r = Vec::new();
    while r.len() < 5_000 {
        let x: f64 = rand_distr::Distribution::sample(&other, &mut rng);
        if (1.0..=20.0).contains(&x) {
            r.push(x);
        }
    }
    r.sort_by(f64::total_cmp);
    let d = ks(&r, |x| dist.cdf(x));
    assert!(
        d > 1.628 / (r.len() as f64).sqrt(),
        "KS distance {d} should reject"
    );
}
