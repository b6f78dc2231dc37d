//! The library's error type. Every message says what was wrong and what to
//! do about it; the binary prints it as one line.

use std::path::PathBuf;

/// Errors from the library. The variants are grouped by who can fix them:
/// bad input (the user), no usable GPU (the machine), and failures at run
/// time.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A parameter or scene value is out of range.
    #[error("{0}")]
    InvalidInput(String),

    /// No GPU adapter (or no device) could be had.
    #[error("{0}")]
    NoGpu(String),

    /// The GPU reported an error at run time (out of memory, device lost,
    /// a validation error that input checks should have prevented).
    #[error("GPU error: {0}")]
    Gpu(String),

    /// The GPU failed during a run (device lost, out of memory): wgpu's
    /// message. The last state known good (from the start of the `run`
    /// call) is the engine's to give, when it was asked to keep one
    /// (`Engine::last_good`).
    #[error("GPU error: {message}")]
    GpuFault { message: String },

    /// The simulation produced a non-finite value.
    #[error("{0}")]
    NonFinite(String),

    /// A sphere became non-finite during a run: the step and sphere that
    /// did. The last state known good is the engine's to give, when it was
    /// asked to keep one (`Engine::keep_last_good`, `Engine::last_good`).
    #[error(
        "sphere {sphere} became non-finite at step {step} (position {position}, velocity {velocity}): \
         try a smaller --dt"
    )]
    Diverged {
        step: u64,
        sphere: usize,
        position: glam::Vec4,
        velocity: glam::Vec4,
    },

    /// A sphere touched more bodies than its contact table holds, so some
    /// contact history would have been lost.
    #[error(
        "sphere {sphere} touches {contacts} bodies, over its contact table's {slots} slots: \
         contact history would be lost; raise --contact-slots to {contacts} or more"
    )]
    ContactOverflow {
        sphere: usize,
        contacts: u32,
        slots: u32,
    },

    /// A verification found results outside their tolerance.
    #[error("{0}")]
    Verification(String),

    /// A run stopped on a signal (SIGINT, SIGTERM) after finishing its
    /// current step or GPU batch; the message says what was written.
    #[error("{message}")]
    Interrupted { signal: i32, message: String },

    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

impl Error {
    /// Shorthand for [`Error::InvalidInput`].
    pub fn invalid(msg: impl Into<String>) -> Self {
        Error::InvalidInput(msg.into())
    }

    /// [`Error::ContactOverflow`] for sphere `sphere` (original index).
    pub fn contact_overflow(sphere: usize, contacts: u32, slots: u32) -> Self {
        Error::ContactOverflow {
            sphere,
            contacts,
            slots,
        }
    }

    /// Exit code for the binary: 2 for bad input (as clap uses for bad
    /// arguments), 3 when no usable GPU was found, 128 + the signal for an
    /// interrupted run (130 SIGINT, 143 SIGTERM, as shells report), 1 for
    /// anything else.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::InvalidInput(_) => 2,
            Error::NoGpu(_) => 3,
            Error::Interrupted { signal, .. } => 128 + signal,
            _ => 1,
        }
    }
}
