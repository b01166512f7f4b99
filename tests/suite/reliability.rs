//! Reliability (docs/reliability.md): a run stopped by SIGTERM writes its tables, a readable
//! recording and a checkpoint, exits 130, and `crackle run --resume` ends with the same tables
//! and summary bit for bit as a run never stopped; so does a run killed outright, from its
//! last periodic checkpoint; an absurd time step ends in the diagnostic with no NaN in the
//! outputs; bad packings, checkpoints and tables are one-line errors with exit code 2 that
//! leave earlier results alone; and random bytes or truncations of every input crackle reads
//! give errors, never panics.

use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use rand::{RngExt, SeedableRng};

use crate::common::{self, crackle};

/// ≈ 1 000 grains to at most a strain of 0.015 at 11× the paper's rate (the stress drops at
/// ≈ 0.0105, ≈ 5 300 steps, a few seconds), a checkpoint every 500 steps.
const TINY: &str = tiny!(
    "",
    "\
    [compression]\nstrain_per_step = 2e-6\nmax_strain = 0.015\ncheckpoint_every = 500\n"
);

const TABLES: [&str; 8] = [
    "stress_strain.csv",
    "breaks.csv",
    "bursts.csv",
    "fragments.csv",
    "windows.csv",
    "strain_bins.csv",
    "correlation.csv",
    "burst_series.csv",
];

fn config_file(dir: &Path, text: &str) -> PathBuf {
    let path = dir.join("run.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn run_command(cfg: &Path, out: &Path) -> Command {
    let mut c = crackle();
    c.args([
        "run",
        "--quiet",
        "--frames",
        "5",
        "--no-elastic-check",
        "--config",
    ])
    .arg(cfg)
    .arg("--out")
    .arg(out);
    c
}

/// The tables and the summary (without its wall time) of a run directory.
fn outputs(dir: &Path) -> Vec<(String, String)> {
    let mut v: Vec<(String, String)> = TABLES
        .iter()
        .map(|t| (t.to_string(), std::fs::read_to_string(dir.join(t)).unwrap()))
        .collect();
    let mut summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    summary.as_object_mut().unwrap().remove("wall_secs");
    v.push(("summary.json".into(), summary.to_string()));
    v
}

/// The uninterrupted run, once per test binary.
fn reference() -> &'static (PathBuf, Vec<(String, String)>) {
    static R: OnceLock<(PathBuf, Vec<(String, String)>)> = OnceLock::new();
    R.get_or_init(|| {
        let dir = common::temp_dir("reliability-reference");
        let cfg = config_file(&dir, TINY);
        let out = dir.join("out");
        assert!(run_command(&cfg, &out).status().unwrap().success());
        assert!(
            !out.join("checkpoint.bin").exists(),
            "a finished run keeps no checkpoint"
        );
        (cfg, outputs(&out))
    })
}

/// Sends `SIG{sig}` to `child` (`kill -{sig}`).
fn signal(child: &Child, sig: &str) {
    let sent = Command::new("kill")
        .args([&format!("-{sig}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success(), "kill -{sig} {}", child.id());
}

fn wait_for(path: &Path, child: &mut Child) {
    let started = Instant::now();
    while !path.exists() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before {path:?}"
        );
        assert!(started.elapsed() < Duration::from_secs(120), "no {path:?}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn sigterm_then_resume_is_bit_identical() {
    let (cfg, expected) = reference();
    let dir = common::temp_dir("reliability-sigterm");
    let out = dir.join("out");
    let mut child = run_command(cfg, &out)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The run is staged beside its directory until it ends.
    wait_for(&dir.join("out.partial/checkpoint.bin"), &mut child);
    assert!(!out.exists(), "nothing in --out before the run has ended");
    signal(&child, "TERM");
    let end = child.wait_with_output().unwrap();
    assert_eq!(end.status.code(), Some(130), "{:?}", end);
    let err = String::from_utf8_lossy(&end.stderr);
    assert!(err.contains("crackle run --resume"), "{err}");
    // Everything so far is there: tables, summary, a readable recording, the checkpoint.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["stop_reason"], "interrupted");
    let rec = crackle::telemetry::read::Recording::open(&out.join("run.rrd")).unwrap();
    assert!(!rec.scalars(crackle::telemetry::entities::STRESS).is_empty());
    assert!(out.join("checkpoint.bin").exists());
    assert!(
        !dir.join("out.partial").exists(),
        "the interrupted run was moved into place"
    );

    let resumed = crackle()
        .args(["run", "--quiet", "--resume"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(resumed.status.success(), "{resumed:?}");
    assert_eq!(&outputs(&out), expected);
    assert!(!out.join("checkpoint.bin").exists());
}

/// Starts `run` (a `crackle run` into `out`), kills it outright at its first checkpoint and
/// resumes it from its staging directory, which it leaves for `out`.
fn kill_at_the_first_checkpoint_then_resume(mut run: Command, out: &Path) {
    let stage = out.with_file_name("out.partial");
    let mut child = run.spawn().unwrap();
    wait_for(&stage.join("checkpoint.bin"), &mut child);
    child.kill().unwrap();
    let _ = child.wait();
    // Killed outright, the run is in its staging directory; resumed, it ends in --out.
    assert!(!out.exists());
    let resumed = crackle()
        .args(["run", "--quiet", "--resume"])
        .arg(&stage)
        .status()
        .unwrap();
    assert!(resumed.success());
    assert!(!stage.exists());
}

#[test]
fn killed_run_resumes_from_its_last_checkpoint() {
    let (cfg, expected) = reference();
    let out = common::temp_dir("reliability-kill").join("out");
    kill_at_the_first_checkpoint_then_resume(run_command(cfg, &out), &out);
    assert_eq!(&outputs(&out), expected);
}

/// A run with the implicit elastic check, killed outright and resumed: its
/// `elastic_check.json` is there (written when the implicit solution is, before the
/// compression), with the implicit modulus and, refreshed by the resumed run, the whole
/// curve's modulus beside it.
#[test]
fn a_killed_run_keeps_its_elastic_check() {
    let (cfg, _) = reference();
    let out = common::temp_dir("reliability-kill-check").join("out");
    let mut run = crackle();
    run.args(["run", "--quiet", "--frames", "5", "--config"])
        .arg(cfg)
        .arg("--out")
        .arg(&out);
    kill_at_the_first_checkpoint_then_resume(run, &out);
    let check: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("elastic_check.json")).expect("elastic_check.json"),
    )
    .unwrap();
    let implicit = check["implicit_modulus_pa"].as_f64().unwrap();
    let curve = check["curve_modulus_pa"].as_f64().unwrap();
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(curve, summary["youngs_modulus_pa"].as_f64().unwrap());
    assert!(
        (curve - implicit).abs() < 0.1 * implicit,
        "{curve} against {implicit}"
    );
}

/// The same fraction of the network's bound (`compression.dt_rule = "network"`, the
/// Gershgorin bound on the assembled beams' highest frequency) is a stable step on the same
/// sample: the run fails the sample and ends by its stop rule, not by divergence.
#[test]
fn the_network_step_rule_is_stable_at_the_largest_fraction() {
    let dir = common::temp_dir("reliability-dt-network");
    let cfg = config_file(
        &dir,
        &TINY.replace(
            "checkpoint_every = 500",
            "dt_fraction = 0.5\ndt_rule = \"network\"",
        ),
    );
    let out = dir.join("out");
    let end = run_command(&cfg, &out).output().unwrap();
    assert!(
        end.status.success(),
        "{}",
        String::from_utf8_lossy(&end.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_ne!(summary["stop_reason"], "diverged");
    assert!(summary["broken_beams"].as_u64().unwrap() > 0, "{summary}");
}

#[test]
fn absurd_time_step_ends_in_the_diagnostic() {
    let dir = common::temp_dir("reliability-dt");
    let cfg = config_file(
        &dir,
        // Half the single oscillator's limit of the stiffest beam alone: a grain held by many
        // beams outruns it (docs/performance.md, "A step rule for the whole network"). The
        // Euler–Bernoulli element, whose channels the beam rule bounds: the paper's beam
        // (`shear_flexibility = 1`, `uniform_bending = 0`) is softer than that bound, and
        // stays stable at the largest fraction allowed.
        &TINY.replace(
            "checkpoint_every = 500",
            "dt_fraction = 0.5\ndt_rule = \"beam\"\n[bonds]\nshear_flexibility = 0.0\n\
             uniform_bending = 1.0",
        ),
    );
    // Into a directory that holds a good run, replacing it: the failed run leaves it as it
    // was and its own output beside it, in out.partial.
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("summary.json"), "a good run").unwrap();
    std::fs::write(out.join("run.rrd"), "its recording").unwrap();
    let end = run_command(&cfg, &out).arg("--force").output().unwrap();
    assert_eq!(end.status.code(), Some(1));
    let err = String::from_utf8_lossy(&end.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("diverged at step") && err.contains("dt_fraction"),
        "{err}"
    );
    assert!(
        err.contains("out.partial") && err.contains("is as it was"),
        "{err}"
    );
    let names: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
    assert_eq!(
        std::fs::read_to_string(out.join("summary.json")).unwrap(),
        "a good run"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("run.rrd")).unwrap(),
        "its recording"
    );
    let out = dir.join("out.partial");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["stop_reason"], "diverged");
    // What was written before the blow-up is finite.
    for table in ["stress_strain.csv", "breaks.csv"] {
        let text = std::fs::read_to_string(out.join(table)).unwrap();
        assert!(
            !text.contains("NaN") && !text.contains("inf"),
            "{table} holds non-finite values"
        );
    }
    let curve = std::fs::read_to_string(out.join("stress_strain.csv")).unwrap();
    for line in curve.lines().skip(1) {
        let stress: f64 = line.split(',').nth(3).unwrap().parse().unwrap();
        assert!(stress.is_finite());
    }
}

fn assert_exit_2(cmd: &mut Command, expect: &str) {
    let end = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&end.stderr);
    assert_eq!(end.status.code(), Some(2), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains(expect), "expected `{expect}` in: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn bad_packings_checkpoints_and_tables_are_refused() {
    let dir = common::temp_dir("reliability-bad");
    let sample = dir.join("sample");
    assert!(
        crackle()
            .args(["sample", "--quiet", "--config"])
            .arg(config_file(&dir, TINY))
            .arg("--out")
            .arg(&sample)
            .status()
            .unwrap()
            .success()
    );
    let csv = std::fs::read_to_string(sample.join("packing.csv")).unwrap();
    let json = std::fs::read_to_string(sample.join("packing.json")).unwrap();
    let variant = |name: &str, csv: &str| -> PathBuf {
        let d = dir.join(name);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("packing.csv"), csv).unwrap();
        std::fs::write(d.join("packing.json"), &json).unwrap();
        d
    };
    let lines: Vec<&str> = csv.lines().collect();
    // Grain 1 moved onto grain 0.
    let mut moved = lines.clone();
    let first: Vec<&str> = lines[1].split(',').collect();
    let second: Vec<&str> = lines[2].split(',').collect();
    let overlapping = format!(
        "{},{},{},{},{}",
        second[0], first[1], first[2], first[3], second[4]
    );
    moved[2] = &overlapping;
    let overlap = variant("overlap", &(moved.join("\n") + "\n"));
    // Grain 0 far outside the cylinder.
    let mut outside = lines.clone();
    let far = format!("{},1.0,0,0.001,{}", first[0], first[4]);
    outside[1] = &far;
    let outside = variant("outside", &(outside.join("\n") + "\n"));
    // Cut in the middle of a line.
    let truncated = variant("truncated", &csv[..csv.len() / 2]);
    // Cut at a line boundary: a smaller sample, unless the count of packing.json is checked.
    let cut = variant("cut", &(lines[..lines.len() / 2].join("\n") + "\n"));
    // Grain 1 numbered 0 again.
    let mut dup = lines.clone();
    let renumbered = format!("{},{}", first[0], second[1..].join(","));
    dup[2] = &renumbered;
    let duplicate = variant("duplicate", &(dup.join("\n") + "\n"));
    // Grain 0 a thousandth of R_min (it tripled the peak stress when accepted).
    let mut small = lines.clone();
    let speck = format!("{},{},{},{},1e-9", first[0], first[1], first[2], first[3]);
    small[1] = &speck;
    let speck = variant("speck", &(small.join("\n") + "\n"));
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("summary.json"), "earlier result").unwrap();
    for (d, expect) in [
        (&overlap, "overlap"),
        (&outside, "sticks out of the cylinder"),
        (&truncated, "packing.csv"),
        (&cut, "lists `particles`"),
        (&duplicate, "column `id`: expected 1"),
        (&speck, "below r_min_m"),
    ] {
        assert_exit_2(
            crackle()
                .args(["run", "--quiet", "--force", "--sample"])
                .arg(d)
                .arg("--out")
                .arg(&out),
            expect,
        );
    }
    // An earlier result in the output directory is never overwritten by a refused run, even
    // one that was allowed to replace it; and no staging directory is left behind.
    assert!(!dir.join("out.partial").exists());
    assert_eq!(
        std::fs::read_to_string(out.join("summary.json")).unwrap(),
        "earlier result"
    );

    // Checkpoints: not one, another format version, cut short.
    let ck = dir.join("ck");
    std::fs::create_dir_all(&ck).unwrap();
    for (bytes, expect) in [
        (b"not a checkpoint".to_vec(), "not a crackle checkpoint"),
        (
            [crackle::checkpoint::MAGIC, &7u32.to_le_bytes()].concat(),
            "format version 7",
        ),
        (
            [
                crackle::checkpoint::MAGIC,
                &crackle::checkpoint::VERSION.to_le_bytes(),
                &[0u8; 40],
            ]
            .concat(),
            "truncated or corrupt",
        ),
    ] {
        std::fs::write(ck.join("checkpoint.bin"), bytes).unwrap();
        assert_exit_2(
            crackle().args(["run", "--quiet", "--resume"]).arg(&ck),
            expect,
        );
    }
    // A truncated table for `crackle analyze`.
    let (cfg, _) = reference();
    let run_dir = dir.join("run");
    assert!(run_command(cfg, &run_dir).status().unwrap().success());
    let bursts = std::fs::read_to_string(run_dir.join("bursts.csv")).unwrap();
    let summary = std::fs::read(run_dir.join("summary.json")).unwrap();
    std::fs::write(run_dir.join("bursts.csv"), &bursts[..bursts.len() * 2 / 3]).unwrap();
    assert_exit_2(
        crackle().args(["analyze", "--quiet"]).arg(&run_dir),
        "bursts.csv",
    );
    // Cut at a line boundary, or a burst larger than the network: refused by the summary's
    // counts, and the summary's statistics are left alone.
    let lines: Vec<&str> = bursts.lines().collect();
    assert!(lines.len() > 4, "the tiny run has bursts to cut");
    let cut = lines[..lines.len() / 2].join("\n") + "\n";
    std::fs::write(run_dir.join("bursts.csv"), cut).unwrap();
    assert_exit_2(
        crackle().args(["analyze", "--quiet"]).arg(&run_dir),
        "summary.json has `bursts`",
    );
    let mut fields: Vec<String> = lines[1].split(',').map(String::from).collect();
    fields[1] = "100000000".into();
    let mut huge: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    huge[1] = fields.join(",");
    std::fs::write(run_dir.join("bursts.csv"), huge.join("\n") + "\n").unwrap();
    assert_exit_2(
        crackle().args(["analyze", "--quiet"]).arg(&run_dir),
        "but the network has",
    );
    assert_eq!(
        std::fs::read(run_dir.join("summary.json")).unwrap(),
        summary
    );
}

/// Random bytes, truncations and flipped bytes of valid inputs: every reader answers with
/// an error (or, for a harmless change, a value), never a panic. Deterministic (seeded).
#[test]
fn readers_never_panic_on_garbage() {
    let dir = common::temp_dir("reliability-fuzz");
    let (cfg, _) = reference();
    let run_dir = dir.join("run");
    assert!(run_command(cfg, &run_dir).status().unwrap().success());
    let sample = dir.join("sample");
    assert!(
        crackle()
            .args(["sample", "--quiet", "--config"])
            .arg(cfg)
            .arg("--out")
            .arg(&sample)
            .status()
            .unwrap()
            .success()
    );
    let mut rng = rand_pcg::Pcg64::seed_from_u64(2026);
    let mutate = |bytes: &[u8], rng: &mut rand_pcg::Pcg64| -> Vec<u8> {
        match rng.random_range(0..3) {
            0 => bytes[..rng.random_range(0..=bytes.len())].to_vec(),
            1 => {
                let mut b = bytes.to_vec();
                for _ in 0..rng.random_range(1..8) {
                    if !b.is_empty() {
                        let k = rng.random_range(0..b.len());
                        b[k] = rng.random();
                    }
                }
                b
            }
            _ => (0..rng.random_range(0..512))
                .map(|_| rng.random())
                .collect(),
        }
    };
    // The configuration parser.
    let toml = crackle::Preset::Small.config().to_toml();
    for _ in 0..300 {
        let b = mutate(toml.as_bytes(), &mut rng);
        let text = String::from_utf8_lossy(&b);
        let _ = crackle::Config::resolve(Some(("fuzz.toml", &text)), &Default::default());
    }
    // Checkpoints: every corruption is caught (the checksum sees flipped bytes).
    let ckpt_dir = dir.join("ckpt");
    let mut child = run_command(cfg, &ckpt_dir).spawn().unwrap();
    let ckpt = dir.join("ckpt.partial/checkpoint.bin");
    wait_for(&ckpt, &mut child);
    std::thread::sleep(Duration::from_millis(50));
    child.kill().unwrap();
    let _ = child.wait();
    let good = std::fs::read(&ckpt).unwrap();
    assert!(crackle::checkpoint::decode(&good).is_ok());
    for _ in 0..200 {
        let b = mutate(&good, &mut rng);
        if b != good {
            assert!(crackle::checkpoint::decode(&b).is_err());
        }
    }
    // Packings, tables and recordings.
    let packing_csv = std::fs::read(sample.join("packing.csv")).unwrap();
    let packing_json = std::fs::read(sample.join("packing.json")).unwrap();
    let bursts = std::fs::read(run_dir.join("bursts.csv")).unwrap();
    let fragments = std::fs::read(run_dir.join("fragments.csv")).unwrap();
    let rrd = std::fs::read(run_dir.join("run.rrd")).unwrap();
    let scratch = dir.join("scratch");
    std::fs::create_dir_all(&scratch).unwrap();
    for i in 0..60 {
        let (csv, json) = if i % 2 == 0 {
            (mutate(&packing_csv, &mut rng), packing_json.clone())
        } else {
            (packing_csv.clone(), mutate(&packing_json, &mut rng))
        };
        std::fs::write(scratch.join("packing.csv"), csv).unwrap();
        std::fs::write(scratch.join("packing.json"), json).unwrap();
        let _ = crackle::io::read_packing(&scratch);
        std::fs::write(scratch.join("bursts.csv"), mutate(&bursts, &mut rng)).unwrap();
        let _ = crackle::io::read_bursts(&scratch.join("bursts.csv"));
        std::fs::write(scratch.join("fragments.csv"), mutate(&fragments, &mut rng)).unwrap();
        let _ = crackle::io::read_fragment_masses(&scratch.join("fragments.csv"));
    }
    // A message length made absurd (the first message's, after the 12-byte stream header):
    // Rerun's decoder would reserve that much memory and abort the process.
    let mut absurd = rrd.clone();
    absurd[12 + 8..12 + 16].copy_from_slice(&(u64::MAX / 3).to_le_bytes());
    std::fs::write(scratch.join("run.rrd"), &absurd).unwrap();
    assert!(crackle::telemetry::read::Recording::open_complete(&scratch.join("run.rrd")).is_err());
    for _ in 0..12 {
        // Truncations: a recording cut short is read as far as it goes. (Flipped bytes are not
        // fuzzed here: one inside an Arrow buffer's length makes Arrow's own decoder reserve
        // petabytes and abort the process, which no reader built on it can catch — see
        // docs/reliability.md; the absurd message length above is the case crackle guards.)
        let cut = rrd[..rng.random_range(0..=rrd.len())].to_vec();
        std::fs::write(scratch.join("run.rrd"), cut).unwrap();
        if let Ok(r) = crackle::telemetry::read::Recording::open(&scratch.join("run.rrd")) {
            let _ = crackle::telemetry::compare::digest(&r);
        }
    }
}

#[test]
fn seeds_past_the_toml_range_a_misdirected_resume_and_a_sample_too_big_are_refused() {
    let dir = common::temp_dir("reliability-seeds");
    // 2⁶³ is the first seed a run's config.toml could not hold.
    let out = dir.join("run");
    assert_exit_2(
        crackle()
            .args(["run", "--quiet", "--seed", "9223372036854775808", "--out"])
            .arg(&out),
        "`seed`",
    );
    assert!(!out.exists());
    // The last seed of an ensemble must not wrap round to 0.
    let ens = dir.join("ens");
    assert_exit_2(
        crackle()
            .args(["ensemble", "--quiet", "--samples", "2"])
            .args(["--first-seed", "18446744073709551615", "--out"])
            .arg(&ens),
        "--first-seed",
    );
    assert!(!ens.exists());
    // `--resume D --out E` would write into D while the user looks in E.
    std::fs::create_dir_all(&out).unwrap();
    assert_exit_2(
        crackle()
            .args(["run", "--resume"])
            .arg(&out)
            .arg("--out")
            .arg(dir.join("elsewhere")),
        "drop --out",
    );
    assert!(!dir.join("elsewhere").exists());
    // A cylinder inside the documented ranges whose sample no machine holds (≈ 10¹¹ grains)
    // is stopped before anything is allocated or written (where the machine's memory can
    // be read).
    let big = dir.join("big");
    if !Path::new("/proc/meminfo").exists() {
        let _ = std::fs::remove_dir_all(&dir);
        return;
    }
    assert_exit_2(
        crackle()
            .args(["sample", "--quiet", "--config"])
            .arg(config_file(
                &dir,
                "[sample]\ndiameter_rmin = 1e5\nheight_rmin = 1e5\n",
            ))
            .arg("--out")
            .arg(&big),
        "sample.diameter_rmin",
    );
    assert!(!big.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A directory that holds a run is replaced only with --force, and then whole: no file of the
/// old run stays beside the new one. A recording named by --save is protected the same way,
/// and a recording cut short is refused by `crackle compare` (exit 2) instead of compared.
#[test]
fn an_earlier_run_is_replaced_only_when_asked_and_then_whole() {
    let (cfg, expected) = reference();
    let dir = common::temp_dir("reliability-replace");
    let out = dir.join("out");
    assert!(run_command(cfg, &out).status().unwrap().success());
    let rrd = std::fs::read(out.join("run.rrd")).unwrap();
    assert_exit_2(&mut run_command(cfg, &out), "--force");
    assert_eq!(std::fs::read(out.join("run.rrd")).unwrap(), rrd);
    assert!(!dir.join("out.partial").exists());

    // An interrupted run's checkpoint: the message points to --resume.
    std::fs::write(out.join("checkpoint.bin"), b"a checkpoint").unwrap();
    assert_exit_2(&mut run_command(cfg, &out), "--resume");
    assert_eq!(
        std::fs::read(out.join("checkpoint.bin")).unwrap(),
        b"a checkpoint"
    );

    // With --force and no recording, the new run's files and nothing of the old one.
    let end = run_command(cfg, &out)
        .args(["--force", "--no-recording"])
        .output()
        .unwrap();
    assert!(end.status.success(), "{end:?}");
    assert!(
        !out.join("run.rrd").exists(),
        "the old recording beside the new tables"
    );
    assert!(!out.join("checkpoint.bin").exists());
    assert_eq!(&outputs(&out), expected);
    assert!(!dir.join("out.partial").exists());

    // --save FILE: an existing file needs --force; the new recording replaces it whole.
    let saved = dir.join("saved.rrd");
    std::fs::write(&saved, b"another recording").unwrap();
    let other = dir.join("other");
    assert_exit_2(
        run_command(cfg, &other).arg("--save").arg(&saved),
        "--force",
    );
    assert!(!other.exists());
    assert_eq!(std::fs::read(&saved).unwrap(), b"another recording");
    let end = run_command(cfg, &other)
        .arg("--save")
        .arg(&saved)
        .arg("--force")
        .output()
        .unwrap();
    assert!(end.status.success(), "{end:?}");
    crackle::telemetry::read::Recording::open_complete(&saved).unwrap();
    assert!(!dir.join("saved.rrd.partial").exists());

    // A recording cut short (a full disk, a killed run): compare says so and exits 2.
    let cut = dir.join("cut.rrd");
    std::fs::write(&cut, &rrd[..rrd.len() / 2]).unwrap();
    assert_exit_2(crackle().arg("compare").arg(&saved).arg(&cut), "incomplete");
}

/// `crackle check-elastic --out DIR` on a run's directory would replace the run's
/// `stress_strain.csv` with the check's explicit curve: refused without --force (nothing
/// touched, nothing staged); with --force the check replaces the run whole. `crackle sample
/// --out DIR` over a different sample is refused too (a run compressed from it would no
/// longer match), while the same seed rewrites it harmlessly.
#[test]
fn a_check_or_a_sample_does_not_mix_into_an_earlier_run() {
    let (cfg, expected) = reference();
    let dir = common::temp_dir("reliability-check-sample");
    let out = dir.join("out");
    assert!(run_command(cfg, &out).status().unwrap().success());
    let check = |out: &Path| {
        let mut c = crackle();
        c.args(["check-elastic", "--quiet", "--config"])
            .arg(cfg)
            .arg("--out")
            .arg(out);
        c
    };
    assert_exit_2(&mut check(&out), "--force");
    assert_eq!(&outputs(&out), expected);
    assert!(!dir.join("out.partial").exists());
    let end = check(&out).arg("--force").output().unwrap();
    assert!(end.status.success(), "{end:?}");
    assert!(out.join("elastic_check.json").exists());
    assert!(
        !out.join("summary.json").exists() && !out.join("breaks.csv").exists(),
        "no table of the replaced run is left beside the check"
    );
    assert!(!dir.join("out.partial").exists());

    let sample = |seed: &str| {
        let mut c = crackle();
        c.args(["sample", "--quiet", "--seed", seed, "--config"])
            .arg(cfg)
            .arg("--out")
            .arg(dir.join("sample"));
        c
    };
    assert!(sample("3").status().unwrap().success());
    let packing = std::fs::read(dir.join("sample/packing.csv")).unwrap();
    assert!(
        sample("3").status().unwrap().success(),
        "the same grains again"
    );
    assert_exit_2(&mut sample("4"), "--force");
    assert_eq!(
        std::fs::read(dir.join("sample/packing.csv")).unwrap(),
        packing
    );
    assert!(sample("4").arg("--force").status().unwrap().success());
    assert_ne!(
        std::fs::read(dir.join("sample/packing.csv")).unwrap(),
        packing
    );
}

/// A full disk, made by a file-size limit (`ulimit -f`, with SIGXFSZ ignored so that a write
/// past it fails with EFBIG as on a full disk): a new run with --force over a finished one
/// ends in an error and leaves the finished run exactly as it was, whether the limit stops a
/// table or only cuts the recording short (the end-of-stream mark is missing while the
/// summary got in), and its own output stays in the staging directory.
#[test]
fn a_full_disk_leaves_the_earlier_run_as_it_was() {
    let (cfg, _) = reference();
    let dir = common::temp_dir("reliability-full-disk");
    let out = dir.join("out");
    assert!(run_command(cfg, &out).status().unwrap().success());
    // Every file of a directory with its bytes, by name.
    let contents = |dir: &Path| -> Vec<(std::ffi::OsString, Vec<u8>)> {
        let mut v: Vec<_> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| {
                let e = e.unwrap();
                (e.file_name(), std::fs::read(e.path()).unwrap())
            })
            .collect();
        v.sort();
        v
    };
    let before = contents(&out);
    let size = |name: &str| std::fs::metadata(out.join(name)).unwrap().len();
    let largest_table = TABLES.iter().map(|t| size(t)).max().unwrap();
    let recording = size("run.rrd");
    assert!(
        largest_table < recording,
        "the recording is the largest file"
    );
    for (limit, expect) in [
        (largest_table / 2, "cannot write"),
        ((largest_table + recording) / 2, "incomplete"),
    ] {
        let blocks = limit / 512;
        let exe = env!("CARGO_BIN_EXE_crackle");
        let end = Command::new("sh")
            .arg("-c")
            .arg(format!(
                "trap '' XFSZ; ulimit -f {blocks}; exec \"$0\" run --quiet --frames 5 \
                 --no-elastic-check --seed 2 --force --config \"$1\" --out \"$2\""
            ))
            .arg(exe)
            .arg(cfg)
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&end.stderr);
        assert!(!end.status.success(), "limit {limit} B: {err}");
        assert!(err.contains(expect), "limit {limit} B: {err}");
        assert!(err.contains("is as it was"), "{err}");
        assert!(
            contents(&out) == before,
            "limit {limit} B: the finished run was touched"
        );
        let stage = dir.join("out.partial");
        assert!(stage.join("staging.json").exists(), "{err}");
        std::fs::remove_dir_all(&stage).unwrap();
    }
}

/// A signal before the compression (here during sedimentation) ends the command at once with
/// exit 130 and one line, writes nothing, and works even when the shell that started crackle
/// ignored SIGINT (as a shell does for a job started in the background).
#[test]
fn a_signal_before_the_compression_exits_130_with_a_message() {
    let dir = common::temp_dir("reliability-early-signal");
    for (sig, ignored) in [("TERM", false), ("INT", true)] {
        let out = dir.join(format!("sample-{sig}"));
        let trap = if ignored { "trap '' INT; " } else { "" };
        let script = format!(
            "{trap}exec '{}' sample --quiet --preset paper --threads 1 --out '{}'",
            env!("CARGO_BIN_EXE_crackle"),
            out.display()
        );
        let child = Command::new("sh")
            .args(["-c", &script])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // The paper's sample takes seconds to settle: the signal comes in the middle.
        std::thread::sleep(Duration::from_millis(700));
        signal(&child, sig);
        let end = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&end.stderr);
        assert_eq!(end.status.code(), Some(130), "SIG{sig}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(err.contains(&format!("interrupted by SIG{sig}")), "{err}");
        assert!(!out.join("packing.csv").exists());
    }
}

/// A run interrupted and resumed ends with the implicit check compared against the whole
/// curve, as a run never stopped: `elastic_check.json` does not keep the modulus of the
/// partial curve it had at the interruption.
#[test]
fn the_elastic_check_of_a_resumed_run_is_that_of_the_whole_curve() {
    let dir = common::temp_dir("reliability-check");
    let cfg = config_file(&dir, TINY);
    let command = |out: &Path| {
        let mut c = crackle();
        c.args(["run", "--quiet", "--no-recording", "--config"])
            .arg(&cfg)
            .arg("--out")
            .arg(out);
        c
    };
    let whole = dir.join("whole");
    assert!(command(&whole).status().unwrap().success());
    let out = dir.join("out");
    let mut child = command(&out).spawn().unwrap();
    wait_for(&dir.join("out.partial/checkpoint.bin"), &mut child);
    signal(&child, "TERM");
    assert_eq!(child.wait().unwrap().code(), Some(130));
    let read = |d: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(d.join("elastic_check.json")).unwrap())
            .unwrap()
    };
    let partial = read(&out)["curve_modulus_pa"].as_f64().unwrap();
    let expected = read(&whole)["curve_modulus_pa"].as_f64().unwrap();
    assert_ne!(
        partial, expected,
        "the interruption came before the curve was whole"
    );
    let resumed = crackle()
        .args(["run", "--quiet", "--resume"])
        .arg(&out)
        .status()
        .unwrap();
    assert!(resumed.success());
    assert_eq!(read(&out)["curve_modulus_pa"].as_f64().unwrap(), expected);
    assert_eq!(
        read(&out)["curve_modulus_rel_diff"],
        read(&whole)["curve_modulus_rel_diff"]
    );
}

/// `largest_fragment_bridge_beams`: a run stopped before its failure (the tiny run to
/// ε = 0.009, at its peak: it fails at ≈ 0.0105) still holds its two clamped layers together by
/// many intact beams; `crackle analyze`, which rebuilds the network from grains.csv and
/// breaks.csv, finds the same count as the run did from its live network.
#[test]
fn analyze_finds_the_bridge_the_run_found() {
    let dir = common::temp_dir("reliability-bridge");
    let cfg = config_file(
        &dir,
        &TINY.replace("max_strain = 0.015", "max_strain = 0.009"),
    );
    let out = dir.join("run");
    assert!(run_command(&cfg, &out).status().unwrap().success());
    let read = || -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
    };
    let run = read()["largest_fragment_bridge_beams"].as_u64();
    let beams = read()["beams"].as_u64().unwrap();
    let bridge = run.expect("the unfailed sample holds both layers");
    assert!(bridge > 10 && bridge < beams, "{bridge} of {beams} beams");
    let mut blank = read();
    blank["largest_fragment_bridge_beams"] = serde_json::Value::Null;
    std::fs::write(out.join("summary.json"), blank.to_string()).unwrap();
    assert!(
        crackle()
            .args(["analyze", "--quiet"])
            .arg(&out)
            .status()
            .unwrap()
            .success()
    );
    assert_eq!(
        read()["largest_fragment_bridge_beams"].as_u64(),
        Some(bridge)
    );
}

/// A reader that stops reading (`crackle config | head -1`) ends the command quietly: exit 0,
/// nothing on stderr, no panic; a full disk stays an error (exit 1, one line).
#[test]
fn a_closed_pipe_ends_a_printing_command_quietly() {
    for args in [
        &["config", "--preset", "paper"][..],
        &["timestep", "--preset", "small"][..],
    ] {
        let mut child = crackle()
            .args(args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // Close the reading end before the command prints anything.
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{args:?}: {:?}, {stderr}", out.status);
        assert!(stderr.is_empty(), "{args:?}: {stderr}");
    }
    if let Ok(full) = std::fs::File::create("/dev/full") {
        let out = crackle()
            .args(["config", "--preset", "paper"])
            .stdout(full)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{stderr}");
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
    }
}

/// `examples/slurm_million.sh`, the cluster node's script, on the tiny sample: Slurm's warning
/// signal (SIGTERM to the script) stops the run with its checkpoint, the script submitted again
/// finishes it with the tables of a run never stopped, and a third time does nothing.
#[test]
fn the_cluster_script_stops_resumes_and_finishes() {
    let (cfg, expected) = reference();
    let dir = common::temp_dir("reliability-slurm-script");
    let out = dir.join("out");
    let bin = Path::new(env!("CARGO_BIN_EXE_crackle")).parent().unwrap();
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/slurm_million.sh");
    let submit = || {
        let mut c = Command::new("bash");
        c.arg(&script)
            .env("PATH", &path)
            .env("PRESET", "small")
            .env("CONFIG", cfg)
            .env("OUT", &out)
            .env("FRAMES", "5")
            .env("SLURM_CPUS_PER_TASK", "1");
        c
    };
    let mut first = submit()
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    wait_for(&dir.join("out.partial/checkpoint.bin"), &mut first);
    signal(&first, "TERM");
    let end = first.wait_with_output().unwrap();
    assert_eq!(end.status.code(), Some(130), "{end:?}");
    assert!(
        out.join("checkpoint.bin").exists(),
        "stopped with its checkpoint"
    );

    let second = submit().output().unwrap();
    assert!(second.status.success(), "{second:?}");
    assert_eq!(&outputs(&out), expected);
    assert!(!out.join("checkpoint.bin").exists());
    // The resubmission names no --frames: the rest is recorded at the first part's interval
    // (FRAMES = 5 over the run; before the fix, the 300 of a new run), so that
    // the two parts together hold those frames and each part's first and last.
    let frames: usize = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "rrd"))
        .map(|p| {
            crackle::telemetry::read::Recording::open(&p)
                .unwrap()
                .recording_values()
                .iter()
                .filter(|(e, c, _)| {
                    e == crackle::telemetry::entities::PARTICLES && c == "Points3D:positions"
                })
                .count()
        })
        .sum();
    assert!((3..=12).contains(&frames), "{frames} particle frames");

    let third = submit().output().unwrap();
    assert!(third.status.success(), "{third:?}");
    assert!(
        String::from_utf8_lossy(&third.stdout).contains("holds a finished run"),
        "{third:?}"
    );
    assert_eq!(&outputs(&out), expected, "the finished run left as it was");
}
