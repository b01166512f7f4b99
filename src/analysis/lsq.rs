//! Weighted least-squares straight-line fits with faer's QR, with the standard errors of the
//! coefficients from the residual variance.

use faer::Mat;
use faer::prelude::*;
use serde::Serialize;

/// `y ≈ intercept + slope · x`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LineFit {
    /// Slope.
    pub slope: f64,
    /// Intercept.
    pub intercept: f64,
    /// Standard error of the slope (NaN with fewer than three points).
    pub slope_se: f64,
    /// Points used.
    pub points: usize,
}

/// Fits a line through `(x_i, y_i)` with weights `w_i` (`None`: all 1). Returns `None` with
/// fewer than two points or when all `x` are equal.
pub fn fit_line(x: &[f64], y: &[f64], w: Option<&[f64]>) -> Option<LineFit> {
    let n = x.len();
    assert_eq!(n, y.len(), "x and y differ in length");
    if n < 2 {
        return None;
    }
    let weight = |i: usize| w.map_or(1.0, |w| w[i]).max(0.0).sqrt();
    let a = Mat::<f64>::from_fn(n, 2, |i, j| weight(i) * if j == 0 { 1.0 } else { x[i] });
    let b = Mat::<f64>::from_fn(n, 1, |i, _| weight(i) * y[i]);
    let x_mean = x.iter().sum::<f64>() / n as f64;
    let sxx: f64 = (0..n)
        .map(|i| weight(i).powi(2) * (x[i] - x_mean).powi(2))
        .sum();
    if sxx <= 0.0 {
        return None;
    }
    let coef = a.qr().solve_lstsq(&b);
    let (intercept, slope) = (coef[(0, 0)], coef[(1, 0)]);
    let slope_se = if n > 2 {
        let rss: f64 = (0..n)
            .map(|i| (weight(i) * (y[i] - intercept - slope * x[i])).powi(2))
            .sum();
        // Var(slope) = s² / Σ w (x − x̄_w)², x̄_w the weighted mean.
        let sw: f64 = (0..n).map(|i| weight(i).powi(2)).sum();
        let xw = (0..n).map(|i| weight(i).powi(2) * x[i]).sum::<f64>() / sw;
        let sxx_w: f64 = (0..n)
            .map(|i| weight(i).powi(2) * (x[i] - xw).powi(2))
            .sum();
        (rss / (n - 2) as f64 / sxx_w).sqrt()
    } else {
        f64::NAN
    };
    Some(LineFit {
        slope,
        intercept,
        slope_se,
        points: n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_line_is_recovered() {
        let x: Vec<f64> = (0..10).map(|i| i as f64).collect();
        let y: Vec<f64> = x.iter().map(|x| 3.0 - 0.5 * x).collect();
        let f = fit_line(&x, &y, None).unwrap();
        assert!((f.slope + 0.5).abs() < 1e-12 && (f.intercept - 3.0).abs() < 1e-12);
        assert!(f.slope_se < 1e-10);
    }

    /// With residuals ±1 alternating on x = 0..n, the slope error matches the textbook
    /// `s / √Sxx`.
    #[test]
    fn slope_error_matches_textbook() {
        let n = 20;
        let x: Vec<f64> = (0..n).map(|i| i as f64).collect();
        let y: Vec<f64> = (0..n)
            .map(|i| 2.0 * i as f64 + if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let f = fit_line(&x, &y, None).unwrap();
        let xm = x.iter().sum::<f64>() / n as f64;
        let sxx: f64 = x.iter().map(|x| (x - xm).powi(2)).sum();
        let rss: f64 = (0..n)
            .map(|i| (y[i] - f.intercept - f.slope * x[i]).powi(2))
            .sum();
        let se = (rss / (n - 2) as f64 / sxx).sqrt();
        assert!((f.slope_se - se).abs() < 1e-12 * se.max(1.0));
    }
}
