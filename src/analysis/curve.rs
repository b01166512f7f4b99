//! Reading the stress–strain curve (paper §III, model.md §6): the peak `(ε_c, σ_c)`, Young's
//! modulus as the least-squares slope (faer) of `σ(ε)` on the rising branch between two
//! fractions of `σ_c`, and the visual yield point: the smallest strain from which `σ` stays
//! more than a fraction `δ` below the elastic line all the way to the peak.

use serde::Serialize;

use super::lsq::fit_line;

/// What the curve says.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CurveReading {
    /// Peak stress `σ_c`, Pa.
    pub peak_stress_pa: f64,
    /// Strain at the peak `ε_c`.
    pub peak_strain: f64,
    /// Index of the peak in the curve.
    pub peak_index: usize,
    /// Young's modulus from the elastic slope, Pa (NaN if the fit range has < 2 points).
    pub youngs_modulus_pa: f64,
    /// Strain intercept of the elastic line (its `σ = 0` strain).
    pub elastic_offset_strain: f64,
    /// Yield strain `ε_Y` (NaN when not found).
    pub yield_strain: f64,
    /// Stress at the yield point `σ_Y`, Pa (NaN when not found).
    pub yield_stress_pa: f64,
}

/// Reads a curve of `(strain, stress)` points in step order.
pub fn read_curve(
    strain: &[f64],
    stress: &[f64],
    fit_low: f64,
    fit_high: f64,
    deviation: f64,
) -> CurveReading {
    let n = strain.len().min(stress.len());
    if n == 0 {
        return CurveReading {
            peak_stress_pa: f64::NAN,
            peak_strain: f64::NAN,
            peak_index: 0,
            youngs_modulus_pa: f64::NAN,
            elastic_offset_strain: f64::NAN,
            yield_strain: f64::NAN,
            yield_stress_pa: f64::NAN,
        };
    }
    let peak_index = (0..n)
        .max_by(|&a, &b| stress[a].total_cmp(&stress[b]).then(b.cmp(&a)))
        .unwrap_or(0);
    let peak = stress[peak_index];
    let peak_strain = strain[peak_index];
    // The rising branch up to the peak, from its first point above `fit_high σ_c` back to
    // the last point below `fit_low σ_c`: early start-up waves are left out.
    let upper = (0..=peak_index.min(n.saturating_sub(1)))
        .find(|&i| stress[i] >= fit_high * peak)
        .unwrap_or(peak_index);
    let lower = (0..upper)
        .rev()
        .find(|&i| stress[i] <= fit_low * peak)
        .map_or(0, |i| i + 1);
    let (xs, ys): (Vec<f64>, Vec<f64>) = (lower..upper.max(lower))
        .map(|i| (strain[i], stress[i]))
        .unzip();
    let fit = fit_line(&xs, &ys, None);
    let (modulus, intercept) = fit.map_or((f64::NAN, f64::NAN), |f| (f.slope, f.intercept));
    let mut yield_index = None;
    if modulus.is_finite() && modulus > 0.0 {
        for i in (upper..=peak_index).rev() {
            let line = intercept + modulus * strain[i];
            if stress[i] < (1.0 - deviation) * line {
                yield_index = Some(i);
            } else {
                break;
            }
        }
    }
    CurveReading {
        peak_stress_pa: peak,
        peak_strain,
        peak_index,
        youngs_modulus_pa: modulus,
        elastic_offset_strain: if modulus.is_finite() {
            -intercept / modulus
        } else {
            f64::NAN
        },
        yield_strain: yield_index.map_or(f64::NAN, |i| strain[i]),
        yield_stress_pa: yield_index.map_or(f64::NAN, |i| stress[i]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_curve_reads_as_undefined() {
        let r = read_curve(&[], &[], 0.1, 0.5, 0.02);
        assert!(r.peak_stress_pa.is_nan() && r.youngs_modulus_pa.is_nan());
    }

    #[test]
    fn a_linear_then_rounded_curve_gives_its_modulus_peak_and_yield() {
        // σ = E ε up to ε = 1, then σ = E (ε − (ε − 1)²) up to the peak at ε = 1.5, then a drop.
        let e = 2.0e9;
        let strain: Vec<f64> = (0..=200).map(|i| i as f64 * 0.01).collect();
        let stress: Vec<f64> = strain
            .iter()
            .map(|&x| {
                if x <= 1.0 {
                    e * x
                } else if x <= 1.5 {
                    e * (x - (x - 1.0).powi(2))
                } else {
                    e * (1.25 - 4.0 * (x - 1.5))
                }
            })
            .collect();
        let r = read_curve(&strain, &stress, 0.1, 0.5, 0.02);
        assert!((r.youngs_modulus_pa - e).abs() < 1e-6 * e);
        assert!(r.elastic_offset_strain.abs() < 1e-9);
        assert_eq!(r.peak_strain, 1.5);
        assert!((r.peak_stress_pa - 1.25 * e).abs() < 1e-6 * e);
        // (ε − 1)² > 0.02 ε first at ε ≈ 1.1536, i.e. the grid point 1.16.
        assert!((r.yield_strain - 1.16).abs() < 1e-9, "{}", r.yield_strain);
    }
}
