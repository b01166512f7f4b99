//! Comparing two crackle recordings (e.g. made by two versions): the differences that matter
//! for the physics, read back from the recordings alone with Rerun's reader.
//!
//! From each recording: σ(ε) (`curves/stress_mpa` against `curves/strain`), its peak and the
//! modulus (slope between 10 % and 50 % of the peak, as in summary.json), the broken beams
//! and bursts of the burst table (`bursts/final/size`; in a recording without it, the live
//! `bursts/size`), `stats/xi_all` and the
//! windowed `stats/xi_window` series; and the set of entities (an older recording's
//! per-burst entities folded into one).

use serde::Serialize;

use super::entities;
use super::read::Recording;
use crate::analysis::curve::read_curve;

/// What a recording says about its run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RecordingDigest {
    /// The file.
    pub path: String,
    /// σ(ε) as (strain, stress in MPa), in step order.
    #[serde(skip)]
    pub curve: Vec<(f64, f64)>,
    /// Peak stress, MPa.
    pub peak_stress_mpa: f64,
    /// Strain at the peak.
    pub peak_strain: f64,
    /// Modulus from the curve, GPa.
    pub modulus_gpa: f64,
    /// Broken beams (sum of the burst sizes).
    pub broken_beams: f64,
    /// Bursts.
    pub bursts: f64,
    /// ξ of all events (NaN if not in the recording).
    pub xi_all: f64,
    /// ξ per window of consecutive bursts.
    pub xi_windows: Vec<f64>,
    /// Entity paths, with the per-burst entities folded into `sample/breaks/b*`.
    #[serde(skip)]
    pub entities: std::collections::BTreeSet<String>,
}

/// Reads the digest of a recording; a recording without a stress–strain curve is not a
/// crackle run (or was cut off before its first row).
pub fn digest(rec: &Recording) -> Result<RecordingDigest, crate::Error> {
    let stress = rec.scalars(entities::STRESS);
    let strain: std::collections::BTreeMap<i64, f64> =
        rec.scalars(entities::STRAIN).into_iter().collect();
    let curve: Vec<(f64, f64)> = stress
        .iter()
        .filter_map(|(step, s)| strain.get(step).map(|e| (*e, *s)))
        .collect();
    if curve.is_empty() {
        return Err(crate::Error::Format {
            path: rec.path().to_path_buf(),
            message: "no stress–strain curve (curves/stress_mpa and curves/strain) in the \
                      recording: not a crackle run, or cut off before its first row"
                .into(),
        });
    }
    let (eps, sig): (Vec<f64>, Vec<f64>) = curve.iter().copied().unzip();
    let reading = read_curve(&eps, &sig, 0.1, 0.5, 0.02);
    // Older recordings logged one entity per burst, `sample/breaks/bNNNNNN`, where crackle now
    // logs the one `sample/breaks`: folded into one name, so that their lists stay short.
    let entities = rec
        .entities()
        .into_iter()
        .map(|e| {
            if e.starts_with(&format!("{}/b", entities::BREAKS)) {
                format!("{}/b*", entities::BREAKS)
            } else {
                e
            }
        })
        .collect();
    // The burst table's bursts where the recording has them (a finished run), else the
    // live ones, one size per burst as it closed (a run cut short).
    let table = rec.scalars(entities::FINAL_SIZE);
    let (bursts, broken_beams) = if table.is_empty() {
        let live = rec.scalars(entities::BURST_SIZE);
        (live.len() as f64, live.iter().map(|(_, v)| v).sum())
    } else {
        (table.len() as f64, table.iter().map(|(_, v)| v).sum())
    };
    Ok(RecordingDigest {
        path: rec.path().display().to_string(),
        peak_stress_mpa: reading.peak_stress_pa,
        peak_strain: reading.peak_strain,
        // σ is in MPa here, so the slope is in MPa: ×1e-3 for GPa.
        modulus_gpa: reading.youngs_modulus_pa * 1e-3,
        broken_beams,
        bursts,
        xi_all: rec
            .scalars(entities::XI_ALL)
            .last()
            .map_or(f64::NAN, |(_, v)| *v),
        xi_windows: rec
            .scalars(entities::XI_WINDOW)
            .into_iter()
            .map(|(_, v)| v)
            .collect(),
        curve,
        entities,
    })
}

/// Tolerances of a comparison.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Tolerances {
    /// Largest difference of σ on the common strain grid, relative to A's peak stress.
    pub stress_max: f64,
    /// RMS difference of σ on the grid, relative to A's peak stress.
    pub stress_rms: f64,
    /// Relative difference of the peak stress, the peak strain and the modulus.
    pub peak: f64,
    /// Relative difference of the broken-beam and burst counts.
    pub counts: f64,
    /// Absolute difference of ξ of all events, and the largest of the windowed ξ.
    pub xi: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            stress_max: 0.05,
            stress_rms: 0.01,
            peak: 0.01,
            counts: 0.05,
            xi: 0.05,
        }
    }
}

/// One compared quantity.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// What.
    pub quantity: &'static str,
    /// In A.
    pub a: f64,
    /// In B.
    pub b: f64,
    /// The difference as tested (relative or absolute, see `tolerance`).
    pub difference: f64,
    /// The tolerance it was tested against.
    pub tolerance: f64,
    /// Whether it is within the tolerance (NaN on both sides counts as equal).
    pub ok: bool,
}

/// The outcome of comparing two recordings.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// Digest of A.
    pub a: RecordingDigest,
    /// Digest of B.
    pub b: RecordingDigest,
    /// The quantities.
    pub rows: Vec<Row>,
    /// Entities only in A.
    pub only_in_a: Vec<String>,
    /// Entities only in B.
    pub only_in_b: Vec<String>,
    /// The tolerances used.
    pub tolerances: Tolerances,
    /// Whether everything is within tolerance and the entity sets agree.
    pub within_tolerance: bool,
}

/// `σ(ε)` of `curve` (strain non-decreasing) at `e`, linearly interpolated.
fn interpolate(curve: &[(f64, f64)], e: f64) -> f64 {
    let k = curve.partition_point(|p| p.0 < e);
    if k == 0 {
        return curve.first().map_or(f64::NAN, |p| p.1);
    }
    if k == curve.len() {
        return curve[k - 1].1;
    }
    let (p, q) = (curve[k - 1], curve[k]);
    if q.0 == p.0 {
        q.1
    } else {
        p.1 + (q.1 - p.1) * (e - p.0) / (q.0 - p.0)
    }
}

fn rel(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a - b).abs() / a.abs().max(b.abs())
    }
}

/// Compares `a` with `b`.
pub fn compare(a: RecordingDigest, b: RecordingDigest, tol: Tolerances) -> Comparison {
    // The common strain grid: 200 points over the strains both curves reach.
    let top = a
        .curve
        .last()
        .map_or(0.0, |p| p.0)
        .min(b.curve.last().map_or(0.0, |p| p.0));
    let scale = a.peak_stress_mpa.abs().max(f64::MIN_POSITIVE);
    let (mut max_d, mut sum_sq, mut n) = (0.0f64, 0.0, 0usize);
    if top > 0.0 {
        for i in 0..=200 {
            let e = top * i as f64 / 200.0;
            let d = interpolate(&a.curve, e) - interpolate(&b.curve, e);
            max_d = max_d.max(d.abs());
            sum_sq += d * d;
            n += 1;
        }
    }
    let (max_rel, rms_rel) = if n == 0 || a.curve.is_empty() || b.curve.is_empty() {
        (f64::INFINITY, f64::INFINITY)
    } else {
        (max_d / scale, (sum_sq / n as f64).sqrt() / scale)
    };
    let xi_window_diff = if a.xi_windows.len() == b.xi_windows.len() {
        a.xi_windows
            .iter()
            .zip(&b.xi_windows)
            .map(|(x, y)| if x == y { 0.0 } else { (x - y).abs() })
            .fold(0.0, f64::max)
    } else {
        f64::INFINITY
    };
    let row = |quantity, a: f64, b: f64, difference: f64, tolerance: f64| Row {
        quantity,
        a,
        b,
        difference,
        tolerance,
        ok: (a.is_nan() && b.is_nan()) || difference <= tolerance,
    };
    let abs = |x: f64, y: f64| if x == y { 0.0 } else { (x - y).abs() };
    let rows = vec![
        row(
            "σ(ε) max |Δσ| / σ_c(A)",
            f64::NAN,
            f64::NAN,
            max_rel,
            tol.stress_max,
        ),
        row(
            "σ(ε) RMS Δσ / σ_c(A)",
            f64::NAN,
            f64::NAN,
            rms_rel,
            tol.stress_rms,
        ),
        row(
            "peak stress (MPa)",
            a.peak_stress_mpa,
            b.peak_stress_mpa,
            rel(a.peak_stress_mpa, b.peak_stress_mpa),
            tol.peak,
        ),
        row(
            "peak strain",
            a.peak_strain,
            b.peak_strain,
            rel(a.peak_strain, b.peak_strain),
            tol.peak,
        ),
        row(
            "modulus (GPa)",
            a.modulus_gpa,
            b.modulus_gpa,
            rel(a.modulus_gpa, b.modulus_gpa),
            tol.peak,
        ),
        row(
            "broken beams",
            a.broken_beams,
            b.broken_beams,
            rel(a.broken_beams, b.broken_beams),
            tol.counts,
        ),
        row(
            "bursts",
            a.bursts,
            b.bursts,
            rel(a.bursts, b.bursts),
            tol.counts,
        ),
        row(
            "ξ all events",
            a.xi_all,
            b.xi_all,
            abs(a.xi_all, b.xi_all),
            tol.xi,
        ),
        row(
            "windowed ξ, max |Δξ| (windows)",
            a.xi_windows.len() as f64,
            b.xi_windows.len() as f64,
            xi_window_diff,
            tol.xi,
        ),
    ];
    // Rows whose A and B are both NaN (σ rows) are judged on the difference alone.
    let rows: Vec<Row> = rows
        .into_iter()
        .map(|r| {
            let ok = if r.quantity.starts_with("σ(ε)") {
                r.difference <= r.tolerance
            } else {
                r.ok
            };
            Row { ok, ..r }
        })
        .collect();
    let only_in_a: Vec<String> = a.entities.difference(&b.entities).cloned().collect();
    let only_in_b: Vec<String> = b.entities.difference(&a.entities).cloned().collect();
    let within_tolerance =
        rows.iter().all(|r| r.ok) && only_in_a.is_empty() && only_in_b.is_empty();
    Comparison {
        a,
        b,
        rows,
        only_in_a,
        only_in_b,
        tolerances: tol,
        within_tolerance,
    }
}

impl Comparison {
    /// The comparison as a text table.
    pub fn table(&self) -> String {
        let mut out = format!("A: {}\nB: {}\n\n", self.a.path, self.b.path);
        out.push_str(&format!(
            "{:<34} {:>14} {:>14} {:>12} {:>10}  {}\n",
            "quantity", "A", "B", "difference", "tolerance", "ok"
        ));
        let num = |x: f64| {
            if x.is_nan() {
                "-".to_string()
            } else {
                format!("{x:.6}")
            }
        };
        for r in &self.rows {
            out.push_str(&format!(
                "{:<34} {:>14} {:>14} {:>12} {:>10}  {}\n",
                r.quantity,
                num(r.a),
                num(r.b),
                format!("{:.3e}", r.difference),
                format!("{:.1e}", r.tolerance),
                if r.ok { "yes" } else { "NO" }
            ));
        }
        for (side, list) in [("A", &self.only_in_a), ("B", &self.only_in_b)] {
            if !list.is_empty() {
                out.push_str(&format!("entities only in {side}: {}\n", list.join(", ")));
            }
        }
        out.push_str(if self.within_tolerance {
            "\nwithin tolerance\n"
        } else {
            "\nBEYOND TOLERANCE\n"
        });
        out
    }
}
