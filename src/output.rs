//! Files the commands write besides recordings (`analyse --curves`, `structure --csv` and
//! `--png`, `view --save`): never over an input, never over an existing file unless `--force`, and never
//! half-written under the name asked for.

use anyhow::{bail, Context, Result};
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// The absolute path `path` names, also when it does not exist yet (its folder then does).
fn canonical(path: &Path) -> Option<PathBuf> {
    if let Ok(p) = path.canonicalize() {
        return Some(p);
    }
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    Some(parent.canonicalize().ok()?.join(path.file_name()?))
}

/// True if `a` and `b` name the same file, however they are reached: the same device and inode
/// (a hard link or a bind mount of a file is that file), or, for files yet to be written, the
/// same absolute path.
pub fn same_file(a: &Path, b: &Path) -> bool {
    helfand_record::same_file(a, b)
        || match (canonical(a), canonical(b)) {
            (Some(a), Some(b)) => a == b,
            _ => false,
        }
}

/// Refuses an output `path` (given as `flag`) that is one of `inputs`, even with `--force`,
/// or that exists without `--force`.
pub fn check_output(path: &Path, flag: &str, inputs: &[PathBuf], force: bool) -> Result<()> {
    if let Some(input) = inputs.iter().find(|i| same_file(path, i)) {
        bail!(
            "{flag} {} is the input {}: refusing to write over an input",
            path.display(),
            input.display()
        );
    }
    if !force && std::fs::symlink_metadata(path).is_ok() {
        bail!(
            "{flag} {} already exists; pass --force to overwrite it",
            path.display()
        );
    }
    Ok(())
}

/// Writes `path` through a temporary name in its folder, renamed into place only when `write`
/// succeeded: a failed write leaves an existing file as it was. Without `force`, a file that
/// appeared at `path` meanwhile is not replaced either. (The library's
/// [`helfand_study::files::write_replacing`], with the path in the error.)
pub fn write_replacing(
    path: &Path,
    force: bool,
    write: impl FnOnce(&mut BufWriter<std::fs::File>) -> Result<()>,
) -> Result<()> {
    helfand_study::files::write_replacing::<anyhow::Error>(path, force, write)
        .with_context(|| format!("cannot write {}", path.display()))
}

/// [`write_replacing`] for a writer that opens the file itself (Rerun's file sink): `write`
/// creates and completes the file at the temporary path it is given.
#[cfg_attr(not(feature = "viz"), allow(dead_code))]
pub fn write_replacing_with(
    path: &Path,
    force: bool,
    write: impl FnOnce(&Path) -> Result<()>,
) -> Result<()> {
    helfand_study::files::write_replacing_with::<anyhow::Error>(path, force, write)
        .with_context(|| format!("cannot write {}", path.display()))
}

/// A recording error for the command line: an existing output names the flag that allows
/// replacing it.
pub fn exists_hint(e: anyhow::Error) -> anyhow::Error {
    match e.downcast_ref::<helfand_record::RecordError>() {
        Some(helfand_record::RecordError::Exists { path }) => anyhow::anyhow!(
            "{} already exists; pass --force to overwrite it",
            path.display()
        ),
        _ => e,
    }
}
