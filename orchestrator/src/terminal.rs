//! The terminal's modes as they were before the stop key took it
//! ([`crate::operator_keys`]), and giving them back: on every way out of the process,
//! [`crate::stopping`]'s exits among them.

#[cfg(unix)]
static SAVED: std::sync::Mutex<Option<nix::sys::termios::Termios>> = std::sync::Mutex::new(None);

/// Keep the terminal's modes as they were (the first kept stands).
#[cfg(unix)]
pub fn keep(modes: nix::sys::termios::Termios) {
    SAVED
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .get_or_insert(modes);
}

/// Give the terminal back as it was before [`crate::operator_keys::listen`] (nothing if it was not taken).
#[cfg(unix)]
pub fn restore() {
    let saved = SAVED.lock().unwrap_or_else(|e| e.into_inner()).take();
    if let Some(t) = saved {
        let _ =
            nix::sys::termios::tcsetattr(std::io::stdin(), nix::sys::termios::SetArg::TCSANOW, &t);
    }
}

#[cfg(not(unix))]
pub fn restore() {}
