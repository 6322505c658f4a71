//! SIGTERM and SIGINT during a bake: stop after the vertices in flight,
//! keep them in the checkpoint, say so, and exit with the shell's status
//! for the signal (143 for SIGTERM, 130 for SIGINT), so that a preempted
//! Slurm task, an evicted pod or a user's Ctrl-C loses nothing that
//! `--resume` cannot continue from. A second signal ends the process at
//! once (same status), for a user who does not want to wait.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use signal_hook::consts::{SIGINT, SIGTERM};

/// The signals that stop a bake, and the flag they set.
pub struct Stop {
    /// Set by the first SIGTERM or SIGINT; the bake polls it.
    pub flag: Arc<AtomicBool>,
    signal: Arc<AtomicUsize>,
}

impl Stop {
    /// Installs the handlers (for the rest of the process).
    pub fn install() -> anyhow::Result<Stop> {
        let flag = Arc::new(AtomicBool::new(false));
        let signal = Arc::new(AtomicUsize::new(0));
        for sig in [SIGTERM, SIGINT] {
            // Registered first, so that it sees the flag as the first
            // signal left it: only a second signal exits here.
            signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, Arc::clone(&flag))?;
            signal_hook::flag::register_usize(sig, Arc::clone(&signal), sig as usize)?;
            signal_hook::flag::register(sig, Arc::clone(&flag))?;
        }
        Ok(Stop { flag, signal })
    }

    /// The signal received, if one was.
    pub fn signal(&self) -> Option<i32> {
        match self.signal.load(Ordering::Relaxed) {
            0 => None,
            s => i32::try_from(s).ok(),
        }
    }
}

/// The signal's name.
pub fn name(signal: i32) -> &'static str {
    match signal {
        SIGTERM => "SIGTERM",
        SIGINT => "SIGINT",
        _ => "a signal",
    }
}

/// A bake stopped by a signal: `main` prints the message and exits with
/// `128 + signal`.
#[derive(Debug)]
pub struct Interrupted {
    /// The signal.
    pub signal: i32,
    /// What was kept and how to continue.
    pub message: String,
}

impl Interrupted {
    /// The exit status: 143 for SIGTERM, 130 for SIGINT.
    pub fn status(&self) -> u8 {
        u8::try_from(128 + self.signal).unwrap_or(1)
    }
}

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Interrupted {}
