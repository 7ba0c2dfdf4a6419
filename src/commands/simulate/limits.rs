//! Limits on a `simulate` plan, checked before anything is allocated: a run that would measure
//! no collision (it can only print NaN), or take samples so dense that it crawls and fills the
//! disk, is refused with a one-line reason; samples far denser than collisions get a warning.

use super::SimulateArgs;
use crate::shared::shortest;
use anyhow::{bail, Result};
use helfand_engine::Clock;
use helfand_engine::MIN_PACKING;

/// Most samples one run may take: each sums over every disk, and a recording writes a ~0.6 kB
/// measurement message per sample (10⁷ samples: ~6 GB).
pub const MAX_SAMPLES: f64 = 1e7;

/// Most snapshots one recorded run may write: each holds every disk (~40 bytes a disk), and
/// between two events the engine writes every snapshot that falls there, so an interval far
/// below the time between collisions makes a run that crawls and fills the disk.
pub const MAX_SNAPSHOTS: f64 = 1e6;

/// Checks the measurement phase: its expected collisions (a disk collides once per t_E on
/// average, so a span of T is N·T/(2 t_E) collisions) and its samples.
pub fn check(args: &SimulateArgs) -> Result<()> {
    // the engine refuses such a nu itself (with its reason; NaN is refused by the parser)
    if args.nu < MIN_PACKING {
        return Ok(());
    }
    if args.n < 2 {
        // the engine says so too, but only after the plan's arithmetic has divided by N
        bail!("--n {}: a run needs at least 2 disks", args.n);
    }
    let t_e = Clock::t_e_at(args.nu);
    let n = args.n as f64;
    let (collisions, time, what) = match (args.time_te, args.time_abs) {
        (Some(t_te), _) => (
            n * t_te / 2.0,
            t_te * t_e,
            format!("--time {}", shortest(t_te)),
        ),
        (None, Some(t)) => (
            n * t / (2.0 * t_e),
            t,
            format!("--time-abs {}", shortest(t)),
        ),
        (None, None) => {
            let c = args.measure_per_disk;
            (
                n * c / 2.0,
                c * t_e,
                format!("--collisions-per-disk {}", shortest(c)),
            )
        }
    };
    if collisions < 1.0 {
        bail!(
            "{what} with N = {} measures about {} collisions: nothing to measure (every result \
             would be NaN); measure at least {} collisions per disk",
            args.n,
            estimate(collisions),
            shortest(2.0 / n)
        );
    }
    let dt = args.sample_dt().absolute(t_e);
    let samples = time / dt;
    let sample_arg = match args.sample_dt_abs {
        Some(dt) => format!("--sample-dt-abs {}", shortest(dt)),
        None => format!("--sample-dt {}", shortest(args.sample_dt_te)),
    };
    if samples > MAX_SAMPLES {
        bail!(
            "{sample_arg} takes about {} samples over the measurement ({what}), more than {} \
             (each sums over every disk; recorded, each is a ~0.6 kB message): use a larger \
             interval",
            estimate(samples),
            shortest(MAX_SAMPLES)
        );
    }
    if let Some(every) = args.snapshot_every_abs() {
        // the equilibration counts too when it is recorded
        let recorded = if args.record_equilibration {
            time + args.equilibrate() * t_e
        } else {
            time
        };
        let snapshots = recorded / every;
        if snapshots > MAX_SNAPSHOTS {
            let every_arg = match args.snapshot_every_te {
                Some(t) => format!("--snapshot-every {}", shortest(t)),
                None => format!("--snapshot-every-abs {}", shortest(every)),
            };
            bail!(
                "{every_arg} writes about {} snapshots over the recorded run ({what}), more than \
                 {} (each holds every disk): use a larger interval",
                estimate(snapshots),
                shortest(MAX_SNAPSHOTS)
            );
        }
    }
    if samples > 10.0 * collisions {
        eprintln!(
            "warning: {sample_arg} takes about {} samples for about {} collisions: far more \
             samples than collisions, which cost time and add no information",
            estimate(samples),
            estimate(collisions)
        );
    }
    Ok(())
}

/// An estimate, to two significant digits.
fn estimate(x: f64) -> String {
    let e = format!("{x:.1e}");
    // back through f64 so "5.0e-2" prints as 0.05 and "1.0e12" as 1e12
    shortest(e.parse().unwrap_or(x))
}
