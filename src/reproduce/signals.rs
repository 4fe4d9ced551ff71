//! SIGINT and SIGTERM during a local study: the executor's loop sees them, passes the same
//! signal on to its running `qgail train` children (which end at once, their last
//! checkpoint intact) and stops, so that no child is orphaned and the same command resumes
//! the study. Linux only; elsewhere a signal ends the process as before.

use std::sync::atomic::{AtomicI32, Ordering};

/// The last signal received (0: none).
static RECEIVED: AtomicI32 = AtomicI32::new(0);

#[cfg(target_os = "linux")]
extern "C" fn on_signal(sig: libc::c_int) {
    // Only an atomic store: async-signal-safe.
    RECEIVED.store(sig, Ordering::SeqCst);
}

/// Catch SIGINT and SIGTERM from now on (see the module docs).
pub fn install() {
    #[cfg(target_os = "linux")]
    // SAFETY: the handler only stores into an atomic; the sigaction struct is zeroed and
    // then filled as sigaction(2) documents.
    unsafe {
        let mut action: libc::sigaction = std::mem::zeroed();
        action.sa_sigaction = on_signal as *const () as libc::sighandler_t;
        action.sa_flags = libc::SA_RESTART;
        libc::sigemptyset(&mut action.sa_mask);
        for sig in [libc::SIGINT, libc::SIGTERM] {
            libc::sigaction(sig, &action, std::ptr::null_mut());
        }
    }
}

/// The signal received since [`install`], if any.
pub fn received() -> Option<i32> {
    match RECEIVED.load(Ordering::SeqCst) {
        0 => None,
        sig => Some(sig),
    }
}

/// Send `sig` to the process `pid` (a child of ours).
pub fn forward(pid: u32, sig: i32) {
    #[cfg(target_os = "linux")]
    // SAFETY: kill(2) on a child's pid that has not been reaped yet.
    unsafe {
        libc::kill(pid as libc::pid_t, sig);
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (pid, sig);
}
