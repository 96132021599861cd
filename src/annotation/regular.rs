//! Opening the files a person's directory holds (images, annotations)
//! without ever blocking: a FIFO, a device or a socket under an image's or
//! an annotation's name is refused with what it is, not read.
//!
//! The file is opened with `O_NONBLOCK` (a FIFO without a writer would
//! block an ordinary open for good) and then checked on the opened handle
//! (`fstat`): what is checked is what is read, even if the name was
//! replaced after the directory was listed. Reading a regular file never
//! blocks, so the flag changes nothing once the check has passed.

use std::fs::{File, OpenOptions};
use std::io::Read as _;
use std::os::unix::fs::{FileTypeExt as _, OpenOptionsExt as _};
use std::path::Path;

/// What a directory entry is, when it is not a regular file.
pub fn kind_of(kind: std::fs::FileType) -> &'static str {
    if kind.is_fifo() {
        "a FIFO"
    } else if kind.is_socket() {
        "a socket"
    } else if kind.is_char_device() || kind.is_block_device() {
        "a device"
    } else if kind.is_dir() {
        "a directory"
    } else {
        "not a file"
    }
}

/// Opens `path` for reading without blocking, and only if it is a regular
/// file; otherwise an `InvalidInput` error saying what it is.
///
/// ```
/// let dir = tempfile::tempdir().unwrap();
/// let e = fibregrasp::annotation::open_regular(dir.path()).unwrap_err();
/// assert_eq!(e.to_string(), "not a regular file (a directory)");
/// ```
pub fn open_regular(path: &Path) -> std::io::Result<File> {
    let file = OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY | libc::O_CLOEXEC)
        .open(path)?;
    let kind = file.metadata()?.file_type();
    if !kind.is_file() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("not a regular file ({})", kind_of(kind)),
        ));
    }
    Ok(file)
}

/// Reads the regular file `path` whole, refusing one larger than
/// `max_bytes` before reading it.
pub fn read_regular(path: &Path, max_bytes: u64) -> std::io::Result<Vec<u8>> {
    let file = open_regular(path)?;
    let len = file.metadata()?.len();
    if len > max_bytes {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("{len} bytes, larger than the {max_bytes} bytes accepted"),
        ));
    }
    let mut bytes = Vec::with_capacity(len as usize);
    // The file may grow after the check: never read past the bound.
    file.take(max_bytes + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max_bytes {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("larger than the {max_bytes} bytes accepted"),
        ));
    }
    Ok(bytes)
}
