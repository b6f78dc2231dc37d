//! Writing state to disk. Every output is written to a temporary file in
//! the destination's folder and renamed into place, so a reader never sees
//! a half-written file and a failed run leaves nothing behind.

mod csv_state;

pub use csv_state::{StateCsvWriter, read_state_csv};
