//! The recording of an ensemble's pooled statistics (`DIR/aggregate.rrd`): series on the
//! timelines `window` (index of the 200-burst window) and `strain_ratio_permille`
//! (1000 ε/ε_c at the bin's centre), so that the viewer plots them against either.

use rerun::RecordingStream;

use crate::ensemble::{Aggregate, PooledGroup};

/// Logs `agg` to `rec` and flushes.
pub fn log_aggregate(
    rec: &RecordingStream,
    agg: &Aggregate,
) -> Result<(), rerun::RecordingStreamError> {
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
    // A flush that fails leaves what was written; aggregate.json is already complete.
    let _ = rec.flush_blocking();
    Ok(())
}
