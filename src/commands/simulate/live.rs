//! `simulate --view` / `--view-connect URL`: the run streamed live to Rerun through
//! `helfand_viz::LiveView` (same entities as `helfand view`). Without `--features viz` the flags
//! exist and say how to build with them.

use super::SimulateArgs;
use anyhow::Result;

/// The live-view observer of a run: `Some` when asked for (with the feature), else nothing.
#[cfg(feature = "viz")]
pub type Live = Option<helfand_viz::LiveView>;
#[cfg(not(feature = "viz"))]
pub type Live = ();

/// Frame interval of the live view unless told otherwise, in t_E (as `view`'s default).
#[cfg(feature = "viz")]
pub const DEFAULT_LIVE_EVERY_TE: f64 = crate::shared::DEFAULT_VIEW_EVERY_TE;

/// The live view `args` ask for (connected or spawned before the run starts, so a viewer that
/// cannot be reached fails the command before any simulation).
#[cfg(feature = "viz")]
pub fn live_view(args: &SimulateArgs) -> Result<Live> {
    use helfand_viz::{open_stream, LiveView, SceneOptions, Sink};
    let sink = match (&args.view_connect, args.view) {
        (Some(url), _) => Sink::Connect(url.clone()),
        (None, true) => Sink::Spawn,
        (None, false) => return Ok(None),
    };
    let every = match args.view_every_abs {
        Some(t) => t,
        None => {
            args.view_every_te.unwrap_or(DEFAULT_LIVE_EVERY_TE)
                * helfand_engine::Clock::t_e_at(args.nu)
        }
    };
    let description = format!(
        "# helfand simulate (live)\n\nN = {}, ν = {}, {} lattice, seed {}; equilibration {} \
         collisions per disk, then the measurement phase.\n\nFrames every {every:.6} time \
         units (the first collision at or after each multiple), from the run's start.\n",
        args.n,
        args.nu,
        args.lattice,
        args.seed,
        args.equilibrate()
    );
    // a live run is its own recording to Rerun (random id): two runs are two recordings
    let rec = open_stream(&sink, None)?;
    Ok(Some(LiveView::new(
        rec,
        description,
        SceneOptions {
            colouring: args.view_colour.into(),
            ..SceneOptions::default()
        },
        every,
    )?))
}

#[cfg(not(feature = "viz"))]
pub fn live_view(args: &SimulateArgs) -> Result<Live> {
    if args.view || args.view_connect.is_some() {
        anyhow::bail!("--view: {}", crate::shared::BUILD_HINT);
    }
    Ok(())
}

/// Sends what the live view still holds.
#[cfg(feature = "viz")]
pub fn finish(live: Live) -> Result<()> {
    if let Some(live) = live {
        live.finish()?;
    }
    Ok(())
}

#[cfg(not(feature = "viz"))]
pub fn finish(_: Live) -> Result<()> {
    Ok(())
}
