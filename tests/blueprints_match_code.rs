//! The checked-in `blueprints/*.rbl` are what `crackle blueprint` generates from the code
//! (compared in a canonical form read back with Rerun's reader: random container and view
//! ids masked), so that a change of the layout in the code without regenerating the files,
//! or an edit of a file by hand, fails here. To refresh them on purpose:
//! `cargo run --release -- blueprint --out blueprints`.

use std::path::Path;

use crackle::telemetry::blueprint::{LAYOUTS, rbl_bytes};
use crackle::telemetry::read::Recording;

mod common;

#[test]
fn checked_in_blueprints_match_the_code() {
    let dir = common::temp_dir("blueprints");
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("blueprints");
    for (name, _, layout) in LAYOUTS {
        let fresh = dir.join(name);
        std::fs::write(&fresh, rbl_bytes(&layout()).unwrap()).unwrap();
        let generated = Recording::open(&fresh).unwrap().blueprint_signature();
        let file = shipped.join(name);
        let checked_in = Recording::open(&file)
            .unwrap_or_else(|e| panic!("{e} (regenerate: crackle blueprint --out blueprints)"))
            .blueprint_signature();
        assert!(
            generated.iter().any(|l| l.contains("TimeSeries")),
            "{name}: no time series view in {generated:#?}"
        );
        assert_eq!(
            checked_in, generated,
            "{name} differs from the code; regenerate with `crackle blueprint --out blueprints`"
        );
    }
}

#[test]
fn blueprint_signature_sees_a_changed_layout() {
    // The check is not vacuous: the two layouts crackle ships differ in their signature.
    let dir = common::temp_dir("blueprints-differ");
    let mut signatures = Vec::new();
    for (name, _, layout) in LAYOUTS {
        let path = dir.join(name);
        std::fs::write(&path, rbl_bytes(&layout()).unwrap()).unwrap();
        signatures.push(Recording::open(&path).unwrap().blueprint_signature());
    }
    assert_ne!(signatures[0], signatures[1]);
}
