//! `helfand eos view`: the final configuration of one `eos run` state as a one-frame Rerun view
//! (the disks coloured by ψ₆ or by local packing, as `helfand view`), to look at the phases side
//! by side: at coexistence a dense hexatic region beside the liquid. Built only with
//! `--features viz`; without it the command exists and says how to get it.

#[cfg(feature = "viz")]
pub use with_viz::{run, EosViewArgs};
#[cfg(not(feature = "viz"))]
pub use without_viz::{run, EosViewArgs};

#[cfg(not(feature = "viz"))]
mod without_viz {
    use anyhow::{bail, Result};
    use clap::Args;
    use std::ffi::OsString;
    use std::process::ExitCode;

    /// Anything: the command only says how to build the real one.
    #[derive(Args, Debug)]
    pub struct EosViewArgs {
        #[arg(trailing_var_arg = true, allow_hyphen_values = true, hide = true)]
        pub rest: Vec<OsString>,
    }

    pub fn run(_: EosViewArgs) -> Result<ExitCode> {
        bail!("{}", crate::shared::BUILD_HINT)
    }
}

#[cfg(feature = "viz")]
mod with_viz {
    use crate::args::positive;
    use crate::shared::ViewColour;
    use anyhow::{bail, Context, Result};
    use clap::Args;
    use helfand_study::eos::EosConfiguration;
    use helfand_viz::{open_stream, Scene, SceneOptions, Sink};
    use std::path::PathBuf;
    use std::process::ExitCode;

    #[derive(Args, Debug)]
    pub struct EosViewArgs {
        /// A folder made by `eos run`.
        pub dir: PathBuf,
        /// The state's packing fraction (its final configuration is
        /// DIR/configurations/nu<ν>.json, or crystal-nu<ν>.json with `--start crystal`).
        #[arg(long, value_parser = positive)]
        pub nu: f64,
        /// Which branch's state at that ν: `melt` (melted and compressed) or `crystal` (started
        /// as the perfect crystal), as `eos run --start`.
        #[arg(long, value_enum, default_value_t = super::super::StartArg::Melt)]
        pub start: super::super::StartArg,
        /// Write the view to this .rrd file (refused if it exists, unless --force). Open it
        /// with `rerun FILE.rrd`.
        #[arg(long, value_name = "FILE.rrd")]
        pub save: PathBuf,
        /// What the disks' colours show: ψ₆ (hue arg ψ₆, brightness |ψ₆|) or the local packing
        /// fraction (Voronoi cell).
        #[arg(long, value_enum, default_value_t = ViewColour::Psi6)]
        pub colour: ViewColour,
        /// Replace an existing --save file.
        #[arg(long)]
        pub force: bool,
    }

    pub fn run(args: EosViewArgs) -> Result<ExitCode> {
        let path =
            helfand_study::eos::state_file(&args.dir, "configurations", args.nu, args.start.into());
        let text = std::fs::read_to_string(&path).with_context(|| {
            format!(
                "cannot read {} (is {} a folder made by `eos run` with a state at ν = {}?)",
                path.display(),
                args.dir.display(),
                args.nu
            )
        })?;
        let c: EosConfiguration = serde_json::from_str(&text)
            .with_context(|| format!("{}: not an eos configuration", path.display()))?;
        if c.positions.len() != c.n || c.n == 0 {
            bail!(
                "{}: {} positions for n = {}",
                path.display(),
                c.positions.len(),
                c.n
            );
        }
        crate::output::check_output(
            &args.save,
            "--save",
            std::slice::from_ref(&path),
            args.force,
        )?;
        let description = format!(
            "# eos state ν = {:.4}, N = {}\n\nThe final configuration of `helfand eos run` in `{}` \
             (box {:.3} × {:.3} σ): one frame, no dynamics (velocities are not kept; the plots \
             hold this frame's Ψ₆ only).\n",
            c.nu,
            c.n,
            args.dir.display(),
            c.box_size[0],
            c.box_size[1]
        );
        let id = format!(
            "helfand-eos-view-n{}-nu{:.4}-{}",
            c.n,
            c.nu,
            match args.colour {
                ViewColour::Psi6 => "psi6",
                ViewColour::Density => "density",
            }
        );
        let velocities = vec![[0.0, 0.0]; c.n];
        crate::output::write_replacing_with(&args.save, args.force, |partial| {
            let rec = open_stream(&Sink::Save(partial.to_path_buf()), Some(&id))?;
            let mut scene = Scene::new(
                rec,
                c.n,
                c.box_size,
                SceneOptions {
                    velocities: false,
                    colouring: args.colour.into(),
                },
            )?;
            scene.log_description(&description)?;
            scene.log_frame(0.0, 0, c.box_size, &c.positions, &velocities)?;
            scene.finish()?;
            Ok(())
        })?;
        println!(
            "helfand eos view: ν = {:.4}, {} disks from {} written to {} (Rerun {}; open it with `rerun {}`)",
            c.nu,
            c.n,
            path.display(),
            args.save.display(),
            helfand_viz::RERUN_VERSION,
            args.save.display()
        );
        Ok(ExitCode::SUCCESS)
    }
}
