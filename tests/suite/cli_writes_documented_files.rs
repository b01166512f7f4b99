//! `crackle sample --out DIR` writes the documented files (docs/outputs.md): `packing.csv`
//! with the header `id,x,y,z,radius` and one grain a row, and `packing.json` with the keys
//! the documentation lists and a grain count equal to the table's rows. Bad input exits with
//! code 2, one line on stderr naming the problem, and leaves nothing behind.

use std::path::Path;

use crate::common::{self, crackle};

/// A cylinder a quarter of the paper's height and diameter (≈ 300 grains): enough for the
/// files, quick to make.
const TINY: &str = "[sample]\ndiameter_rmin = 120.0\nheight_rmin = 250.0\n";

#[test]
fn sample_writes_the_documented_files() {
    let dir = common::temp_dir("cli-sample");
    let cfg = dir.join("tiny.toml");
    std::fs::write(&cfg, TINY).unwrap();
    let out = dir.join("out");
    let status = crackle()
        .args(["sample", "--quiet", "--seed", "3", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let csv = std::fs::read_to_string(out.join("packing.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("id,x,y,z,radius"));
    let rows: Vec<&str> = lines.collect();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("packing.json")).unwrap()).unwrap();
    for key in [
        "particles",
        "mean_radius_rmin",
        "mean_contacts",
        "packing_fraction",
        "sigma_r",
        "seed",
        "wall_secs",
        "radius_histogram",
        "radius_vs_height",
        "contact_histogram",
        "contacts_vs_height",
        "crackle_version",
    ] {
        assert!(json.get(key).is_some(), "packing.json lacks `{key}`");
    }
    assert_eq!(json["particles"].as_u64().unwrap() as usize, rows.len());
    assert_eq!(json["seed"].as_u64(), Some(3));
    // Radii in metres: between R_min = 1e-5 m and R_max = 2e-4 m.
    for row in &rows {
        let r: f64 = row.rsplit(',').next().unwrap().parse().unwrap();
        assert!((1e-5..=2e-4).contains(&r), "radius {r}");
    }
    // Nothing temporary is left beside the results.
    let names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

fn assert_bad_input(args: &[&str], expect: &str, out: &Path) {
    let o = crackle().args(args).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{args:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    assert!(err.contains(expect), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out.exists(), "{args:?} left {out:?} behind");
}

#[test]
fn bad_input_exits_2_with_one_line_and_writes_nothing() {
    let dir = common::temp_dir("cli-bad");
    let out = dir.join("out");
    let out_s = out.to_str().unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[sample]\nradius_ratio = 0.5\n").unwrap();
    assert_bad_input(
        &["sample", "--config", bad.to_str().unwrap(), "--out", out_s],
        "sample.radius_ratio",
        &out,
    );
    let unknown = dir.join("unknown.toml");
    std::fs::write(&unknown, "[sample]\nradius = 3\n").unwrap();
    assert_bad_input(
        &[
            "sample",
            "--config",
            unknown.to_str().unwrap(),
            "--out",
            out_s,
        ],
        "sample.radius",
        &out,
    );
    let missing = dir.join("missing.toml");
    assert_bad_input(
        &[
            "sample",
            "--config",
            missing.to_str().unwrap(),
            "--out",
            out_s,
        ],
        "missing.toml",
        &out,
    );
    assert_bad_input(&["sample", "--seed", "abc", "--out", out_s], "--seed", &out);
    assert_bad_input(
        &["sample", "--preset", "huge", "--out", out_s],
        "--preset",
        &out,
    );
    // Clamped layers that leave no grain free to compress.
    let thick = dir.join("thick.toml");
    std::fs::write(
        &thick,
        tiny!("", "[compression]\nlayer_thickness_rmax = 20.0\n"),
    )
    .unwrap();
    assert_bad_input(
        &[
            "run",
            "--quiet",
            "--config",
            thick.to_str().unwrap(),
            "--out",
            out_s,
        ],
        "layer_thickness_rmax",
        &out,
    );
    // A file where the output directory should be.
    let blocker = dir.join("blocker");
    std::fs::write(&blocker, "").unwrap();
    let inside = blocker.join("out");
    assert_bad_input(
        &["sample", "--out", inside.to_str().unwrap()],
        "blocker",
        &inside,
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `crackle export` writes the bonded sample: a LAMMPS `bpm/sphere` data file whose header
/// counts match its `Atoms` and `Bonds` sections (the run's network of near-neighbour beams,
/// of a full Delaunay with 6–7.5 edges per grain), and a VTK file
/// with as many points and lines; `--sample DIR` reuses a saved sample.
/// `crackle check-elastic --implicit-only` writes the implicit side alone: the modulus, the
/// predicted first break and the lateral expansion, the explicit keys null, no stress table.
#[test]
fn check_elastic_implicit_only_writes_the_implicit_side() {
    let dir = common::temp_dir("cli-implicit-only");
    let cfg = dir.join("tiny.toml");
    std::fs::write(&cfg, TINY).unwrap();
    let out = dir.join("check");
    let ok = crackle()
        .args(["check-elastic", "--quiet", "--implicit-only", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(&out)
        .status()
        .unwrap();
    assert!(ok.success());
    let text = std::fs::read_to_string(out.join("elastic_check.json")).unwrap();
    let check: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert!(check["implicit_modulus_pa"].as_f64().unwrap() > 0.0);
    assert!(check["predicted_first_break_strain"].as_f64().unwrap() > 0.0);
    assert!(check["explicit_modulus_pa"].is_null(), "{check}");
    assert!(check["explicit_first_break_strain"].is_null(), "{check}");
    let lateral = &check["lateral_expansion"];
    assert_eq!(lateral["by_tenth"].as_array().unwrap().len(), 10, "{check}");
    assert!(lateral["middle"].as_f64().unwrap() > 0.0, "{check}");
    assert!(!out.join("stress_strain.csv").exists());
}

#[test]
fn export_writes_lammps_and_vtk() {
    let dir = common::temp_dir("cli-export");
    let cfg = dir.join("tiny.toml");
    std::fs::write(&cfg, TINY).unwrap();
    let sample = dir.join("sample");
    let ok = crackle()
        .args(["sample", "--quiet", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(&sample)
        .status()
        .unwrap();
    assert!(ok.success());
    let data = dir.join("out/sample.data");
    let vtk = dir.join("out/sample.vtk");
    let ok = crackle()
        .args(["export", "--quiet", "--sample"])
        .arg(&sample)
        .arg("--lammps")
        .arg(&data)
        .arg("--vtk")
        .arg(&vtk)
        .status()
        .unwrap();
    assert!(ok.success());
    let text = std::fs::read_to_string(&data).unwrap();
    let header = |word: &str| -> usize {
        text.lines()
            .find(|l| l.ends_with(word))
            .and_then(|l| l.split_whitespace().next())
            .and_then(|n| n.parse().ok())
            .unwrap()
    };
    let (atoms, bonds) = (header(" atoms"), header(" bonds"));
    let section = |name: &str| -> usize {
        text.split(name)
            .nth(1)
            .unwrap()
            .lines()
            .skip_while(|l| l.trim().is_empty())
            .take_while(|l| !l.trim().is_empty())
            .count()
    };
    assert_eq!(section("Atoms # bpm/sphere"), atoms);
    assert_eq!(section("\nBonds\n"), bonds);
    let grains = std::fs::read_to_string(sample.join("packing.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    assert_eq!(atoms, grains);
    // The bonds are the run's network: the Delaunay edges between near neighbours
    // (`bonds.max_length_ratio`), as the library builds them for the same packing; the full
    // Delaunay has 6–7.5 edges per grain.
    let packing = crackle::io::read_packing(&sample).unwrap();
    let config = crackle::Preset::Small.config();
    let net = crackle::bonds::network::BeamNetwork::for_packing(
        &packing,
        &config.material,
        &config.bonds,
    )
    .unwrap();
    assert_eq!(bonds, net.len());
    let all = crackle::config::BondsConfig {
        max_length_ratio: 0.0,
        ..config.bonds.clone()
    };
    let full = crackle::bonds::network::BeamNetwork::for_packing(&packing, &config.material, &all)
        .unwrap();
    let per_grain = full.len() as f64 / atoms as f64;
    assert!(
        (6.0..=7.5).contains(&per_grain),
        "{per_grain} Delaunay edges per grain"
    );
    assert!(net.len() < full.len(), "{} {}", net.len(), full.len());
    let v = std::fs::read_to_string(&vtk).unwrap();
    assert!(v.contains(&format!("POINTS {atoms} double")));
    assert!(v.contains(&format!("LINES {bonds} {}", 3 * bonds)));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `crackle run` writes the tables with the documented headers, `summary.json` with the
/// documented keys, and the recording; the burst sizes in `bursts.csv` sum to the rows of
/// `breaks.csv` and to `broken_beams`.
#[test]
fn run_writes_the_documented_files() {
    let dir = common::temp_dir("cli-run");
    let cfg = dir.join("run.toml");
    std::fs::write(
        &cfg,
        // The paper's beam read literally (`P7`, docs/model-choices.md, Question 31): on this
        // run's band the masses `crackle analyze` rebuilt from grains.csv once differed from
        // the engine's in their last bit, which moved the band's mass fractions.
        tiny!(
            "",
            "\
         [bonds]\nshear_flexibility = 1.0\nuniform_bending = 0.0\n\
         [compression]\nstrain_per_step = 2e-6\nmax_strain = 0.012\n"
        ),
    )
    .unwrap();
    let out = dir.join("out");
    let status = crackle()
        .args(["run", "--quiet", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let read = |name: &str| std::fs::read_to_string(out.join(name)).unwrap();
    let headers = [
        ("stress_strain.csv", crackle::io::STRESS_STRAIN_HEADER),
        ("breaks.csv", crackle::io::BREAKS_HEADER),
        ("bursts.csv", crackle::io::BURSTS_HEADER),
        ("fragments.csv", crackle::io::FRAGMENTS_HEADER),
        ("grains.csv", crackle::io::GRAINS_HEADER),
        ("grains_end.csv", crackle::io::GRAINS_END_HEADER),
    ];
    let docs =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/outputs.md")).unwrap();
    // A table has its documented header, and docs/outputs.md's table for the file lists
    // exactly its columns, in order.
    let check_table = |name: &str, header: &str| {
        assert_eq!(read(name).lines().next(), Some(header), "{name}");
        assert_eq!(
            common::documented_columns(&docs, name),
            header.split(',').collect::<Vec<_>>(),
            "docs/outputs.md's table for {name} against its header"
        );
    };
    for (name, header) in headers {
        check_table(name, header);
    }
    // A JSON file has the keys, and docs/outputs.md names each of them.
    let check_keys = |name: &str, keys: &[&str]| -> serde_json::Value {
        let v: serde_json::Value = serde_json::from_str(&read(name)).unwrap();
        for key in keys {
            assert!(v.get(key).is_some(), "{name} lacks `{key}`");
            assert!(
                docs.contains(&format!("`{key}`")),
                "docs/outputs.md lacks `{key}`"
            );
        }
        v
    };
    let summary = check_keys(
        "summary.json",
        &[
            "particles",
            "beams",
            "steps",
            "dt_secs",
            "wall_secs",
            "first_break_strain",
            "yield_strain",
            "peak_strain",
            "peak_stress_pa",
            "youngs_modulus_pa",
            "broken_beams",
            "bursts",
            "largest_burst",
            "band_angle_deg",
            "band_width_diameters",
            "band_normal",
            "band_centre",
            "band_gap_diameters",
            "band_misplaced_fraction",
            "band_localization",
            "band_slab_mass_fraction",
            "band_surface_angle_deg",
            "band_face_angles_deg",
            "band_faces_angle_deg",
            "fragments",
            "largest_fragment_mass_fraction",
            "second_fragment_mass_fraction",
            "seed",
            "crackle_version",
            "xi_all",
            "xi_all_se",
            "b_value_all",
            "cutoff_size",
            "cutoff_exponent",
            "xi_windows",
            "xi_strain_bins",
            "nu_energy",
            "tau_fragments",
            "mu_fragments",
            "m_star_fraction",
            "d2_windows",
        ],
    );
    // The implicit elastic check runs by default and documents its keys.
    let check = check_keys(
        "elastic_check.json",
        &[
            "check_strain",
            "implicit_modulus_pa",
            "explicit_modulus_pa",
            "modulus_rel_diff",
            "curve_modulus_pa",
            "displacement_rel_l2",
            "predicted_first_break_strain",
            "explicit_first_break_strain",
            "dofs",
            "factor_secs",
            "lateral_expansion",
        ],
    );
    assert!(check["implicit_modulus_pa"].as_f64().unwrap() > 0.0);
    let breaks = read("breaks.csv").lines().count() - 1;
    let sizes: usize = read("bursts.csv")
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().parse::<usize>().unwrap())
        .sum();
    assert_eq!(sizes, breaks);
    assert_eq!(summary["broken_beams"].as_u64().unwrap() as usize, breaks);
    let particles: usize = read("fragments.csv")
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().parse::<usize>().unwrap())
        .sum();
    assert_eq!(summary["particles"].as_u64().unwrap() as usize, particles);
    // grains.csv: one row per grain, each in a fragment of fragments.csv; config.toml is the
    // run's settings, read back equal to what the run resolved.
    let grains = crackle::io::read_grains(&out.join("grains.csv")).unwrap();
    assert_eq!(grains.positions.len(), particles);
    let fragments = read("fragments.csv").lines().count() - 1;
    assert!(grains.fragment.iter().all(|&f| f < fragments));
    // grains_end.csv: the clamped layers moved as rigid bodies, the bottom one not at all and
    // the top one straight down by ΔH = ε H0 (the strain's definition, paper §III); the free
    // grains moved.
    let end = crackle::io::read_grains_end(&out.join("grains_end.csv")).unwrap();
    assert_eq!(end.len(), particles);
    let dh = summary["final_strain"].as_f64().unwrap() * summary["height_m"].as_f64().unwrap();
    assert!(dh > 0.0);
    let mut free_moved = 0;
    for ((p0, p1), role) in grains.positions.iter().zip(&end).zip(&grains.role) {
        let descent = match role {
            crackle::compression::Role::Bottom => 0.0,
            crackle::compression::Role::Top => dh,
            crackle::compression::Role::Free => {
                free_moved += usize::from((p1 - p0).norm() > 1e-3 * dh);
                continue;
            }
        };
        assert!(
            (p1.x - p0.x).abs() < 1e-12 && (p1.y - p0.y).abs() < 1e-12,
            "{role:?} moved sideways"
        );
        assert!(
            ((p0.z - p1.z) - descent).abs() <= 1e-6 * dh,
            "{role:?}: {} against {descent}",
            p0.z - p1.z
        );
    }
    assert!(free_moved > 0);
    let config = crackle::io::read_config(&out.join("config.toml")).unwrap();
    let resolved = crackle::Config::resolve(
        Some(("run.toml", &std::fs::read_to_string(&cfg).unwrap())),
        &Default::default(),
    )
    .unwrap();
    assert_eq!(config, resolved);
    // The recording holds the run: read back, its stress curve is stress_strain.csv's, point
    // for point (MPa), and its bursts closed live (`bursts/size`, at each burst's last step)
    // and the final burst series are bursts.csv's, burst for burst.
    let rec = crackle::telemetry::read::Recording::open_complete(&out.join("run.rrd")).unwrap();
    let column = |file: &str, x: usize, y: usize, scale: f64| -> Vec<(i64, f64)> {
        read(file)
            .lines()
            .skip(1)
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                (f[x].parse().unwrap(), f[y].parse::<f64>().unwrap() * scale)
            })
            .collect()
    };
    let curve = column("stress_strain.csv", 0, 3, 1e-6);
    assert!(curve.len() > 10, "{} points", curve.len());
    assert_eq!(rec.scalars(crackle::telemetry::entities::STRESS), curve);
    let bursts = column("bursts.csv", 3, 1, 1.0);
    assert!(bursts.len() > 3, "{} bursts", bursts.len());
    assert_eq!(
        rec.scalars(crackle::telemetry::entities::BURST_SIZE),
        bursts
    );
    assert_eq!(
        rec.scalars(crackle::telemetry::entities::FINAL_SIZE),
        bursts
    );
    // The breaks are one entity whose class id is the burst (its row in bursts.csv), every
    // burst's breaks logged, and one annotation names each burst by its size.
    let values = rec.recording_values();
    let of = |component: &str| -> Vec<&str> {
        values
            .iter()
            .filter(|(e, c, _)| e == crackle::telemetry::entities::BREAKS && c == component)
            .map(|(_, _, v)| v.as_str())
            .collect()
    };
    let classes: std::collections::BTreeSet<usize> = of("Points3D:class_ids")
        .iter()
        .flat_map(|v| v.split(", ").map(|x| x.parse::<usize>().unwrap()))
        .collect();
    assert_eq!(classes, (0..bursts.len()).collect());
    // No row draws its labels: with them every break is drawn with its burst's label.
    let rows = of("Points3D:positions").len();
    let hidden = of("Points3D:show_labels");
    assert_eq!(
        hidden.len(),
        rows,
        "{} rows, show_labels on {}",
        rows,
        hidden.len()
    );
    assert!(hidden.iter().all(|v| *v == "false"), "{hidden:?}");
    let context = of("AnnotationContext:context");
    assert_eq!(context.len(), 1, "{context:?}");
    for (id, line) in read("bursts.csv").lines().skip(1).enumerate() {
        let size = line.split(',').nth(1).unwrap();
        assert!(
            context[0].contains(&format!("burst {id}: {size} beams at strain")),
            "burst {id} of {size} beams is not labelled"
        );
    }
    // `crackle analyze` recomputes the same statistics from the tables alone.
    let before = read("summary.json");
    let status = crackle()
        .args(["analyze", "--quiet"])
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let after: serde_json::Value = serde_json::from_str(&read("summary.json")).unwrap();
    let before: serde_json::Value = serde_json::from_str(&before).unwrap();
    for key in [
        "xi_all",
        "xi_windows",
        "nu_energy",
        "tau_fragments",
        "d2_windows",
        "peak_stress_pa",
        "largest_fragment_bridge_beams",
    ] {
        assert_eq!(
            before[key], after[key],
            "`{key}` changed under crackle analyze"
        );
    }
    // Every number reads back to the same f64 (a key analyze does not own, like `dt_secs`,
    // keeps its last bit), and what it recomputes comes out the same: the summary is unchanged.
    assert_eq!(before, after, "crackle analyze changed summary.json");
    for (name, header) in [
        ("windows.csv", crackle::io::WINDOWS_HEADER),
        ("strain_bins.csv", crackle::io::WINDOWS_HEADER),
        ("burst_series.csv", crackle::io::BURST_SERIES_HEADER),
        ("correlation.csv", crackle::io::CORRELATION_HEADER),
    ] {
        check_table(name, header);
    }
    // A directory without a run is bad input: exit 2, one line.
    let missing = crackle()
        .args(["analyze"])
        .arg(dir.join("nothing"))
        .output()
        .unwrap();
    assert_eq!(missing.status.code(), Some(2));
    assert_eq!(
        String::from_utf8_lossy(&missing.stderr)
            .trim()
            .lines()
            .count(),
        1
    );
    let _ = std::fs::remove_dir_all(&dir);
}
