//! The checked-in `blueprints/*.rbl` are what `crackle blueprint` generates from the code
//! (compared in a canonical form read back with Rerun's reader: random container and view
//! ids masked), so that a change of the layout in the code without regenerating the files,
//! or an edit of a file by hand, fails here. To refresh them on purpose:
//! `cargo run --release -- blueprint --out blueprints`.

use std::path::Path;

use crackle::telemetry::TIMELINES;
use crackle::telemetry::blueprint::{LAYOUTS, rbl_bytes, run_layout};
use crackle::telemetry::entities::{BREAKS, SCENE_ROOTS};
use crackle::telemetry::read::Recording;

use crate::common;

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

/// `(view entity, class, title)` of every view in `values`.
fn views(values: &[(String, String, String)]) -> Vec<(String, String, String)> {
    values
        .iter()
        .filter(|(_, c, _)| c == "ViewBlueprint:class_identifier")
        .map(|(e, _, class)| {
            let title = value(values, e, "ViewBlueprint:display_name").unwrap_or_default();
            (e.clone(), class.clone(), title.to_string())
        })
        .collect()
}

/// The views of `class` in `values`, as `(view entity, title)`.
fn views_of(values: &[(String, String, String)], class: &str) -> Vec<(String, String)> {
    views(values)
        .into_iter()
        .filter(|(_, c, _)| c == class)
        .map(|(view, _, title)| (view, title))
        .collect()
}

/// The value of `component` at `entity` in `values`.
fn value<'a>(
    values: &'a [(String, String, String)],
    entity: &str,
    component: &str,
) -> Option<&'a str> {
    values
        .iter()
        .find(|(e, c, _)| e == entity && c == component)
        .map(|(_, _, v)| v.as_str())
}

/// The blueprint values of a layout, read back from its `.rbl` bytes with Rerun's reader;
/// `test` names the caller's folder (the tests run in parallel).
fn read_back(
    test: &str,
    name: &str,
    layout: fn() -> rerun::blueprint::Blueprint,
) -> Vec<(String, String, String)> {
    let dir = common::temp_dir(&format!("blueprint-read-back-{test}"));
    let path = dir.join(name);
    std::fs::write(&path, rbl_bytes(&layout()).unwrap()).unwrap();
    Recording::open(&path).unwrap().blueprint_values()
}

#[test]
fn every_curve_opens_on_the_whole_run_against_strain() {
    // What a user sees on opening a finished recording: each time-series view's x axis spans
    // the whole run (not the viewer's default window behind the cursor), on the strain.
    for (name, _, layout) in LAYOUTS {
        let values = read_back("whole-run", name, layout);
        let time_series = views_of(&values, "TimeSeries");
        assert!(time_series.len() >= 3, "{name}: {time_series:?}");
        for (view, title) in &time_series {
            let range = value(&values, &format!("{view}/TimeAxis"), "TimeAxis:view_range");
            assert_eq!(
                range,
                Some("{start: {Infinite=}, end: {Infinite=}}"),
                "{name}: the view {title:?} does not open on the whole run"
            );
        }
        let panel = |component: &str| value(&values, "/time_panel", component);
        assert_eq!(
            panel("TimePanelBlueprint:timeline"),
            Some("microstrain"),
            "{name}"
        );
        // PlayState::Following: a live run shows its present.
        assert_eq!(panel("TimePanelBlueprint:play_state"), Some("3"), "{name}");
    }
}

#[test]
fn the_default_layout_has_a_view_for_each_figure_of_the_paper() {
    let values = read_back("figures", "run.rbl", run_layout);
    let titles: Vec<String> = views(&values).into_iter().map(|(_, _, t)| t).collect();
    for figure in ["3", "4", "5", "6", "7", "8", "9b", "10", "11"] {
        assert!(
            titles
                .iter()
                .any(|t| t.starts_with(&format!("Fig. {figure}:"))),
            "no view titled after Fig. {figure}: {titles:#?}"
        );
    }
    // Two views of Fig. 4: the fragments, and the two residues alone.
    assert_eq!(
        titles.iter().filter(|t| t.starts_with("Fig. 4:")).count(),
        2
    );
    // A statistics panel that may be empty says when.
    for t in titles.iter().filter(|t| t.contains("window")) {
        assert!(
            t.contains("empty below 200 bursts"),
            "{t:?} does not say when it is empty"
        );
    }
}

#[test]
fn the_3d_views_show_scenes_in_millimetres() {
    // Every 3D view's contents lie under a scene root, and the CI run's recording gives each
    // root a scale of 1 000 (metres shown as millimetres), so that the viewer frames a sample
    // of any size crackle builds (the 0.4 mm CI sample opened as a dot in metres).
    let values = read_back("millimetres", "run.rbl", run_layout);
    let three_d = views_of(&values, "3D");
    assert!(three_d.len() >= 4, "{three_d:?}");
    for (view, title) in &three_d {
        let contents = value(
            &values,
            &format!("{view}/ViewContents"),
            "ViewContents:query",
        )
        .unwrap_or_default();
        for query in contents.split(", ") {
            assert!(
                SCENE_ROOTS
                    .iter()
                    .any(|root| query.starts_with(&format!("{root}/"))),
                "{title:?} shows {query}, outside the scene roots {SCENE_ROOTS:?}"
            );
        }
    }
    // Each step's breaks are logged at that step to one entity: every 3D view shows it from
    // the start of the run to the time cursor, on every timeline.
    for (view, title) in &three_d {
        let ranges = value(
            &values,
            &format!("{view}/ViewContents/overrides{BREAKS}/visualizers"),
            "VisibleTimeRanges:ranges",
        )
        .unwrap_or_else(|| panic!("{title:?}: no visible time range for {BREAKS}"));
        for timeline in TIMELINES {
            assert!(
                ranges.contains(&format!(
                    "{{timeline: {timeline}, range: {{start: {{Infinite=}}, end: {{CursorRelative=0}}}}}}"
                )),
                "{title:?}: {ranges}"
            );
        }
    }
    let reference = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/reference.rrd");
    let recorded = Recording::open(&reference).unwrap().recording_values();
    for root in SCENE_ROOTS {
        let scale = value(&recorded, root, "Transform3D:scale");
        assert_eq!(scale, Some("[1000.0, 1000.0, 1000.0]"), "{root}");
    }
}
