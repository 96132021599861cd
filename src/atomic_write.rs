//! Writing a file so that a crash never leaves half of it: the bytes go to
//! a temporary file beside it, are synced, and the temporary file is renamed
//! over the target (a rename within a directory is atomic), then the
//! directory is synced so the rename itself survives a power cut.

use std::io::Write as _;
use std::path::Path;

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
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let written = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
        return written;
    }
    // The rename is durable once the directory is; a directory that cannot
    // be opened for syncing (some file systems) still holds the new file.
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}
