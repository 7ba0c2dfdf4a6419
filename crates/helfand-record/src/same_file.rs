//! Whether two paths name one file: by device and inode where the system has them, so that a
//! hard link, a bind mount, a symlink or a `..` spelling of an input is recognised as the input
//! (a path comparison misses the first two, and `--force` then destroyed the input).

use std::path::{Path, PathBuf};

/// True if `a` and `b` are the same existing file (or the same folder), however they are
/// reached. A path that does not exist is no file's twin: an output that is yet to be created
/// cannot be an input.
pub fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (std::fs::metadata(a), std::fs::metadata(b)) {
            (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        match (a.canonicalize(), b.canonicalize()) {
            (Ok(a), Ok(b)) => a == b,
            _ => false,
        }
    }
}

/// The first of `candidates` that is the same file as `path` ([`same_file`]).
pub fn find_same<'a>(path: &Path, candidates: &'a [PathBuf]) -> Option<&'a PathBuf> {
    candidates.iter().find(|c| same_file(path, c))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("helfand-same-file-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn hard_links_symlinks_and_dotted_paths_are_the_same_file_a_copy_is_not() {
        let dir = scratch("links");
        let a = dir.join("a.mcap");
        std::fs::write(&a, b"one").unwrap();
        let hard = dir.join("hard.mcap");
        std::fs::hard_link(&a, &hard).unwrap();
        let copy = dir.join("copy.mcap");
        std::fs::copy(&a, &copy).unwrap();
        std::fs::create_dir_all(dir.join("sub")).unwrap();
        let dotted = dir.join("sub/../a.mcap");
        assert!(same_file(&a, &hard));
        assert!(same_file(&a, &dotted));
        #[cfg(unix)]
        {
            let soft = dir.join("soft.mcap");
            std::os::unix::fs::symlink(&a, &soft).unwrap();
            assert!(same_file(&soft, &hard));
        }
        assert!(!same_file(&a, &copy));
        assert!(!same_file(&a, &dir.join("absent.mcap")));
        assert_eq!(find_same(&hard, &[copy.clone(), a.clone()]), Some(&a));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
