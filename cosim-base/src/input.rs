//! Reading a text input (a system description, a sweep file, the paper's tables) that
//! cannot exhaust memory or block: a regular file of bounded size.

use crate::error::{Error, io_error};

/// The most a text input (a system description, a sweep file, the paper's tables) may
/// hold: far above any real one, far below what would exhaust memory.
pub const MAX_TEXT_INPUT_BYTES: u64 = 64 << 20;

/// Check that `path`, a file the command reads, is a regular file (links followed),
/// before anything is read: a folder, a device (`/dev/zero` never ends) or a FIFO (which
/// blocks) is refused by name. Returns its length.
pub fn check_input_file(path: &std::path::Path) -> Result<u64, Error> {
    let metadata = std::fs::metadata(path).map_err(|e| io_error(path, &e))?;
    if metadata.is_dir() {
        return Err(Error::Input(format!(
            "{}: is a folder, not a file",
            path.display()
        )));
    }
    if !metadata.is_file() {
        return Err(Error::Input(format!(
            "{}: is not a regular file (a device, a FIFO or a socket)",
            path.display()
        )));
    }
    Ok(metadata.len())
}

/// Read an input: a regular file of at most [`MAX_TEXT_INPUT_BYTES`]; `label` names it
/// in the size error (an SSD inside an unpacked archive is named by the archive).
pub fn read_input_bytes(path: &std::path::Path, label: &str) -> Result<Vec<u8>, Error> {
    use std::io::Read;
    let length = check_input_file(path)?;
    let refuse_size = || {
        Error::Input(format!(
            "{label}: is larger than {} MiB, more than any description fes-ilc reads",
            MAX_TEXT_INPUT_BYTES >> 20
        ))
    };
    if length > MAX_TEXT_INPUT_BYTES {
        return Err(refuse_size());
    }
    let file = std::fs::File::open(path).map_err(|e| io_error(path, &e))?;
    let mut bytes = Vec::new();
    // the length may grow while it is read
    file.take(MAX_TEXT_INPUT_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| io_error(path, &e))?;
    if bytes.len() as u64 > MAX_TEXT_INPUT_BYTES {
        return Err(refuse_size());
    }
    Ok(bytes)
}

/// Read a text input: a regular file of at most [`MAX_TEXT_INPUT_BYTES`], in UTF-8.
pub fn read_input_text(path: &std::path::Path) -> Result<String, Error> {
    let bytes = read_input_bytes(path, &path.display().to_string())?;
    String::from_utf8(bytes).map_err(|e| {
        Error::Input(format!(
            "{}: is not UTF-8 text (byte {} is invalid)",
            path.display(),
            e.utf8_error().valid_up_to()
        ))
    })
}
