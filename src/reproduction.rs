//! crackle's results beside the paper's (model.md §10): the reproduction table that
//! `crackle versus-paper` prints and `crackle aggregate` writes per sweep point.
//!
//! Each row is one quantity of the paper with its value there, the band accepted as a
//! reproduction (docs/model-choices.md gives where each band comes from), crackle's value
//! (the mean over the samples with its standard error, or a pooled fit), how many samples
//! meet the band where the criterion is per sample, and a verdict. A per-sample criterion is
//! met when at least three quarters of the samples meet it (6 of 8); a pooled or mean value
//! when it lies inside the band. Rows without a band are reported, not judged.

use serde::Serialize;

use crate::ensemble::{Aggregate, SampleData, Spread};

/// The verdict of one row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Inside the accepted band (for enough samples).
    Meets,
    /// Outside it.
    Misses,
    /// Reported only: the paper gives no number to meet, or crackle has none to offer.
    Report,
    /// Not measurable here (e.g. no window of 200 bursts).
    Unmeasured,
}

impl Verdict {
    /// The word of the table.
    pub fn word(self) -> &'static str {
        match self {
            Verdict::Meets => "meets",
            Verdict::Misses => "misses",
            Verdict::Report => "report",
            Verdict::Unmeasured => "not measured",
        }
    }
}

/// One row of the reproduction table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// Machine name (the column prefix of sweep.csv).
    pub key: &'static str,
    /// What is compared.
    pub quantity: &'static str,
    /// The paper's value, as the paper gives it.
    pub paper: &'static str,
    /// The band accepted as a reproduction, as text.
    pub accepted: String,
    /// crackle's value: the mean over samples, or a pooled fit.
    pub value: f64,
    /// Its standard error (NaN for one sample or where none is defined).
    pub se: f64,
    /// Samples the value is over.
    pub samples: usize,
    /// For per-sample criteria: how many samples meet the band.
    pub meeting: Option<usize>,
    /// The verdict.
    pub verdict: Verdict,
}

/// Fraction of the samples that must meet a per-sample criterion.
pub const SAMPLE_QUORUM: f64 = 0.75;

/// A closed interval `[lo, hi]` (either end may be infinite).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Band(f64, f64);

impl Band {
    fn holds(&self, x: f64) -> bool {
        x.is_finite() && x >= self.0 && x <= self.1
    }

    fn text(&self) -> String {
        match (self.0.is_finite(), self.1.is_finite()) {
            (true, true) if self.0 < 0.0 => format!("[{}, {}]", self.0, self.1),
            (true, true) => format!("{}–{}", self.0, self.1),
            (true, false) => format!("≥ {}", self.0),
            (false, true) => format!("≤ {}", self.1),
            (false, false) => "any".into(),
        }
    }
}

/// Spearman's rank correlation of `y` with `x` (ties get their mean rank); NaN with fewer
/// than three finite pairs.
pub fn rank_correlation(x: &[f64], y: &[f64]) -> f64 {
    let pairs: Vec<(f64, f64)> = x
        .iter()
        .zip(y)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(a, b)| (*a, *b))
        .collect();
    if pairs.len() < 3 {
        return f64::NAN;
    }
    let ranks = |v: Vec<f64>| -> Vec<f64> {
        let mut idx: Vec<usize> = (0..v.len()).collect();
        idx.sort_by(|&i, &j| v[i].total_cmp(&v[j]));
        let mut r = vec![0.0; v.len()];
        let mut k = 0;
        while k < idx.len() {
            let mut e = k;
            while e + 1 < idx.len() && v[idx[e + 1]] == v[idx[k]] {
                e += 1;
            }
            let mean = 0.5 * (k + e) as f64 + 1.0;
            for &i in &idx[k..=e] {
                r[i] = mean;
            }
            k = e + 1;
        }
        r
    };
    let rx = ranks(pairs.iter().map(|p| p.0).collect());
    let ry = ranks(pairs.iter().map(|p| p.1).collect());
    let n = rx.len() as f64;
    let (mx, my) = (rx.iter().sum::<f64>() / n, ry.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in rx.iter().zip(&ry) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx) * (a - mx);
        syy += (b - my) * (b - my);
    }
    if sxx == 0.0 || syy == 0.0 {
        return f64::NAN;
    }
    sxy / (sxx * syy).sqrt()
}

/// Builds rows one by one.
struct Table<'a> {
    samples: &'a [SampleData],
    rows: Vec<Row>,
}

impl Table<'_> {
    /// A per-sample criterion: each sample's value `f(s)` against `band`; the row's value is
    /// the mean over the samples.
    fn per_sample(
        &mut self,
        key: &'static str,
        quantity: &'static str,
        paper: &'static str,
        band: Option<(f64, f64)>,
        f: impl Fn(&SampleData) -> f64,
    ) {
        let values: Vec<f64> = self.samples.iter().map(&f).collect();
        let spread = Spread::of(values.iter().copied());
        let (meeting, verdict, accepted) = match band {
            Some((lo, hi)) => {
                let b = Band(lo, hi);
                let k = values.iter().filter(|&&v| b.holds(v)).count();
                let verdict = if spread.n == 0 {
                    Verdict::Unmeasured
                } else if k as f64 >= SAMPLE_QUORUM * self.samples.len() as f64 {
                    Verdict::Meets
                } else {
                    Verdict::Misses
                };
                (
                    Some(k),
                    verdict,
                    format!("{} in ≥ 3/4 of samples", b.text()),
                )
            }
            None => (
                None,
                if spread.n == 0 {
                    Verdict::Unmeasured
                } else {
                    Verdict::Report
                },
                "–".into(),
            ),
        };
        self.rows.push(Row {
            key,
            quantity,
            paper,
            accepted,
            value: spread.mean,
            se: spread.se,
            samples: spread.n,
            meeting,
            verdict,
        });
    }

    /// A single value (pooled, or a mean `spread`) against `band`.
    fn value(
        &mut self,
        key: &'static str,
        quantity: &'static str,
        paper: &'static str,
        band: Option<(f64, f64)>,
        Estimate { value, se, samples }: Estimate,
    ) {
        let verdict = match band {
            _ if !value.is_finite() => Verdict::Unmeasured,
            Some((lo, hi)) if Band(lo, hi).holds(value) => Verdict::Meets,
            Some(_) => Verdict::Misses,
            None => Verdict::Report,
        };
        self.rows.push(Row {
            key,
            quantity,
            paper,
            accepted: band.map_or("–".into(), |(lo, hi)| Band(lo, hi).text()),
            value,
            se,
            samples,
            meeting: None,
            verdict,
        });
    }
}

/// A value with its standard error and the samples behind it.
struct Estimate {
    value: f64,
    se: f64,
    samples: usize,
}

/// Whether sample `s` split as the paper's do: two residues of at least 15 % of the mass
/// each, the band between them at 25–50° to the load and 3–10 mean diameters wide.
pub fn splits_as_the_paper(s: &SampleData) -> bool {
    let x = &s.scalars;
    x.second_fragment_mass_fraction >= 0.15
        && Band(25.0, 50.0).holds(s.band_angle_deg)
        && Band(3.0, 10.0).holds(x.band_width_diameters)
}

/// The reproduction table of `samples`, with their pooled statistics `agg`.
pub fn table(samples: &[SampleData], agg: &Aggregate) -> Vec<Row> {
    let inf = f64::INFINITY;
    let mut t = Table {
        samples,
        rows: Vec::new(),
    };
    t.per_sample(
        "stress_drop",
        "final σ / σ_c (the stress drops to ≤ 5 %)",
        "drops to zero",
        Some((-inf, 0.05)),
        |s| s.scalars.final_stress_pa / s.peak_stress_pa,
    );
    t.per_sample(
        "largest_fragment",
        "mass fraction of the largest residue",
        "a few tenths",
        Some((0.15, inf)),
        |s| s.scalars.largest_fragment_mass_fraction,
    );
    t.per_sample(
        "second_fragment",
        "mass fraction of the second residue",
        "a few tenths",
        Some((0.15, inf)),
        |s| s.scalars.second_fragment_mass_fraction,
    );
    t.per_sample(
        "band_angle_deg",
        "band angle to the load axis, ° (plane between the residues)",
        "30–45",
        Some((25.0, 50.0)),
        |s| s.band_angle_deg,
    );
    t.per_sample(
        "band_surface_angle_deg",
        "band angle to the load axis, ° (median local angle of the band's mid-surface)",
        "30–45",
        Some((25.0, 50.0)),
        |s| s.scalars.band_surface_angle_deg,
    );
    // Reported, not judged: the judged rows stay those every study question was counted on
    // (docs/model-choices.md, Question 51).
    t.per_sample(
        "band_faces_angle_deg",
        "band angle to the load axis, ° (mean of the residues' own faces)",
        "30–45",
        None,
        |s| s.scalars.band_faces_angle_deg,
    );
    t.per_sample(
        "band_width_diameters",
        "band width, mean diameters",
        "5–8",
        Some((3.0, 10.0)),
        |s| s.scalars.band_width_diameters,
    );
    t.per_sample(
        "splits_as_the_paper",
        "two residues ≥ 15 % with a 25–50°, 3–10 d band between them (1 = yes)",
        "always (740 samples)",
        Some((1.0, 1.0)),
        |s| if splits_as_the_paper(s) { 1.0 } else { 0.0 },
    );
    t.per_sample(
        "band_localization",
        "broken beams inside the band's slab (fraction)",
        "most of the band's beams broken",
        None,
        |s| s.scalars.band_localization,
    );
    t.per_sample(
        "band_slab_mass_fraction",
        "the slab's share of the mass (uniform damage would put this fraction inside)",
        "–",
        None,
        |s| s.scalars.band_slab_mass_fraction,
    );
    t.per_sample(
        "bridge_beams",
        "beams still tying one piece's two layers together (samples that did not split)",
        "–",
        None,
        |s| s.scalars.largest_fragment_bridge_beams,
    );
    t.per_sample(
        "broken_fraction",
        "broken beams at the end (fraction)",
        "–",
        None,
        |s| s.scalars.final_damage,
    );
    t.per_sample(
        "bursts",
        "bursts per sample (the paper's t_c = 25 Δt)",
        "1 800–2 200",
        Some((1000.0, 4000.0)),
        |s| s.bursts.len() as f64,
    );
    t.per_sample(
        "largest_burst",
        "largest burst, beams",
        "≈ 23 000",
        Some((1000.0, inf)),
        |s| s.scalars.largest_burst as f64,
    );
    t.per_sample(
        "largest_burst_strain_ratio",
        "strain of the largest burst / ε_c",
        "slightly after the peak",
        Some((0.9, 1.1)),
        |s| s.scalars.largest_burst_strain / s.peak_strain,
    );
    t.value(
        "xi_all",
        "ξ, all events (pooled)",
        "2.22",
        Some((2.0, 2.45)),
        Estimate {
            value: agg.xi_all_pooled,
            se: agg.xi_all_pooled_se,
            samples: samples.len(),
        },
    );
    let windows: Vec<_> = agg
        .windows
        .iter()
        .filter(|w| 2 * w.samples >= samples.len())
        .collect();
    let first = windows.first();
    let last = windows.last().filter(|_| windows.len() > 1);
    t.value(
        "xi_window_first",
        "ξ of the first 200-burst window (pooled)",
        "≈ 4.3",
        Some((3.0, inf)),
        Estimate {
            value: first.map_or(f64::NAN, |w| w.xi_pooled),
            se: first.map_or(f64::NAN, |w| w.xi_pooled_se),
            samples: first.map_or(0, |w| w.samples),
        },
    );
    t.value(
        "xi_window_last",
        "ξ of the last window (pooled; held by half the samples or more)",
        "≈ 1.6",
        Some((-inf, 2.0)),
        Estimate {
            value: last.map_or(f64::NAN, |w| w.xi_pooled),
            se: last.map_or(f64::NAN, |w| w.xi_pooled_se),
            samples: last.map_or(0, |w| w.samples),
        },
    );
    let ratio: Vec<f64> = windows.iter().map(|w| w.strain_ratio.mean).collect();
    let xi: Vec<f64> = windows.iter().map(|w| w.xi_pooled).collect();
    t.value(
        "xi_window_trend",
        "rank correlation of the windows' ξ with strain",
        "−1 (falls monotonically)",
        Some((-1.0, -0.5)),
        Estimate {
            value: rank_correlation(&ratio, &xi),
            se: f64::NAN,
            samples: windows.len(),
        },
    );
    t.rows.push(Row {
        key: "windows",
        quantity: "200-burst windows (held by half the samples or more)",
        paper: "11",
        accepted: "–".into(),
        value: windows.len() as f64,
        se: f64::NAN,
        samples: samples.len(),
        meeting: None,
        verdict: Verdict::Report,
    });
    let nu = Spread::of(samples.iter().map(|s| s.scalars.nu_energy));
    t.value(
        "nu_energy",
        "ν_E (⟨E⟩ ∝ Δ^ν_E), mean over samples",
        "1.15",
        Some((1.0, 1.3)),
        Estimate {
            value: nu.mean,
            se: nu.se,
            samples: nu.n,
        },
    );
    t.value(
        "tau_fragments",
        "τ of the fragment masses (pooled, intermediate range)",
        "2.1",
        Some((1.8, 2.4)),
        Estimate {
            value: agg.tau_fragments,
            se: agg.tau_fragments_se,
            samples: samples.len(),
        },
    );
    // D2 of the last (up to) four windows, averaged over their samples.
    let tail: Vec<f64> = windows
        .iter()
        .rev()
        .take(4)
        .map(|w| w.d2.mean)
        .filter(|d| d.is_finite())
        .collect();
    let d2 = Spread::of(tail.iter().copied());
    t.value(
        "d2_last_windows",
        "D2 of the last four windows",
        "2.55",
        Some((2.2, 2.9)),
        Estimate {
            value: d2.mean,
            se: d2.se,
            samples: d2.n,
        },
    );
    let dist: Vec<f64> = windows.iter().map(|w| w.mean_distance_d0.mean).collect();
    t.value(
        "distance_first_window",
        "⟨Δr⟩/D0 of the first window",
        "≈ 0.5",
        Some((0.3, 0.7)),
        Estimate {
            value: dist.first().copied().unwrap_or(f64::NAN),
            se: windows.first().map_or(f64::NAN, |w| w.mean_distance_d0.se),
            samples: windows.first().map_or(0, |w| w.samples),
        },
    );
    t.value(
        "distance_trend",
        "rank correlation of the windows' ⟨Δr⟩/D0 with strain",
        "< 0 (sharp drop near the peak)",
        Some((-1.0, -0.5)),
        Estimate {
            value: rank_correlation(&ratio, &dist),
            se: f64::NAN,
            samples: windows.len(),
        },
    );
    let waits: Vec<f64> = windows.iter().map(|w| w.mean_waiting_time_s.mean).collect();
    t.value(
        "waiting_time_trend",
        "rank correlation of the windows' ⟨t_w⟩ with strain",
        "−1 (decreases monotonically)",
        Some((-1.0, -0.5)),
        Estimate {
            value: rank_correlation(&ratio, &waits),
            se: f64::NAN,
            samples: windows.len(),
        },
    );
    t.rows
}

/// The table as aligned text, one row a line, with a heading.
pub fn describe(rows: &[Row], heading: &str) -> String {
    let mut s = format!("{heading}\n");
    let fmt = |r: &Row| {
        let v = if r.value.is_finite() {
            if r.value.abs() >= 100.0 {
                format!("{:.0}", r.value)
            } else {
                format!("{:.3}", r.value)
            }
        } else {
            "–".into()
        };
        let se = if r.se.is_finite() {
            format!(" ± {:.3}", r.se)
        } else {
            String::new()
        };
        let meeting = r
            .meeting
            .map_or(String::new(), |k| format!(" [{k}/{}]", r.samples));
        format!("{v}{se}{meeting}")
    };
    let w = rows
        .iter()
        .map(|r| r.quantity.chars().count())
        .max()
        .unwrap_or(10);
    s.push_str(&format!(
        "{:<w$}  {:<26}  {:<26}  {:<24}  verdict\n",
        "quantity", "paper", "accepted", "crackle"
    ));
    for r in rows {
        s.push_str(&format!(
            "{:<w$}  {:<26}  {:<26}  {:<24}  {}\n",
            r.quantity,
            r.paper,
            r.accepted,
            fmt(r),
            r.verdict.word()
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rank_correlation_of_known_orders() {
        let x = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert!((rank_correlation(&x, &[5.0, 4.0, 3.0, 2.0, 1.0]) + 1.0).abs() < 1e-12);
        assert!((rank_correlation(&x, &[1.0, 4.0, 9.0, 16.0, 25.0]) - 1.0).abs() < 1e-12);
        // d = (0, 0, 1, -1, 0): ρ = 1 − 6·2/(5·24) = 0.9.
        assert!((rank_correlation(&x, &[1.0, 2.0, 4.0, 3.0, 5.0]) - 0.9).abs() < 1e-12);
        assert!(rank_correlation(&x[..2], &[1.0, 2.0]).is_nan());
    }
}
