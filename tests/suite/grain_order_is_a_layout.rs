//! `compression.grain_order = "morton"` renumbers the grains along a Z-order curve before they
//! are bonded: a layout of the same sample, not another physics. The network is the same set
//! of beams between the same grains (by their sedimentation ids), the tables give every grain
//! its sedimentation id, position, radius and role, the elastic curve is the same to
//! round-off, and one and two threads give the same bits.

use crackle::compression::NoObserver;
use crackle::experiment::{RunResult, analyze, prepare};
use crackle::sample::GrainOrder;

use crate::compression_experiment::{tiny_config, tiny_packing};

fn run(order: GrainOrder, threads: usize) -> RunResult {
    let mut config = tiny_config(threads);
    config.compression.grain_order = order;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut c = prepare(tiny_packing(), &config).unwrap();
        let record = c
            .run(&mut crackle::progress::Silent, &mut NoObserver)
            .unwrap();
        analyze(record, 0.0)
    })
}

/// Each beam as its two grains' sedimentation ids, smaller first, sorted.
fn beams_by_id(r: &RunResult) -> Vec<(u32, u32)> {
    let ids = &r.record.original_ids;
    let mut pairs: Vec<(u32, u32)> = r
        .record
        .beam_a
        .iter()
        .zip(&r.record.beam_b)
        .map(|(&a, &b)| {
            let (a, b) = (ids[a as usize], ids[b as usize]);
            (a.min(b), a.max(b))
        })
        .collect();
    pairs.sort_unstable();
    pairs
}

#[test]
fn the_morton_order_is_a_layout_of_the_same_sample() {
    let plain = run(GrainOrder::Sedimentation, 1);
    let one = run(GrainOrder::Morton, 1);
    let two = run(GrainOrder::Morton, 2);
    // The renumbering is a permutation, and not the identity.
    let ids = &one.record.original_ids;
    let mut sorted = ids.clone();
    sorted.sort_unstable();
    assert_eq!(sorted, (0..ids.len() as u32).collect::<Vec<_>>());
    assert!(
        ids.iter()
            .enumerate()
            .filter(|&(i, &id)| i as u32 != id)
            .count()
            > ids.len() / 2
    );
    // The same network between the same grains.
    assert_eq!(beams_by_id(&one), beams_by_id(&plain));
    // grains.csv: the same grains, by sedimentation id, apart from the fragment column (the
    // fragments' ranks may differ once the runs part).
    let columns = |r: &RunResult| -> Vec<String> {
        crackle::io::grains_csv(&r.record, &r.fragments)
            .lines()
            .map(|l| l.rsplit_once(',').unwrap().0.to_string())
            .collect()
    };
    assert_eq!(columns(&one), columns(&plain));
    // The same physics: before the first break the curves agree to round-off.
    let first = plain.record.breaks[0].step.min(one.record.breaks[0].step);
    let peak = plain.summary.peak_stress_pa;
    let mut rows = 0;
    for (a, b) in plain.record.curve.iter().zip(&one.record.curve) {
        if a.step >= first {
            break;
        }
        assert_eq!(a.step, b.step);
        assert!(
            (a.stress_pa - b.stress_pa).abs() <= 1e-9 * peak,
            "step {}: {} against {} Pa",
            a.step,
            a.stress_pa,
            b.stress_pa
        );
        rows += 1;
    }
    assert!(rows > 50, "{rows} rows before the first break");
    // One and two threads: the same bits.
    assert_eq!(one.record.curve, two.record.curve);
    assert_eq!(one.record.breaks, two.record.breaks);
    assert_eq!(crackle::io::breaks_csv(&one), crackle::io::breaks_csv(&two));
    assert_eq!(
        crackle::io::grains_end_csv(&one.record),
        crackle::io::grains_end_csv(&two.record)
    );
}
