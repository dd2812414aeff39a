//! Whether another process still runs: how a folder left by a killed process (an
//! unpacked FMU's, a results folder's staging) is told from a live one's.

/// Whether process `pid` runs; None where this platform cannot tell (not Unix).
#[allow(unsafe_code)]
pub fn alive(pid: u32) -> Option<bool> {
    #[cfg(unix)]
    {
        // 0 names no process (kill would address this process's group)
        let Some(pid) = libc::pid_t::try_from(pid).ok().filter(|p| *p > 0) else {
            return Some(false);
        };
        // SAFETY: signal 0 checks for the process and sends nothing
        if unsafe { libc::kill(pid, 0) } == 0 {
            return Some(true);
        }
        // EPERM: it runs, as another user
        Some(std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM))
    }
    #[cfg(not(unix))]
    {
        let _ = pid;
        None
    }
}
