//! `crackle compare` on recordings of real runs: the same seed twice (and on another thread
//! count) compares equal with exit 0; another seed differs beyond tolerance with exit 1 and
//! names the quantities; an unreadable file is exit 2 with one line; `--json` is an object
//! with the documented keys.

use std::path::{Path, PathBuf};

use crate::common::{self, crackle};

const TINY: &str = tiny!(
    "",
    "\
    [compression]\nstrain_per_step = 2e-6\nmax_strain = 0.008\n"
);

fn tiny_run(dir: &Path, name: &str, seed: u64, threads: usize) -> PathBuf {
    tiny_run_with(dir, name, TINY, seed, threads)
}

/// A run of the configuration `text` into `dir/name`; its recording.
fn tiny_run_with(dir: &Path, name: &str, text: &str, seed: u64, threads: usize) -> PathBuf {
    let cfg = dir.join(format!("{name}.toml"));
    std::fs::write(&cfg, text).unwrap();
    let out = dir.join(name);
    let status = crackle()
        .args(["run", "--quiet", "--frames", "5", "--config"])
        .arg(&cfg)
        .args([
            "--seed",
            &seed.to_string(),
            "--threads",
            &threads.to_string(),
        ])
        .arg("--out")
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    out.join("run.rrd")
}

#[test]
fn compare_tells_equal_from_different_runs() {
    let dir = common::temp_dir("compare");
    let a = tiny_run(&dir, "a", 1, 2);
    let b = tiny_run(&dir, "b", 1, 1);
    let c = tiny_run(&dir, "c", 2, 2);
    let same = crackle().arg("compare").arg(&a).arg(&b).output().unwrap();
    let text = String::from_utf8_lossy(&same.stdout);
    assert_eq!(same.status.code(), Some(0), "{text}");
    assert!(text.contains("within tolerance"), "{text}");

    let other = crackle().arg("compare").arg(&a).arg(&c).output().unwrap();
    let text = String::from_utf8_lossy(&other.stdout);
    assert_eq!(other.status.code(), Some(1), "{text}");
    assert!(
        text.contains("BEYOND TOLERANCE") && text.contains("NO"),
        "{text}"
    );

    // Loose enough tolerances accept the other seed's curve shape only if set so.
    let json = crackle()
        .arg("compare")
        .arg(&a)
        .arg(&c)
        .arg("--json")
        .output()
        .unwrap();
    assert_eq!(json.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    for key in [
        "a",
        "b",
        "rows",
        "only_in_a",
        "only_in_b",
        "tolerances",
        "within_tolerance",
    ] {
        assert!(v.get(key).is_some(), "compare --json lacks `{key}`");
    }
    assert_eq!(v["within_tolerance"], serde_json::Value::Bool(false));
    let peak = v["rows"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["quantity"] == "peak stress (MPa)")
        .unwrap();
    assert!(peak["a"].as_f64().unwrap() > 0.0);

    // Unreadable input: exit 2, one line naming the file.
    let junk = dir.join("junk.rrd");
    std::fs::write(&junk, b"not a recording").unwrap();
    let bad = crackle()
        .arg("compare")
        .arg(&a)
        .arg(&junk)
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("junk.rrd"), "{err}");
}

/// `--stdout` streams the recording to standard output (to pipe into a viewer): what comes out
/// is a recording with the run's curve, and it compares equal with the file of the same run.
#[test]
fn stdout_sink_streams_a_readable_recording() {
    let dir = common::temp_dir("compare-stdout");
    let file = tiny_run(&dir, "file", 1, 2);
    let cfg = dir.join("file.toml");
    let out = crackle()
        .args([
            "run",
            "--quiet",
            "--frames",
            "5",
            "--no-recording",
            "--stdout",
            "--config",
        ])
        .arg(&cfg)
        .arg("--out")
        .arg(dir.join("piped"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let piped = dir.join("piped.rrd");
    std::fs::write(&piped, &out.stdout).unwrap();
    let rec = crackle::telemetry::read::Recording::open(&piped).unwrap();
    assert!(!rec.scalars(crackle::telemetry::entities::STRESS).is_empty());
    let same = crackle()
        .arg("compare")
        .arg(&file)
        .arg(&piped)
        .output()
        .unwrap();
    assert_eq!(
        same.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&same.stdout)
    );
}

/// The recording's bursts — those it numbers live (`bursts/size`) and the final series
/// (`bursts/final/size`) — are the burst table, burst for burst, whether `t_c` is
/// `bursts.tc_steps` or the wave-crossing one (fixed before the run from the implicit
/// modulus); `crackle compare` counts those bursts.
#[test]
fn the_recordings_bursts_are_the_tables_for_both_tc_rules() {
    let dir = common::temp_dir("compare-bursts");
    for (name, extra) in [
        ("steps", ""),
        ("crossing", "[bursts]\ntc_crossing_fraction = 0.05\n"),
    ] {
        let rrd = tiny_run_with(&dir, name, &format!("{TINY}{extra}"), 1, 2);
        let out = dir.join(name);
        let table: Vec<(i64, f64)> = std::fs::read_to_string(out.join("bursts.csv"))
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                (f[3].parse().unwrap(), f[1].parse().unwrap())
            })
            .collect();
        assert!(table.len() > 3, "{name}: {} bursts", table.len());
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        let tc = summary["tc_steps"].as_f64().unwrap();
        let in_steps = crackle::config::Config::default().bursts.tc_steps;
        if name == "crossing" {
            // The rules differ here, or the test proves nothing.
            assert!((tc - in_steps).abs() > 1.0, "{name}: t_c = {tc} steps");
        } else {
            assert_eq!(tc, in_steps);
        }
        let rec = crackle::telemetry::read::Recording::open(&rrd).unwrap();
        assert_eq!(
            rec.scalars(crackle::telemetry::entities::FINAL_SIZE),
            table,
            "{name}"
        );
        assert_eq!(
            rec.scalars(crackle::telemetry::entities::BURST_SIZE),
            table,
            "{name}: the live bursts"
        );
        let digest = crackle::telemetry::compare::digest(&rec).unwrap();
        assert_eq!(digest.bursts, table.len() as f64);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
