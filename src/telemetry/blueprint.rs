//! The viewer layouts of a crackle recording (Rerun blueprints): the default one sent with
//! every recording, and the same layouts as `.rbl` files in `blueprints/` (written by
//! `crackle blueprint`). docs/telemetry.md shows what each view holds.

use std::path::Path;

use rerun::blueprint::components::{PlayState, ViewClass, VisibleTimeRange};
use rerun::blueprint::{
    BarChartView, Blueprint, BlueprintActivation, ContainerLike, Horizontal, Spatial2DView,
    Spatial3DView, Tabs, TextDocumentView, TextLogView, TimePanel, TimeSeriesView, Vertical,
};
use rerun::datatypes::{TimeRange, TimeRangeBoundary};
use rerun::external::re_log_encoding::Encoder;
use rerun::external::re_log_types::BlueprintActivationCommand;
use rerun::external::re_sdk_types::blueprint::archetypes::{
    TimeAxis, ViewBlueprint, ViewContents, VisibleTimeRanges,
};
use rerun::log::{Chunk, LogMsg};
use rerun::{EntityPath, RecordingStream, RecordingStreamBuilder, StoreKind};

use super::TIMELINES;
use super::entities::{self, BREAKS};

/// Application id of every crackle recording (a blueprint applies to recordings of the same
/// application).
pub const APPLICATION_ID: &str = "crackle";

/// A layout crackle ships: file name in `blueprints/`, what it is for, and the layout.
pub type Layout = (&'static str, &'static str, fn() -> Blueprint);

/// The layouts crackle ships.
pub const LAYOUTS: [Layout; 2] = [
    (
        "run.rbl",
        "the default layout of a run: sample and breaks in 3D, stress–strain, damage, bursts, \
         exponents, spatial statistics, fragments, log",
        run_layout,
    ),
    (
        "statistics.rbl",
        "the crackling-noise statistics side by side: burst sizes, windowed exponents, \
         distances, waiting times, correlation integral, fragment masses",
        statistics_layout,
    ),
];

fn stress() -> ContainerLike {
    TimeSeriesView::new("Fig. 3: stress σ (MPa) against strain, the implicit line, ε0, σ_Y and σ_c")
        .with_contents([
            entities::STRESS.to_string(),
            entities::IMPLICIT_STRESS.to_string(),
            entities::and_below(entities::MARKERS),
        ])
        .into()
}

fn damage() -> ContainerLike {
    TimeSeriesView::new("Fig. 3: σ/σ_c (at the end) and the damage d against strain")
        .with_contents([
            entities::STRESS_OVER_PEAK.to_string(),
            entities::DAMAGE.to_string(),
        ])
        .into()
}

fn bursts() -> ContainerLike {
    TimeSeriesView::new("Fig. 6: burst sizes Δ and their moving average against strain")
        .with_contents([
            entities::BURST_SIZE.to_string(),
            entities::MOVING_AVERAGE_SIZE.to_string(),
        ])
        .into()
}

fn exponents() -> ContainerLike {
    TimeSeriesView::new(
        "Fig. 8: ξ and b per 200-burst window, ξ per strain bin and ξ of all events, against \
         strain (live; final; empty below 200 bursts)",
    )
    .with_contents([
        entities::XI_WINDOW.to_string(),
        entities::B_WINDOW.to_string(),
        entities::FINAL_XI_WINDOW.to_string(),
        entities::FINAL_B_WINDOW.to_string(),
        entities::FINAL_XI_STRAIN_BIN.to_string(),
        entities::XI_ALL_LINE.to_string(),
    ])
    .into()
}

fn distances() -> ContainerLike {
    TimeSeriesView::new("Fig. 10: <Δr>/D0 and D2 per window (empty below 200 bursts)")
        .with_contents([
            entities::MEAN_DISTANCE.to_string(),
            entities::D2_WINDOW.to_string(),
        ])
        .into()
}

fn waiting() -> ContainerLike {
    TimeSeriesView::new("Fig. 10: <t_w> (s) per window (empty below 200 bursts)")
        .with_contents([entities::MEAN_WAITING_TIME.to_string()])
        .into()
}

fn correlation() -> ContainerLike {
    Spatial2DView::new(
        "Fig. 11: C(r) of the latest window (log10 r/D0, log10 C; empty below 200 bursts)",
    )
    .with_contents([entities::CORRELATION.to_string()])
    .into()
}

fn size_distributions() -> ContainerLike {
    Spatial2DView::new(
        "Fig. 7: p(Δ) per 200-burst window (log10 Δ, log10 p; blue first to yellow last; empty below 200 bursts)",
    )
    .with_contents([entities::SIZE_DISTRIBUTION.to_string()])
    .into()
}

fn fragment_masses() -> ContainerLike {
    BarChartView::new("Fig. 5: fragments per logarithmic mass bin")
        .with_contents([entities::MASS_DISTRIBUTION.to_string()])
        .into()
}

fn summary() -> ContainerLike {
    TextDocumentView::new("Summary")
        .with_contents([entities::SUMMARY.to_string()])
        .into()
}

/// The time panel: the `microstrain` timeline (every curve against the strain, as the
/// paper's figures are), following the newest data (a live run shows its present; a
/// finished recording opens at its end).
fn time_panel() -> TimePanel {
    TimePanel::new()
        .with_timeline("microstrain")
        .with_play_state(PlayState::Following)
}

/// The default layout: 3D views on the left (sample with breaks and burst centres, the
/// reassembled fragments, the elastic check's displacement fields) above the log; the
/// curves and statistics on the right.
pub fn run_layout() -> Blueprint {
    let three_d = Tabs::new([
        Spatial3DView::new("Sample, breaks and bursts")
            .with_contents([entities::and_below(entities::SAMPLE)])
            .into(),
        Spatial3DView::new("Fig. 4: fragments, reassembled, coloured by size")
            .with_contents([entities::REASSEMBLED.to_string()])
            .into(),
        Spatial3DView::new("Fig. 4: the two residues (the band is the gap)")
            .with_contents([entities::and_below(entities::RESIDUES)])
            .into(),
        Spatial3DView::new("Fig. 9b: bursts of Δ > 5, sized by Δ, blue early to yellow late")
            .with_contents([entities::BURST_POSITIONS.to_string()])
            .into(),
        Spatial3DView::new("Elastic check: displacements")
            .with_contents([entities::and_below(entities::ELASTIC_CHECK)])
            .into(),
    ]);
    let left = Vertical::new([
        three_d.into(),
        TextLogView::new("Log")
            .with_contents([entities::LOG.to_string()])
            .into(),
    ])
    .with_row_shares([3.0, 1.0]);
    let right = Vertical::new([
        stress(),
        damage(),
        bursts(),
        exponents(),
        Tabs::new([
            size_distributions(),
            distances(),
            waiting(),
            correlation(),
            fragment_masses(),
            summary(),
        ])
        .into(),
    ]);
    Blueprint::new(Horizontal::new([left.into(), right.into()]).with_column_shares([3.0, 2.0]))
        .with_time_panel(time_panel())
}

/// The statistics side by side.
pub fn statistics_layout() -> Blueprint {
    Blueprint::new(Horizontal::new([
        Vertical::new([bursts(), exponents(), distances()]).into(),
        Vertical::new([
            size_distributions(),
            waiting(),
            correlation(),
            fragment_masses(),
        ])
        .into(),
    ]))
    .with_time_panel(time_panel())
}

/// Sends the default layout with `rec` (the viewer uses it until the user changes the
/// layout, and "reset" brings it back).
pub fn send_default(rec: &RecordingStream) -> Result<(), String> {
    let messages = blueprint_messages(&run_layout())?;
    let blueprint_id = messages
        .first()
        .map(|m| m.store_id().clone())
        .ok_or("the blueprint has no message")?;
    rec.send_blueprint(
        messages,
        BlueprintActivationCommand {
            blueprint_id,
            make_active: true,
            make_default: true,
        },
    );
    Ok(())
}

/// The x axis of every time-series view: the whole run. The viewer's own default, while the
/// time cursor follows the newest data, scrolls a window of about 2 000 units of the timeline
/// behind the cursor, so that a finished run opened in it showed only its end; with the range
/// from −∞ to +∞ a finished recording opens on the whole run and a live one grows with it.
fn whole_run_axis() -> TimeAxis {
    TimeAxis::new().with_view_range(TimeRange::EVERYTHING)
}

/// The visible time range of [`BREAKS`] in a 3D view: from the start of the run to the time
/// cursor, on each of the recording's timelines. The breaks of each step are logged at that
/// step to one entity; by default a 3D view shows an entity's latest data only, so without
/// this range the view would show the last step's breaks alone.
fn breaks_so_far() -> VisibleTimeRanges {
    VisibleTimeRanges::new(TIMELINES.map(|timeline| {
        VisibleTimeRange(rerun::datatypes::VisibleTimeRange {
            timeline: timeline.into(),
            range: TimeRange {
                start: TimeRangeBoundary::Infinite,
                end: TimeRangeBoundary::AT_CURSOR,
            },
        })
    }))
}

/// The messages of `blueprint`'s store (no activation command), with the view properties that
/// the SDK's builder cannot set yet written beside them in the same store: [`whole_run_axis`]
/// for each time-series view and [`breaks_so_far`] for the breaks in each 3D view (a view's properties live at `view/<id>/<Archetype>`, and the
/// builder's ids are random, so they are read back from its messages).
fn blueprint_messages(blueprint: &Blueprint) -> Result<Vec<LogMsg>, String> {
    let (rec, storage) = RecordingStreamBuilder::new(APPLICATION_ID)
        .memory()
        .map_err(|e| e.to_string())?;
    blueprint
        .send(
            &rec,
            BlueprintActivation {
                make_active: true,
                make_default: true,
            },
        )
        .map_err(|e| e.to_string())?;
    rec.flush_blocking().map_err(|e| e.to_string())?;
    let mut messages: Vec<LogMsg> = storage
        .take()
        .into_iter()
        .filter(|m| {
            m.store_id().kind() == StoreKind::Blueprint
                && !matches!(m, LogMsg::BlueprintActivationCommand(_))
        })
        .collect();
    let store = messages
        .first()
        .map(|m| m.store_id().clone())
        .ok_or("the blueprint has no message")?;
    let class = ViewBlueprint::descriptor_class_identifier().component;
    let views_of = |wanted: &str| -> Vec<String> {
        messages
            .iter()
            .filter_map(|m| match m {
                LogMsg::ArrowMsg(_, arrow) => Chunk::from_arrow_msg(arrow).ok(),
                _ => None,
            })
            .filter(|chunk| {
                chunk
                    .iter_component::<ViewClass>(class)
                    .any(|row| row.iter().any(|c| c.as_str() == wanted))
            })
            .map(|chunk| chunk.entity_path().to_string())
            .collect()
    };
    let time_series = views_of(TIME_SERIES_CLASS);
    let spatial = views_of(SPATIAL_3D_CLASS);
    let (props, props_storage) = RecordingStreamBuilder::new(APPLICATION_ID)
        .recording_id(store.recording_id().clone())
        .blueprint()
        .memory()
        .map_err(|e| e.to_string())?;
    // The viewer reads blueprint data on this timeline.
    props.set_time_sequence("blueprint", 0);
    for view in &time_series {
        props
            .log(format!("{view}/TimeAxis"), &whole_run_axis())
            .map_err(|e| e.to_string())?;
    }
    let breaks = EntityPath::from(BREAKS);
    for view in &spatial {
        let id = view
            .rsplit('/')
            .next()
            .and_then(|id| uuid::Uuid::parse_str(id).ok())
            .ok_or_else(|| format!("a view path without an id: {view}"))?;
        props
            .log(
                ViewContents::blueprint_base_visualizer_path_for_entity(id, &breaks),
                &breaks_so_far(),
            )
            .map_err(|e| e.to_string())?;
    }
    props.flush_blocking().map_err(|e| e.to_string())?;
    messages.extend(
        props_storage
            .take()
            .into_iter()
            .filter(|m| matches!(m, LogMsg::ArrowMsg(..))),
    );
    Ok(messages)
}

/// The class identifier of Rerun's time-series view.
const TIME_SERIES_CLASS: &str = "TimeSeries";

/// The class identifier of Rerun's 3D view.
const SPATIAL_3D_CLASS: &str = "3D";

/// The `.rbl` bytes of `blueprint`: its blueprint store alone, as the viewer saves one.
pub fn rbl_bytes(blueprint: &Blueprint) -> Result<Vec<u8>, String> {
    Encoder::encode(blueprint_messages(blueprint)?.into_iter().map(Ok)).map_err(|e| e.to_string())
}

/// Writes every layout of [`LAYOUTS`] into `dir`; returns the files written.
pub fn write_layouts(dir: &Path) -> Result<Vec<std::path::PathBuf>, crate::Error> {
    let mut written = Vec::new();
    for (name, _, layout) in LAYOUTS {
        let path = dir.join(name);
        let bytes = rbl_bytes(&layout()).map_err(|message| crate::Error::Io {
            path: path.clone(),
            message: format!("cannot encode the blueprint: {message}"),
        })?;
        crate::io::write_atomic(&path, &bytes)?;
        written.push(path);
    }
    Ok(written)
}
