//! The entities of a view and how they are logged: one [`Scene`] per stream, fed frame by frame
//! and measurement by measurement (from a recording or from a running engine).

use crate::error::VizError;
use helfand_analysis::ordering::{
    local_packing, packing_colour, voronoi_areas, PACKING_COLOUR_RANGE,
};
use helfand_analysis::{orientational_order, psi6_colour};
use rerun::blueprint::{
    Blueprint, BlueprintActivation, Horizontal, Spatial2DView, Tabs, TextDocumentView,
    TimeSeriesView, Vertical,
};
use rerun::{
    Arrows2D, Color, Ellipses2D, LineStrips2D, Points2D, Radius, RecordingStream,
    RecordingStreamBuilder, Scalars, SeriesLines, TextDocument,
};
use std::path::PathBuf;

/// The simulated-time timeline, in σ √(m / k_BT) (Rerun shows it as seconds).
pub const SIM_TIME: &str = "sim_time";
/// The sequence timeline: collisions executed since the start of the run (both phases), the
/// recording's event index of the next collision.
pub const EVENT_INDEX: &str = "event_index";
/// Points2D: every disk, radius σ/2, in box coordinates (folded into [0, L)), coloured as
/// [`SceneOptions::colouring`] says.
pub const DISKS: &str = "box/disks";
/// Ellipses2D: a ring around each disk that collided since the previous frame.
pub const COLLIDED: &str = "box/collided";
/// Arrows2D (with `--velocities`): each disk's velocity times [`VELOCITY_ARROW_TIME`].
pub const VELOCITIES: &str = "box/velocities";
/// LineStrips2D (static): the periodic box.
pub const OUTLINE: &str = "box/outline";
/// Scalars per frame: Ψ₆ = |⟨ψ₆⟩|.
pub const PLOT_PSI6: &str = "plots/order/psi6";
/// Scalars per frame: fraction of disks with exactly 6 Voronoi neighbours.
pub const PLOT_SIX_FOLD: &str = "plots/order/six_fold_fraction";
/// Scalars per measurement: the running virial Z of the measurement phase.
pub const PLOT_Z: &str = "plots/z";
/// Scalars per measurement: collisions per disk per unit time since the previous measurement.
pub const PLOT_COLLISION_RATE: &str = "plots/collision_rate";
/// TextDocument (static): what the colours mean.
pub const LEGEND: &str = "legend";
/// TextDocument (static): the run description.
pub const DESCRIPTION: &str = "description";

/// Velocity arrows are v times this much simulated time: at k_BT = 1 a typical arrow is about
/// 0.6 σ long, shorter than the spacing of a dense fluid, so neighbouring arrows do not cross.
pub const VELOCITY_ARROW_TIME: f64 = 0.5;

/// Where a stream goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Sink {
    /// An .rrd file, written at this path (the caller renames it into place).
    Save(PathBuf),
    /// A Rerun viewer spawned from the `rerun` executable on PATH (or one already listening on
    /// the default port).
    Spawn,
    /// A running viewer or server at this gRPC URL (e.g. `rerun+http://127.0.0.1:9876/proxy`).
    Connect(String),
}

/// Opens a stream named "helfand". With `recording_id` the recording's identity is that string and
/// no recording properties (which hold the wall-clock start time) are sent, so a file written twice
/// from the same input holds the same data (Rerun's row and chunk ids, made from the clock, and the
/// blueprint's random id still differ); without it Rerun picks a random id.
pub fn open_stream(sink: &Sink, recording_id: Option<&str>) -> Result<RecordingStream, VizError> {
    let mut builder = RecordingStreamBuilder::new("helfand");
    if let Some(id) = recording_id {
        builder = builder.recording_id(id);
    }
    let rec = match sink {
        Sink::Save(path) => builder
            // chunks cut by size only, never by Rerun's wall-clock tick, so the same input gives
            // the same chunks (a live stream keeps the tick: it bounds the viewer's latency)
            .batcher_config(rerun::log::ChunkBatcherConfig {
                flush_tick: std::time::Duration::from_secs(24 * 3600),
                ..rerun::log::ChunkBatcherConfig::DEFAULT
            })
            .save(path),
        Sink::Spawn => builder.spawn(),
        Sink::Connect(url) => builder.connect_grpc_opts(url.clone()),
    }
    .map_err(VizError::rerun)?;
    // the wall-clock `log_time` timeline would make every written file different and means
    // nothing for a simulation: `sim_time` and `event_index` are the timelines
    rec.set_log_time_enabled(false);
    Ok(rec)
}

/// What the disks' colours show.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Colouring {
    /// Bond-orientational order ψ₆ (`helfand_analysis::psi6_colour`: hue arg ψ₆, brightness
    /// |ψ₆|), as `helfand structure --png`.
    #[default]
    Psi6,
    /// Local packing fraction (π/4)/(Voronoi cell area)
    /// (`helfand_analysis::ordering::packing_colour`: blue → red over
    /// `PACKING_COLOUR_RANGE`).
    Density,
}

/// What a scene shows besides the disks, and how it colours them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SceneOptions {
    /// Velocity arrows ([`VELOCITIES`]).
    pub velocities: bool,
    /// The disks' colouring.
    pub colouring: Colouring,
}

/// What one frame measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameSummary {
    /// Global bond-orientational order Ψ₆ = |(1/N) Σ ψ₆(i)| of the frame.
    pub global_psi6: f64,
    /// Fraction of the frame's disks with exactly 6 Voronoi neighbours.
    pub six_fold_fraction: f64,
    /// Disks marked as collided since the previous frame.
    pub collided: usize,
}

/// What the disk colours mean (markdown), per colouring.
fn colour_markdown(colouring: Colouring) -> String {
    match colouring {
        Colouring::Psi6 => "# Colours: ψ₆ (`--colour psi6`)\n\
             Each disk (diameter σ, box coordinates) is coloured by its bond-orientational order \
             ψ₆ = (1/n_b) Σ exp(6iθ) over its Voronoi neighbours, as in `helfand structure --png`:\n\n\
             * **hue: arg ψ₆**, the 6-fold bond angle (arg 0 red, 120° green, −120° blue; a \
               lattice turned by 60° has the same hue, so crystallites of different orientation \
               differ in colour);\n\
             * **brightness: |ψ₆|** (black: no 6-fold order).\n\n"
            .to_string(),
        Colouring::Density => {
            let (lo, hi) = PACKING_COLOUR_RANGE;
            format!(
                "# Colours: local packing fraction (`--colour density`)\n\
                 Each disk (diameter σ, box coordinates) is coloured by its local packing \
                 fraction φ = (π/4)/A, A its Voronoi cell area (σ = 1), as `helfand structure`'s \
                 Voronoi packing:\n\n\
                 * **blue** φ ≤ {lo}, **cyan** {c}, **green** {g}, **yellow** {y}, **red** \
                   φ ≥ {hi} (hue linear in φ between, full brightness; close packing is \
                   0.9069);\n\
                 * a dense (solid or hexatic) patch is yellow–red beside a blue–green liquid.\n\n",
                c = lo + 0.25 * (hi - lo),
                g = lo + 0.5 * (hi - lo),
                y = lo + 0.75 * (hi - lo),
            )
        }
    }
}

/// The legend: what the colours and marks mean (markdown).
fn legend_markdown(colouring: Colouring) -> String {
    format!(
        "{}\
         White rings (`{COLLIDED}`): disks that collided since the previous frame. Arrows \
         (`{VELOCITIES}`, if shown): velocity × {VELOCITY_ARROW_TIME} time units.\n\n\
         Rerun draws 2D views with y downwards: the picture is `structure --png`'s mirrored top \
         to bottom (colours are computed in box coordinates and are the same).\n\n\
         # Timelines\n\
         `{SIM_TIME}`: simulated time in σ √(m/k_BT) (shown by Rerun as seconds); \
         `{EVENT_INDEX}`: collisions executed since the start of the run.\n\n\
         # Plots\n\
         `{PLOT_PSI6}`: Ψ₆ = |⟨ψ₆⟩| per frame; `{PLOT_SIX_FOLD}`: fraction of 6-coordinated \
         disks per frame; `{PLOT_Z}`: Z = P/(n k_BT) from the virial since the start of the \
         measurement phase; `{PLOT_COLLISION_RATE}`: collisions per disk per unit time since the \
         previous measurement.\n\n\
         Written with Rerun {}; Rerun promises to read an .rrd with the same or the next \
         version only.\n",
        colour_markdown(colouring),
        crate::RERUN_VERSION
    )
}

/// The default layout: the box beside the plots, legend and description in tabs below them.
fn blueprint() -> Blueprint {
    Blueprint::new(
        Horizontal::new([
            Spatial2DView::new("box").with_origin("/box").into(),
            Vertical::new([
                TimeSeriesView::new("Ψ₆ and 6-fold fraction")
                    .with_origin("/plots/order")
                    .into(),
                TimeSeriesView::new("Z")
                    .with_origin(format!("/{PLOT_Z}"))
                    .into(),
                TimeSeriesView::new("collision rate per disk")
                    .with_origin(format!("/{PLOT_COLLISION_RATE}"))
                    .into(),
                Tabs::new([
                    TextDocumentView::new("legend")
                        .with_origin(format!("/{LEGEND}"))
                        .into(),
                    TextDocumentView::new("description")
                        .with_origin(format!("/{DESCRIPTION}"))
                        .into(),
                ])
                .into(),
            ])
            .into(),
        ])
        .with_column_shares([2.0, 1.0]),
    )
}

/// One view of one system: N disks in a fixed periodic box.
pub struct Scene {
    rec: RecordingStream,
    n: usize,
    options: SceneOptions,
    /// Disks that collided since the previous frame.
    collided: Vec<bool>,
}

impl Scene {
    /// Logs the static parts (box outline, legend, plot names) and sends the default blueprint.
    pub fn new(
        rec: RecordingStream,
        n: usize,
        box_size: [f64; 2],
        options: SceneOptions,
    ) -> Result<Self, VizError> {
        let [lx, ly] = box_size.map(|l| l as f32);
        rec.log_static(
            OUTLINE,
            &LineStrips2D::new([[[0.0, 0.0], [lx, 0.0], [lx, ly], [0.0, ly], [0.0, 0.0]]])
                .with_radii([Radius::new_ui_points(1.0)])
                .with_colors([Color::from_rgb(128, 128, 128)]),
        )
        .map_err(VizError::rerun)?;
        rec.log_static(
            LEGEND,
            &TextDocument::from_markdown(legend_markdown(options.colouring)),
        )
        .map_err(VizError::rerun)?;
        for (path, name) in [
            (PLOT_PSI6, "Ψ₆"),
            (PLOT_SIX_FOLD, "6-fold fraction"),
            (PLOT_Z, "Z (virial)"),
            (PLOT_COLLISION_RATE, "collisions per disk per time"),
        ] {
            rec.log_static(path, &SeriesLines::new().with_names([name]))
                .map_err(VizError::rerun)?;
        }
        rec.send_blueprint_opts(&rerun::blueprint::BlueprintOpts {
            blueprint: blueprint(),
            activation: BlueprintActivation::default(),
        })
        .map_err(VizError::rerun)?;
        Ok(Scene {
            rec,
            n,
            options,
            collided: vec![false; n],
        })
    }

    /// The run description (markdown), static.
    pub fn log_description(&self, markdown: &str) -> Result<(), VizError> {
        self.rec
            .log_static(DESCRIPTION, &TextDocument::from_markdown(markdown))
            .map_err(VizError::rerun)
    }

    /// Disks `i` and `j` collided (shown as rings in the next frame). Indices past N are ignored
    /// (the replay that feeds the frames refuses them).
    #[inline]
    pub fn mark_collision(&mut self, i: u32, j: u32) {
        for k in [i, j] {
            if let Some(c) = self.collided.get_mut(k as usize) {
                *c = true;
            }
        }
    }

    fn set_time(&self, time: f64, event_index: u64) {
        // a time before 0 (never, for the engine's clock) would be refused by Rerun's duration
        self.rec.set_duration_secs(SIM_TIME, time.max(0.0));
        self.rec
            .set_time_sequence(EVENT_INDEX, i64::try_from(event_index).unwrap_or(i64::MAX));
    }

    /// One configuration at `time` (`event_index` collisions executed before it): the disks
    /// coloured by ψ₆ or local packing, the rings of the disks collided since the previous frame (then cleared), the
    /// velocity arrows if asked for, and Ψ₆ and the 6-fold fraction.
    pub fn log_frame(
        &mut self,
        time: f64,
        event_index: u64,
        box_size: [f64; 2],
        positions: &[[f64; 2]],
        velocities: &[[f64; 2]],
    ) -> Result<FrameSummary, VizError> {
        let order = orientational_order(positions, box_size)
            .map_err(|source| VizError::Structure { time, source })?;
        self.set_time(time, event_index);
        let [lx, ly] = box_size;
        // f32 is ample for a picture (1e-7 of the box) and halves the file
        let folded: Vec<[f32; 2]> = positions
            .iter()
            .map(|p| [p[0].rem_euclid(lx) as f32, p[1].rem_euclid(ly) as f32])
            .collect();
        let rgb: Vec<[u8; 3]> = match self.options.colouring {
            Colouring::Psi6 => order.psi6.iter().map(|&z| psi6_colour(z)).collect(),
            Colouring::Density => local_packing(
                &voronoi_areas(positions, box_size)
                    .map_err(|source| VizError::Structure { time, source })?,
            )
            .into_iter()
            .map(packing_colour)
            .collect(),
        };
        let colours: Vec<Color> = rgb
            .into_iter()
            .map(|[r, g, b]| Color::from_rgb(r, g, b))
            .collect();
        self.rec
            .log(
                DISKS,
                &Points2D::new(folded.iter().copied())
                    .with_radii([0.5f32])
                    .with_colors(colours),
            )
            .map_err(VizError::rerun)?;
        let rings: Vec<[f32; 2]> = folded
            .iter()
            .zip(&self.collided)
            .filter(|(_, &c)| c)
            .map(|(p, _)| *p)
            .collect();
        let collided = rings.len();
        self.rec
            .log(
                COLLIDED,
                &Ellipses2D::from_centers_and_half_sizes(rings, vec![[0.5f32, 0.5]; collided])
                    .with_line_radii([Radius::new_ui_points(0.75)])
                    .with_colors([Color::from_rgb(255, 255, 255)]),
            )
            .map_err(VizError::rerun)?;
        self.collided.iter_mut().for_each(|c| *c = false);
        if self.options.velocities {
            let scale = VELOCITY_ARROW_TIME;
            self.rec
                .log(
                    VELOCITIES,
                    &Arrows2D::from_vectors(
                        velocities
                            .iter()
                            .map(|v| [(v[0] * scale) as f32, (v[1] * scale) as f32]),
                    )
                    .with_origins(folded.iter().copied())
                    .with_radii([Radius::new_ui_points(0.5)])
                    .with_colors([Color::from_rgb(200, 200, 200)]),
                )
                .map_err(VizError::rerun)?;
        }
        self.rec
            .log(PLOT_PSI6, &Scalars::single(order.global_psi6))
            .map_err(VizError::rerun)?;
        self.rec
            .log(PLOT_SIX_FOLD, &Scalars::single(order.six_fold_fraction))
            .map_err(VizError::rerun)?;
        Ok(FrameSummary {
            global_psi6: order.global_psi6,
            six_fold_fraction: order.six_fold_fraction,
            collided,
        })
    }

    /// One measurement: the running Z (none at the measurement start) and the collision rate per
    /// disk since the previous measurement (none for the first).
    pub fn log_measurement(
        &self,
        time: f64,
        event_index: u64,
        z: Option<f64>,
        collision_rate_per_disk: Option<f64>,
    ) -> Result<(), VizError> {
        self.set_time(time, event_index);
        if let Some(z) = z.filter(|z| z.is_finite()) {
            self.rec
                .log(PLOT_Z, &Scalars::single(z))
                .map_err(VizError::rerun)?;
        }
        if let Some(rate) = collision_rate_per_disk.filter(|r| r.is_finite()) {
            self.rec
                .log(PLOT_COLLISION_RATE, &Scalars::single(rate))
                .map_err(VizError::rerun)?;
        }
        Ok(())
    }

    /// Number of disks.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Sends everything logged so far and closes the stream (a saved file is complete after this).
    pub fn finish(self) -> Result<(), VizError> {
        self.rec.flush_blocking().map_err(VizError::rerun)?;
        self.rec.disconnect();
        Ok(())
    }
}
