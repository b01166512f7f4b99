//! Packing statistics of the paper's Fig. 2: the radius density against the analytic one,
//! `⟨R⟩(z)`, the contact-number histogram `p(n_c)` with its exponential tail, and `⟨n_c⟩(z)`.
//!
//! Two grains are in contact when the gap between their surfaces is below
//! `sample.contact_gap_tol` times the smaller radius (overlap removal leaves hairline gaps
//! where gravity pressed grains together). The contact count runs in parallel over grains,
//! each grain counting its own, so the result does not depend on the number of threads.

use nalgebra::Vector3;
use rayon::prelude::*;
use serde::Serialize;

use super::Packing;
use super::grid::Grid;
use super::radii::RadiusDistribution;
use crate::analysis::lsq::fit_line;
use crate::config::Config;

/// Height bins of the profiles `⟨R⟩(z)` and `⟨n_c⟩(z)`.
pub const HEIGHT_BINS: usize = 20;
/// Bins of the radius histogram.
pub const RADIUS_BINS: usize = 38;

/// The packing statistics written to `packing.json`. Lengths in units of `R_min`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PackingStats {
    /// Number of grains.
    pub particles: usize,
    /// `⟨R⟩ / R_min` over the sample.
    pub mean_radius_rmin: f64,
    /// `⟨R⟩ / R_min` of the radius distribution itself (analytic).
    pub mean_radius_analytic_rmin: f64,
    /// Mean contact number over all grains.
    pub mean_contacts: f64,
    /// Mean contact number of the grains farther than `2 R_max` from the side wall, the
    /// bottom and the top.
    pub mean_contacts_bulk: f64,
    /// Grain volume over cylinder volume.
    pub packing_fraction: f64,
    /// Volume of the grains whose centres lie in the inner cylinder (`2 R_max` from every
    /// boundary) over that cylinder's volume.
    pub packing_fraction_bulk: f64,
    /// Kolmogorov–Smirnov distance between the sample's radii and the analytic CDF.
    pub radius_ks_distance: f64,
    /// The 5 % critical KS distance for this many grains, `1.358/√n`.
    pub radius_ks_critical_5pct: f64,
    /// Fraction of grains with no contact.
    pub rattler_fraction: f64,
    /// The radius histogram against the analytic density.
    pub radius_histogram: RadiusHistogram,
    /// `⟨R⟩(z)`.
    pub radius_vs_height: HeightProfile,
    /// `p(n_c)`.
    pub contact_histogram: ContactHistogram,
    /// `⟨n_c⟩(z)`.
    pub contacts_vs_height: HeightProfile,
}

/// Measured and analytic radius densities on equal bins of `R`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RadiusHistogram {
    /// Lower bin edges, `R_min`.
    pub r_lo_rmin: Vec<f64>,
    /// Upper bin edges, `R_min`.
    pub r_hi_rmin: Vec<f64>,
    /// Measured density, per `R_min` (counts / (n · bin width)).
    pub density: Vec<f64>,
    /// Analytic density averaged over the bin, per `R_min`.
    pub density_analytic: Vec<f64>,
}

/// A quantity averaged in equal slices of height.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HeightProfile {
    /// Slice centres, `R_min`.
    pub z_rmin: Vec<f64>,
    /// The mean in each slice (NaN → null where a slice is empty).
    pub mean: Vec<Option<f64>>,
    /// Grains in each slice.
    pub grains: Vec<usize>,
}

/// `p(n_c)` and the exponential fitted to its tail `n_c ≥ 3`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContactHistogram {
    /// Contact numbers 0, 1, 2, …
    pub contacts: Vec<u32>,
    /// Fraction of grains with that many contacts.
    pub probability: Vec<f64>,
    /// `p(n_c) ≈ A exp(−n_c / n0)` for `n_c ≥ 3`, fitted by least squares on `ln p`
    /// weighted by the counts: `n0`.
    pub tail_decay: Option<f64>,
    /// Standard error of `1/n0`.
    pub tail_rate_se: Option<f64>,
}

/// A grid over the grains in units of `R_min` (shared by the statistics and the checks).
pub(crate) fn grid_of(pos: &[Vector3<f64>], half: f64, height: f64, cell: f64) -> Grid {
    let mut grid = Grid::new(half, height, cell);
    for (i, p) in pos.iter().enumerate() {
        grid.insert(i as u32, [p.x, p.y, p.z]);
    }
    grid
}

/// Contact number of each grain (see the module docs for the gap tolerance).
pub fn contact_numbers(packing: &Packing, gap_tol: f64) -> Vec<u32> {
    let s = 1.0 / packing.r_min_m;
    let pos: Vec<Vector3<f64>> = packing.positions.iter().map(|p| p * s).collect();
    let rad: Vec<f64> = packing.radii.iter().map(|r| r * s).collect();
    let r_max = rad.iter().cloned().fold(0.0, f64::max);
    let half = 0.5 * packing.diameter_m * s;
    let grid = grid_of(&pos, half, packing.height_m * s, 2.0 * r_max + 1.0);
    (0..pos.len())
        .into_par_iter()
        .map(|i| {
            let mut n = 0;
            grid.for_each_near([pos[i].x, pos[i].y, pos[i].z], |j| {
                let j = j as usize;
                if j != i {
                    let gap = (pos[i] - pos[j]).norm() - rad[i] - rad[j];
                    if gap < gap_tol * rad[i].min(rad[j]) {
                        n += 1;
                    }
                }
            });
            n
        })
        .collect()
}

/// Computes the packing statistics of `packing`, made with `config`.
pub fn packing_stats(packing: &Packing, config: &Config) -> PackingStats {
    let s = 1.0 / packing.r_min_m;
    let n = packing.len();
    let rad: Vec<f64> = packing.radii.iter().map(|r| r * s).collect();
    let z: Vec<f64> = packing.positions.iter().map(|p| p.z * s).collect();
    let height = packing.height_m * s;
    let half = 0.5 * packing.diameter_m * s;
    let sc = &config.sample;
    let dist = RadiusDistribution::new(1.0, sc.radius_ratio, sc.mean_radius_rmin, sc.sigma_r);
    let r_max = sc.radius_ratio;
    let contacts = contact_numbers(packing, sc.contact_gap_tol);

    let mean = |v: &mut dyn Iterator<Item = f64>| {
        let (sum, count) = v.fold((0.0, 0usize), |(s, c), x| (s + x, c + 1));
        if count > 0 {
            sum / count as f64
        } else {
            f64::NAN
        }
    };
    let mean_radius = mean(&mut rad.iter().cloned());
    let mean_contacts = mean(&mut contacts.iter().map(|&c| c as f64));
    let margin = 2.0 * r_max;
    let in_bulk = |i: usize| {
        let p = packing.positions[i] * s;
        (p.x * p.x + p.y * p.y).sqrt() < half - margin && p.z > margin && p.z < height - margin
    };
    let mean_contacts_bulk = mean(&mut (0..n).filter(|&i| in_bulk(i)).map(|i| contacts[i] as f64));

    let volume = |r: f64| 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    let cyl = std::f64::consts::PI * half * half * height;
    let packing_fraction = rad.iter().map(|&r| volume(r)).sum::<f64>() / cyl;
    let inner = std::f64::consts::PI * (half - margin).powi(2) * (height - 2.0 * margin);
    let packing_fraction_bulk = if inner > 0.0 {
        (0..n)
            .filter(|&i| in_bulk(i))
            .map(|i| volume(rad[i]))
            .sum::<f64>()
            / inner
    } else {
        f64::NAN
    };

    // Kolmogorov–Smirnov distance of the radii to the analytic CDF.
    let mut sorted = rad.clone();
    sorted.sort_by(f64::total_cmp);
    let mut ks: f64 = 0.0;
    for (i, &r) in sorted.iter().enumerate() {
        let f = dist.cdf(r);
        ks = ks
            .max((f - i as f64 / n as f64).abs())
            .max(((i + 1) as f64 / n as f64 - f).abs());
    }

    let width = (r_max - 1.0) / RADIUS_BINS as f64;
    let mut counts = vec![0usize; RADIUS_BINS];
    for &r in &rad {
        counts[(((r - 1.0) / width) as usize).min(RADIUS_BINS - 1)] += 1;
    }
    let r_lo: Vec<f64> = (0..RADIUS_BINS).map(|b| 1.0 + b as f64 * width).collect();
    let r_hi: Vec<f64> = (0..RADIUS_BINS)
        .map(|b| 1.0 + (b + 1) as f64 * width)
        .collect();
    let radius_histogram = RadiusHistogram {
        density: counts
            .iter()
            .map(|&c| c as f64 / (n.max(1) as f64 * width))
            .collect(),
        density_analytic: (0..RADIUS_BINS)
            .map(|b| (dist.cdf(r_hi[b]) - dist.cdf(r_lo[b])) / width)
            .collect(),
        r_lo_rmin: r_lo,
        r_hi_rmin: r_hi,
    };

    let profile = |values: &dyn Fn(usize) -> f64| {
        let dz = height / HEIGHT_BINS as f64;
        let mut sum = [0.0; HEIGHT_BINS];
        let mut grains = vec![0usize; HEIGHT_BINS];
        for (i, zi) in z.iter().enumerate() {
            let b = ((zi / dz) as usize).min(HEIGHT_BINS - 1);
            sum[b] += values(i);
            grains[b] += 1;
        }
        HeightProfile {
            z_rmin: (0..HEIGHT_BINS).map(|b| (b as f64 + 0.5) * dz).collect(),
            mean: (0..HEIGHT_BINS)
                .map(|b| (grains[b] > 0).then(|| sum[b] / grains[b] as f64))
                .collect(),
            grains,
        }
    };
    let radius_vs_height = profile(&|i| rad[i]);
    let contacts_vs_height = profile(&|i| contacts[i] as f64);

    let max_c = contacts.iter().cloned().max().unwrap_or(0) as usize;
    let mut hist = vec![0usize; max_c + 1];
    for &c in &contacts {
        hist[c as usize] += 1;
    }
    let (mut xs, mut ys, mut ws) = (Vec::new(), Vec::new(), Vec::new());
    for (c, &h) in hist.iter().enumerate().skip(3) {
        if h > 0 {
            xs.push(c as f64);
            ys.push((h as f64 / n as f64).ln());
            ws.push(h as f64);
        }
    }
    let tail = fit_line(&xs, &ys, Some(&ws)).filter(|f| f.points >= 3 && f.slope < 0.0);
    let contact_histogram = ContactHistogram {
        contacts: (0..=max_c as u32).collect(),
        probability: hist.iter().map(|&h| h as f64 / n.max(1) as f64).collect(),
        tail_decay: tail.map(|f| -1.0 / f.slope),
        tail_rate_se: tail.map(|f| f.slope_se),
    };

    PackingStats {
        particles: n,
        mean_radius_rmin: mean_radius,
        mean_radius_analytic_rmin: dist.moment(1.0),
        mean_contacts,
        mean_contacts_bulk,
        packing_fraction,
        packing_fraction_bulk,
        radius_ks_distance: ks,
        radius_ks_critical_5pct: 1.358 / (n.max(1) as f64).sqrt(),
        rattler_fraction: hist.first().map_or(0.0, |&h| h as f64 / n.max(1) as f64),
        radius_histogram,
        radius_vs_height,
        contact_histogram,
        contacts_vs_height,
    }
}
