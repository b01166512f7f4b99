//! Ensembles of samples (model.md §10: the paper's curves average 600–740 samples): which
//! samples a run or a shard of it does, and the pooled statistics of many samples as the
//! paper forms them.
//!
//! Sample `k` of an ensemble (`k = 0..N`) has the seed `first_seed + k` and the same
//! parameters otherwise; shard `I/K` does the samples with `k mod K = I`, so that the shards
//! of a cluster's array job together are exactly the unsharded ensemble.
//!
//! Pooling (paper §V–§VI):
//! - all events: the burst sizes of every sample in one maximum-likelihood fit (cutoff fitted,
//!   kept for the windows only if the likelihood-ratio test finds it);
//! - windows: window `k` (bursts `200k..200(k+1)` of each sample) pooled over the samples that
//!   have it, ξ fitted on the pooled sizes; and per sample, averaged, with the standard error
//!   across samples (ξ, D2, ⟨Δr⟩/D0, ⟨t_w⟩, ε/ε_c);
//! - strain: bins of `ε/ε_c` (each sample normalised by its own peak strain), pooled ξ and the
//!   across-sample means of ⟨Δr⟩/D0 and ⟨t_w⟩;
//! - fragments: the intermediate masses (two residues left out) of every sample over its own
//!   mass, pooled into one fit of `m^{−τ} exp(−(m/m*)^μ)`, so `m*` is in units of `m0`;
//! - per-sample scalars (ξ_all, peak, modulus, band angle): mean, standard deviation and
//!   standard error.

use serde::Serialize;

use crate::analysis::crackling::{
    BurstRecord, FragmentSize, StatsParams, fit_fragment_masses, fit_sizes, intermediate_masses,
    window_stats,
};
use crate::analysis::powerlaw::{Domain, fit};
use crate::error::Error;

/// A shard `I/K` of an ensemble.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This shard's index `I`, `0 ≤ I < K`.
    pub index: usize,
    /// Number of shards `K`.
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || format!("`{s}`: expected I/K with 0 ≤ I < K, e.g. 0/4");
        let (i, k) = s.split_once('/').ok_or_else(bad)?;
        let (index, count): (usize, usize) = (
            i.trim().parse().map_err(|_| bad())?,
            k.trim().parse().map_err(|_| bad())?,
        );
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

/// Checks that the seeds `first_seed ..= first_seed + samples − 1` are all valid seeds
/// (none past [`crate::config::MAX_SEED`], none wrapping round to 0).
pub fn check_seeds(first_seed: u64, samples: usize) -> Result<(), crate::ConfigError> {
    let last = first_seed.checked_add(samples.saturating_sub(1) as u64);
    match last {
        Some(last) if last <= crate::config::MAX_SEED => Ok(()),
        _ => Err(crate::ConfigError::Invalid {
            param: "--first-seed".into(),
            value: first_seed.to_string(),
            allowed: format!(
                "at most {} for {samples} samples (the last seed must not pass {})",
                crate::config::MAX_SEED.saturating_sub(samples.saturating_sub(1) as u64),
                crate::config::MAX_SEED
            ),
        }),
    }
}

/// The samples `(index, seed)` of an ensemble of `samples` from `first_seed`, in `shard`.
pub fn members(samples: usize, first_seed: u64, shard: Option<Shard>) -> Vec<(usize, u64)> {
    (0..samples)
        .filter(|k| shard.is_none_or(|s| k % s.count == s.index))
        .map(|k| (k, first_seed + k as u64))
        .collect()
}

/// The directory name of sample `index`.
pub fn sample_dir_name(index: usize) -> String {
    format!("sample-{index:04}")
}

/// What the pooling needs of one finished sample.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleData {
    /// Its seed.
    pub seed: u64,
    /// Its bursts in time order.
    pub bursts: Vec<BurstRecord>,
    /// Its fragments by decreasing mass.
    pub fragments: Vec<FragmentSize>,
    /// Its beams (the upper end of the size support).
    pub beams: usize,
    /// Its diameter `D0`, m.
    pub diameter_m: f64,
    /// Peak strain `ε_c`.
    pub peak_strain: f64,
    /// Peak stress, Pa.
    pub peak_stress_pa: f64,
    /// Young's modulus, Pa.
    pub youngs_modulus_pa: f64,
    /// ξ of its own bursts.
    pub xi_all: f64,
    /// Its damage band's angle, degrees (NaN without a band).
    pub band_angle_deg: f64,
    /// The rest of its summary that the reproduction table needs.
    pub scalars: SampleScalars,
}

/// Scalars of a sample's `summary.json` for the reproduction table (NaN where a summary of
/// an older crackle lacks them).
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
pub struct SampleScalars {
    /// Grains.
    #[serde(default)]
    pub particles: usize,
    /// Stress at the end, Pa.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub final_stress_pa: f64,
    /// Mass fraction of the largest fragment.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub largest_fragment_mass_fraction: f64,
    /// Mass fraction of the second fragment.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub second_fragment_mass_fraction: f64,
    /// Intact beams tying the largest fragment's two clamped layers together (NaN when the
    /// sample has split).
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub largest_fragment_bridge_beams: f64,
    /// Band width, mean diameters.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub band_width_diameters: f64,
    /// Fraction of the broken beams inside the band's slab.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub band_localization: f64,
    /// Fraction of the mass inside the band's slab.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub band_slab_mass_fraction: f64,
    /// Median local angle of the band's mid-surface to the load axis, degrees.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub band_surface_angle_deg: f64,
    /// The mean angle of the residues' own faces to the load axis, degrees.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub band_faces_angle_deg: f64,
    /// Fraction of the beams broken at the end.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub final_damage: f64,
    /// Size of the largest burst.
    #[serde(default)]
    pub largest_burst: usize,
    /// Its strain.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub largest_burst_strain: f64,
    /// `ν_E`.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub nu_energy: f64,
}

fn nan() -> f64 {
    f64::NAN
}

/// A JSON number, with `null` (how `summary.json` writes NaN, and an absent count) read as NaN.
pub(crate) fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(<Option<f64> as serde::Deserialize>::deserialize(d)?.unwrap_or(f64::NAN))
}

impl Default for SampleScalars {
    fn default() -> Self {
        let nan = f64::NAN;
        SampleScalars {
            particles: 0,
            final_stress_pa: nan,
            largest_fragment_mass_fraction: nan,
            second_fragment_mass_fraction: nan,
            largest_fragment_bridge_beams: nan,
            band_width_diameters: nan,
            band_localization: nan,
            band_slab_mass_fraction: nan,
            band_surface_angle_deg: nan,
            band_faces_angle_deg: nan,
            final_damage: nan,
            largest_burst: 0,
            largest_burst_strain: nan,
            nu_energy: nan,
        }
    }
}

/// Mean, standard deviation and standard error of a quantity over samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    /// Mean over the samples where it is defined.
    pub mean: f64,
    /// Standard deviation (n − 1).
    pub sd: f64,
    /// Standard error of the mean, `sd/√n`.
    pub se: f64,
    /// Samples where it is defined.
    pub n: usize,
}

impl Spread {
    /// Of the finite values of `x`.
    pub fn of(x: impl IntoIterator<Item = f64>) -> Spread {
        let v: Vec<f64> = x.into_iter().filter(|x| x.is_finite()).collect();
        let n = v.len();
        if n == 0 {
            return Spread {
                mean: f64::NAN,
                sd: f64::NAN,
                se: f64::NAN,
                n,
            };
        }
        let mean = v.iter().sum::<f64>() / n as f64;
        let sd = if n > 1 {
            (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            f64::NAN
        };
        Spread {
            mean,
            sd,
            se: sd / (n as f64).sqrt(),
            n,
        }
    }
}

/// One pooled window or strain bin.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PooledGroup {
    /// Window index, or bin index of `ε/ε_c`.
    pub index: usize,
    /// Samples contributing.
    pub samples: usize,
    /// Bursts pooled.
    pub events: usize,
    /// Lower and upper `ε/ε_c` of the bin (for windows: mean over samples of the window's
    /// mean strain over `ε_c`, twice).
    pub strain_ratio_lo: f64,
    /// See `strain_ratio_lo`.
    pub strain_ratio_hi: f64,
    /// ξ of the pooled sizes (with the pooled all-event cutoff when the test found one).
    pub xi_pooled: f64,
    /// Its standard error.
    pub xi_pooled_se: f64,
    /// ξ of each sample's own group, across samples.
    pub xi: Spread,
    /// `⟨Δr⟩/D0` across samples.
    pub mean_distance_d0: Spread,
    /// `⟨t_w⟩`, s, across samples.
    pub mean_waiting_time_s: Spread,
    /// D2 across samples.
    pub d2: Spread,
    /// Mean `ε/ε_c` of the group across samples.
    pub strain_ratio: Spread,
}

/// The pooled statistics of an ensemble (`aggregate.json`; keys in docs/ensembles.md).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Aggregate {
    /// Samples pooled.
    pub samples: usize,
    /// Their seeds.
    pub seeds: Vec<u64>,
    /// Bursts pooled.
    pub bursts: usize,
    /// ξ of all events pooled (cutoff fitted), with its standard error.
    pub xi_all_pooled: f64,
    /// See `xi_all_pooled`.
    pub xi_all_pooled_se: f64,
    /// Cutoff size `Δ* = λ^{−1/c}` and stretch `c` of the pooled fit (NaN when none).
    pub cutoff_size: f64,
    /// See `cutoff_size`.
    pub cutoff_exponent: f64,
    /// How the windows were fitted: `"pooled"` cutoff or `"pure_power_law"`.
    pub window_cutoff: &'static str,
    /// ξ of each sample's bursts, across samples.
    pub xi_all: Spread,
    /// Peak strain, peak stress (Pa), modulus (Pa), band angle (deg) across samples.
    pub peak_strain: Spread,
    /// See `peak_strain`.
    pub peak_stress_pa: Spread,
    /// See `peak_strain`.
    pub youngs_modulus_pa: Spread,
    /// See `peak_strain`.
    pub band_angle_deg: Spread,
    /// The band's median local surface angle (deg) across samples.
    pub band_surface_angle_deg: Spread,
    /// The mean angle of the residues' faces (deg) across samples.
    pub band_faces_angle_deg: Spread,
    /// Fragment mass fit of the pooled intermediate masses over each sample's mass: τ, μ,
    /// `m*/m0` (NaN when too few).
    pub tau_fragments: f64,
    /// See `tau_fragments`.
    pub tau_fragments_se: f64,
    /// See `tau_fragments`.
    pub mu_fragments: f64,
    /// See `tau_fragments`.
    pub m_star_fraction: f64,
    /// Intermediate fragments pooled.
    pub fragments_pooled: usize,
    /// The lower end `m_min/m0` of the mass fit (chosen by the Kolmogorov–Smirnov distance;
    /// NaN when too few) and the fragments above it.
    pub fragments_fit_min_fraction: f64,
    /// See `fragments_fit_min_fraction`.
    pub fragments_fitted: usize,
    /// Windows of consecutive bursts, by index.
    pub windows: Vec<PooledGroup>,
    /// Bins of `ε/ε_c`.
    pub strain_bins: Vec<PooledGroup>,
    /// Width of the `ε/ε_c` bins.
    pub strain_ratio_bin: f64,
}

/// A pooled group from each member sample's own statistics `stats` and the pooled fit.
fn pooled_group(
    index: usize,
    stats: &[(&SampleData, crate::analysis::crackling::Window)],
    (events, xi_pooled, xi_pooled_se): (usize, f64, f64),
    range: (f64, f64),
) -> PooledGroup {
    let spread = |f: fn(&crate::analysis::crackling::Window) -> f64| {
        Spread::of(stats.iter().map(|(_, w)| f(w)))
    };
    PooledGroup {
        index,
        samples: stats.len(),
        events,
        strain_ratio_lo: range.0,
        strain_ratio_hi: range.1,
        xi_pooled,
        xi_pooled_se,
        xi: spread(|w| w.xi),
        mean_distance_d0: spread(|w| w.mean_distance_d0),
        mean_waiting_time_s: spread(|w| w.mean_waiting_time_s),
        d2: spread(|w| w.d2),
        strain_ratio: Spread::of(stats.iter().map(|(s, w)| w.mean_strain / s.peak_strain)),
    }
}

/// Pools `samples` with windows of `window` bursts and bins of `ε/ε_c` of width `ratio_bin`;
/// fragments of at most `powder_grains` grains are left out of the mass fit.
pub fn aggregate(
    samples: &[SampleData],
    window: usize,
    ratio_bin: f64,
    powder_grains: usize,
) -> Result<Aggregate, Error> {
    if samples.is_empty() {
        return Err(Error::Setup("no finished sample to aggregate".into()));
    }
    let window = window.max(1);
    let beams = samples.iter().map(|s| s.beams).max().unwrap_or(2);
    let sizes: Vec<f64> = samples
        .iter()
        .flat_map(|s| s.bursts.iter().map(|b| b.size as f64))
        .collect();
    let fits = fit_sizes(&sizes, beams);
    let cutoff = fits.window_cutoff;
    let params = |s: &SampleData| StatsParams {
        window,
        strain_bin: 1.0,
        moving_average: 1,
        beams: s.beams,
        diameter_m: s.diameter_m,
        powder_grains,
    };
    let domain = Domain::Discrete {
        x_min: 1,
        x_max: beams.max(2) as u64,
    };
    let pooled_fit = |groups: &[&[BurstRecord]]| {
        let sizes: Vec<f64> = groups
            .iter()
            .flat_map(|g| g.iter().map(|b| b.size as f64))
            .collect();
        let f = if sizes.len() >= 10 {
            fit(&sizes, domain, cutoff)
        } else {
            None
        };
        (
            sizes.len(),
            f.map_or(f64::NAN, |f| f.exponent),
            f.map_or(f64::NAN, |f| f.exponent_se),
        )
    };
    // Windows by index.
    let max_windows = samples
        .iter()
        .map(|s| s.bursts.len() / window)
        .max()
        .unwrap_or(0);
    let mut windows = Vec::new();
    for k in 0..max_windows {
        let members: Vec<(&SampleData, &[BurstRecord])> = samples
            .iter()
            .filter(|s| s.bursts.len() >= (k + 1) * window)
            .map(|s| (s, &s.bursts[k * window..(k + 1) * window]))
            .collect();
        let stats: Vec<_> = members
            .iter()
            .map(|(s, g)| {
                let range = (g[0].strain, g[g.len() - 1].strain);
                (*s, window_stats(k, g, range, &params(s), cutoff))
            })
            .collect();
        let groups: Vec<&[BurstRecord]> = members.iter().map(|(_, g)| *g).collect();
        let ratio = Spread::of(stats.iter().map(|(s, w)| w.mean_strain / s.peak_strain)).mean;
        windows.push(pooled_group(k, &stats, pooled_fit(&groups), (ratio, ratio)));
    }
    // Bins of ε/ε_c.
    let ratio_bin = if ratio_bin > 0.0 { ratio_bin } else { 0.1 };
    let top = samples
        .iter()
        .flat_map(|s| s.bursts.iter().map(move |b| b.strain / s.peak_strain))
        .filter(|r| r.is_finite())
        .fold(0.0, f64::max);
    let bins = ((top / ratio_bin).floor() as usize + 1).min(10_000);
    let mut strain_bins = Vec::new();
    for k in 0..bins {
        let (lo, hi) = (k as f64 * ratio_bin, (k + 1) as f64 * ratio_bin);
        let members: Vec<(&SampleData, Vec<BurstRecord>)> = samples
            .iter()
            .map(|s| {
                let g: Vec<BurstRecord> = s
                    .bursts
                    .iter()
                    .filter(|b| {
                        let r = b.strain / s.peak_strain;
                        r >= lo && r < hi
                    })
                    .copied()
                    .collect();
                (s, g)
            })
            .filter(|(_, g)| !g.is_empty())
            .collect();
        if members.is_empty() {
            continue;
        }
        let stats: Vec<_> = members
            .iter()
            .map(|(s, g)| (*s, window_stats(k, g, (lo, hi), &params(s), cutoff)))
            .collect();
        let groups: Vec<&[BurstRecord]> = members.iter().map(|(_, g)| g.as_slice()).collect();
        strain_bins.push(pooled_group(k, &stats, pooled_fit(&groups), (lo, hi)));
    }
    // Fragments: intermediate masses over each sample's mass.
    let intermediate: Vec<f64> = samples
        .iter()
        .flat_map(|s| {
            let total: f64 = s.fragments.iter().map(|f| f.mass_kg).sum();
            intermediate_masses(&s.fragments, powder_grains)
                .into_iter()
                .map(move |m| m / total)
                .collect::<Vec<_>>()
        })
        .filter(|m| m.is_finite() && *m > 0.0)
        .collect();
    let frag = fit_fragment_masses(&intermediate);
    Ok(Aggregate {
        samples: samples.len(),
        seeds: samples.iter().map(|s| s.seed).collect(),
        bursts: sizes.len(),
        xi_all_pooled: fits.all.map_or(f64::NAN, |f| f.exponent),
        xi_all_pooled_se: fits.all.map_or(f64::NAN, |f| f.exponent_se),
        cutoff_size: fits
            .all
            .filter(|f| f.lambda > 0.0)
            .map_or(f64::NAN, |f| f.cutoff),
        cutoff_exponent: fits
            .all
            .filter(|f| f.lambda > 0.0)
            .map_or(f64::NAN, |f| f.stretch),
        window_cutoff: fits.window_cutoff_name,
        xi_all: Spread::of(samples.iter().map(|s| s.xi_all)),
        peak_strain: Spread::of(samples.iter().map(|s| s.peak_strain)),
        peak_stress_pa: Spread::of(samples.iter().map(|s| s.peak_stress_pa)),
        youngs_modulus_pa: Spread::of(samples.iter().map(|s| s.youngs_modulus_pa)),
        band_angle_deg: Spread::of(samples.iter().map(|s| s.band_angle_deg)),
        band_surface_angle_deg: Spread::of(
            samples.iter().map(|s| s.scalars.band_surface_angle_deg),
        ),
        band_faces_angle_deg: Spread::of(samples.iter().map(|s| s.scalars.band_faces_angle_deg)),
        tau_fragments: frag.map_or(f64::NAN, |f| f.exponent),
        tau_fragments_se: frag.map_or(f64::NAN, |f| f.exponent_se),
        mu_fragments: frag.map_or(f64::NAN, |f| f.stretch),
        m_star_fraction: frag.map_or(f64::NAN, |f| f.cutoff),
        fragments_pooled: intermediate.len(),
        fragments_fit_min_fraction: frag.map_or(f64::NAN, |f| f.x_min),
        fragments_fitted: frag.map_or(0, |f| f.events),
        windows,
        strain_bins,
        strain_ratio_bin: ratio_bin,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_ensemble() {
        let all = members(10, 7, None);
        let mut joined: Vec<_> = (0..3)
            .flat_map(|i| members(10, 7, Some(Shard { index: i, count: 3 })))
            .collect();
        joined.sort();
        assert_eq!(joined, all);
        assert_eq!(all[3], (3, 10));
        assert!("3/3".parse::<Shard>().is_err());
        assert!("1/0".parse::<Shard>().is_err());
        assert_eq!("1/4".parse::<Shard>(), Ok(Shard { index: 1, count: 4 }));
    }

    /// Three samples of 400 bursts with sizes drawn exactly from `Δ^{−2.2}` on `1..=10⁴`
    /// (inverse transform of the tabulated distribution): window k pools the k-th 200 of each
    /// sample, and the pooled exponents recover 2.2 within four standard errors.
    #[test]
    fn pooled_windows_recover_a_known_exponent() {
        use rand::{RngExt, SeedableRng};
        let (xi, n_max) = (2.2, 10_000usize);
        let weights: Vec<f64> = (1..=n_max).map(|d| (d as f64).powf(-xi)).collect();
        let total: f64 = weights.iter().sum();
        let mut cdf = Vec::with_capacity(n_max);
        let mut acc = 0.0;
        for w in &weights {
            acc += w / total;
            cdf.push(acc);
        }
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let samples: Vec<SampleData> = (0..3)
            .map(|s| SampleData {
                seed: s,
                bursts: (0..400)
                    .map(|i| {
                        let u: f64 = rng.random();
                        let size = cdf.partition_point(|&c| c < u).min(n_max - 1) + 1;
                        BurstRecord {
                            size,
                            strain: 0.01 * (i as f64 + 0.5) / 400.0,
                            energy_j: size as f64,
                            duration_s: 0.0,
                            waiting_time_s: 1e-6,
                            position: [
                                i as f64 * 1e-4,
                                (i % 7) as f64 * 1e-4,
                                (i % 13) as f64 * 1e-4,
                            ],
                        }
                    })
                    .collect(),
                fragments: vec![
                    FragmentSize {
                        mass_kg: 1.0,
                        particles: 10,
                    },
                    FragmentSize {
                        mass_kg: 0.5,
                        particles: 5,
                    },
                ],
                beams: n_max,
                diameter_m: 1e-3,
                peak_strain: 0.01,
                peak_stress_pa: 4e7,
                youngs_modulus_pa: 4e9,
                xi_all: f64::NAN,
                band_angle_deg: f64::NAN,
                scalars: SampleScalars::default(),
            })
            .collect();
        let a = aggregate(&samples, 200, 0.1, 4).unwrap();
        assert_eq!(a.bursts, 1200);
        assert_eq!(a.windows.len(), 2);
        for w in &a.windows {
            assert_eq!((w.samples, w.events), (3, 600));
            assert!(
                (w.xi_pooled - xi).abs() < 4.0 * w.xi_pooled_se,
                "window {}: {} ± {}",
                w.index,
                w.xi_pooled,
                w.xi_pooled_se
            );
        }
        assert!((a.xi_all_pooled - xi).abs() < 4.0 * a.xi_all_pooled_se);
        // Strain bins of ε/ε_c: ten of width 0.1, each pooling 40 bursts of every sample.
        assert_eq!(a.strain_bins.len(), 10);
        assert!(
            a.strain_bins
                .iter()
                .all(|b| b.events == 120 && b.samples == 3)
        );
    }

    #[test]
    fn spread_of_known_values() {
        let s = Spread::of([1.0, 2.0, 3.0, f64::NAN]);
        assert_eq!(s.n, 3);
        assert!((s.mean - 2.0).abs() < 1e-15);
        assert!((s.sd - 1.0).abs() < 1e-15);
        assert!((s.se - 1.0 / 3f64.sqrt()).abs() < 1e-15);
    }
}
