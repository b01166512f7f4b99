//! `crackle ensemble`: shards 0/2 and 1/2 together give exactly the samples of the unsharded
//! ensemble (bit-identical tables); an ensemble killed mid-way and run again skips the
//! finished samples, redoes the half-finished one and ends with the same tables as an
//! uninterrupted run; `crackle aggregate` pools the result into the documented files; an
//! ensemble directory made with other parameters is refused (exit 2).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

mod common;

const TINY: &str = "[sample]\nradius_ratio = 4.0\nmean_radius_rmin = 2.0\nsigma_r = 0.3\n\
    diameter_rmin = 40.0\nheight_rmin = 92.0\n\
    [compression]\nstrain_per_step = 2e-6\nmax_strain = 0.005\n";

fn crackle() -> Command {
    Command::new(env!("CARGO_BIN_EXE_crackle"))
}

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
        for column in header.lines().next().unwrap().split(',') {
            assert!(
                docs.contains(&format!("`{column}`")),
                "docs/ensembles.md lacks `{column}`"
            );
        }
    }
    assert!(
        std::fs::metadata(whole.join("aggregate.rrd"))
            .unwrap()
            .len()
            > 100
    );
}
