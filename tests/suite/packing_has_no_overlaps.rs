//! A sedimented packing (preset `small`, and a wide flat cylinder filled in parallel
//! batches) is a valid sample (model.md §1): no two grains
//! overlap by more than 1e-9 R_min, every grain lies inside the cylinder, the radii keep the
//! analytic density (KS at 1 %), and the packing is homogeneous — no size segregation with
//! height (the mean radius of the bottom and top thirds within 10 % of each other) and the
//! contact number of the bottom and top thirds within 15 % of each other.

use crate::common;

#[test]
fn no_overlaps_and_inside_the_cylinder() {
    for (packing, _, _) in [common::small(), common::wide()] {
        let (overlap, out) = packing.worst_overlap_and_protrusion();
        assert!(overlap <= 1e-9, "largest overlap {overlap} R_min");
        assert!(out <= 1e-9, "largest protrusion {out} R_min");
    }
}

#[test]
fn radii_keep_the_analytic_density() {
    let (_, stats, _) = common::small();
    let critical_1pct = 1.628 / (stats.particles as f64).sqrt();
    assert!(
        stats.radius_ks_distance < critical_1pct,
        "KS {} ≥ {critical_1pct}",
        stats.radius_ks_distance
    );
}

#[test]
fn no_size_segregation_with_height() {
    let (packing, _, config) = common::small();
    let contacts = crackle::sample::stats::contact_numbers(packing, config.sample.contact_gap_tol);
    let h = packing.height_m;
    let third = |lo: f64, hi: f64| {
        let idx: Vec<usize> = (0..packing.len())
            .filter(|&i| {
                let z = packing.positions[i].z;
                z >= lo * h && z < hi * h
            })
            .collect();
        let n = idx.len() as f64;
        let r = idx.iter().map(|&i| packing.radii[i]).sum::<f64>() / n;
        let c = idx.iter().map(|&i| contacts[i] as f64).sum::<f64>() / n;
        (r, c)
    };
    // The top third is compared below the layer disturbed by the cut at H0.
    let (r_bot, c_bot) = third(0.05, 0.35);
    let (r_top, c_top) = third(0.55, 0.85);
    assert!(
        (r_top / r_bot - 1.0).abs() < 0.10,
        "<R> bottom {r_bot}, top {r_top}"
    );
    assert!(
        (c_top / c_bot - 1.0).abs() < 0.15,
        "<n_c> bottom {c_bot}, top {c_top}"
    );
}

#[test]
fn a_saved_packing_reads_back_bit_for_bit() {
    let (packing, stats, config) = common::small();
    let dir = common::temp_dir("readback");
    let report = crackle::sample::SedimentationReport::default();
    let meta = crackle::io::PackingMeta {
        crackle_version: "test",
        seed: config.seed,
        preset: config.preset.name(),
        r_min_m: packing.r_min_m,
        diameter_m: packing.diameter_m,
        height_m: packing.height_m,
        sigma_r: config.sample.sigma_r,
        wall_secs: 0.0,
        stats,
        sedimentation: &report,
    };
    crackle::io::write_packing(&dir, packing, &meta).unwrap();
    let back = crackle::io::read_packing(&dir).unwrap();
    assert_eq!(&back, packing);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_footprint_estimate_errs_high_but_not_far() {
    // The estimate assumes a packing fraction of 0.65, above what sedimentation reaches
    // (0.59–0.63): it may not undercount, and should not overcount by more than 0.65/0.55.
    for (packing, _, config) in [common::small(), common::wide()] {
        let f = crackle::sample::sedimentation::footprint(config);
        let ratio = f.grains / packing.len() as f64;
        assert!(
            (1.0..1.2).contains(&ratio),
            "estimate {} of {} grains",
            f.grains,
            packing.len()
        );
        assert!(f.run_bytes > 0.0 && f.grid_bytes > 0.0);
    }
}
