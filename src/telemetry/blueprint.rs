//! The viewer layouts of a crackle recording (Rerun blueprints): the default one sent with
//! every recording, and the same layouts as `.rbl` files in `blueprints/` (written by
//! `crackle blueprint`). docs/telemetry.md shows what each view holds.

use std::path::Path;

use rerun::blueprint::components::PlayState;
use rerun::blueprint::{
    BarChartView, Blueprint, BlueprintActivation, ContainerLike, Horizontal, Spatial2DView,
    Spatial3DView, Tabs, TextDocumentView, TextLogView, TimePanel, TimeSeriesView, Vertical,
};
use rerun::external::re_log_encoding::Encoder;
use rerun::{RecordingStream, RecordingStreamBuilder, StoreKind};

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
    TimeSeriesView::new("Stress σ (MPa) and the implicit line")
        .with_contents(["/curves/stress_mpa", "/curves/implicit_stress_mpa"])
        .into()
}

fn damage() -> ContainerLike {
    TimeSeriesView::new("Damage d")
        .with_contents(["/curves/damage"])
        .into()
}

fn bursts() -> ContainerLike {
    TimeSeriesView::new("Burst sizes Δ and their moving average")
        .with_contents(["/bursts/size", "/bursts/moving_average_size"])
        .into()
}

fn exponents() -> ContainerLike {
    TimeSeriesView::new("ξ and b per 200-burst window (live; final; empty below 200 bursts)")
        .with_contents([
            "/stats/xi_window",
            "/stats/b_window",
            "/stats/final/xi_window",
            "/stats/final/b_window",
        ])
        .into()
}

fn distances() -> ContainerLike {
    TimeSeriesView::new("<Δr>/D0 and D2 per window")
        .with_contents(["/stats/mean_distance_d0", "/stats/d2_window"])
        .into()
}

fn waiting() -> ContainerLike {
    TimeSeriesView::new("<t_w> (s) per window")
        .with_contents(["/stats/mean_waiting_time_s"])
        .into()
}

fn correlation() -> ContainerLike {
    Spatial2DView::new("C(r) of the latest window (log10 r/D0, log10 C)")
        .with_contents(["/stats/correlation_integral"])
        .into()
}

fn fragment_masses() -> ContainerLike {
    BarChartView::new("Fragments per logarithmic mass bin")
        .with_contents(["/fragments/mass_distribution"])
        .into()
}

fn summary() -> ContainerLike {
    TextDocumentView::new("Summary")
        .with_contents(["/summary"])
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
            .with_contents(["/sample/**"])
            .into(),
        Spatial3DView::new("Fragments (reassembled)")
            .with_contents(["/fragments/reassembled"])
            .into(),
        Spatial3DView::new("Elastic check: displacements")
            .with_contents(["/elastic_check/**"])
            .into(),
    ]);
    let left = Vertical::new([
        three_d.into(),
        TextLogView::new("Log").with_contents(["/log"]).into(),
    ])
    .with_row_shares([3.0, 1.0]);
    let right = Vertical::new([
        stress(),
        damage(),
        bursts(),
        exponents(),
        Tabs::new([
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
        Vertical::new([waiting(), correlation(), fragment_masses()]).into(),
    ]))
    .with_time_panel(time_panel())
}

/// Sends the default layout with `rec` (the viewer uses it until the user changes the
/// layout, and "reset" brings it back).
pub fn send_default(rec: &RecordingStream) -> Result<(), rerun::RecordingStreamError> {
    run_layout().send(
        rec,
        BlueprintActivation {
            make_active: true,
            make_default: true,
        },
    )
}

/// The `.rbl` bytes of `blueprint`: its blueprint store alone, as the viewer saves one.
pub fn rbl_bytes(blueprint: &Blueprint) -> Result<Vec<u8>, String> {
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
    let messages: Vec<_> = storage
        .take()
        .into_iter()
        .filter(|m| {
            m.store_id().kind() == StoreKind::Blueprint
                && !matches!(
                    m,
                    rerun::external::re_log_types::LogMsg::BlueprintActivationCommand(_)
                )
        })
        .map(Ok)
        .collect();
    Encoder::encode(messages).map_err(|e| e.to_string())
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
