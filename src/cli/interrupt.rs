//! Ctrl-C and SIGTERM during `run`: the first asks the run to stop after
//! its current step or GPU batch (it then writes the checkpoint and the
//! frame it was asked for and exits 130 or 143); a second of either exits
//! at once, with the files as they were (each written atomically or frame
//! by frame, so still valid).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use jostle::Error;

/// The signal that asked the run to stop, once one has.
pub struct Interrupt {
    which: Arc<AtomicUsize>,
}

impl Interrupt {
    /// Installs the handlers (on Unix; elsewhere nothing ever arrives).
    pub fn install() -> Result<Self, Error> {
        let which = Arc::new(AtomicUsize::new(0));
        #[cfg(unix)]
        {
            use signal_hook::consts::{SIGINT, SIGTERM};
            let seen = Arc::new(AtomicBool::new(false));
            let failed = |e: std::io::Error| Error::invalid(format!("cannot handle signals: {e}"));
            for sig in [SIGINT, SIGTERM] {
                // In this order: a signal that finds `seen` set exits at
                // once (128 + signal); the first one only sets it.
                signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, seen.clone())
                    .map_err(failed)?;
                signal_hook::flag::register(sig, seen.clone()).map_err(failed)?;
                signal_hook::flag::register_usize(sig, which.clone(), sig as usize)
                    .map_err(failed)?;
            }
        }
        #[cfg(not(unix))]
        let _ = AtomicBool::new(false);
        Ok(Interrupt { which })
    }

    /// The signal number, once one arrived.
    pub fn signal(&self) -> Option<i32> {
        match self.which.load(Ordering::SeqCst) {
            0 => None,
            s => Some(s as i32),
        }
    }
}

/// The signal's name.
pub fn signal_name(signal: i32) -> &'static str {
    match signal {
        2 => "SIGINT (Ctrl-C)",
        15 => "SIGTERM",
        _ => "a signal",
    }
}
