//! What a run measures beyond its state: the time series of energies,
//! energy books and contacts (`thermo.rs`), from the census of a state's
//! contacts (`census.rs`, which also walks them one by one), and the
//! contacts themselves with their forces (`contacts.rs`). Works from what any engine reads back (state,
//! history, energy books, wall loads), so every engine gives the same
//! columns.

pub mod census;
pub mod contacts;
pub mod spheres;
pub mod thermo;

pub use census::{Census, census};
pub use contacts::{ContactRecord, contact_list};
pub use thermo::{Thermo, ThermoRow};
