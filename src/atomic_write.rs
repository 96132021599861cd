//! Writing a file so that a crash never leaves half of it, and so that the
//! write cannot be turned to another file: the bytes go to a new temporary
//! file beside it, are synced, and the temporary file is renamed over the
//! target (a rename within a directory is atomic), then the directory is
//! synced so the rename itself survives a power cut.
//!
//! The temporary file's name is unpredictable (`.{name}.{16 random hex
//! digits}.tmp`) and it is created exclusively (`O_CREAT | O_EXCL`, and
//! `O_NOFOLLOW`): a link planted under any name in the directory is never
//! followed, the open fails instead and another name is drawn. The rename
//! replaces the target's directory entry: a target that is a symbolic link
//! is replaced by the new file, and the file it pointed to is left as it was.

use std::fs::{File, OpenOptions};
use std::io::Write as _;
use std::os::unix::fs::OpenOptionsExt as _;
use std::path::{Path, PathBuf};

/// Names drawn before giving up when every one is taken.
const ATTEMPTS: usize = 16;

/// Replaces `path` with `bytes`, atomically. On error the target is as it
/// was and the temporary file is removed.
///
/// ```
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("a.json");
/// fibregrasp::atomic_write::write_atomically(&path, b"{}").unwrap();
/// fibregrasp::atomic_write::write_atomically(&path, b"[1]").unwrap();
/// assert_eq!(std::fs::read(&path).unwrap(), b"[1]");
/// assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
/// ```
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let (mut f, tmp) = create_temporary(dir, &name)?;
    let written = (|| {
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
        return written;
    }
    // The rename is durable once the directory is; a directory that cannot
    // be opened for syncing (some file systems) still holds the new file.
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// A new file in `dir` under an unpredictable name derived from `name`,
/// created exclusively and never through a link.
fn create_temporary(dir: &Path, name: &str) -> std::io::Result<(File, PathBuf)> {
    let mut last = None;
    for _ in 0..ATTEMPTS {
        let tmp = dir.join(format!(".{name}.{:016x}.tmp", rand::random::<u64>()));
        match OpenOptions::new()
            .write(true)
            .create_new(true)
            .mode(0o644)
            .custom_flags(libc::O_NOFOLLOW | libc::O_CLOEXEC)
            .open(&tmp)
        {
            Ok(f) => return Ok((f, tmp)),
            // Taken (by a file or a link): draw another name.
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => last = Some(e),
            Err(e) => return Err(e),
        }
    }
    Err(last.unwrap_or_else(|| std::io::Error::other("no temporary name")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::symlink;

    #[test]
    fn a_target_that_is_a_link_is_replaced_and_what_it_pointed_to_is_untouched() {
        let dir = tempfile::tempdir().unwrap();
        let outside = tempfile::tempdir().unwrap();
        let secret = outside.path().join("secret");
        std::fs::write(&secret, b"keep").unwrap();
        let path = dir.path().join("a.annotation.json");
        symlink(&secret, &path).unwrap();
        write_atomically(&path, b"new").unwrap();
        assert_eq!(std::fs::read(&secret).unwrap(), b"keep");
        let meta = std::fs::symlink_metadata(&path).unwrap();
        assert!(meta.file_type().is_file(), "{meta:?}");
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
    }

    #[test]
    fn links_planted_under_temporary_names_are_never_followed() {
        let dir = tempfile::tempdir().unwrap();
        let outside = tempfile::tempdir().unwrap();
        let secret = outside.path().join("secret");
        std::fs::write(&secret, b"keep").unwrap();
        let name = "a.annotation.json";
        // Every name the old scheme would have used, and a dangling link too.
        symlink(
            &secret,
            dir.path()
                .join(format!(".{name}.{}.tmp", std::process::id())),
        )
        .unwrap();
        symlink(
            outside.path().join("none"),
            dir.path().join(format!(".{name}.tmp")),
        )
        .unwrap();
        let path = dir.path().join(name);
        for k in 0..20 {
            write_atomically(&path, format!("{k}").as_bytes()).unwrap();
        }
        assert_eq!(std::fs::read(&secret).unwrap(), b"keep");
        assert!(!outside.path().join("none").exists());
        assert_eq!(std::fs::read(&path).unwrap(), b"19");
        // Nothing left behind but the links planted.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 3);
    }
}
