//! The recording of an ensemble's pooled statistics (`DIR/aggregate.rrd`): series on the
//! timelines `window` (index of the 200-burst window) and `strain_ratio_permille`
//! (1000 ε/ε_c at the bin's centre), so that the viewer plots them against either.

use rerun::RecordingStream;

use crate::ensemble::{Aggregate, PooledGroup};

/// Logs `agg` to `rec` and flushes (a flush that fails or hangs is an error: the file is not
/// whole).
pub fn log_aggregate(rec: &RecordingStream, agg: &Aggregate) -> Result<(), crate::Error> {
    let series = |g: &PooledGroup| {
        [
            ("xi_pooled", g.xi_pooled),
            ("xi_mean", g.xi.mean),
            ("b_pooled", g.xi_pooled - 1.0),
            ("mean_distance_d0", g.mean_distance_d0.mean),
            ("mean_waiting_time_s", g.mean_waiting_time_s.mean),
            ("d2_mean", g.d2.mean),
            ("strain_ratio", g.strain_ratio.mean),
        ]
    };
    for w in &agg.windows {
        rec.set_time_sequence("window", w.index as i64);
        for (name, v) in series(w) {
            if v.is_finite() {
                rec.log(format!("windows/{name}"), &rerun::Scalars::new([v]))?;
            }
        }
    }
    rec.reset_time();
    for b in &agg.strain_bins {
        let centre = 0.5 * (b.strain_ratio_lo + b.strain_ratio_hi);
        rec.set_time_sequence("strain_ratio_permille", (centre * 1000.0).round() as i64);
        for (name, v) in series(b) {
            if v.is_finite() {
                rec.log(format!("strain_bins/{name}"), &rerun::Scalars::new([v]))?;
            }
        }
    }
    rec.reset_time();
    rec.log_static(
        "summary",
        &rerun::TextDocument::from_markdown(format!(
            "# Ensemble of {} samples\n\n| quantity | value |\n|---|---|\n\
             | bursts pooled | {} |\n| ξ all events, pooled | {:.3} ± {:.3} |\n\
             | ξ all events, per sample | {:.3} ± {:.3} |\n| peak strain | {:.5} ± {:.5} |\n\
             | peak stress | {:.2} ± {:.2} MPa |\n| band angle | {:.1} ± {:.1}° ({} samples) |\n\
             | fragments τ, μ, m*/m0 | {:.3}, {:.2}, {:.4} |\n",
            agg.samples,
            agg.bursts,
            agg.xi_all_pooled,
            agg.xi_all_pooled_se,
            agg.xi_all.mean,
            agg.xi_all.se,
            agg.peak_strain.mean,
            agg.peak_strain.se,
            agg.peak_stress_pa.mean * 1e-6,
            agg.peak_stress_pa.se * 1e-6,
            agg.band_angle_deg.mean,
            agg.band_angle_deg.se,
            agg.band_angle_deg.n,
            agg.tau_fragments,
            agg.mu_fragments,
            agg.m_star_fraction
        )),
    )?;
    flush(rec)
}

/// Flushes `rec`, bounded by [`super::FLUSH_TIMEOUT`]: what was logged is in the file, or
/// the error says it is not.
fn flush(rec: &RecordingStream) -> Result<(), crate::Error> {
    rec.flush_with_timeout(super::FLUSH_TIMEOUT)
        .map_err(|e| crate::Error::Recording(format!("cannot write the recording out: {e}")))
}

/// One point of a sweep for [`log_sweep`].
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPoint {
    /// How the point is labelled in the views (its directory and settings).
    pub label: String,
    /// The value of each swept key, as given on the command line.
    pub values: Vec<String>,
    /// `(metric, value, standard error)` of the reproduction table.
    pub metrics: Vec<(String, f64, f64)>,
}

/// Logs a sweep (`DIR/sweep.rrd`): for each metric and each swept key, a 2D plot
/// `sweep/<metric>/vs/<key>` of the metric (y) against the key's value (x; the values of a
/// key that is not a number are placed at 0, 1, 2, … in their order, named in the legend
/// document `sweep/axes`), each point labelled with its settings and with a vertical bar of
/// ± one standard error. Flushes.
pub fn log_sweep(
    rec: &RecordingStream,
    keys: &[String],
    points: &[SweepPoint],
) -> Result<(), crate::Error> {
    let mut legend = String::from("# Sweep axes\n\n");
    // x of each point for each key: the number itself, or the index of the word.
    let xs: Vec<Vec<f64>> = (0..keys.len())
        .map(|k| {
            let words: Vec<&str> = points.iter().map(|p| p.values[k].as_str()).collect();
            let numeric = words.iter().all(|w| w.parse::<f64>().is_ok());
            legend.push_str(&format!("- `{}`: ", keys[k]));
            if numeric {
                legend.push_str("its value\n");
                words.iter().map(|w| w.parse::<f64>().unwrap()).collect()
            } else {
                let mut distinct: Vec<&str> = Vec::new();
                for w in &words {
                    if !distinct.contains(w) {
                        distinct.push(w);
                    }
                }
                let names: Vec<String> = distinct
                    .iter()
                    .enumerate()
                    .map(|(i, w)| format!("{i} = {w}"))
                    .collect();
                legend.push_str(&format!("{}\n", names.join(", ")));
                words
                    .iter()
                    .map(|w| distinct.iter().position(|d| d == w).unwrap() as f64)
                    .collect()
            }
        })
        .collect();
    rec.log_static("sweep/axes", &rerun::TextDocument::from_markdown(legend))?;
    let Some(first) = points.first() else {
        return flush(rec);
    };
    for (m, (metric, _, _)) in first.metrics.iter().enumerate() {
        for (k, key) in keys.iter().enumerate() {
            let mut pos = Vec::new();
            let mut labels = Vec::new();
            let mut bars = Vec::new();
            for (p, point) in points.iter().enumerate() {
                let Some(&(_, v, se)) = point.metrics.get(m) else {
                    continue;
                };
                if !v.is_finite() {
                    continue;
                }
                let x = xs[k][p] as f32;
                pos.push([x, v as f32]);
                labels.push(point.label.clone());
                if se.is_finite() {
                    bars.push(vec![[x, (v - se) as f32], [x, (v + se) as f32]]);
                }
            }
            let path = format!("sweep/{metric}/vs/{key}");
            rec.log_static(
                path.as_str(),
                &rerun::Points2D::new(pos)
                    .with_labels(labels)
                    .with_radii([rerun::Radius::new_ui_points(5.0)]),
            )?;
            if !bars.is_empty() {
                rec.log_static(format!("{path}/se"), &rerun::LineStrips2D::new(bars))?;
            }
        }
    }
    flush(rec)
}
