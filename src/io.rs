//! Files: the packing table and its metadata. Every file is written to a temporary name
//! beside its destination and renamed into place when complete, so an interrupted or failed
//! write never leaves half a file, and never replaces an earlier result with one.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::sample::{Packing, PackingStats, SedimentationReport};

/// Header of `packing.csv`: one grain a row, lengths in metres.
pub const PACKING_HEADER: &str = "id,x,y,z,radius";

fn io_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Creates `dir` (and its parents) if needed and checks that files can be written in it.
pub fn prepare_out_dir(dir: &Path) -> Result<()> {
    fs::create_dir_all(dir).map_err(|e| io_err(dir, format!("cannot create directory: {e}")))?;
    let probe = dir.join(".crackle-write-test");
    fs::write(&probe, b"").map_err(|e| io_err(dir, format!("directory is not writable: {e}")))?;
    let _ = fs::remove_file(&probe);
    Ok(())
}

/// Writes `bytes` to `path` through a temporary file and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = temp_name(path);
    let result = (|| {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = fs::remove_file(&tmp);
        io_err(path, format!("cannot write: {e}"))
    })
}

fn temp_name(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

/// `packing.csv`: `id,x,y,z,radius`, metres, shortest round-trip decimal form of each `f64`
/// (so reading it back gives the same bits).
pub fn packing_csv(packing: &Packing) -> String {
    let mut s = String::with_capacity(packing.len() * 100);
    s.push_str(PACKING_HEADER);
    s.push('\n');
    for (i, (p, r)) in packing.positions.iter().zip(&packing.radii).enumerate() {
        s.push_str(&format!("{i},{},{},{},{}\n", p.x, p.y, p.z, r));
    }
    s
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
    let text = fs::read_to_string(&json_path).map_err(|e| io_err(&json_path, e))?;
    let meta: serde_json::Value = serde_json::from_str(&text).map_err(|e| Error::Format {
        path: json_path.clone(),
        message: format!("not valid JSON: {e}"),
    })?;
    let num = |key: &str| -> Result<f64> {
        meta.get(key)
            .and_then(|v| v.as_f64())
            .filter(|v| v.is_finite() && *v > 0.0)
            .ok_or_else(|| Error::Format {
                path: json_path.clone(),
                message: format!("key `{key}`: expected a positive number"),
            })
    };
    let (diameter_m, height_m, r_min_m) = (num("diameter_m")?, num("height_m")?, num("r_min_m")?);

    let csv_path = dir.join("packing.csv");
    let mut reader = csv::Reader::from_path(&csv_path).map_err(|e| io_err(&csv_path, e))?;
    let header = reader.headers().map_err(|e| io_err(&csv_path, e))?.clone();
    if header.iter().collect::<Vec<_>>().join(",") != PACKING_HEADER {
        return Err(Error::Format {
            path: csv_path,
            message: format!("header must be `{PACKING_HEADER}`"),
        });
    }
    let mut packing = Packing {
        positions: Vec::new(),
        radii: Vec::new(),
        diameter_m,
        height_m,
        r_min_m,
    };
    for (row, record) in reader.records().enumerate() {
        let line = row + 2;
        let record = record.map_err(|e| Error::Format {
            path: csv_path.clone(),
            message: format!("line {line}: {e}"),
        })?;
        let field = |k: usize| -> Result<f64> {
            let name = header.get(k).unwrap_or("?");
            record
                .get(k)
                .and_then(|s| s.trim().parse::<f64>().ok())
                .filter(|v| v.is_finite())
                .ok_or_else(|| Error::Format {
                    path: csv_path.clone(),
                    message: format!("line {line}: column `{name}`: expected a finite number"),
                })
        };
        if record.len() != 5 {
            return Err(Error::Format {
                path: csv_path.clone(),
                message: format!("line {line}: expected 5 columns, found {}", record.len()),
            });
        }
        // Grains are numbered 0, 1, 2, … in the order they settled: a duplicate or a gap is a
        // table spliced or edited by hand.
        let id = field(0)?;
        if id != row as f64 {
            return Err(Error::Format {
                path: csv_path.clone(),
                message: format!(
                    "line {line}: column `id`: expected {row} (ids are 0, 1, 2, … in order), \
                     found {id}"
                ),
            });
        }
        let r = field(4)?;
        // Sedimentation draws every radius in [R_min, R_max]: 1e-9 of slack for the decimal
        // round trip.
        if r < r_min_m * (1.0 - 1e-9) {
            return Err(Error::Format {
                path: csv_path.clone(),
                message: format!(
                    "line {line}: column `radius`: {r} m is below r_min_m = {r_min_m} m of \
                     packing.json"
                ),
            });
        }
        packing
            .positions
            .push(Vector3::new(field(1)?, field(2)?, field(3)?));
        packing.radii.push(r);
    }
    if packing.is_empty() {
        return Err(Error::Format {
            path: csv_path,
            message: "no grains".into(),
        });
    }
    // A table cut at a line boundary reads as a smaller sample: the count in packing.json says.
    if let Some(listed) = meta.get("particles")
        && listed.as_u64() != Some(packing.len() as u64)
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

/// The bonded sample as a LAMMPS data file for `atom_style bpm/sphere` (SI units): one atom
/// type, one bond type; `Atoms` rows are `atom-ID molecule-ID atom-type diameter density x y z`,
/// `Bonds` rows `bond-ID bond-type atom1 atom2` (ids from 1). Only intact beams are listed.
pub fn lammps_data(
    packing: &Packing,
    net: &crate::bonds::network::BeamNetwork,
    density: f64,
) -> String {
    let mut s = String::with_capacity(packing.len() * 120 + net.len() * 40);
    let half = 0.5 * packing.diameter_m;
    let r_max = packing.radii.iter().cloned().fold(0.0, f64::max);
    let intact: Vec<usize> = (0..net.len()).filter(|&k| net.intact[k]).collect();
    s.push_str("crackle bonded sample (atom_style bpm/sphere, SI units)\n\n");
    s.push_str(&format!(
        "{} atoms\n{} bonds\n1 atom types\n1 bond types\n\n",
        packing.len(),
        intact.len()
    ));
    s.push_str(&format!(
        "{} {} xlo xhi\n{} {} ylo yhi\n{} {} zlo zhi\n\n",
        -half - r_max,
        half + r_max,
        -half - r_max,
        half + r_max,
        -r_max,
        packing.height_m + r_max
    ));
    s.push_str("Atoms # bpm/sphere\n\n");
    for (i, (p, r)) in packing.positions.iter().zip(&packing.radii).enumerate() {
        s.push_str(&format!(
            "{} 1 1 {} {} {} {} {}\n",
            i + 1,
            2.0 * r,
            density,
            p.x,
            p.y,
            p.z
        ));
    }
    s.push_str("\nBonds\n\n");
    for (id, &k) in intact.iter().enumerate() {
        s.push_str(&format!("{} 1 {} {}\n", id + 1, net.a[k] + 1, net.b[k] + 1));
    }
    s
}

/// The bonded sample as a legacy VTK poly-data file for ParaView: grain centres as points
/// with their radius, beams as lines.
pub fn vtk_polydata(packing: &Packing, net: &crate::bonds::network::BeamNetwork) -> String {
    let mut s = String::with_capacity(packing.len() * 80 + net.len() * 24);
    let intact: Vec<usize> = (0..net.len()).filter(|&k| net.intact[k]).collect();
    s.push_str(
        "# vtk DataFile Version 3.0\ncrackle bonded sample (SI units)\nASCII\nDATASET POLYDATA\n",
    );
    s.push_str(&format!("POINTS {} double\n", packing.len()));
    for p in &packing.positions {
        s.push_str(&format!("{} {} {}\n", p.x, p.y, p.z));
    }
    s.push_str(&format!("LINES {} {}\n", intact.len(), 3 * intact.len()));
    for &k in &intact {
        s.push_str(&format!("2 {} {}\n", net.a[k], net.b[k]));
    }
    s.push_str(&format!(
        "POINT_DATA {}\nSCALARS radius double 1\nLOOKUP_TABLE default\n",
        packing.len()
    ));
    for r in &packing.radii {
        s.push_str(&format!("{r}\n"));
    }
    s
}

/// Header of `stress_strain.csv` (units in docs/outputs.md).
pub const STRESS_STRAIN_HEADER: &str =
    "step,time_s,strain,stress_pa,damage,broken_beams,kinetic_energy_j,contact_pairs";
/// Header of `breaks.csv`.
pub const BREAKS_HEADER: &str =
    "step,time_s,strain,beam,grain_a,grain_b,x,y,z,dominant,energy_j,burst";
/// Header of `bursts.csv`.
pub const BURSTS_HEADER: &str =
    "id,size,first_step,last_step,time_s,duration_s,energy_j,waiting_time_s,x,y,z,strain";
/// Header of `fragments.csv`.
pub const FRAGMENTS_HEADER: &str = "id,particles,mass_kg,mass_fraction,x,y,z";

/// A float as the shortest decimal that reads back to the same bits; empty for NaN.
fn num(x: f64) -> String {
    if x.is_nan() {
        String::new()
    } else {
        format!("{x}")
    }
}

/// `stress_strain.csv`.
pub fn stress_strain_csv(curve: &[crate::compression::StressPoint]) -> String {
    let mut s = String::with_capacity(curve.len() * 120);
    s.push_str(STRESS_STRAIN_HEADER);
    s.push('\n');
    for p in curve {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{}\n",
            p.step,
            num(p.time_s),
            num(p.strain),
            num(p.stress_pa),
            num(p.damage),
            p.broken_beams,
            num(p.kinetic_energy_j),
            p.contact_pairs
        ));
    }
    s
}

/// `breaks.csv`: one row per broken beam, in time order, with the burst it belongs to.
pub fn breaks_csv(
    run: &crate::experiment::RunResult,
    compression: &crate::compression::Compression,
) -> String {
    let net = &compression.engine.net;
    let dt = compression.engine.dt;
    let breaks = &run.record.breaks;
    let mut burst_of = vec![0usize; breaks.len()];
    for b in &run.bursts {
        for slot in &mut burst_of[b.first_break..b.first_break + b.size] {
            *slot = b.id;
        }
    }
    let mut s = String::with_capacity(breaks.len() * 160);
    s.push_str(BREAKS_HEADER);
    s.push('\n');
    for (b, burst) in breaks.iter().zip(burst_of) {
        let k = b.beam as usize;
        let dominant = match b.dominant {
            crate::bonds::beam::Dominant::Stretching => "stretching",
            crate::bonds::beam::Dominant::Bending => "bending",
        };
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{dominant},{},{burst}\n",
            b.step,
            num(b.step as f64 * dt),
            num(compression.strain_at(b.step as f64)),
            b.beam,
            net.a[k],
            net.b[k],
            num(b.midpoint[0]),
            num(b.midpoint[1]),
            num(b.midpoint[2]),
            num(b.energy_j),
        ));
    }
    s
}

/// `bursts.csv`.
pub fn bursts_csv(bursts: &[crate::analysis::bursts::Burst]) -> String {
    let mut s = String::with_capacity(bursts.len() * 160);
    s.push_str(BURSTS_HEADER);
    s.push('\n');
    for b in bursts {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{}\n",
            b.id,
            b.size,
            b.first_step,
            b.last_step,
            num(b.time_s),
            num(b.duration_s),
            num(b.energy_j),
            num(b.waiting_time_s),
            num(b.position[0]),
            num(b.position[1]),
            num(b.position[2]),
            num(b.strain)
        ));
    }
    s
}

/// Header of `grains.csv`: one grain a row, at its position at the start of the loading.
pub const GRAINS_HEADER: &str = "id,x,y,z,radius,role,fragment";

/// `grains.csv`: each grain's initial position and radius (m), its role in the loading
/// (`free`, `bottom`, `top`) and the fragment it belongs to at the end (the id of
/// `fragments.csv`): the reassembled sample of the paper's Fig. 4.
pub fn grains_csv(
    compression: &crate::compression::Compression,
    fragments: &crate::analysis::fragments::Fragments,
) -> String {
    use crate::compression::Role;
    let p = &compression.initial_positions;
    let r = &compression.engine.bodies.radius;
    let mut s = String::with_capacity(p.len() * 90);
    s.push_str(GRAINS_HEADER);
    s.push('\n');
    for i in 0..p.len() {
        let role = match compression.roles[i] {
            Role::Free => "free",
            Role::Bottom => "bottom",
            Role::Top => "top",
        };
        s.push_str(&format!(
            "{i},{},{},{},{},{role},{}\n",
            num(p[i].x),
            num(p[i].y),
            num(p[i].z),
            num(r[i]),
            fragments.of_grain[i]
        ));
    }
    s
}

/// What `grains.csv` holds: each grain's initial position (m), radius (m) and fragment id.
#[derive(Debug, Clone, PartialEq)]
pub struct GrainTable {
    /// Positions at the start of the loading, m.
    pub positions: Vec<Vector3<f64>>,
    /// Radii, m.
    pub radii: Vec<f64>,
    /// Fragment of each grain at the end (ids of fragments.csv).
    pub fragment: Vec<usize>,
    /// Role of each grain in the loading.
    pub role: Vec<crate::compression::Role>,
}

/// Reads `grains.csv`.
pub fn read_grains(path: &Path) -> Result<GrainTable> {
    let rows = read_table(path, GRAINS_HEADER)?;
    let mut t = GrainTable {
        positions: Vec::with_capacity(rows.len()),
        radii: Vec::with_capacity(rows.len()),
        fragment: Vec::with_capacity(rows.len()),
        role: Vec::with_capacity(rows.len()),
    };
    for (i, r) in rows.iter().enumerate() {
        let f = |c: &str| field::<f64>(path, GRAINS_HEADER, r, i + 2, c);
        t.positions.push(Vector3::new(f("x")?, f("y")?, f("z")?));
        t.radii.push(f("radius")?);
        t.fragment
            .push(field::<usize>(path, GRAINS_HEADER, r, i + 2, "fragment")?);
        let role = field::<String>(path, GRAINS_HEADER, r, i + 2, "role")?;
        t.role.push(match role.as_str() {
            "free" => crate::compression::Role::Free,
            "bottom" => crate::compression::Role::Bottom,
            "top" => crate::compression::Role::Top,
            other => {
                return Err(Error::Format {
                    path: path.to_path_buf(),
                    message: format!(
                        "line {}: column `role`: expected free, bottom or top, found `{other}`",
                        i + 2
                    ),
                });
            }
        });
    }
    Ok(t)
}

/// The grains `(grain_a, grain_b)` of every broken beam in `breaks.csv`.
pub fn read_broken_pairs(path: &Path) -> Result<Vec<(usize, usize)>> {
    let rows = read_table(path, BREAKS_HEADER)?;
    rows.iter()
        .enumerate()
        .map(|(i, r)| {
            Ok((
                field::<usize>(path, BREAKS_HEADER, r, i + 2, "grain_a")?,
                field::<usize>(path, BREAKS_HEADER, r, i + 2, "grain_b")?,
            ))
        })
        .collect()
}

/// `fragments.csv`, by decreasing mass.
pub fn fragments_csv(fragments: &crate::analysis::fragments::Fragments) -> String {
    let mut s = String::with_capacity(fragments.list.len() * 100);
    s.push_str(FRAGMENTS_HEADER);
    s.push('\n');
    for f in &fragments.list {
        s.push_str(&format!(
            "{},{},{},{},{},{},{}\n",
            f.id,
            f.particles,
            num(f.mass_kg),
            num(f.mass_fraction),
            num(f.centre[0]),
            num(f.centre[1]),
            num(f.centre[2])
        ));
    }
    s
}

/// The run's resolved settings in its directory: every parameter, as `crackle config`
/// prints them (what `crackle analyze` and `crackle versus-paper` read back).
pub const CONFIG_FILE: &str = "config.toml";

/// Writes `config` as `dir/config.toml`.
pub fn write_config(dir: &Path, config: &crate::Config) -> Result<()> {
    write_atomic(&dir.join(CONFIG_FILE), config.to_toml().as_bytes())
}

/// Reads a configuration written by [`write_config`] (laid over its preset, validated).
pub fn read_config(path: &Path) -> Result<crate::Config> {
    let text = fs::read_to_string(path).map_err(|e| io_err(path, format!("cannot read: {e}")))?;
    Ok(crate::Config::resolve(
        Some((&path.display().to_string(), &text)),
        &crate::Overrides::default(),
    )?)
}

/// Writes the run's tables and `summary.json` into `dir`.
pub fn write_run(
    dir: &Path,
    run: &crate::experiment::RunResult,
    compression: &crate::compression::Compression,
) -> Result<()> {
    prepare_out_dir(dir)?;
    write_atomic(
        &dir.join("stress_strain.csv"),
        stress_strain_csv(&run.record.curve).as_bytes(),
    )?;
    write_atomic(
        &dir.join("breaks.csv"),
        breaks_csv(run, compression).as_bytes(),
    )?;
    write_atomic(&dir.join("bursts.csv"), bursts_csv(&run.bursts).as_bytes())?;
    write_atomic(
        &dir.join("fragments.csv"),
        fragments_csv(&run.fragments).as_bytes(),
    )?;
    write_atomic(
        &dir.join("grains.csv"),
        grains_csv(compression, &run.fragments).as_bytes(),
    )?;
    let records: Vec<crate::analysis::crackling::BurstRecord> =
        run.bursts.iter().map(Into::into).collect();
    write_stats(dir, &records, &run.stats)?;
    write_json(&dir.join("summary.json"), &run.summary)
}

/// Writes `value` as pretty JSON (NaN as `null`) to `path`, atomically.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    let json = serde_json::to_string_pretty(value).expect("crackle's reports serialise");
    write_atomic(path, format!("{json}\n").as_bytes())
}

/// Header of `windows.csv` and `strain_bins.csv`.
pub const WINDOWS_HEADER: &str = "index,events,mean_strain,strain_lo,strain_hi,xi,xi_se,b_value,mean_size,mean_waiting_time_s,mean_distance_d0,d2,d2_se";
/// Header of `correlation.csv`.
pub const CORRELATION_HEADER: &str = "window,mean_strain,r_m,c";
/// Header of `burst_series.csv`.
pub const BURST_SERIES_HEADER: &str = "id,strain,size,moving_average_size";

/// `windows.csv` / `strain_bins.csv`.
pub fn windows_csv(windows: &[crate::analysis::crackling::Window]) -> String {
    let mut s = String::from(WINDOWS_HEADER);
    s.push('\n');
    for w in windows {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            w.index,
            w.events,
            num(w.mean_strain),
            num(w.strain_lo),
            num(w.strain_hi),
            num(w.xi),
            num(w.xi_se),
            num(w.b_value),
            num(w.mean_size),
            num(w.mean_waiting_time_s),
            num(w.mean_distance_d0),
            num(w.d2),
            num(w.d2_se)
        ));
    }
    s
}

/// `burst_series.csv`: each burst's strain and size with the moving average of the size.
pub fn burst_series_csv(
    bursts: &[crate::analysis::crackling::BurstRecord],
    stats: &crate::analysis::crackling::CracklingStats,
) -> String {
    let mut s = String::from(BURST_SERIES_HEADER);
    s.push('\n');
    for (i, (b, m)) in bursts.iter().zip(&stats.moving_average_size).enumerate() {
        s.push_str(&format!("{i},{},{},{}\n", num(b.strain), b.size, num(*m)));
    }
    s
}

/// Writes the statistics' tables into `dir`.
pub fn write_stats(
    dir: &Path,
    bursts: &[crate::analysis::crackling::BurstRecord],
    stats: &crate::analysis::crackling::CracklingStats,
) -> Result<()> {
    write_atomic(
        &dir.join("windows.csv"),
        windows_csv(&stats.windows).as_bytes(),
    )?;
    write_atomic(
        &dir.join("strain_bins.csv"),
        windows_csv(&stats.strain_bins).as_bytes(),
    )?;
    let mut c = String::from(CORRELATION_HEADER);
    c.push('\n');
    for (w, values) in stats.windows.iter().zip(&stats.correlation) {
        for (r, v) in stats.correlation_radii.iter().zip(values) {
            c.push_str(&format!(
                "{},{},{},{}\n",
                w.index,
                num(w.mean_strain),
                num(*r),
                num(*v)
            ));
        }
    }
    write_atomic(&dir.join("correlation.csv"), c.as_bytes())?;
    write_atomic(
        &dir.join("burst_series.csv"),
        burst_series_csv(bursts, stats).as_bytes(),
    )
}

/// Reads a CSV table with the given header into rows of fields, with errors naming the
/// file, line and column.
fn read_table(path: &Path, header: &str) -> Result<Vec<Vec<String>>> {
    let text = fs::read_to_string(path).map_err(|e| io_err(path, format!("cannot read: {e}")))?;
    let mut lines = text.lines();
    let found = lines.next().unwrap_or("");
    if found.trim() != header {
        return Err(Error::Format {
            path: path.to_path_buf(),
            message: format!("line 1: expected the header `{header}`, found `{found}`"),
        });
    }
    let columns = header.split(',').count();
    lines
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            let fields: Vec<String> = l.split(',').map(|f| f.trim().to_string()).collect();
            if fields.len() != columns {
                return Err(Error::Format {
                    path: path.to_path_buf(),
                    message: format!(
                        "line {}: expected {columns} fields, found {}",
                        i + 2,
                        fields.len()
                    ),
                });
            }
            Ok(fields)
        })
        .collect()
}

fn field<T: std::str::FromStr>(
    path: &Path,
    header: &str,
    row: &[String],
    line: usize,
    column: &str,
) -> Result<T> {
    let k = header
        .split(',')
        .position(|c| c == column)
        .expect("known column");
    let v = &row[k];
    if v.is_empty() {
        // An empty field is NaN for floats; other types reject it below.
        if let Ok(x) = "NaN".parse::<T>() {
            return Ok(x);
        }
    }
    v.parse::<T>().map_err(|_| Error::Format {
        path: path.to_path_buf(),
        message: format!("line {line}: column {column}: expected a number, found `{v}`"),
    })
}

/// Reads `bursts.csv` back as the statistics' records.
pub fn read_bursts(path: &Path) -> Result<Vec<crate::analysis::crackling::BurstRecord>> {
    let rows = read_table(path, BURSTS_HEADER)?;
    rows.iter()
        .enumerate()
        .map(|(i, r)| {
            let f = |c: &str| field::<f64>(path, BURSTS_HEADER, r, i + 2, c);
            Ok(crate::analysis::crackling::BurstRecord {
                size: field::<usize>(path, BURSTS_HEADER, r, i + 2, "size")?,
                strain: f("strain")?,
                energy_j: f("energy_j")?,
                duration_s: f("duration_s")?,
                waiting_time_s: f("waiting_time_s")?,
                position: [f("x")?, f("y")?, f("z")?],
            })
        })
        .collect()
}

/// Reads the masses of `fragments.csv` (kg, in the file's order).
pub fn read_fragment_masses(path: &Path) -> Result<Vec<crate::analysis::crackling::FragmentSize>> {
    let rows = read_table(path, FRAGMENTS_HEADER)?;
    rows.iter()
        .enumerate()
        .map(|(i, r)| {
            Ok(crate::analysis::crackling::FragmentSize {
                mass_kg: field::<f64>(path, FRAGMENTS_HEADER, r, i + 2, "mass_kg")?,
                particles: field::<usize>(path, FRAGMENTS_HEADER, r, i + 2, "particles")?,
            })
        })
        .collect()
}

/// Reads what the ensemble's pooling needs of a finished run in `dir` (its `summary.json`,
/// `bursts.csv` and `fragments.csv`).
pub fn read_sample_data(dir: &Path) -> Result<crate::ensemble::SampleData> {
    let path = dir.join("summary.json");
    let text = std::fs::read_to_string(&path).map_err(|e| Error::Io {
        path: path.clone(),
        message: format!("cannot read: {e}"),
    })?;
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| Error::Format {
        path: path.clone(),
        message: format!("not JSON: {e}"),
    })?;
    let number = |key: &str| -> Result<f64> {
        match v.get(key) {
            Some(serde_json::Value::Null) => Ok(f64::NAN),
            Some(x) => x.as_f64().ok_or_else(|| Error::Format {
                path: path.clone(),
                message: format!("key `{key}`: expected a number"),
            }),
            None => Err(Error::Format {
                path: path.clone(),
                message: format!("key `{key}` missing"),
            }),
        }
    };
    Ok(crate::ensemble::SampleData {
        seed: number("seed")? as u64,
        bursts: read_bursts(&dir.join("bursts.csv"))?,
        fragments: read_fragment_masses(&dir.join("fragments.csv"))?,
        beams: number("beams")? as usize,
        diameter_m: number("diameter_m")?,
        peak_strain: number("peak_strain")?,
        peak_stress_pa: number("peak_stress_pa")?,
        youngs_modulus_pa: number("youngs_modulus_pa")?,
        xi_all: number("xi_all")?,
        band_angle_deg: number("band_angle_deg")?,
        scalars: {
            let opt = |key: &str| v.get(key).and_then(|x| x.as_f64()).unwrap_or(f64::NAN);
            let count = |key: &str| v.get(key).and_then(|x| x.as_u64()).unwrap_or(0) as usize;
            crate::ensemble::SampleScalars {
                particles: count("particles"),
                final_stress_pa: opt("final_stress_pa"),
                largest_fragment_mass_fraction: opt("largest_fragment_mass_fraction"),
                second_fragment_mass_fraction: opt("second_fragment_mass_fraction"),
                largest_fragment_bridge_beams: opt("largest_fragment_bridge_beams"),
                band_width_diameters: opt("band_width_diameters"),
                band_localization: opt("band_localization"),
                band_slab_mass_fraction: opt("band_slab_mass_fraction"),
                band_surface_angle_deg: opt("band_surface_angle_deg"),
                final_damage: opt("final_damage"),
                largest_burst: count("largest_burst"),
                largest_burst_strain: opt("largest_burst_strain"),
                nu_energy: opt("nu_energy"),
            }
        },
    })
}

/// Header of `aggregate_windows.csv` and `aggregate_strain_bins.csv`.
pub const POOLED_GROUPS_HEADER: &str = "index,samples,events,strain_ratio_lo,strain_ratio_hi,xi_pooled,xi_pooled_se,xi_mean,xi_se,mean_distance_d0,mean_distance_d0_se,mean_waiting_time_s,mean_waiting_time_s_se,d2_mean,d2_se,strain_ratio_mean";

/// `aggregate_windows.csv` / `aggregate_strain_bins.csv`: one row per pooled group.
pub fn pooled_groups_csv(groups: &[crate::ensemble::PooledGroup]) -> String {
    let mut s = format!("{POOLED_GROUPS_HEADER}\n");
    for g in groups {
        let cells = [
            num(g.strain_ratio_lo),
            num(g.strain_ratio_hi),
            num(g.xi_pooled),
            num(g.xi_pooled_se),
            num(g.xi.mean),
            num(g.xi.se),
            num(g.mean_distance_d0.mean),
            num(g.mean_distance_d0.se),
            num(g.mean_waiting_time_s.mean),
            num(g.mean_waiting_time_s.se),
            num(g.d2.mean),
            num(g.d2.se),
            num(g.strain_ratio.mean),
        ];
        s.push_str(&format!(
            "{},{},{},{}\n",
            g.index,
            g.samples,
            g.events,
            cells.join(",")
        ));
    }
    s
}
