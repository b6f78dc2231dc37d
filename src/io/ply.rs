//! PLY point clouds through the `ply-rs-bw` crate: ASCII, binary little-
//! and big-endian. The `vertex` element's `x y z` are the positions; any
//! other scalar vertex property is a column (`radius`, `vx vy vz`,
//! `red green blue`, …); list properties and other elements (faces) are
//! skipped. jostle keeps the timestep and time in a `comment jostle`
//! header line; PLY has no place for a box or for text columns.

use std::cell::Cell;
use std::path::Path;

use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{
    Addable, ElementDef, Encoding, Ply, Property, PropertyAccess, PropertyAccessResult,
    PropertyDef, PropertyType, ScalarType,
};
use ply_rs_bw::writer::Writer;

use super::frame::{Attribute, Frame, Values};
use super::text::{io_error, parse_error};
use crate::Error;

/// One vertex as read: its scalar values in header order (NaN stands in
/// for a list property, which is dropped).
struct Row(Vec<f64>);

impl PropertyAccess for Row {
    fn new() -> Self {
        Row(Vec::new())
    }

    fn set_property(&mut self, _name: &str, p: Property) -> PropertyAccessResult {
        let v = match p {
            Property::Char(x) => f64::from(x),
            Property::UChar(x) => f64::from(x),
            Property::Short(x) => f64::from(x),
            Property::UShort(x) => f64::from(x),
            Property::Int(x) => f64::from(x),
            Property::UInt(x) => f64::from(x),
            Property::Float(x) => f64::from(x),
            Property::Double(x) => x,
            _ => f64::NAN,
        };
        self.0.push(v);
        PropertyAccessResult::Set
    }
}

/// An element jostle does not read.
struct Skip;

impl PropertyAccess for Skip {
    fn new() -> Self {
        Skip
    }
}

fn is_int(t: &ScalarType) -> bool {
    !matches!(t, ScalarType::Float | ScalarType::Double)
}

/// Reads the vertices of a PLY file as a frame.
pub fn read(path: &Path) -> Result<Frame, Error> {
    let file = std::fs::File::open(path).map_err(|e| io_error(path, e))?;
    read_from(path, std::io::BufReader::with_capacity(1 << 20, file))
}

/// Reads a PLY frame from `input` (`path` names it in errors).
pub fn read_from(path: &Path, input: impl std::io::BufRead) -> Result<Frame, Error> {
    let bad = |e: ply_rs_bw::parser::ParseError| {
        parse_error(
            path,
            None,
            e.line().map(|l| l as u64),
            &format!("not a valid PLY file: {e}"),
        )
    };
    let mut reader = Reader::new(input);
    let parser = Parser::<Row>::new();
    let header = parser.read_header(&mut reader).map_err(bad)?;
    let Some(vertex_def) = header.elements.get("vertex") else {
        return Err(parse_error(
            path,
            None,
            None,
            "the PLY file has no `vertex` element",
        ));
    };
    let mut rows = Vec::new();
    for (name, def) in &header.elements {
        if name == "vertex" {
            rows = parser
                .read_payload_for_element(&mut reader, def, &header)
                .map_err(bad)?;
            break;
        }
        Parser::<Skip>::new()
            .read_payload_for_element(&mut reader, def, &header)
            .map_err(bad)?;
    }
    let mut columns = Vec::new();
    for (k, (name, def)) in vertex_def.properties.iter().enumerate() {
        let PropertyType::Scalar(t) = &def.data_type else {
            continue;
        };
        let values: Vec<f64> = rows.iter().map(|r| r.0[k]).collect();
        columns.push(Attribute {
            name: column_name(name),
            values: if is_int(t) {
                Values::Int(values.into_iter().map(|v| v as i64).collect())
            } else {
                Values::Float(values)
            },
        });
    }
    let mut f = Frame::from_columns(columns).map_err(|m| parse_error(path, None, None, &m))?;
    for c in &header.comments {
        if let Some(rest) = c.strip_prefix("jostle ") {
            f.read_meta_words(rest);
        }
    }
    f.validate(&path.display().to_string())?;
    Ok(f)
}

/// A PLY property name (letters, digits, `_`, `-`) for a column:
/// `force[2]` becomes `force__2`, other characters `_`.
fn ply_name(column: &str) -> String {
    let base = match column.strip_suffix(']').and_then(|s| s.rsplit_once('[')) {
        Some((b, k)) if k.parse::<u32>().is_ok() => format!("{b}__{k}"),
        _ => column.to_string(),
    };
    base.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The column a PLY property names (undoing [`ply_name`]'s `__k`).
fn column_name(property: &str) -> String {
    match property.rsplit_once("__") {
        Some((b, k)) if !b.is_empty() && k.parse::<u32>().is_ok() => format!("{b}[{k}]"),
        _ => property.to_string(),
    }
}

/// One vertex to write: its values in property order. The writer asks for
/// the properties in header order, one call each, so a cursor finds them.
struct OutRow {
    values: Vec<f64>,
    next: Cell<usize>,
}

impl OutRow {
    fn take(&self) -> Option<f64> {
        let k = self.next.get();
        self.next.set(k + 1);
        self.values.get(k).copied()
    }
}

impl PropertyAccess for OutRow {
    fn new() -> Self {
        OutRow {
            values: Vec::new(),
            next: Cell::new(0),
        }
    }
    fn get_uchar(&self, _: &str) -> Option<u8> {
        self.take().map(|v| v as u8)
    }
    fn get_int(&self, _: &str) -> Option<i32> {
        self.take().map(|v| v as i32)
    }
    fn get_float(&self, _: &str) -> Option<f32> {
        self.take().map(|v| v as f32)
    }
    fn get_double(&self, _: &str) -> Option<f64> {
        self.take()
    }
}

/// Writes `frame` as PLY into `out`; returns the names of text columns
/// left out (PLY holds numbers only). Float columns are `float` when every
/// value is exactly an `f32`, else `double`; integer columns `int` (or
/// `uchar` for colours in 0–255, `double` beyond the `int` range).
pub fn write(
    frame: &Frame,
    ascii: bool,
    out: &mut impl std::io::Write,
) -> Result<Vec<String>, std::io::Error> {
    let mut ply = Ply::<OutRow>::new();
    ply.header.encoding = if ascii {
        Encoding::Ascii
    } else {
        Encoding::BinaryLittleEndian
    };
    let meta = frame.meta_words();
    if !meta.is_empty() {
        ply.header.comments.push(format!("jostle {meta}"));
    }
    let mut vertex = ElementDef::new("vertex".to_string());
    vertex.count = frame.len();
    let mut kept = Vec::new();
    let mut dropped = Vec::new();
    for c in frame.to_columns() {
        let t = match &c.values {
            Values::Text(_) => {
                dropped.push(c.name);
                continue;
            }
            Values::Float(v) => {
                if v.iter().all(|x| f64::from(*x as f32) == *x) {
                    ScalarType::Float
                } else {
                    ScalarType::Double
                }
            }
            Values::Int(v) => {
                let colour = ["red", "green", "blue", "alpha"].contains(&c.name.as_str());
                if colour && v.iter().all(|x| (0..=255).contains(x)) {
                    ScalarType::UChar
                } else if v.iter().all(|x| i32::try_from(*x).is_ok()) {
                    ScalarType::Int
                } else {
                    ScalarType::Double
                }
            }
        };
        let name = ply_name(&c.name);
        vertex
            .properties
            .add(PropertyDef::new(name, PropertyType::Scalar(t)));
        kept.push(c.values);
    }
    let rows = (0..frame.len())
        .map(|i| OutRow {
            values: kept.iter().map(|v| v.number(i).unwrap_or(0.0)).collect(),
            next: Cell::new(0),
        })
        .collect();
    ply.header.elements.add(vertex);
    ply.payload.insert("vertex".to_string(), rows);
    Writer::new().write_ply_unchecked(out, &ply)?;
    Ok(dropped)
}
