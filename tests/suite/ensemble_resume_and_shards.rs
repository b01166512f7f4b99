//! `crackle ensemble`: shards 0/2 and 1/2 together give exactly the samples of the unsharded
//! ensemble (bit-identical tables); an ensemble killed mid-way and run again skips the
//! finished samples, redoes the half-finished one and ends with the same tables as an
//! uninterrupted run; `crackle aggregate` pools the result into the documented files; an
//! ensemble directory made with other parameters is refused (exit 2).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use crate::common::{self, crackle};

const TINY: &str = tiny!(
    "",
    "\
    [compression]\nstrain_per_step = 2e-6\nmax_strain = 0.005\n"
);

fn ensemble(cfg: &Path, out: &Path, extra: &[&str]) -> Command {
    let mut c = crackle();
    c.args([
        "ensemble",
        "--quiet",
        "--samples",
        "4",
        "--no-recording",
        "--config",
    ])
    .arg(cfg)
    .arg("--out")
    .arg(out)
    .args(extra);
    c
}

/// The tables of every sample, by sample directory (summary.json without its wall time).
fn tables(dir: &Path) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut samples: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.file_name()
                .unwrap()
                .to_str()
                .unwrap()
                .starts_with("sample-")
        })
        .collect();
    samples.sort();
    for s in samples {
        for name in [
            "bursts.csv",
            "breaks.csv",
            "stress_strain.csv",
            "fragments.csv",
            "summary.json",
        ] {
            let mut text = std::fs::read_to_string(s.join(name)).unwrap();
            if name == "summary.json" {
                let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
                v.as_object_mut().unwrap().remove("wall_secs");
                text = v.to_string();
            }
            out.push((
                format!("{}/{name}", s.file_name().unwrap().to_str().unwrap()),
                text,
            ));
        }
    }
    out
}

#[test]
fn shards_resume_and_aggregate() {
    let dir = common::temp_dir("ensemble");
    let cfg = dir.join("tiny.toml");
    std::fs::write(&cfg, TINY).unwrap();

    let whole = dir.join("whole");
    assert!(
        ensemble(&cfg, &whole, &["--jobs", "2"])
            .status()
            .unwrap()
            .success()
    );
    let reference = tables(&whole);
    assert_eq!(reference.len(), 4 * 5);

    let sharded = dir.join("sharded");
    for shard in ["0/2", "1/2"] {
        assert!(
            ensemble(&cfg, &sharded, &["--shard", shard, "--jobs", "1"])
                .status()
                .unwrap()
                .success()
        );
    }
    assert_eq!(
        tables(&sharded),
        reference,
        "shards differ from the whole ensemble"
    );

    // Kill a one-at-a-time ensemble once its first sample is done, then run it again.
    let killed = dir.join("killed");
    let mut child = ensemble(&cfg, &killed, &["--jobs", "1"]).spawn().unwrap();
    let started = Instant::now();
    while !killed.join("sample-0000/done.json").exists() {
        assert!(
            started.elapsed() < Duration::from_secs(120),
            "no sample finished"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    let _ = child.wait();
    let first_done = std::fs::metadata(killed.join("sample-0000/done.json"))
        .unwrap()
        .modified()
        .unwrap();
    assert!(
        !killed.join("sample-0003/done.json").exists(),
        "the kill came too late to test anything"
    );
    let resumed = ensemble(&cfg, &killed, &["--jobs", "1"]).output().unwrap();
    assert!(resumed.status.success());
    // The finished sample was skipped, not redone.
    let after = std::fs::metadata(killed.join("sample-0000/done.json"))
        .unwrap()
        .modified()
        .unwrap();
    assert_eq!(first_done, after);
    assert_eq!(tables(&killed), reference, "resumed ensemble differs");

    // Other parameters in the same directory: refused, exit 2, one line.
    let other = dir.join("other.toml");
    std::fs::write(&other, TINY.replace("0.005", "0.004")).unwrap();
    let refused = ensemble(&other, &whole, &[]).output().unwrap();
    assert_eq!(refused.status.code(), Some(2));
    let err = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("other parameters"), "{err}");

    // Aggregate: the documented files and keys.
    let agg = crackle()
        .args(["aggregate", "--quiet", "--config"])
        .arg(&cfg)
        .arg(&whole)
        .status()
        .unwrap();
    assert!(agg.success());
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(whole.join("aggregate.json")).unwrap())
            .unwrap();
    let docs =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/ensembles.md")).unwrap();
    for key in [
        "samples",
        "seeds",
        "bursts",
        "xi_all_pooled",
        "xi_all",
        "peak_strain",
        "band_angle_deg",
        "tau_fragments",
        "mu_fragments",
        "m_star_fraction",
        "windows",
        "strain_bins",
    ] {
        assert!(json.get(key).is_some(), "aggregate.json lacks `{key}`");
        assert!(
            docs.contains(&format!("`{key}`")),
            "docs/ensembles.md lacks `{key}`"
        );
    }
    assert_eq!(json["samples"], 4);
    assert_eq!(json["seeds"], serde_json::json!([1, 2, 3, 4]));
    for table in ["aggregate_windows.csv", "aggregate_strain_bins.csv"] {
        let header = std::fs::read_to_string(whole.join(table)).unwrap();
        assert_eq!(
            common::documented_columns(&docs, table),
            header
                .lines()
                .next()
                .unwrap()
                .split(',')
                .collect::<Vec<_>>(),
            "docs/ensembles.md's table for {table} against its header"
        );
    }
    assert!(
        std::fs::metadata(whole.join("aggregate.rrd"))
            .unwrap()
            .len()
            > 100
    );
}

/// `crackle sweep`: the product of the values × seeds, one ensemble directory per point
/// holding each sample's settings; its shards together are the whole sweep; a resumed sweep
/// with other values is refused; `crackle aggregate` writes one row per point; `crackle
/// versus-paper` prints the reproduction table of a point (and JSON with `--json`) and
/// refuses the sweep's root.
#[test]
fn sweep_points_aggregate_and_versus_paper() {
    let dir = common::temp_dir("sweep");
    let cfg = dir.join("tiny.toml");
    std::fs::write(&cfg, TINY).unwrap();
    let sweep = |out: &Path, extra: &[&str]| {
        let mut c = crackle();
        c.args([
            "sweep",
            "--quiet",
            "--samples",
            "2",
            "--no-recording",
            "--no-elastic-check",
            "--set",
            "compression.local_damping=0,0.3",
            "--set",
            "bonds.breaking=elongated,bending_always",
            "--config",
        ])
        .arg(&cfg)
        .arg("--out")
        .arg(out)
        .args(extra);
        c.output().unwrap()
    };
    let whole = dir.join("whole");
    assert!(sweep(&whole, &["--jobs", "2"]).status.success());
    for p in 0..4 {
        for k in 0..2 {
            let s = whole.join(format!("point-{p:03}/sample-{k:04}"));
            assert!(s.join("done.json").exists(), "{s:?}");
        }
    }
    // Point 3 is (0.3, bending_always), the first key varying slowest; seed 2 is sample 1.
    let c = crackle::io::read_config(&whole.join("point-003/sample-0001/config.toml")).unwrap();
    assert_eq!(c.compression.local_damping, 0.3);
    assert_eq!(
        c.bonds.breaking,
        crackle::config::BreakingScope::BendingAlways
    );
    assert_eq!(c.seed, 2);
    let sharded = dir.join("sharded");
    for shard in ["0/3", "1/3", "2/3"] {
        assert!(sweep(&sharded, &["--shard", shard]).status.success());
    }
    for p in 0..4 {
        for k in 0..2 {
            let name = format!("point-{p:03}/sample-{k:04}/bursts.csv");
            assert_eq!(
                std::fs::read_to_string(sharded.join(&name)).unwrap(),
                std::fs::read_to_string(whole.join(&name)).unwrap(),
                "{name}"
            );
        }
    }
    let mut other = crackle();
    other
        .args([
            "sweep",
            "--quiet",
            "--samples",
            "2",
            "--set",
            "compression.local_damping=0,0.5",
            "--config",
        ])
        .arg(&cfg)
        .arg("--out")
        .arg(&whole);
    let refused = other.output().unwrap();
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("other points"));

    let agg = crackle()
        .args(["aggregate", "--quiet"])
        .arg(&whole)
        .output()
        .unwrap();
    assert!(
        agg.status.success(),
        "{}",
        String::from_utf8_lossy(&agg.stderr)
    );
    let csv = std::fs::read_to_string(whole.join("sweep.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 5, "{csv}");
    let header: Vec<&str> = lines[0].split(',').collect();
    assert_eq!(
        &header[..4],
        &[
            "point",
            "compression.local_damping",
            "bonds.breaking",
            "samples"
        ]
    );
    for col in [
        "xi_all",
        "bursts",
        "bursts_meeting",
        "band_angle_deg",
        "stress_drop",
    ] {
        assert!(header.contains(&col), "sweep.csv lacks {col}");
    }
    assert!(lines[4].starts_with("point-003,0.3,bending_always,2,"));
    for line in &lines[1..] {
        assert_eq!(line.split(',').count(), header.len(), "{line}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(whole.join("sweep.json")).unwrap()).unwrap();
    assert_eq!(json.as_array().unwrap().len(), 4);
    assert!(std::fs::metadata(whole.join("sweep.rrd")).unwrap().len() > 100);

    let point = whole.join("point-001");
    let table = crackle().arg("versus-paper").arg(&point).output().unwrap();
    assert!(table.status.success());
    let text = String::from_utf8_lossy(&table.stdout);
    assert!(text.contains("ξ, all events (pooled)"), "{text}");
    assert!(text.contains("2 samples"), "{text}");
    let js = crackle()
        .args(["versus-paper", "--json"])
        .arg(&point)
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&js.stdout).unwrap();
    assert_eq!(v["samples"], 2);
    let rows = v["rows"].as_array().unwrap();
    let bursts = rows.iter().find(|r| r["key"] == "bursts").unwrap();
    // Two samples: the mean of their burst counts.
    let counts: Vec<f64> = (0..2)
        .map(|k| {
            let s: serde_json::Value = serde_json::from_str(
                &std::fs::read_to_string(point.join(format!("sample-{k:04}/summary.json")))
                    .unwrap(),
            )
            .unwrap();
            s["bursts"].as_f64().unwrap()
        })
        .collect();
    assert_eq!(
        bursts["value"].as_f64().unwrap(),
        0.5 * (counts[0] + counts[1])
    );
    let root = crackle().arg("versus-paper").arg(&whole).output().unwrap();
    assert_eq!(root.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&root.stderr).contains("is a sweep"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `crackle analyze DIR` reads the run's own settings (DIR/config.toml): a run made with
/// windows of 10 bursts is re-analysed with windows of 10 without any flag, `--config` lays
/// other analysis settings over them, and `--seed` is refused.
#[test]
fn analyze_uses_the_run_s_own_settings() {
    let dir = common::temp_dir("analyze-config");
    // The CI run (23 bursts), with windows of 10 bursts.
    let ci = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/ci.toml"))
        .unwrap();
    let cfg = dir.join("ci10.toml");
    std::fs::write(&cfg, format!("{ci}\n[bursts]\nwindow = 10\n")).unwrap();
    let run = dir.join("run");
    assert!(
        crackle()
            .args([
                "run",
                "--quiet",
                "--no-recording",
                "--no-elastic-check",
                "--config"
            ])
            .arg(&cfg)
            .arg("--out")
            .arg(&run)
            .status()
            .unwrap()
            .success()
    );
    let windows = |d: &Path| -> Vec<String> {
        std::fs::read_to_string(d.join("windows.csv"))
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').nth(1).unwrap().to_string())
            .collect()
    };
    let before = windows(&run);
    assert!(
        !before.is_empty() && before.iter().all(|e| e == "10"),
        "{before:?}"
    );
    let analyze = |extra: &[&str]| {
        crackle()
            .args(["analyze", "--quiet"])
            .args(extra)
            .arg(&run)
            .output()
            .unwrap()
    };
    assert!(analyze(&[]).status.success());
    assert_eq!(windows(&run), before);
    let twenty = dir.join("twenty.toml");
    std::fs::write(&twenty, "[bursts]\nwindow = 20\n").unwrap();
    assert!(
        analyze(&["--config", twenty.to_str().unwrap()])
            .status
            .success()
    );
    assert!(windows(&run).iter().all(|e| e == "20"));
    let refused = analyze(&["--seed", "3"]);
    assert_eq!(refused.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}
