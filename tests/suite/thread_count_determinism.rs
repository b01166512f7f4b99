//! Same seed and parameters give the same bits, whatever the number of threads: the sample
//! (grains dropped in parallel batches with an ordered commit) and its statistics (the
//! parallel contact count gathers in a fixed order) from a 1-thread and a 2-thread pool are
//! identical; another seed gives another sample. The cylinder is wide (batches of 6 grains),
//! so the parallel path and its conflict re-runs are exercised.

use crate::common;

use crackle::sample::{packing_stats, sediment};

fn build(threads: usize, seed: u64) -> (Vec<u64>, String, usize) {
    let config = common::wide_config(seed, threads);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let (packing, report) = sediment(&config, &mut crackle::progress::Silent);
        let stats = packing_stats(&packing, &config);
        let bits = packing
            .positions
            .iter()
            .flat_map(|p| [p.x, p.y, p.z])
            .chain(packing.radii.iter().cloned())
            .map(f64::to_bits)
            .collect();
        let json = serde_json::to_string(&(&stats, &report)).unwrap();
        (bits, json, report.refollowed)
    })
}

#[test]
fn one_and_two_threads_give_identical_samples() {
    let (bits1, stats1, refollowed) = build(1, 5);
    let (bits2, stats2, _) = build(2, 5);
    assert!(
        refollowed > 0,
        "no conflict re-run: the test does not exercise the batches"
    );
    assert!(bits1 == bits2, "packings differ between 1 and 2 threads");
    assert_eq!(stats1, stats2);
    let (bits3, _, _) = build(2, 6);
    assert!(
        bits1 != bits3,
        "a different seed must give a different sample"
    );
}
