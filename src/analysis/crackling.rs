//! The crackling-noise statistics of a run (paper §V–§VI, model.md §8), computed from the
//! burst and fragment tables alone, so that `crackle analyze DIR` gives the same numbers as
//! the end of `crackle run`.
//!
//! - All events: `p(Δ) ∝ Δ^{−ξ} exp(−(Δ/Δ*)^c)` on `1..=beams` with ξ, Δ*, c fitted
//!   ([`super::powerlaw`], `0.5 ≤ c ≤ 3`), the pure power law beside it and the
//!   likelihood-ratio test between them; `b = ξ − 1`. The windows hold the pooled cutoff
//!   only if that test finds it (p < 0.05); otherwise they fit pure power laws.
//! - Windows of `window` consecutive bursts (default 200, non-overlapping, the last partial
//!   window dropped) and equal strain bins (default `Δε = 0.0005`): ξ with the cutoff held at
//!   the pooled fit's `λ` and `c` (200 events cannot pin a cutoff), with its standard error,
//!   `b = ξ − 1`, the mean strain, ⟨Δ⟩, ⟨t_w⟩, `⟨Δr⟩/D0 = √⟨|r_{i+1} − r_i|²⟩ / D0` of
//!   consecutive bursts and `D2` ([`super::spatial`]).
//! - `⟨E⟩ ∝ Δ^{ν_E}` and `⟨T⟩ ∝ Δ^{ν_T}` (the paper's average energy and duration against the
//!   size): least squares (faer) on the logarithms of the arithmetic means of `E` (`T`) in
//!   logarithmic bins of Δ (the bin of single breaks, `T = 0`, is left out of ν_T).
//! - The moving average of Δ over 50 bursts.
//! - Fragment masses: `p(m) ∝ m^{−τ} exp(−(m/m*)^μ)` fitted (continuous) on the intermediate
//!   range — all fragments but the two residues and the powder (fragments of at most
//!   `powder_grains` grains: the paper's powder is "a single particle or a few particles up to
//!   3–4", whose masses are the grains' own) — and `m*/m0` with `m0` the sample's mass.

use nalgebra::Vector3;
use serde::Serialize;

use super::lsq::fit_line;
use super::powerlaw::{Cutoff, Domain, PowerLawFit, fit, likelihood_ratio};
use super::spatial::correlation_dimension;

/// What the statistics need of a burst.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BurstRecord {
    /// Size Δ.
    pub size: usize,
    /// Strain at the burst.
    pub strain: f64,
    /// Energy, J.
    pub energy_j: f64,
    /// Duration, s.
    pub duration_s: f64,
    /// Waiting time to the next burst, s (NaN for the last).
    pub waiting_time_s: f64,
    /// Position, m.
    pub position: [f64; 3],
}

/// Settings of the statistics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StatsParams {
    /// Bursts per window. Default 200.
    pub window: usize,
    /// Width of the strain bins. Default 0.0005.
    pub strain_bin: f64,
    /// Bursts in the moving average of Δ. Default 50.
    pub moving_average: usize,
    /// Beams of the sample: the upper end of the size support.
    pub beams: usize,
    /// Sample diameter `D0`, m.
    pub diameter_m: f64,
    /// Fragments of at most this many grains are powder, left out of the fragment-mass fit
    /// with the two residues. Default 4.
    pub powder_grains: usize,
}

/// A fragment as the mass fit sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FragmentSize {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Grains in it.
    pub particles: usize,
}

/// The intermediate range of the fragments (by decreasing mass, as in fragments.csv): all
/// but the two residues and the powder (fragments of at most `powder_grains` grains, whose
/// masses are those of the sedimented grains), as fractions of `total` when given.
pub fn intermediate_masses(fragments: &[FragmentSize], powder_grains: usize) -> Vec<f64> {
    fragments
        .iter()
        .skip(2)
        .filter(|f| f.particles > powder_grains)
        .map(|f| f.mass_kg)
        .collect()
}

/// One window (of bursts or of strain) and its statistics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Window {
    /// Index of the window.
    pub index: usize,
    /// Bursts in it.
    pub events: usize,
    /// Mean strain of its bursts.
    pub mean_strain: f64,
    /// Strain range (for strain bins; the first and last burst's strains for burst windows).
    pub strain_lo: f64,
    /// See `strain_lo`.
    pub strain_hi: f64,
    /// ξ with the cutoff held at the pooled fit's (NaN with fewer than 10 events).
    pub xi: f64,
    /// Its standard error.
    pub xi_se: f64,
    /// `b = ξ − 1`.
    pub b_value: f64,
    /// Mean size ⟨Δ⟩.
    pub mean_size: f64,
    /// Mean waiting time ⟨t_w⟩, s.
    pub mean_waiting_time_s: f64,
    /// `√⟨|r_{i+1} − r_i|²⟩ / D0` of consecutive bursts in the window.
    pub mean_distance_d0: f64,
    /// Correlation dimension of the bursts' positions (NaN when no scaling range).
    pub d2: f64,
    /// Its standard error.
    pub d2_se: f64,
}

/// The statistics of a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CracklingStats {
    /// All-event fit with cutoff (`None` with too few bursts).
    pub all: Option<PowerLawFit>,
    /// All-event pure power law.
    pub all_pure: Option<PowerLawFit>,
    /// Likelihood-ratio statistic and p-value, pure against cutoff.
    pub lr_statistic: f64,
    /// See `lr_statistic`.
    pub lr_p_value: f64,
    /// How the windows' cutoff was set: `"pooled"` (λ, c of the all-event fit) or
    /// `"pure_power_law"` (no cutoff when the pooled fit has none).
    pub window_cutoff: &'static str,
    /// Windows of consecutive bursts.
    pub windows: Vec<Window>,
    /// Equal strain bins.
    pub strain_bins: Vec<Window>,
    /// `ν_E` with its standard error.
    pub nu_energy: f64,
    /// See `nu_energy`.
    pub nu_energy_se: f64,
    /// `ν_T` (duration against size) with its standard error.
    pub nu_duration: f64,
    /// See `nu_duration`.
    pub nu_duration_se: f64,
    /// Moving average of Δ over `moving_average` bursts (one per burst, from the
    /// `moving_average`-th on; NaN before).
    pub moving_average_size: Vec<f64>,
    /// Fragment mass fit (intermediate range).
    pub fragments: Option<PowerLawFit>,
    /// `m*/m0`.
    pub m_star_fraction: f64,
    /// Radii of the correlation integrals, m: `D0 · 10^{−3 + k/8}`, `k = 0..=27`.
    pub correlation_radii: Vec<f64>,
    /// `C(r)` at those radii for each window of consecutive bursts.
    pub correlation: Vec<Vec<f64>>,
}

/// Range of the cutoff's stretching exponent `c`. Below ≈ 0.5 the stretched exponential
/// `exp(−λ x^c) ≈ e^{−λ} x^{−λc}` turns into a second power law and trades off against ξ (the
/// likelihood is flat along that ridge), so `c` is kept above it.
const C_MIN: f64 = 0.5;
/// See [`C_MIN`].
const C_MAX: f64 = 3.0;

fn mean(x: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = x.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    if n == 0 { f64::NAN } else { s / n as f64 }
}

/// Statistics of one group of bursts (a window of consecutive bursts or a strain bin), its
/// exponent fitted with `cutoff`; `ξ` needs at least 10 bursts.
pub fn window_stats(
    index: usize,
    group: &[BurstRecord],
    strain_range: (f64, f64),
    p: &StatsParams,
    cutoff: Cutoff,
) -> Window {
    let sizes: Vec<f64> = group.iter().map(|b| b.size as f64).collect();
    let domain = Domain::Discrete {
        x_min: 1,
        x_max: p.beams.max(2) as u64,
    };
    let f = if group.len() >= 10 {
        fit(&sizes, domain, cutoff)
    } else {
        None
    };
    let (xi, se) = f.map_or((f64::NAN, f64::NAN), |f| (f.exponent, f.exponent_se));
    let pos: Vec<Vector3<f64>> = group.iter().map(|b| Vector3::from(b.position)).collect();
    let dist = if pos.len() >= 2 {
        mean(pos.windows(2).map(|w| (w[1] - w[0]).norm_squared())).sqrt() / p.diameter_m
    } else {
        f64::NAN
    };
    let d2 = correlation_dimension(&pos, 10, 0.2);
    Window {
        index,
        events: group.len(),
        mean_strain: mean(group.iter().map(|b| b.strain)),
        strain_lo: strain_range.0,
        strain_hi: strain_range.1,
        xi,
        xi_se: se,
        b_value: xi - 1.0,
        mean_size: mean(sizes.iter().cloned()),
        mean_waiting_time_s: mean(
            group
                .iter()
                .map(|b| b.waiting_time_s)
                .filter(|t| t.is_finite()),
        ),
        mean_distance_d0: dist,
        d2: d2.map_or(f64::NAN, |d| d.d2),
        d2_se: d2.map_or(f64::NAN, |d| d.d2_se),
    }
}

/// `⟨y⟩ ∝ x^ν`, the paper's "power law dependence of the average energy and duration on the
/// burst size": in bins of width 0.25 in `ln x`, the logarithm of each bin's arithmetic mean of
/// `y` against the logarithm of its mean `x`, by least squares with each bin weighted by its
/// count. The mean is arithmetic, not that of `ln y`: the energy of a burst of Δ beams is a sum
/// of Δ beam energies of wide spread, whose geometric mean rises faster than Δ (the spread of
/// `ln E` narrows as Δ grows) even where `⟨E⟩ = Δ⟨e⟩`, so the mean of `ln y` reads ν > 1 where
/// the average grows as Δ¹. Bins whose mean `y` is not positive (single-step bursts have
/// `T = 0`) are left out.
fn binned_exponent(pairs: &[(f64, f64)]) -> (f64, f64) {
    let pts: Vec<(f64, f64)> = pairs
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y >= 0.0 && x.is_finite() && y.is_finite())
        .copied()
        .collect();
    if pts.len() < 3 {
        return (f64::NAN, f64::NAN);
    }
    let lo = pts.iter().map(|p| p.0.ln()).fold(f64::INFINITY, f64::min);
    let width = 0.25;
    let mut bins: std::collections::BTreeMap<i64, (f64, f64, f64)> = Default::default();
    for (x, y) in pts {
        let k = ((x.ln() - lo) / width).floor() as i64;
        let e = bins.entry(k).or_insert((0.0, 0.0, 0.0));
        e.0 += x;
        e.1 += y;
        e.2 += 1.0;
    }
    let (mut xs, mut ys, mut ws) = (Vec::new(), Vec::new(), Vec::new());
    for (sx, sy, n) in bins.values() {
        if *sy > 0.0 {
            xs.push((sx / n).ln());
            ys.push((sy / n).ln());
            ws.push(*n);
        }
    }
    fit_line(&xs, &ys, Some(&ws)).map_or((f64::NAN, f64::NAN), |f| (f.slope, f.slope_se))
}

/// Fewest fragments above the lower bound of the mass fit.
pub const FRAGMENT_FIT_MIN_EVENTS: usize = 10;

/// `p(m) ∝ m^{−τ} exp(−(m/m*)^μ)` on the intermediate fragment masses `masses` (the two
/// residues and the powder left out by the caller), by continuous maximum likelihood on
/// `[m_min, max m]`, with `m_min` chosen as Clauset, Shalizi & Newman (2009) do: among the
/// masses at the 0, 2.5, …, 80 % quantiles (keeping at least [`FRAGMENT_FIT_MIN_EVENTS`] above),
/// the one whose fit is closest to the data (Kolmogorov–Smirnov). Grains differ 8 000-fold in
/// mass, so the lightest fragments of a few grains are sparser than the power law and a fit
/// from the lightest one bends the exponent below 1 (or below 0). `None` with fewer than
/// [`FRAGMENT_FIT_MIN_EVENTS`] masses.
pub fn fit_fragment_masses(masses: &[f64]) -> Option<PowerLawFit> {
    if masses.len() < FRAGMENT_FIT_MIN_EVENTS {
        return None;
    }
    let mut sorted: Vec<f64> = masses.iter().copied().filter(|m| m.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let hi = *sorted.last()?;
    let n = sorted.len();
    let mut best: Option<PowerLawFit> = None;
    for k in 0..=32 {
        let i = (k as f64 * 0.025 * n as f64).floor() as usize;
        if n - i < FRAGMENT_FIT_MIN_EVENTS {
            break;
        }
        let fit = fit(
            &sorted[i..],
            Domain::Continuous {
                x_min: sorted[i],
                x_max: hi,
            },
            Cutoff::Fitted {
                c_min: C_MIN,
                c_max: 4.0,
            },
        );
        if let Some(f) = fit.filter(|f| f.ks.is_finite() && best.is_none_or(|b| f.ks < b.ks)) {
            best = Some(f);
        }
    }
    best
}

/// The all-event burst-size fits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SizeFits {
    /// With a fitted cutoff.
    pub all: Option<PowerLawFit>,
    /// As a pure power law.
    pub all_pure: Option<PowerLawFit>,
    /// The cutoff the windows use: the fitted one only when the likelihood-ratio test finds
    /// it (p < 0.05).
    pub window_cutoff: Cutoff,
    /// Its name: `"pooled"` or `"pure_power_law"`.
    pub window_cutoff_name: &'static str,
    /// The likelihood-ratio statistic and p-value of the cutoff.
    pub lr: (f64, f64),
}

/// The all-event burst-size fits of `sizes` on `1..=beams`.
pub fn fit_sizes(sizes: &[f64], beams: usize) -> SizeFits {
    let domain = Domain::Discrete {
        x_min: 1,
        x_max: beams.max(2) as u64,
    };
    let all = fit(
        sizes,
        domain,
        Cutoff::Fitted {
            c_min: C_MIN,
            c_max: C_MAX,
        },
    );
    let all_pure = fit(sizes, domain, Cutoff::None);
    let lr = match (&all_pure, &all) {
        (Some(a), Some(b)) => likelihood_ratio(a, b),
        _ => (f64::NAN, f64::NAN),
    };
    let (cutoff, name) = match all {
        Some(f) if f.lambda > 0.0 && lr.1 < 0.05 => (
            Cutoff::Fixed {
                lambda: f.lambda,
                c: f.stretch,
            },
            "pooled",
        ),
        _ => (Cutoff::None, "pure_power_law"),
    };
    SizeFits {
        all,
        all_pure,
        window_cutoff: cutoff,
        window_cutoff_name: name,
        lr,
    }
}

/// The radii of the correlation integrals for a sample of diameter `d0` (m):
/// `D0 · 10^{−3 + k/8}`, `k = 0..=27`.
pub fn correlation_radii(d0: f64) -> Vec<f64> {
    (0..=27)
        .map(|k| d0 * 10f64.powf(-3.0 + k as f64 / 8.0))
        .collect()
}

/// The statistics of `bursts` (in time order) and of the fragments `fragments` (by
/// decreasing mass).
pub fn crackling_stats(
    bursts: &[BurstRecord],
    fragments: &[FragmentSize],
    p: &StatsParams,
) -> CracklingStats {
    let sizes: Vec<f64> = bursts.iter().map(|b| b.size as f64).collect();
    let SizeFits {
        all,
        all_pure,
        window_cutoff: cutoff,
        window_cutoff_name: window_cutoff,
        lr: (lr_statistic, lr_p_value),
    } = fit_sizes(&sizes, p.beams);
    // Full windows only: a last partial window is dropped.
    let full: Vec<&[BurstRecord]> = bursts
        .chunks(p.window.max(1))
        .filter(|g| g.len() == p.window.max(1))
        .collect();
    let windows = full
        .iter()
        .enumerate()
        .map(|(k, g)| {
            let range = (g[0].strain, g[g.len() - 1].strain);
            window_stats(k, g, range, p, cutoff)
        })
        .collect();
    let mut strain_bins = Vec::new();
    if let (Some(first), Some(last)) = (bursts.first(), bursts.last())
        && p.strain_bin > 0.0
    {
        let k0 = (first.strain / p.strain_bin).floor() as i64;
        let k1 = (last.strain / p.strain_bin).floor() as i64;
        for k in k0..=k1 {
            let (lo, hi) = (k as f64 * p.strain_bin, (k + 1) as f64 * p.strain_bin);
            let group: Vec<BurstRecord> = bursts
                .iter()
                .filter(|b| b.strain >= lo && b.strain < hi)
                .copied()
                .collect();
            if !group.is_empty() {
                strain_bins.push(window_stats(strain_bins.len(), &group, (lo, hi), p, cutoff));
            }
        }
    }
    let (nu_energy, nu_energy_se) = binned_exponent(
        &bursts
            .iter()
            .map(|b| (b.size as f64, b.energy_j))
            .collect::<Vec<_>>(),
    );
    let (nu_duration, nu_duration_se) = binned_exponent(
        &bursts
            .iter()
            .map(|b| (b.size as f64, b.duration_s))
            .collect::<Vec<_>>(),
    );
    let m_avg = p.moving_average.max(1);
    let moving_average_size = (0..bursts.len())
        .map(|i| {
            if i + 1 < m_avg {
                f64::NAN
            } else {
                mean(sizes[i + 1 - m_avg..=i].iter().cloned())
            }
        })
        .collect();
    let total: f64 = fragments.iter().map(|f| f.mass_kg).sum();
    let intermediate = intermediate_masses(fragments, p.powder_grains);
    let fragments = fit_fragment_masses(&intermediate);
    let m_star_fraction = fragments.map_or(f64::NAN, |f| f.cutoff / total);
    let correlation_radii = correlation_radii(p.diameter_m);
    let correlation = full
        .iter()
        .map(|g| {
            let pos: Vec<Vector3<f64>> = g.iter().map(|b| Vector3::from(b.position)).collect();
            super::spatial::correlation_integral(&pos, &correlation_radii)
        })
        .collect();
    CracklingStats {
        all,
        all_pure,
        lr_statistic,
        lr_p_value,
        window_cutoff,
        windows,
        strain_bins,
        nu_energy,
        nu_energy_se,
        nu_duration,
        nu_duration_se,
        moving_average_size,
        fragments,
        m_star_fraction,
        correlation_radii,
        correlation,
    }
}

/// One window as `summary.json` lists it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WindowXi {
    /// Mean strain of the window's bursts.
    pub mean_strain: f64,
    /// ξ.
    pub xi: f64,
    /// Its standard error.
    pub xi_se: f64,
    /// Bursts in the window.
    pub events: usize,
}

/// One window's correlation dimension as `summary.json` lists it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WindowD2 {
    /// Mean strain of the window's bursts.
    pub mean_strain: f64,
    /// D2.
    pub d2: f64,
    /// Its standard error.
    pub d2_se: f64,
}

/// The statistics' keys of `summary.json` (docs/outputs.md).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StatsSummary {
    /// ξ of all bursts (cutoff fitted).
    pub xi_all: f64,
    /// Its standard error.
    pub xi_all_se: f64,
    /// 95 % profile-likelihood interval of ξ (c held at its estimate).
    pub xi_all_ci: [f64; 2],
    /// `b = ξ − 1`.
    pub b_value_all: f64,
    /// `Δ*` of the all-event fit (beams; null if none).
    pub cutoff_size: f64,
    /// `c` of the all-event fit.
    pub cutoff_exponent: f64,
    /// ξ of the pure power law on all bursts.
    pub xi_all_pure: f64,
    /// p-value of the likelihood-ratio test (small: the cutoff is needed).
    pub cutoff_lr_p_value: f64,
    /// KS distance of the all-event fit.
    pub xi_all_ks: f64,
    /// How the windows' cutoff was set: "pooled" or "pure_power_law".
    pub window_cutoff: &'static str,
    /// ξ per window of consecutive bursts.
    pub xi_windows: Vec<WindowXi>,
    /// ξ per strain bin.
    pub xi_strain_bins: Vec<WindowXi>,
    /// `ν_E`.
    pub nu_energy: f64,
    /// Its standard error.
    pub nu_energy_se: f64,
    /// Duration–size exponent.
    pub nu_duration: f64,
    /// Its standard error.
    pub nu_duration_se: f64,
    /// τ of the fragment masses (intermediate range).
    pub tau_fragments: f64,
    /// Its standard error.
    pub tau_fragments_se: f64,
    /// μ of the fragment masses' cutoff.
    pub mu_fragments: f64,
    /// `m*/m0`.
    pub m_star_fraction: f64,
    /// D2 per window of consecutive bursts.
    pub d2_windows: Vec<WindowD2>,
}

impl CracklingStats {
    /// The keys of `summary.json`.
    pub fn summary(&self) -> StatsSummary {
        let nan = f64::NAN;
        let a = self.all;
        let xi = |w: &Window| WindowXi {
            mean_strain: w.mean_strain,
            xi: w.xi,
            xi_se: w.xi_se,
            events: w.events,
        };
        StatsSummary {
            xi_all: a.map_or(nan, |f| f.exponent),
            xi_all_se: a.map_or(nan, |f| f.exponent_se),
            xi_all_ci: a.map_or([nan, nan], |f| [f.exponent_lo, f.exponent_hi]),
            b_value_all: a.map_or(nan, |f| f.exponent - 1.0),
            cutoff_size: a.map_or(nan, |f| if f.cutoff.is_finite() { f.cutoff } else { nan }),
            cutoff_exponent: a.map_or(nan, |f| if f.lambda > 0.0 { f.stretch } else { nan }),
            xi_all_pure: self.all_pure.map_or(nan, |f| f.exponent),
            cutoff_lr_p_value: self.lr_p_value,
            xi_all_ks: a.map_or(nan, |f| f.ks),
            window_cutoff: self.window_cutoff,
            xi_windows: self.windows.iter().map(xi).collect(),
            xi_strain_bins: self.strain_bins.iter().map(xi).collect(),
            nu_energy: self.nu_energy,
            nu_energy_se: self.nu_energy_se,
            nu_duration: self.nu_duration,
            nu_duration_se: self.nu_duration_se,
            tau_fragments: self.fragments.map_or(nan, |f| f.exponent),
            tau_fragments_se: self.fragments.map_or(nan, |f| f.exponent_se),
            mu_fragments: self
                .fragments
                .map_or(nan, |f| if f.lambda > 0.0 { f.stretch } else { nan }),
            m_star_fraction: self.m_star_fraction,
            d2_windows: self
                .windows
                .iter()
                .map(|w| WindowD2 {
                    mean_strain: w.mean_strain,
                    d2: w.d2,
                    d2_se: w.d2_se,
                })
                .collect(),
        }
    }
}
