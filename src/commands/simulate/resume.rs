//! `simulate --resume REC`: the state a run continues from, read from a recording's end.

use super::SimulateArgs;
use anyhow::{bail, Context, Result};
use helfand_record::{Continuation, EndReason, ParentRun, Recording, SnapshotKind};
use helfand_study::RunStart;

/// Reads the end of the recording `--resume` names and makes `args` a run that continues it:
/// N, ν, lattice, seed and cells from its run description, the start (checkpoint, else last
/// snapshot) and the parent for the new run description. Prints a note when the continuation
/// cannot be exact.
pub fn prepare(args: &mut SimulateArgs) -> Result<()> {
    let Some(given) = args.resume.clone() else {
        // clap's `requires` does not fire for it (the flag was silently ignored)
        if let Some(seed) = args.branch_seed {
            bail!("--branch-seed {seed} branches a recorded run: it needs --resume REC.mcap");
        }
        return Ok(());
    };
    if args.trajectories > 1 && args.branch_seed.is_none() {
        bail!(
            "--resume continues one run; for {} independent trajectories from its end, branch them: --branch-seed S --trajectories {} --record-dir DIR",
            args.trajectories,
            args.trajectories
        );
    }
    let path = crate::shared::find_recording(&given);
    let rec = Recording::open(&path)?;
    if let Some(out) = &args.record {
        let out = crate::shared::resolve_path(out)?;
        // by device and inode: a hard link or a bind mount of the input is the input
        if helfand_record::same_file(&path, &out) {
            bail!(
                "--record {} is the recording being resumed; record the continuation into a new file",
                out.display()
            );
        }
    }
    let d = rec.description();
    if rec.end().reason == EndReason::Aborted {
        bail!(
            "{} ended as aborted (the simulation failed), so its last state is not trusted; resume a recording that completed or was interrupted",
            path.display()
        );
    }
    let lattice = d.lattice;
    let end = rec
        .end_state()
        .with_context(|| format!("cannot read the end of {}", path.display()))?;
    // the checks `verify` makes on the same state: a run never continues from one it rejects
    helfand_record::check_end_state(&rec, &end).map_err(|e| {
        anyhow::anyhow!(
            "{}: {e}; not resumed (`helfand verify` checks the whole file; `helfand recover` copies it without the checkpoint, to continue from its last snapshot)",
            path.display()
        )
    })?;
    let (start, continuation, index, time) = match (end.checkpoint, end.last_snapshot) {
        (_, Some(s)) if args.branch_seed.is_some() => {
            check_disks(&path, s.snapshot.positions.len(), d.n)?;
            let (index, time) = (s.snapshot.collisions, s.snapshot.time);
            (
                RunStart::Branch(Box::new(s.snapshot)),
                Continuation::Branch,
                index,
                time,
            )
        }
        (Some(c), _) => {
            if c.n() != d.n || c.box_size != d.box_size {
                bail!(
                    "{}: its engine checkpoint ({} disks, box {:?}) does not match its run description ({} disks, box {:?})",
                    path.display(),
                    c.n(),
                    c.box_size,
                    d.n,
                    d.box_size
                );
            }
            let (index, time) = (c.collisions, c.time());
            (
                RunStart::Checkpoint(Box::new(c)),
                Continuation::Checkpoint,
                index,
                time,
            )
        }
        (None, Some(s)) => {
            let snapshot = s.snapshot;
            check_disks(&path, snapshot.positions.len(), d.n)?;
            let why = if s.kind == SnapshotKind::End {
                "it has no engine checkpoint (written before checkpoints existed, or recovered)"
            } else {
                "it does not end with its final snapshot (a cut or recovered file)"
            };
            eprintln!(
                "note: {} cannot be continued exactly: {why}. Starting afresh from its last snapshot (event {}, t = {}): a new trajectory of that state, not the collisions the recorded run went on with.",
                path.display(),
                snapshot.collisions,
                snapshot.time
            );
            let (index, time) = (snapshot.collisions, snapshot.time);
            (
                RunStart::Snapshot(Box::new(snapshot)),
                Continuation::Snapshot,
                index,
                time,
            )
        }
        (None, None) => bail!(
            "{} holds no snapshot to continue from (nothing of the run was recorded)",
            path.display()
        ),
    };
    args.n = d.n;
    args.nu = d.nu;
    args.lattice = lattice;
    args.seed = args.branch_seed.unwrap_or(d.seed);
    args.cells = d.cells;
    args.start = start;
    args.parent = Some(ParentRun {
        file: given.display().to_string(),
        event_index: index,
        time,
        continuation,
        grandparent: d.parent.as_ref().map(|p| p.file.clone()),
    });
    Ok(())
}

fn check_disks(path: &std::path::Path, in_snapshot: usize, described: usize) -> Result<()> {
    if in_snapshot != described {
        bail!(
            "{}: its last snapshot holds {in_snapshot} disks, its run description {described}",
            path.display()
        );
    }
    Ok(())
}
