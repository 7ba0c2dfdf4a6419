//! Writing an output file safely: under a hidden temporary name in its folder
//! ([`helfand_record::partial_path`]), renamed into place only when complete, and never over an
//! existing file unless `force`. The commands' outputs (`analyse --curves`, `structure --png`,
//! figures, REPRODUCTION.md) all go through [`write_replacing`].

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Why an output file was not written.
#[derive(Debug, thiserror::Error)]
pub enum OutputFileError {
    /// The file exists and `force` was not given.
    #[error("output {} already exists (not overwritten)", path.display())]
    Exists {
        /// The file that exists.
        path: PathBuf,
    },
    #[error("cannot create {}: {source}", path.display())]
    /// The temporary file could not be created.
    Create {
        /// The temporary file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    #[error("cannot write {}: {source}", path.display())]
    /// Writing the file failed.
    Write {
        /// The file asked for.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    #[error("cannot rename {} to {}: {source}", from.display(), to.display())]
    /// The finished file could not be renamed into place.
    Rename {
        /// The temporary file.
        from: PathBuf,
        /// The file asked for.
        to: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    #[error("the temporary name {} is taken by an existing file, which is not truncated; move it away", path.display())]
    /// A file already has the temporary name: it is neither truncated nor removed.
    TemporaryTaken {
        /// The temporary name.
        path: PathBuf,
    },
}

/// Writes `path` through a temporary name in its folder, renamed into place only when `write`
/// succeeded: a failed write leaves an existing file as it was. Without `force`, an existing
/// file is not replaced, also one that appeared while writing.
pub fn write_replacing<E: From<OutputFileError>>(
    path: &Path,
    force: bool,
    write: impl FnOnce(&mut BufWriter<std::fs::File>) -> Result<(), E>,
) -> Result<(), E> {
    write_replacing_with(path, force, |partial| {
        // create_new: never truncate a file that has the temporary name
        let file = std::fs::File::options()
            .write(true)
            .create_new(true)
            .open(partial)
            .map_err(|source| OutputFileError::Create {
                path: partial.to_path_buf(),
                source,
            })?;
        let mut out = BufWriter::new(file);
        write(&mut out)?;
        out.flush().map_err(|source| {
            OutputFileError::Write {
                path: path.to_path_buf(),
                source,
            }
            .into()
        })
    })
}

/// [`write_replacing`] for a writer that opens the file itself (Rerun's file sink): `write`
/// creates and completes the file at the temporary path it is given.
pub fn write_replacing_with<E: From<OutputFileError>>(
    path: &Path,
    force: bool,
    write: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    let exists = || !force && std::fs::symlink_metadata(path).is_ok();
    if exists() {
        return Err(OutputFileError::Exists {
            path: path.to_path_buf(),
        }
        .into());
    }
    let partial = helfand_record::partial_path(path);
    // a file under the temporary name is not this write's: neither truncated nor removed
    if std::fs::symlink_metadata(&partial).is_ok() {
        return Err(OutputFileError::TemporaryTaken { path: partial }.into());
    }
    let result = (|| {
        write(&partial)?;
        if exists() {
            return Err(OutputFileError::Exists {
                path: path.to_path_buf(),
            }
            .into());
        }
        std::fs::rename(&partial, path).map_err(|source| {
            OutputFileError::Rename {
                from: partial.clone(),
                to: path.to_path_buf(),
                source,
            }
            .into()
        })
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&partial);
    }
    result
}
