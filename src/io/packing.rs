//! `packing.csv` and `packing.json`: the sedimented sample, read back to the same bits.

use std::path::Path;

use nalgebra::Vector3;
use serde::Serialize;

use super::rows::{PackingRow, read_rows, to_csv};
use super::{prepare_out_dir, write_atomic};
use crate::error::{Error, Result};
use crate::sample::{Packing, PackingStats, SedimentationReport};

/// Header of `packing.csv`: one grain a row, lengths in metres.
pub const PACKING_HEADER: &str = "id,x,y,z,radius";

/// `packing.csv`: `id,x,y,z,radius`, metres, shortest round-trip decimal form of each `f64`
/// (so reading it back gives the same bits).
pub fn packing_csv(packing: &Packing) -> String {
    to_csv(
        PACKING_HEADER,
        packing
            .positions
            .iter()
            .zip(&packing.radii)
            .enumerate()
            .map(|(i, (p, &r))| PackingRow {
                id: i,
                x: p.x.into(),
                y: p.y.into(),
                z: p.z.into(),
                radius: r.into(),
            }),
    )
}

/// Metadata of a sample: what `packing.json` holds.
#[derive(Debug, Clone, Serialize)]
pub struct PackingMeta<'a> {
    /// crackle's version.
    pub crackle_version: &'static str,
    /// Seed of the sample.
    pub seed: u64,
    /// Preset the configuration started from.
    pub preset: &'static str,
    /// Length unit of the `_rmin` values, metres.
    pub r_min_m: f64,
    /// Cylinder diameter, metres.
    pub diameter_m: f64,
    /// Cylinder height, metres.
    pub height_m: f64,
    /// `σ_R` of the radius distribution.
    pub sigma_r: f64,
    /// Wall-clock seconds the sample took.
    pub wall_secs: f64,
    /// The statistics (flattened into the top level).
    #[serde(flatten)]
    pub stats: &'a PackingStats,
    /// What the sedimentation did.
    pub sedimentation: &'a SedimentationReport,
}

/// What `read_packing` needs of `packing.json`: the cylinder, and the grain count as a check
/// of the table (absent in the files of an older crackle).
#[derive(serde::Deserialize)]
struct SampleJson {
    diameter_m: f64,
    height_m: f64,
    r_min_m: f64,
    particles: Option<u64>,
}

/// Writes `DIR/packing.csv` and `DIR/packing.json`.
pub fn write_packing(dir: &Path, packing: &Packing, meta: &PackingMeta) -> Result<()> {
    prepare_out_dir(dir)?;
    let json = serde_json::to_string_pretty(meta).expect("metadata serialises");
    write_atomic(&dir.join("packing.csv"), packing_csv(packing).as_bytes())?;
    write_atomic(&dir.join("packing.json"), format!("{json}\n").as_bytes())
}

/// Reads a packing back from `DIR/packing.csv` and the cylinder from `DIR/packing.json`.
pub fn read_packing(dir: &Path) -> Result<Packing> {
    let json_path = dir.join("packing.json");
    let meta: SampleJson = super::read_json(&json_path, "a sample's packing.json")?;
    for (key, v) in [
        ("diameter_m", meta.diameter_m),
        ("height_m", meta.height_m),
        ("r_min_m", meta.r_min_m),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(Error::Format {
                path: json_path,
                message: format!("key `{key}`: expected a positive number, found {v}"),
            });
        }
    }
    let (diameter_m, height_m, r_min_m) = (meta.diameter_m, meta.height_m, meta.r_min_m);

    let csv_path = dir.join("packing.csv");
    let rows: Vec<PackingRow> = read_rows(&csv_path, PACKING_HEADER)?;
    let mut packing = Packing {
        positions: Vec::with_capacity(rows.len()),
        radii: Vec::with_capacity(rows.len()),
        diameter_m,
        height_m,
        r_min_m,
    };
    for (row, cells) in rows.iter().enumerate() {
        let line = row + 2;
        let bad = |message: String| Error::Format {
            path: csv_path.clone(),
            message: format!("line {line}: {message}"),
        };
        for (name, x) in [
            ("x", cells.x),
            ("y", cells.y),
            ("z", cells.z),
            ("radius", cells.radius),
        ] {
            if !x.0.is_finite() {
                return Err(bad(format!("column `{name}`: expected a finite number")));
            }
        }
        // Grains are numbered 0, 1, 2, … in the order they settled: a duplicate or a gap is a
        // table spliced or edited by hand.
        if cells.id != row {
            return Err(bad(format!(
                "column `id`: expected {row} (ids are 0, 1, 2, … in order), found {}",
                cells.id
            )));
        }
        let r = cells.radius.0;
        // Sedimentation draws every radius in [R_min, R_max]: 1e-9 of slack for the decimal
        // round trip.
        if r < r_min_m * (1.0 - 1e-9) {
            return Err(bad(format!(
                "column `radius`: {r} m is below r_min_m = {r_min_m} m of packing.json"
            )));
        }
        packing
            .positions
            .push(Vector3::new(cells.x.0, cells.y.0, cells.z.0));
        packing.radii.push(r);
    }
    if packing.is_empty() {
        return Err(Error::Format {
            path: csv_path,
            message: "no grains".into(),
        });
    }
    // A table cut at a line boundary reads as a smaller sample: the count in packing.json says.
    if let Some(listed) = meta.particles
        && listed != packing.len() as u64
    {
        return Err(Error::Format {
            path: csv_path,
            message: format!(
                "{} grains, but packing.json lists `particles` = {listed}: the table was cut \
                 short or belongs to another sample",
                packing.len()
            ),
        });
    }
    // A packing must be what sedimentation makes: grains inside the cylinder of
    // packing.json, not overlapping (1e-6 R_min of slack for the decimal round trip).
    let tol = 1e-6 * r_min_m;
    let half = 0.5 * diameter_m;
    for (i, (p, &r)) in packing.positions.iter().zip(&packing.radii).enumerate() {
        let out = ((p.x * p.x + p.y * p.y).sqrt() + r - half)
            .max(r - p.z)
            .max(p.z + r - height_m);
        if out > tol {
            return Err(Error::Format {
                path: csv_path,
                message: format!(
                    "line {}: grain {i} sticks out of the cylinder of packing.json (diameter_m \
                     {diameter_m}, height_m {height_m}) by {:.3e} m; expected every grain inside",
                    i + 2,
                    out
                ),
            });
        }
    }
    let (overlap, _) = packing.worst_overlap_and_protrusion();
    if overlap > 1e-6 {
        return Err(Error::Format {
            path: csv_path,
            message: format!(
                "grains overlap by up to {overlap:.3e} R_min; expected spheres that do not \
                 overlap (≤ 1e-6 R_min)"
            ),
        });
    }
    Ok(packing)
}
