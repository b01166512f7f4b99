//! Spatial statistics of the bursts (paper §VI, model.md §8): the correlation integral
//! `C(r) = N(<r) / (n(n−1)/2)` of a set of burst positions (all pairs, self-pairs excluded)
//! and the correlation dimension `D2`, the least-squares slope (faer) of `log C` against
//! `log r` over the scaling range.
//!
//! The scaling range runs from the smallest `r` with at least `min_pairs` pairs closer than it
//! to `high_fraction · s_mid`, `s_mid` the middle one of the three principal standard
//! deviations of the points (for a cylinder `D0/4`, for a disc across it the same): beyond
//! that the finite extent bends `C(r)` down. With the default 0.2 a uniform catalogue in the
//! paper's cylinder gives `D2 = 3.0` and one on a plane `2.0` (tests/suite/correlation_dimension.rs).
//! `n` points cannot resolve a dimension above ≈ `2 log10 n`.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use serde::Serialize;

use super::lsq::fit_line;

/// The correlation dimension of a point set.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CorrelationDimension {
    /// `D2`.
    pub d2: f64,
    /// Its standard error (least squares).
    pub d2_se: f64,
    /// Scaling range, m.
    pub r_lo: f64,
    /// See `r_lo`.
    pub r_hi: f64,
    /// Points.
    pub points: usize,
    /// Radii of the range used in the fit.
    pub radii_fitted: usize,
}

/// The sorted pair distances of `points`.
fn pair_distances(points: &[Vector3<f64>]) -> Vec<f64> {
    let mut d = Vec::with_capacity(points.len() * points.len().saturating_sub(1) / 2);
    for i in 0..points.len() {
        for j in i + 1..points.len() {
            d.push((points[i] - points[j]).norm());
        }
    }
    d.sort_by(f64::total_cmp);
    d
}

/// `C(r)` at `radii`.
pub fn correlation_integral(points: &[Vector3<f64>], radii: &[f64]) -> Vec<f64> {
    let d = pair_distances(points);
    let total = d.len().max(1) as f64;
    radii
        .iter()
        .map(|&r| d.partition_point(|&x| x < r) as f64 / total)
        .collect()
}

/// The middle principal standard deviation of the points.
fn middle_spread(points: &[Vector3<f64>]) -> f64 {
    let n = points.len() as f64;
    let c = points.iter().sum::<Vector3<f64>>() / n;
    let cov = points
        .iter()
        .map(|p| (p - c) * (p - c).transpose())
        .sum::<Matrix3<f64>>()
        / n;
    let mut ev: Vec<f64> = SymmetricEigen::new(cov)
        .eigenvalues
        .iter()
        .cloned()
        .collect();
    ev.sort_by(f64::total_cmp);
    ev[1].max(0.0).sqrt()
}

/// `D2` of `points` over the scaling range (see the module docs); `None` with fewer than
/// three radii in the range.
pub fn correlation_dimension(
    points: &[Vector3<f64>],
    min_pairs: usize,
    high_fraction: f64,
) -> Option<CorrelationDimension> {
    if points.len() < 3 {
        return None;
    }
    let d = pair_distances(points);
    let total = d.len() as f64;
    let lo = d.get(min_pairs.max(1) - 1).copied()?;
    let hi = high_fraction * middle_spread(points);
    if !(lo > 0.0 && hi > lo) {
        return None;
    }
    // 8 radii per decade across the range.
    let k = ((hi / lo).log10() * 8.0).ceil().max(2.0) as usize;
    let radii: Vec<f64> = (0..=k)
        .map(|i| lo * (hi / lo).powf(i as f64 / k as f64))
        .collect();
    let (xs, ys): (Vec<f64>, Vec<f64>) = radii
        .iter()
        .map(|&r| (r, d.partition_point(|&x| x < r) as f64 / total))
        .filter(|&(_, c)| c > 0.0)
        .map(|(r, c)| (r.ln(), c.ln()))
        .unzip();
    if xs.len() < 3 {
        return None;
    }
    let f = fit_line(&xs, &ys, None)?;
    Some(CorrelationDimension {
        d2: f.slope,
        d2_se: f.slope_se,
        r_lo: lo,
        r_hi: hi,
        points: points.len(),
        radii_fitted: xs.len(),
    })
}
