//! Messages to the user on stderr that never fail the command.

/// Write a line to stderr, never failing the command: a closed stderr (`... 2>&1 |
/// true`) must not turn a finished run into a panic.
pub fn say(text: &str) {
    use std::io::Write;
    let mut err = std::io::stderr().lock();
    let _ = err.write_all(text.as_bytes());
    let _ = err.write_all(b"\n");
}
