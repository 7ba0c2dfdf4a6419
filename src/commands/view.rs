//! `helfand view`: a recording in Rerun (helfand-viz). Its frames are placed like `structure`'s:
//! `--every` / `--from` / `--to` in Enskog mean free times t_E after the measurement start, their
//! `-abs` twins in absolute simulated time. Built only with `--features viz`; without it the
//! command exists and says how to get it.

#[cfg(feature = "viz")]
pub use with_viz::{run, ViewArgs};
#[cfg(not(feature = "viz"))]
pub use without_viz::{run, ViewArgs};

#[cfg(not(feature = "viz"))]
mod without_viz {
    use anyhow::{bail, Result};
    use clap::Args;
    use std::ffi::OsString;
    use std::process::ExitCode;

    /// Anything: the command only says how to build the real one.
    #[derive(Args, Debug)]
    pub struct ViewArgs {
        #[arg(trailing_var_arg = true, allow_hyphen_values = true, hide = true)]
        pub rest: Vec<OsString>,
    }

    pub fn run(_: ViewArgs) -> Result<ExitCode> {
        bail!("{}", crate::shared::BUILD_HINT)
    }
}

#[cfg(feature = "viz")]
mod with_viz {
    use crate::shared::{shortest_12 as short, DEFAULT_VIEW_EVERY_TE};
    use anyhow::{bail, Context, Result};
    use clap::{ArgGroup, Args};
    use helfand_analysis::ConfigurationReplay;
    use helfand_record::{Item, Recording, Select};
    use helfand_viz::{open_stream, Scene, SceneOptions, Sink};
    use std::cell::RefCell;
    use std::path::PathBuf;
    use std::process::ExitCode;

    /// Most disk positions one view writes (frames × N): about 12 bytes each, so ~1.2 GB.
    pub const MAX_DISK_FRAMES: f64 = 1e8;

    #[derive(Args, Debug)]
    #[command(group(ArgGroup::new("sink").args(["save", "spawn", "connect"]).required(true)))]
    pub struct ViewArgs {
        /// The recording (.mcap).
        pub file: PathBuf,
        /// Write the view to this .rrd file (refused if it exists, unless --force; never the
        /// recording itself). Open it with `rerun FILE.rrd`.
        #[arg(long, value_name = "FILE.rrd")]
        pub save: Option<PathBuf>,
        /// Stream to a Rerun viewer spawned from `rerun` on PATH (needs a display and a GPU).
        #[arg(long)]
        pub spawn: bool,
        /// Stream to a running Rerun viewer or server at this gRPC URL, e.g.
        /// rerun+http://127.0.0.1:9876/proxy.
        #[arg(long, value_name = "URL")]
        pub connect: Option<String>,
        #[command(flatten)]
        pub frames: crate::shared::FrameTimes,
        /// Also show each disk's velocity as an arrow (velocity × 0.5 time units).
        #[arg(long)]
        pub velocities: bool,
        /// What the disks' colours show: ψ₆ (hue arg ψ₆, brightness |ψ₆|) or the local packing
        /// fraction of each disk's Voronoi cell (blue 0.55 → red 0.85); the legend says which.
        #[arg(long, value_enum, default_value_t = crate::shared::ViewColour::Psi6)]
        pub colour: crate::shared::ViewColour,
        /// Replace an existing --save file.
        #[arg(long, requires = "save")]
        pub force: bool,
    }

    /// FNV-1a: a stable identity for the view of one recording with one set of options (the
    /// Rerun recording id), so two views of the same input are the same recording to Rerun.
    fn fnv1a(bytes: &[u8]) -> u64 {
        bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
            (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
        })
    }

    /// The run description as markdown: the main parameters, then the recording's JSON.
    fn description_markdown(recording: &Recording) -> String {
        let d = recording.description();
        let length = match (d.measure_collisions, d.measure_time) {
            (Some(c), _) => format!("{c} collisions"),
            (None, Some(t)) => format!("time {t}"),
            (None, None) => "unknown".into(),
        };
        format!(
            "# {}\n\n\
             N = {}, ν = {}, {} lattice, seed {}; box {:.4} × {:.4} σ.\n\n\
             Equilibration {} collisions; measurement {length}; sample interval {}.\n\n\
             Enskog (Henderson g₂): Z = {:.5}, t_E = {:.6}.\n\n\
             Recorded by helfand {} (format {} v{}); ended: {:?}.\n\n\
             ```json\n{}\n```\n",
            recording.path().display(),
            d.n,
            d.nu,
            d.lattice,
            d.seed,
            d.box_size[0],
            d.box_size[1],
            d.equilibration_collisions,
            d.sample_dt.map_or("none".into(), |t| t.to_string()),
            d.enskog.z,
            d.enskog.mean_free_time,
            d.helfand_version,
            d.format,
            d.format_version,
            recording.end().reason,
            recording.description_json(),
        )
    }

    pub fn run(args: ViewArgs) -> Result<ExitCode> {
        let path = crate::shared::find_recording(&args.file);
        let recording = Recording::open(&path)?;
        let stream = recording.measurement_stream()?;
        let start = stream.snapshot().clone();
        let end = stream
            .end_time()
            .with_context(|| format!("{}: the recording has no end time", path.display()))?;
        let n = start.positions.len();
        let t_e = crate::shared::recording_clock(&start, &path)?.t_e;
        let every = args.frames.every(DEFAULT_VIEW_EVERY_TE, t_e);
        let span = end - start.time;
        let (from, last) = args.frames.span(span, t_e)?;
        let frame_count = ((last - from) / every).floor() + 1.0;
        if frame_count * n as f64 > MAX_DISK_FRAMES || from + every == from {
            bail!(
                "--every {} t_E from {} to {} t_E gives {frame_count:.0} frames of {n} disks, more than {MAX_DISK_FRAMES:.0} disk positions; choose a larger --every or a shorter --from/--to span",
                short(every / t_e),
                short(from / t_e),
                short(last / t_e)
            );
        }
        let sink = match (&args.save, &args.connect) {
            (Some(p), _) => {
                crate::output::check_output(p, "--save", std::slice::from_ref(&path), args.force)?;
                Sink::Save(p.clone())
            }
            (None, Some(url)) => Sink::Connect(url.clone()),
            (None, None) => Sink::Spawn,
        };
        // identity from what the view shows: the recording's description and end, the frames
        let identity = format!(
            "{}|{:?}|{from}|{last}|{every}|{}{}",
            recording.description_json(),
            recording.end(),
            args.velocities,
            // psi6 adds nothing, so a default view keeps the id it had before --colour existed
            match args.colour {
                crate::shared::ViewColour::Psi6 => "",
                crate::shared::ViewColour::Density => "|density",
            }
        );
        let recording_id = format!("helfand-view-{:016x}", fnv1a(identity.as_bytes()));
        let write = |sink: &Sink| -> Result<usize> {
            let rec = open_stream(sink, Some(&recording_id))?;
            let mut scene = Scene::new(
                rec,
                n,
                start.box_size,
                SceneOptions {
                    velocities: args.velocities,
                    colouring: args.colour.into(),
                },
            )?;
            scene.log_description(&description_markdown(&recording))?;
            log_measurements(&recording, &scene, n)?;
            let collisions = recording.measurement_stream()?.collisions();
            let frames = log_frames(collisions, &start, &mut scene, |k| {
                let offset = from + k as f64 * every;
                (offset <= last * (1.0 + 1e-12)).then(|| start.time + offset.min(span))
            })?;
            scene.finish()?;
            Ok(frames)
        };
        let frames = match &sink {
            Sink::Save(p) => {
                let mut frames = 0;
                crate::output::write_replacing_with(p, args.force, |partial| {
                    frames = write(&Sink::Save(partial.to_path_buf()))?;
                    Ok(())
                })?;
                frames
            }
            other => write(other)?,
        };
        match &sink {
            Sink::Save(p) => println!(
                "helfand view: {frames} frames of {n} disks from {} written to {} (Rerun {}; open it with `rerun {}`)",
                path.display(),
                p.display(),
                helfand_viz::RERUN_VERSION,
                p.display()
            ),
            _ => println!(
                "helfand view: {frames} frames of {n} disks from {} sent to the viewer",
                path.display()
            ),
        }
        Ok(ExitCode::SUCCESS)
    }

    /// Z and the collision rate of every measurement of the measurement phase.
    fn log_measurements(recording: &Recording, scene: &Scene, n: usize) -> Result<()> {
        let items = recording.items(Select {
            snapshots: false,
            batches: false,
            measurements: true,
            run_end: false,
        })?;
        let mut previous: Option<(f64, u64)> = None;
        for item in items {
            let Item::Measurement(m) = item? else {
                continue;
            };
            let rate = previous.and_then(|(t, c)| {
                let dt = m.time - t;
                (dt > 0.0 && m.measurement_collisions >= c)
                    .then(|| 2.0 * (m.measurement_collisions - c) as f64 / (n as f64 * dt))
            });
            scene.log_measurement(m.time, m.collisions, m.z_running, rate)?;
            previous = Some((m.time, m.measurement_collisions));
        }
        Ok(())
    }

    /// Frames at the times `frame_time(k)` gives for k = 0, 1, … until it gives `None`; returns
    /// how many. The disks of the collisions applied before a frame are marked in it.
    fn log_frames(
        mut collisions: helfand_record::Collisions,
        start: &helfand_engine::Snapshot,
        scene: &mut Scene,
        frame_time: impl Fn(u64) -> Option<f64>,
    ) -> Result<usize> {
        let mut replay = ConfigurationReplay::new(start)?;
        // the replay reads one collision past each frame and keeps it for the next: the disks
        // are marked from the collisions it read, each in the frame whose time it precedes
        let read: RefCell<Vec<(f64, u32, u32)>> = RefCell::new(Vec::new());
        let mut frames = 0;
        for k in 0u64.. {
            let Some(t) = frame_time(k) else {
                break;
            };
            let mut source = collisions
                .by_ref()
                .map(|c| c.map_err(anyhow::Error::from))
                .inspect(|c| {
                    if let Ok(c) = c {
                        read.borrow_mut().push((c.time, c.i, c.j));
                    }
                });
            let snapshot = replay.snapshot_at(t, &mut source)?;
            let mut read = read.borrow_mut();
            for &(_, i, j) in read.iter().filter(|c| c.0 <= t) {
                scene.mark_collision(i, j);
            }
            read.retain(|c| c.0 > t);
            scene.log_frame(
                snapshot.time,
                snapshot.collisions,
                snapshot.box_size,
                &snapshot.positions,
                &snapshot.velocities,
            )?;
            frames += 1;
        }
        Ok(frames)
    }
}
