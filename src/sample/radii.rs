//! Truncated log-normal grain radii (paper Eq. 3, model.md §1).
//!
//! The paper's `p(R) ∝ exp(-(ln R - ln R̄)²/(2σ_R²))` on `R_min ≤ R ≤ R_max` is read as a
//! density **in R**. Completing the square shows that this is exactly a log-normal density in
//! the usual sense (`ln R` normal) with location `ln R̄ + σ_R²` and width `σ_R`:
//! `exp(-(y-μ)²/2σ²) = R · (1/R) exp(-(y-μ)²/2σ²) ∝ (1/R) exp(-(y-μ-σ²)²/2σ²)`, `y = ln R`.
//! So radii are drawn from `rand_distr::LogNormal(ln R̄ + σ², σ)` and rejected outside the
//! bounds, and the analytic density and CDF follow from the normal distribution.

use rand::Rng;
use rand_distr::{Distribution, LogNormal};

/// The truncated log-normal radius distribution, in units of `R_min`.
#[derive(Debug, Clone)]
pub struct RadiusDistribution {
    r_min: f64,
    r_max: f64,
    /// Location of `ln R` of the equivalent log-normal: `ln R̄ + σ²`.
    mu: f64,
    sigma: f64,
    /// `Φ(a)` and `Φ(b) - Φ(a)` for the truncation bounds.
    cdf_lo: f64,
    cdf_span: f64,
    sampler: LogNormal<f64>,
}

impl RadiusDistribution {
    /// `r_min ≤ R ≤ r_max`, `R̄ = r_bar`, width `sigma` (all validated by the config).
    pub fn new(r_min: f64, r_max: f64, r_bar: f64, sigma: f64) -> Self {
        let mu = r_bar.ln() + sigma * sigma;
        let cdf_lo = normal_cdf((r_min.ln() - mu) / sigma);
        let cdf_hi = normal_cdf((r_max.ln() - mu) / sigma);
        RadiusDistribution {
            r_min,
            r_max,
            mu,
            sigma,
            cdf_lo,
            cdf_span: cdf_hi - cdf_lo,
            sampler: LogNormal::new(mu, sigma).expect("σ > 0 checked by the config"),
        }
    }

    /// Draws one radius.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        loop {
            let r = self.sampler.sample(rng);
            if r >= self.r_min && r <= self.r_max {
                return r;
            }
        }
    }

    /// The normalised density `p(R)` on the bounded support.
    pub fn pdf(&self, r: f64) -> f64 {
        if r < self.r_min || r > self.r_max {
            return 0.0;
        }
        let z = (r.ln() - self.mu) / self.sigma;
        (-0.5 * z * z).exp()
            / (r * self.sigma * (2.0 * std::f64::consts::PI).sqrt())
            / self.cdf_span
    }

    /// The cumulative distribution `P(R' ≤ r)`.
    pub fn cdf(&self, r: f64) -> f64 {
        if r <= self.r_min {
            return 0.0;
        }
        if r >= self.r_max {
            return 1.0;
        }
        ((normal_cdf((r.ln() - self.mu) / self.sigma) - self.cdf_lo) / self.cdf_span)
            .clamp(0.0, 1.0)
    }

    /// The moment `⟨R^k⟩`, by the closed form of the truncated log-normal.
    pub fn moment(&self, k: f64) -> f64 {
        // ∫ R^k LN(μ,σ) over [a,b] = e^{kμ + k²σ²/2} [Φ(β - kσ) - Φ(α - kσ)].
        let s = self.sigma;
        let a = (self.r_min.ln() - self.mu) / s;
        let b = (self.r_max.ln() - self.mu) / s;
        (k * self.mu + 0.5 * k * k * s * s).exp() * (normal_cdf(b - k * s) - normal_cdf(a - k * s))
            / self.cdf_span
    }

    /// Smallest and largest radius.
    pub fn bounds(&self) -> (f64, f64) {
        (self.r_min, self.r_max)
    }
}

/// The standard normal CDF.
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * erfc(-x / std::f64::consts::SQRT_2)
}

/// Complementary error function, from the Chebyshev-fitted form of Numerical Recipes
/// (`erfcc`, fractional error < 1.2e-7 everywhere) — ample for the statistics it serves.
pub fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let poly = -z * z - 1.265_512_23
        + t * (1.000_023_68
            + t * (0.374_091_96
                + t * (0.096_784_18
                    + t * (-0.186_288_06
                        + t * (0.278_868_07
                            + t * (-1.135_203_98
                                + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77))))))));
    let r = t * poly.exp();
    if x >= 0.0 { r } else { 2.0 - r }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn erfc_known_values() {
        assert!((erfc(0.0) - 1.0).abs() < 1e-7);
        assert!((erfc(1.0) - 0.157_299_207_050_285_1).abs() < 2e-8);
        assert!((erfc(-0.5) - 1.520_499_877_813_046_5).abs() < 2e-7);
        assert!((normal_cdf(1.959_963_985) - 0.975).abs() < 1e-7);
    }

    #[test]
    fn density_integrates_to_one_and_matches_moments() {
        let d = RadiusDistribution::new(1.0, 20.0, 5.0, 0.7);
        let n = 200_000;
        let h = 19.0 / n as f64;
        let (mut total, mut m1) = (0.0, 0.0);
        for i in 0..n {
            let r = 1.0 + (i as f64 + 0.5) * h;
            total += d.pdf(r) * h;
            m1 += r * d.pdf(r) * h;
        }
        assert!((total - 1.0).abs() < 1e-6, "∫p = {total}");
        assert!((m1 - d.moment(1.0)).abs() < 1e-5 * m1);
        // The density read in R (no 1/R factor) peaks at R̄ = 5.
        assert!(d.pdf(5.0) > d.pdf(4.9) && d.pdf(5.0) > d.pdf(5.1));
    }

    #[test]
    fn samples_stay_in_bounds() {
        let d = RadiusDistribution::new(1.0, 20.0, 5.0, 0.7);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        for _ in 0..10_000 {
            let r = d.sample(&mut rng);
            assert!((1.0..=20.0).contains(&r));
        }
    }
}
