//! Shared fixtures: the tiny sample's configuration, the `small` preset's sample (built once
//! for the whole suite), the command under test, temporary directories.
#![allow(dead_code)]

/// The tiny sample every fast end-to-end test runs (≈ 1 000 grains: radius ratio 4, 40 R_min
/// across, 92 high), as TOML: `tiny!(before, after)` puts `before` (top-level keys such as
/// the preset) ahead of its `[sample]` table and `after` (more tables) behind it, as one
/// string literal.
macro_rules! tiny {
    ($before:literal, $after:literal) => {
        concat!(
            $before,
            "[sample]\nradius_ratio = 4.0\nmean_radius_rmin = 2.0\nsigma_r = 0.3\n",
            "diameter_rmin = 40.0\nheight_rmin = 92.0\n",
            $after
        )
    };
}

/// The `crackle` binary of this build.
pub fn crackle() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_crackle"))
}

use std::path::PathBuf;
use std::sync::OnceLock;

use crackle::sample::{Packing, PackingStats, packing_stats, sediment};
use crackle::{Config, Preset};

/// The `small` preset with the default seed: its packing, statistics and configuration.
pub fn small() -> &'static (Packing, PackingStats, Config) {
    static SMALL: OnceLock<(Packing, PackingStats, Config)> = OnceLock::new();
    SMALL.get_or_init(|| {
        let config = Preset::Small.config();
        let (packing, _) = sediment(&config, &mut crackle::progress::Silent);
        let stats = packing_stats(&packing, &config);
        (packing, stats, config)
    })
}

/// A flat cylinder of the paper's diameter and 120 R_min high (≈ 2 300 grains): wide
/// enough that grains are dropped in parallel batches of 6, so it exercises the ordered
/// commit and the conflict re-runs.
pub fn wide_config(seed: u64, threads: usize) -> Config {
    let text = "preset = \"paper\"\n[sample]\nheight_rmin = 120.0\n";
    Config::resolve(
        Some(("wide.toml", text)),
        &crackle::Overrides {
            seed: Some(seed),
            threads: Some(threads),
            ..Default::default()
        },
    )
    .unwrap()
}

/// The wide sample with the default seed, built once per test binary.
pub fn wide() -> &'static (Packing, PackingStats, Config) {
    static WIDE: OnceLock<(Packing, PackingStats, Config)> = OnceLock::new();
    WIDE.get_or_init(|| {
        let config = wide_config(1, 0);
        let (packing, _) = sediment(&config, &mut crackle::progress::Silent);
        let stats = packing_stats(&packing, &config);
        (packing, stats, config)
    })
}

/// A fresh, empty temporary directory for one test. The directories of this run stay for a
/// look after a failure; those of earlier runs, whose process has ended, are removed the first
/// time a run asks for one (each run writes tens of megabytes).
pub fn temp_dir(name: &str) -> PathBuf {
    static SWEPT: std::sync::Once = std::sync::Once::new();
    SWEPT.call_once(remove_ended_runs_dirs);
    let dir = std::env::temp_dir().join(format!("crackle-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Removes the `crackle-test-NAME-PID` directories whose process `PID` is no longer running
/// (Linux: no `/proc/PID`). A directory of a run still going, in this checkout or another, is
/// left alone; elsewhere than Linux nothing is removed.
fn remove_ended_runs_dirs() {
    if !std::path::Path::new("/proc/self").exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(std::env::temp_dir()) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(rest) = name.to_str().and_then(|n| n.strip_prefix("crackle-test-")) else {
            continue;
        };
        let Some(pid) = rest.rsplit('-').next().and_then(|p| p.parse::<u32>().ok()) else {
            continue;
        };
        if pid != std::process::id() && !std::path::Path::new(&format!("/proc/{pid}")).exists() {
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
}

/// The stiffness matrix of a straight chain of `n` equal beams along x (`6(n+1)` degrees of
/// freedom), with grain 0 clamped: the rows and columns of the free grains 1..=n.
pub fn clamped_chain_stiffness(
    section: &crackle::bonds::beam::BeamSection,
    n: usize,
) -> nalgebra::DMatrix<f64> {
    let k = crackle::bonds::beam::stiffness_matrix(section, &nalgebra::Vector3::x());
    let dofs = 6 * (n + 1);
    let mut big = nalgebra::DMatrix::<f64>::zeros(dofs, dofs);
    for e in 0..n {
        for i in 0..12 {
            for j in 0..12 {
                big[(6 * e + i, 6 * e + j)] += k[(i, j)];
            }
        }
    }
    big.view((6, 6), (dofs - 6, dofs - 6)).into_owned()
}

/// The columns a doc (docs/outputs.md, docs/ensembles.md) documents for `file`: the backticked names in the first cell of
/// each row of the tables under the headings that name it (before the heading's dash), in
/// order.
pub fn documented_columns(docs: &str, file: &str) -> Vec<String> {
    let mut columns = Vec::new();
    let mut inside = false;
    for line in docs.lines() {
        if line.starts_with("## ") || line.starts_with("### ") {
            let title = line.split('—').next().unwrap_or("");
            inside = line.starts_with("### ") && title.contains(&format!("`{file}`"));
        } else if inside && line.starts_with("| `") {
            let cell = line.split('|').nth(1).unwrap_or("");
            columns.extend(cell.split('`').skip(1).step_by(2).map(str::to_string));
        }
    }
    columns
}
