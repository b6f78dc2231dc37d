//! VTK for ParaView: legacy `.vtk` (POLYDATA or UNSTRUCTURED_GRID points,
//! ASCII or big-endian BINARY), XML `.vtu` / `.vtp` (inline ascii or
//! base64, appended raw or base64, zlib-compressed or not), and `.pvd`
//! series of them for trajectories; one file a format (`legacy.rs`,
//! `xml.rs`, `parallel.rs` for `.pvtp`/`.pvtu`, `pvd.rs`; `surface.rs`: walls
//! as triangles), the point arrays they share here.
//!
//! Hand-written: the one Rust VTK crate (`vtkio` 0.6) is unmaintained and
//! pulls old parser stacks and a C compression library. XML is parsed with
//! `roxmltree`, base64 with `base64`, zlib with `flate2`.
//!
//! Multi-component point arrays become attributes `name[1]`…`name[k]`
//! (a 3-component `velocity` becomes `vx vy vz`). jostle writes the
//! timestep and time in the legacy title line and as `TimeValue` /
//! `TimeStep` field data in XML; the box is not kept.

use std::io::Read;
use std::path::{Path, PathBuf};

use base64::Engine;

use crate::Error;
use crate::io::frame::{Attribute, Frame, Values};
use crate::io::text::{io_error, parse_error};

mod legacy;
mod parallel;
mod pvd;
mod surface;
mod xml;

pub use legacy::{read_legacy, read_legacy_bytes, write_legacy};
pub use parallel::{parallel_pieces, write_pvtp, write_pvtu};
pub use pvd::{MAX_PVD, SeriesEntry, pvd_entries, pvd_text, read_pvd};
pub use surface::{SurfaceSeries, read_surface_vtp, write_surface_vtp};
pub use xml::{PieceLoader, read_xml, read_xml_bytes, read_xml_with, write_vtp, write_vtu};

/// Largest single VTK file read into memory (the legacy and XML readers
/// read whole files; trajectories are series of them).
pub const MAX_FILE: u64 = 16 << 30;

pub(super) fn read_all(path: &Path) -> Result<Vec<u8>, Error> {
    let file = std::fs::File::open(path).map_err(|e| io_error(path, e))?;
    let len = file.metadata().map_err(|e| io_error(path, e))?.len();
    if len > MAX_FILE {
        return Err(Error::invalid(format!(
            "{}: {len} bytes is larger than the {MAX_FILE}-byte limit for one VTK file; \
             split the data set into a .pvd series",
            path.display()
        )));
    }
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(MAX_FILE)
        .read_to_end(&mut bytes)
        .map_err(|e| io_error(path, e))?;
    Ok(bytes)
}

/// A point array as read: name, components, values.
pub(super) struct Array {
    name: String,
    components: usize,
    int: bool,
    values: Vec<f64>,
}

/// Turns point arrays into a frame's columns.
pub(super) fn arrays_to_frame(points: Vec<f64>, arrays: Vec<Array>) -> Result<Frame, String> {
    let n = points.len() / 3;
    let mut columns = Vec::new();
    for (d, name) in ["x", "y", "z"].iter().enumerate() {
        columns.push(Attribute {
            name: (*name).into(),
            values: Values::Float((0..n).map(|i| points[3 * i + d]).collect()),
        });
    }
    for a in arrays {
        if a.values.len() != n * a.components {
            return Err(format!(
                "point array {} has {} values, expected {} ({n} points × {} components)",
                a.name,
                a.values.len(),
                n * a.components,
                a.components
            ));
        }
        if matches!(a.name.as_str(), "TimeValue" | "TimeStep") {
            continue;
        }
        let names: Vec<String> = if a.components == 3
            && matches!(a.name.as_str(), "velocity" | "velocities" | "vel" | "v")
        {
            ["vx", "vy", "vz"].map(String::from).to_vec()
        } else if a.components == 1 {
            vec![a.name.clone()]
        } else {
            (1..=a.components)
                .map(|k| format!("{}[{k}]", a.name))
                .collect()
        };
        for (c, name) in names.into_iter().enumerate() {
            let v = (0..n).map(|i| a.values[i * a.components + c]);
            columns.push(Attribute {
                name,
                values: if a.int {
                    Values::Int(v.map(|x| x as i64).collect())
                } else {
                    Values::Float(v.collect())
                },
            });
        }
    }
    Frame::from_columns(columns)
}

/// The point arrays jostle writes: velocity as one 3-component array,
/// every other numeric column as a scalar; text columns are returned as
/// left out.
pub(super) fn frame_to_arrays(frame: &Frame) -> (Vec<Array>, Vec<String>) {
    let mut arrays = Vec::new();
    let mut dropped = Vec::new();
    if let Some(v) = &frame.velocities {
        arrays.push(Array {
            name: "velocity".into(),
            components: 3,
            int: false,
            values: v.iter().flatten().copied().collect(),
        });
    }
    for c in frame.to_columns() {
        if ["x", "y", "z", "vx", "vy", "vz"].contains(&c.name.as_str()) {
            continue;
        }
        let values = match &c.values {
            Values::Text(_) => {
                dropped.push(c.name);
                continue;
            }
            v => (0..v.len()).map(|i| v.number(i).unwrap_or(0.0)).collect(),
        };
        arrays.push(Array {
            name: c
                .name
                .chars()
                .map(|ch| if ch.is_whitespace() { '_' } else { ch })
                .collect(),
            components: 1,
            int: matches!(c.values, Values::Int(_)),
            values,
        });
    }
    (arrays, dropped)
}
