//! Atomic file writes: write a temporary file beside the target, flush it to disk, rename.

use crate::error::{Error, Result};
use std::io::Write;
use std::path::Path;

/// Write `bytes` to `path` atomically (temp file in the same folder, fsync, rename).
pub fn atomic_write(path: &Path, bytes: &[u8]) -> Result<()> {
    atomic_write_with(path, |w| w.write_all(bytes))
}

/// Write to `path` atomically through a buffered writer filled by `fill`.
///
/// The rename replaces whatever `path` names, so it is refused for anything but a regular
/// file: a device (`--out /dev/full` would become a regular file, even for root), a
/// folder, a pipe. A symbolic link is followed: the file it points to is replaced, the
/// link stays.
pub fn atomic_write_with(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let resolved;
    let path = match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => {
            resolved = match std::fs::canonicalize(path) {
                Ok(p) => p,
                // A link to a file not made yet: write that file, where the link points
                // (a relative target is relative to the link's folder).
                Err(_) => {
                    let target = std::fs::read_link(path).map_err(|e| Error::io(path, e))?;
                    path.parent().unwrap_or(Path::new("")).join(target)
                }
            };
            resolved.as_path()
        }
        _ => path,
    };
    if let Ok(m) = std::fs::metadata(path) {
        if !m.is_file() {
            // Bad input (exit code 2), not a failed write.
            return Err(Error::Other(format!(
                "{}: exists and is not a regular file; an output replaces its target, so give a file name",
                path.display()
            )));
        }
    }
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let result = (|| -> std::io::Result<()> {
        let file = std::fs::File::create(&tmp)?;
        let mut w = std::io::BufWriter::new(file);
        fill(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        Ok(())
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, e));
    }
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))?;
    // The rename lives in the folder: flush it too, so that a power loss cannot undo it
    // (the old file would survive, so nothing is corrupted, only repeated). Not every
    // file system lets a folder be opened or synced; the write itself has succeeded.
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A target that is not a regular file is refused and left as it was; a symbolic
    /// link is followed, so its file gets the bytes and the link stays a link, also when
    /// the file does not exist yet.
    #[test]
    fn refuses_non_files_and_follows_links() {
        let dir = std::env::temp_dir().join(format!("fdem-atomic-nf-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("sub")).unwrap();
        let e = atomic_write(&dir.join("sub"), b"x")
            .unwrap_err()
            .to_string();
        assert!(e.contains("sub") && e.contains("not a regular file"), "{e}");
        assert!(dir.join("sub").is_dir());
        #[cfg(unix)]
        {
            let e = atomic_write(Path::new("/dev/null"), b"x")
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("/dev/null") && e.contains("not a regular file"),
                "{e}"
            );
            std::fs::write(dir.join("real.txt"), b"old").unwrap();
            std::os::unix::fs::symlink(dir.join("real.txt"), dir.join("link.txt")).unwrap();
            atomic_write(&dir.join("link.txt"), b"new").unwrap();
            assert!(std::fs::symlink_metadata(dir.join("link.txt"))
                .unwrap()
                .file_type()
                .is_symlink());
            assert_eq!(std::fs::read(dir.join("real.txt")).unwrap(), b"new");
            // A relative link to a file that does not exist yet: the file is made.
            std::os::unix::fs::symlink("later.txt", dir.join("dangling.txt")).unwrap();
            atomic_write(&dir.join("dangling.txt"), b"made").unwrap();
            assert_eq!(std::fs::read(dir.join("later.txt")).unwrap(), b"made");
            assert!(std::fs::symlink_metadata(dir.join("dangling.txt"))
                .unwrap()
                .file_type()
                .is_symlink());
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn writes_and_replaces() {
        let dir = std::env::temp_dir().join(format!("fdem-atomic-{}", std::process::id()));
        let p = dir.join("a.txt");
        atomic_write(&p, b"one").unwrap();
        atomic_write(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        let leftovers: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
            .collect();
        assert!(leftovers.is_empty());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
