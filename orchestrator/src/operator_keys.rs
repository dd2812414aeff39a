//! The stop key: while a real-time run goes in a terminal, `s` or the space bar stops
//! it as the page's button and the signals do ([`crate::stopping`]). On Unix terminals; on
//! Windows there is no stop key (yet): Ctrl-C and the page stop the run there.
//!
//! The terminal is put out of canonical mode and echo (each key arrives at once, and
//! is not printed), with its signals and its output processing left as they are:
//! Ctrl-C is still SIGINT, and the run's lines still begin at the margin. It is given
//! back on every way out: the guard's drop after the run, [`crate::terminal::restore`] before
//! any `process::exit` (a second signal, the grace period) and from the panic hook ([`crate::terminal`]).

#[cfg(unix)]
use cosim::master::{OperatorControl, StopReason};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// The keys that stop the run.
pub const STOP_KEYS: [u8; 3] = [b's', b'S', b' '];

/// Listening for the stop key until dropped (then the terminal is as it was).
pub struct StopKey {
    listening: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

/// Listen for the stop key on standard input, if it is a terminal (None otherwise: a
/// run under a script or a scheduler has no keys to read).
#[cfg(unix)]
pub fn listen() -> Option<StopKey> {
    use nix::sys::termios::{LocalFlags, SetArg, SpecialCharacterIndices, tcgetattr, tcsetattr};
    use std::io::IsTerminal;
    let stdin = std::io::stdin();
    if !stdin.is_terminal() {
        return None;
    }
    let saved = tcgetattr(&stdin).ok()?;
    let mut keys = saved.clone();
    keys.local_flags
        .remove(LocalFlags::ICANON | LocalFlags::ECHO);
    keys.control_chars[SpecialCharacterIndices::VMIN as usize] = 1;
    keys.control_chars[SpecialCharacterIndices::VTIME as usize] = 0;
    crate::terminal::keep(saved);
    tcsetattr(&stdin, SetArg::TCSANOW, &keys).ok()?;
    install_panic_restore();
    let listening = Arc::new(AtomicBool::new(true));
    let flag = listening.clone();
    let thread = std::thread::Builder::new()
        .name("stop key".into())
        .spawn(move || read_keys(&flag))
        .ok();
    cosim::say("press s or the space bar to stop the run (as Ctrl-C does)");
    Some(StopKey { listening, thread })
}

#[cfg(unix)]
fn read_keys(listening: &AtomicBool) {
    use nix::poll::{PollFd, PollFlags, PollTimeout, poll};
    use std::io::Read;
    use std::os::fd::AsFd;
    let stdin = std::io::stdin();
    while listening.load(Ordering::Acquire) {
        let ready = {
            let mut fds = [PollFd::new(stdin.as_fd(), PollFlags::POLLIN)];
            match poll(&mut fds, PollTimeout::from(100u16)) {
                Ok(n) if n > 0 => fds[0].revents().unwrap_or(PollFlags::empty()),
                Ok(_) | Err(nix::errno::Errno::EINTR) => continue,
                Err(_) => return,
            }
        };
        if !ready.contains(PollFlags::POLLIN) {
            // the terminal hung up
            return;
        }
        let mut bytes = [0u8; 16];
        let n = match stdin.lock().read(&mut bytes) {
            Ok(0) | Err(_) => return,
            Ok(n) => n,
        };
        if bytes[..n].iter().any(|b| STOP_KEYS.contains(b)) {
            crate::stopping::request(StopReason::Operator(OperatorControl::Key));
        }
    }
}

#[cfg(not(unix))]
pub fn listen() -> Option<StopKey> {
    None
}

#[cfg(unix)]
fn install_panic_restore() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            crate::terminal::restore();
            previous(info);
        }));
    });
}

impl Drop for StopKey {
    fn drop(&mut self) {
        self.listening.store(false, Ordering::Release);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        crate::terminal::restore();
    }
}
