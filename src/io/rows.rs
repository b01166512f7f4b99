//! The rows of crackle's CSV tables as serde structs, written and read with the `csv` crate.
//! Each struct's fields are its table's columns, in order, under the same names (a unit test
//! checks each against its header); floats go through [`Num`], so that a table holds what it
//! always has: Rust's shortest round-trip decimal of each `f64` (never an exponent, so the
//! bits come back), and an empty cell for NaN.

use std::path::Path;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::io_err;
use crate::error::{Error, Result};

/// A float cell: empty for NaN, otherwise `f64`'s `Display` (the shortest decimal that reads
/// back to the same bits).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl Serialize for Num {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        if self.0.is_nan() {
            s.serialize_str("")
        } else {
            s.collect_str(&self.0)
        }
    }
}

impl<'de> Deserialize<'de> for Num {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let text = <std::borrow::Cow<'de, str>>::deserialize(d)?;
        let text = text.trim();
        if text.is_empty() {
            return Ok(Num(f64::NAN));
        }
        text.parse()
            .map(Num)
            .map_err(|_| serde::de::Error::custom(format!("expected a number, found `{text}`")))
    }
}

impl From<f64> for Num {
    fn from(x: f64) -> Self {
        Num(x)
    }
}

/// `header` and one line per row, each line ended by `\n`.
pub(crate) fn to_csv<R: Serialize>(header: &str, rows: impl IntoIterator<Item = R>) -> String {
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    w.write_record(header.split(','))
        .expect("writing to memory cannot fail");
    for row in rows {
        w.serialize(row).expect("a table row serialises");
    }
    let bytes = w.into_inner().expect("writing to memory cannot fail");
    String::from_utf8(bytes).expect("the cells are UTF-8")
}

/// The rows of the table `path`, whose first line must be `header`; errors name the file,
/// the line and the column.
pub(crate) fn read_rows<R: DeserializeOwned>(path: &Path, header: &str) -> Result<Vec<R>> {
    let bytes = std::fs::read(path).map_err(|e| io_err(path, format!("cannot read: {e}")))?;
    let format = |message: String| Error::Format {
        path: path.to_path_buf(),
        message,
    };
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(bytes.as_slice());
    let found = reader
        .headers()
        .map_err(|e| format(format!("line 1: {e}")))?
        .iter()
        .collect::<Vec<_>>()
        .join(",");
    if found != header {
        return Err(format(format!(
            "line 1: expected the header `{header}`, found `{found}`"
        )));
    }
    let columns: Vec<&str> = header.split(',').collect();
    reader
        .deserialize()
        .map(|row| {
            row.map_err(|e| {
                let line = e.position().map_or(0, |p| p.line());
                format(match e.kind() {
                    csv::ErrorKind::UnequalLengths { len, .. } => format!(
                        "line {line}: expected {} fields, found {len}",
                        columns.len()
                    ),
                    csv::ErrorKind::Deserialize { err, .. } => {
                        let column = err
                            .field()
                            .and_then(|k| columns.get(k as usize))
                            .map_or(String::new(), |c| format!("column `{c}`: "));
                        format!("line {line}: {column}{}", err.kind())
                    }
                    _ => format!("line {line}: {e}"),
                })
            })
        })
        .collect()
}

/// A row of `stress_strain.csv`.
#[derive(Debug, Serialize, Deserialize)]
pub(crate) struct StressStrainRow {
    pub step: u64,
    pub time_s: Num,
    pub strain: Num,
    pub stress_pa: Num,
    pub damage: Num,
    pub broken_beams: usize,
    pub kinetic_energy_j: Num,
    pub contact_pairs: usize,
}

/// A row of `breaks.csv`.
#[derive(Debug, Serialize, Deserialize)]
pub(crate) struct BreakRow {
    pub step: u64,
    pub time_s: Num,
    pub strain: Num,
    pub beam: u32,
    pub grain_a: usize,
    pub grain_b: usize,
    pub x: Num,
    pub y: Num,
    pub z: Num,
    pub dominant: crate::bonds::beam::Dominant,
    pub energy_j: Num,
    pub burst: usize,
}

/// A row of `bursts.csv`.
#[derive(Debug, Serialize, Deserialize)]
pub(crate) struct BurstRow {
    pub id: usize,
    pub size: usize,
    pub first_step: u64,
    pub last_step: u64,
    pub time_s: Num,
    pub duration_s: Num,
    pub energy_j: Num,
    pub waiting_time_s: Num,
    pub x: Num,
    pub y: Num,
    pub z: Num,
    pub strain: Num,
}

/// A row of `grains.csv`.
#[derive(Debug, Serialize, Deserialize)]
pub(crate) struct GrainRow {
    pub id: usize,
    pub x: Num,
    pub y: Num,
    pub z: Num,
    pub radius: Num,
    pub role: crate::compression::Role,
    pub fragment: usize,
}

/// A row of `grains_end.csv`.
#[derive(Debug, Serialize, Deserialize)]
pub(crate) struct GrainEndRow {
    pub id: usize,
    pub x: Num,
    pub y: Num,
    pub z: Num,
}

/// A row of `fragments.csv`.
#[derive(Debug, Serialize, Deserialize)]
pub(crate) struct FragmentRow {
    pub id: usize,
    pub particles: usize,
    pub mass_kg: Num,
    pub mass_fraction: Num,
    pub x: Num,
    pub y: Num,
    pub z: Num,
}

/// A row of `windows.csv` and `strain_bins.csv`.
#[derive(Debug, Serialize, Deserialize)]
pub(crate) struct WindowRow {
    pub index: usize,
    pub events: usize,
    pub mean_strain: Num,
    pub strain_lo: Num,
    pub strain_hi: Num,
    pub xi: Num,
    pub xi_se: Num,
    pub b_value: Num,
    pub mean_size: Num,
    pub mean_waiting_time_s: Num,
    pub mean_distance_d0: Num,
    pub d2: Num,
    pub d2_se: Num,
}

/// A row of `correlation.csv`.
#[derive(Debug, Serialize, Deserialize)]
pub(crate) struct CorrelationRow {
    pub window: usize,
    pub mean_strain: Num,
    pub r_m: Num,
    pub c: Num,
}

/// A row of `burst_series.csv`.
#[derive(Debug, Serialize, Deserialize)]
pub(crate) struct BurstSeriesRow {
    pub id: usize,
    pub strain: Num,
    pub size: usize,
    pub moving_average_size: Num,
}

/// A row of `aggregate_windows.csv` and `aggregate_strain_bins.csv`.
#[derive(Debug, Serialize, Deserialize)]
pub(crate) struct PooledGroupRow {
    pub index: usize,
    pub samples: usize,
    pub events: usize,
    pub strain_ratio_lo: Num,
    pub strain_ratio_hi: Num,
    pub xi_pooled: Num,
    pub xi_pooled_se: Num,
    pub xi_mean: Num,
    pub xi_se: Num,
    pub mean_distance_d0: Num,
    pub mean_distance_d0_se: Num,
    pub mean_waiting_time_s: Num,
    pub mean_waiting_time_s_se: Num,
    pub d2_mean: Num,
    pub d2_se: Num,
    pub strain_ratio_mean: Num,
}

/// A row of `packing.csv`.
#[derive(Debug, Serialize, Deserialize)]
pub(crate) struct PackingRow {
    pub id: usize,
    pub x: Num,
    pub y: Num,
    pub z: Num,
    pub radius: Num,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The columns serde writes for `row`: its field names, in order.
    fn columns_of<R: Serialize>(row: R) -> String {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.serialize(row).unwrap();
        let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
        text.lines().next().unwrap().to_string()
    }

    const N: Num = Num(0.5);

    #[test]
    fn every_row_struct_has_its_tables_header() {
        use crate::bonds::beam::Dominant;
        use crate::compression::Role;
        use crate::io::*;
        let pairs = [
            (
                columns_of(StressStrainRow {
                    step: 0,
                    time_s: N,
                    strain: N,
                    stress_pa: N,
                    damage: N,
                    broken_beams: 0,
                    kinetic_energy_j: N,
                    contact_pairs: 0,
                }),
                STRESS_STRAIN_HEADER,
            ),
            (
                columns_of(BreakRow {
                    step: 0,
                    time_s: N,
                    strain: N,
                    beam: 0,
                    grain_a: 0,
                    grain_b: 0,
                    x: N,
                    y: N,
                    z: N,
                    dominant: Dominant::Bending,
                    energy_j: N,
                    burst: 0,
                }),
                BREAKS_HEADER,
            ),
            (
                columns_of(BurstRow {
                    id: 0,
                    size: 0,
                    first_step: 0,
                    last_step: 0,
                    time_s: N,
                    duration_s: N,
                    energy_j: N,
                    waiting_time_s: N,
                    x: N,
                    y: N,
                    z: N,
                    strain: N,
                }),
                BURSTS_HEADER,
            ),
            (
                columns_of(GrainRow {
                    id: 0,
                    x: N,
                    y: N,
                    z: N,
                    radius: N,
                    role: Role::Free,
                    fragment: 0,
                }),
                GRAINS_HEADER,
            ),
            (
                columns_of(GrainEndRow {
                    id: 0,
                    x: N,
                    y: N,
                    z: N,
                }),
                GRAINS_END_HEADER,
            ),
            (
                columns_of(FragmentRow {
                    id: 0,
                    particles: 0,
                    mass_kg: N,
                    mass_fraction: N,
                    x: N,
                    y: N,
                    z: N,
                }),
                FRAGMENTS_HEADER,
            ),
            (
                columns_of(WindowRow {
                    index: 0,
                    events: 0,
                    mean_strain: N,
                    strain_lo: N,
                    strain_hi: N,
                    xi: N,
                    xi_se: N,
                    b_value: N,
                    mean_size: N,
                    mean_waiting_time_s: N,
                    mean_distance_d0: N,
                    d2: N,
                    d2_se: N,
                }),
                WINDOWS_HEADER,
            ),
            (
                columns_of(CorrelationRow {
                    window: 0,
                    mean_strain: N,
                    r_m: N,
                    c: N,
                }),
                CORRELATION_HEADER,
            ),
            (
                columns_of(BurstSeriesRow {
                    id: 0,
                    strain: N,
                    size: 0,
                    moving_average_size: N,
                }),
                BURST_SERIES_HEADER,
            ),
            (
                columns_of(PooledGroupRow {
                    index: 0,
                    samples: 0,
                    events: 0,
                    strain_ratio_lo: N,
                    strain_ratio_hi: N,
                    xi_pooled: N,
                    xi_pooled_se: N,
                    xi_mean: N,
                    xi_se: N,
                    mean_distance_d0: N,
                    mean_distance_d0_se: N,
                    mean_waiting_time_s: N,
                    mean_waiting_time_s_se: N,
                    d2_mean: N,
                    d2_se: N,
                    strain_ratio_mean: N,
                }),
                POOLED_GROUPS_HEADER,
            ),
            (
                columns_of(PackingRow {
                    id: 0,
                    x: N,
                    y: N,
                    z: N,
                    radius: N,
                }),
                PACKING_HEADER,
            ),
        ];
        for (columns, header) in pairs {
            assert_eq!(columns, header);
        }
    }

    #[test]
    fn a_float_cell_is_the_shortest_decimal_that_reads_back_and_nan_is_empty() {
        let xs = [
            0.1,
            -0.0,
            1.5e-9,
            6.02214076e23,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            1.0 / 3.0,
        ];
        let text = to_csv("x", xs.iter().map(|&x| (Num(x),)));
        let cells: Vec<&str> = text.lines().skip(1).collect();
        for (x, cell) in xs.iter().zip(&cells) {
            assert_eq!(*cell, format!("{x}"));
            assert!(!cell.contains('e'), "{cell}");
            assert_eq!(cell.parse::<f64>().unwrap().to_bits(), x.to_bits());
        }
        assert_eq!(to_csv("x,y", [(Num(f64::NAN), 3)]), "x,y\n,3\n");
    }

    #[test]
    fn a_bad_cell_names_its_line_and_column() {
        let dir = std::env::temp_dir().join(format!("crackle-rows-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.csv");
        std::fs::write(&path, "x,y\n1.5,2\n,x\n").unwrap();
        #[derive(Deserialize)]
        struct Row {
            #[allow(dead_code)]
            x: Num,
            #[allow(dead_code)]
            y: usize,
        }
        let e = read_rows::<Row>(&path, "x,y").err().unwrap().to_string();
        assert!(e.contains("line 3: column `y`"), "{e}");
        std::fs::write(&path, "x,y\n1.5,2,3\n").unwrap();
        let e = read_rows::<Row>(&path, "x,y").err().unwrap().to_string();
        assert!(e.contains("line 2: expected 2 fields, found 3"), "{e}");
        std::fs::write(&path, "x,z\n").unwrap();
        let e = read_rows::<Row>(&path, "x,y").err().unwrap().to_string();
        assert!(e.contains("line 1: expected the header `x,y`"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
