//! VTK for ParaView: legacy `.vtk` (POLYDATA or UNSTRUCTURED_GRID points,
//! ASCII or big-endian BINARY), XML `.vtu` / `.vtp` (inline ascii or
//! base64, appended raw or base64, zlib-compressed or not), and `.pvd`
//! series of them for trajectories.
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

use super::frame::{Attribute, Frame, Values};
use super::text::{io_error, parse_error};
use crate::Error;

/// Largest single VTK file read into memory (the legacy and XML readers
/// read whole files; trajectories are series of them).
pub const MAX_FILE: u64 = 16 << 30;

fn read_all(path: &Path) -> Result<Vec<u8>, Error> {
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
struct Array {
    name: String,
    components: usize,
    int: bool,
    values: Vec<f64>,
}

/// Turns point arrays into a frame's columns.
fn arrays_to_frame(points: Vec<f64>, arrays: Vec<Array>) -> Result<Frame, String> {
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
fn frame_to_arrays(frame: &Frame) -> (Vec<Array>, Vec<String>) {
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

// ---------------------------------------------------------------------------
// Legacy .vtk

/// Bytes per value of a legacy type name, and whether it is an integer.
fn legacy_type(t: &str) -> Option<(usize, bool)> {
    Some(match t {
        "unsigned_char" | "char" => (1, true),
        "unsigned_short" | "short" => (2, true),
        "unsigned_int" | "int" => (4, true),
        "unsigned_long" | "long" | "vtktypeint64" | "vtktypeuint64" | "vtkIdType" => (8, true),
        "float" => (4, false),
        "double" => (8, false),
        _ => return None,
    })
}

struct Legacy<'a> {
    path: &'a Path,
    bytes: &'a [u8],
    pos: usize,
    binary: bool,
}

impl Legacy<'_> {
    fn line_no(&self) -> u64 {
        1 + memchr::memchr_iter(b'\n', &self.bytes[..self.pos.min(self.bytes.len())]).count() as u64
    }

    fn err(&self, msg: &str) -> Error {
        parse_error(self.path, None, Some(self.line_no()), msg)
    }

    /// The next white-space separated token, `None` at the end.
    fn token(&mut self) -> Option<&str> {
        let b = self.bytes;
        while self.pos < b.len() && b[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        let start = self.pos;
        while self.pos < b.len() && !b[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        (start < self.pos)
            .then(|| std::str::from_utf8(&b[start..self.pos]).ok())
            .flatten()
    }

    fn need(&mut self, what: &str) -> Result<String, Error> {
        match self.token() {
            Some(t) => Ok(t.to_string()),
            None => Err(self.err(&format!("the file ends where {what} was expected"))),
        }
    }

    fn count(&mut self, what: &str) -> Result<usize, Error> {
        let t = self.need(what)?;
        t.parse()
            .map_err(|_| self.err(&format!("{what} is {t:?}, not a count")))
    }

    /// The rest of the current line (for titles and comments).
    fn rest_of_line(&mut self) -> String {
        let b = self.bytes;
        let start = self.pos;
        while self.pos < b.len() && b[self.pos] != b'\n' {
            self.pos += 1;
        }
        let s = String::from_utf8_lossy(&b[start..self.pos])
            .trim()
            .to_string();
        if self.pos < b.len() {
            self.pos += 1;
        }
        s
    }

    /// `n` values of type `t`: ASCII tokens, or big-endian binary starting
    /// after the current line's newline. The count is checked against the
    /// bytes left before anything is allocated.
    fn values(&mut self, n: usize, t: &str) -> Result<Vec<f64>, Error> {
        let (size, _) = legacy_type(t).ok_or_else(|| {
            self.err(&format!(
                "data type {t:?} is not one jostle reads (int, float, double, …)"
            ))
        })?;
        let left = self.bytes.len() - self.pos.min(self.bytes.len());
        let need = if self.binary {
            n.saturating_mul(size)
        } else {
            n.saturating_mul(2)
        };
        if need > left + 1 {
            return Err(self.err(&format!(
                "{n} values of type {t} need {need} bytes but only {left} remain: the file is \
                 truncated or the count is wrong"
            )));
        }
        if !self.binary {
            let mut out = Vec::with_capacity(n);
            for _ in 0..n {
                let tok = self.need("a value")?;
                out.push(
                    tok.parse::<f64>()
                        .map_err(|_| self.err(&format!("{tok:?} is not a number")))?,
                );
            }
            return Ok(out);
        }
        // Binary data starts after the keyword line's newline.
        while self.pos < self.bytes.len() && self.bytes[self.pos] != b'\n' {
            self.pos += 1;
        }
        self.pos += 1;
        let end = self.pos + n * size;
        if end > self.bytes.len() {
            return Err(self.err("the binary data runs past the end of the file (truncated?)"));
        }
        let raw = &self.bytes[self.pos..end];
        self.pos = end;
        let mut out = Vec::with_capacity(n);
        for c in raw.chunks_exact(size) {
            let mut a = [0u8; 8];
            a[..size].copy_from_slice(c);
            let be = |k: usize| -> [u8; 8] {
                let mut b = [0u8; 8];
                b[8 - k..].copy_from_slice(&a[..k]);
                b
            };
            out.push(match t {
                "unsigned_char" => f64::from(c[0]),
                "char" => f64::from(c[0] as i8),
                "unsigned_short" => f64::from(u16::from_be_bytes([c[0], c[1]])),
                "short" => f64::from(i16::from_be_bytes([c[0], c[1]])),
                "unsigned_int" => f64::from(u32::from_be_bytes(c.try_into().expect("4"))),
                "int" => f64::from(i32::from_be_bytes(c.try_into().expect("4"))),
                "float" => f64::from(f32::from_be_bytes(c.try_into().expect("4"))),
                "double" => f64::from_be_bytes(c.try_into().expect("8")),
                "unsigned_long" | "vtktypeuint64" => u64::from_be_bytes(be(8)) as f64,
                _ => i64::from_be_bytes(be(8)) as f64,
            });
        }
        Ok(out)
    }

    /// Skips a `METADATA` block (its keyword already read): up to the
    /// blank line that ends it.
    fn skip_metadata(&mut self) {
        self.rest_of_line();
        while self.pos < self.bytes.len() && !self.rest_of_line().is_empty() {}
    }

    /// Skips a `METADATA` block if one comes next (VTK 5.1 writes one after
    /// some arrays).
    fn skip_metadata_if_any(&mut self) {
        let save = self.pos;
        if self.token() == Some("METADATA") {
            self.skip_metadata();
        } else {
            self.pos = save;
        }
    }

    /// Skips a cell section: `n size` then `size` integers (legacy ≤ 4.2)
    /// or `OFFSETS`/`CONNECTIVITY` arrays (5.1).
    fn skip_cells(&mut self) -> Result<(), Error> {
        let n = self.count("the cell count")?;
        let size = self.count("the cell list size")?;
        let save = self.pos;
        if self.token() == Some("OFFSETS") {
            let t = self.need("the OFFSETS type")?;
            self.values(n, &t)?;
            let c = self.need("CONNECTIVITY")?;
            if c != "CONNECTIVITY" {
                return Err(self.err(&format!("expected CONNECTIVITY, found {c:?}")));
            }
            let t = self.need("the CONNECTIVITY type")?;
            self.values(size, &t)?;
        } else {
            self.pos = save;
            self.values(size, "int")?;
        }
        Ok(())
    }
}

/// Reads a legacy `.vtk` file's points and point data.
pub fn read_legacy(path: &Path) -> Result<Frame, Error> {
    let bytes = read_all(path)?;
    read_legacy_bytes(path, &bytes)
}

/// [`read_legacy`] on bytes in memory.
pub fn read_legacy_bytes(path: &Path, bytes: &[u8]) -> Result<Frame, Error> {
    let mut r = Legacy {
        path,
        bytes,
        pos: 0,
        binary: false,
    };
    let magic = r.rest_of_line();
    if !magic.starts_with("# vtk DataFile") {
        return Err(parse_error(
            path,
            None,
            Some(1),
            &format!(
                "expected `# vtk DataFile Version …`, found {:?}",
                truncate(&magic)
            ),
        ));
    }
    let title = r.rest_of_line();
    let mode = r.rest_of_line();
    r.binary = match mode.as_str() {
        "ASCII" => false,
        "BINARY" => true,
        m => {
            return Err(parse_error(
                path,
                None,
                Some(3),
                &format!("expected ASCII or BINARY, found {:?}", truncate(m)),
            ));
        }
    };
    let mut points: Option<Vec<f64>> = None;
    let mut arrays = Vec::new();
    let mut in_cell_data = false;
    let mut cell_count = 0;
    let mut point_count = 0;
    while let Some(kw) = r.token().map(str::to_string) {
        match kw.as_str() {
            "DATASET" => {
                let t = r.need("the dataset type")?;
                if !["POLYDATA", "UNSTRUCTURED_GRID"].contains(&t.as_str()) {
                    return Err(r.err(&format!(
                        "DATASET {t}: jostle reads POLYDATA and UNSTRUCTURED_GRID point sets"
                    )));
                }
            }
            "POINTS" => {
                let n = r.count("the point count")?;
                let t = r.need("the point type")?;
                points = Some(r.values(n.saturating_mul(3), &t)?);
            }
            "VERTICES" | "LINES" | "POLYGONS" | "TRIANGLE_STRIPS" | "CELLS" => r.skip_cells()?,
            "CELL_TYPES" => {
                let n = r.count("the cell count")?;
                r.values(n, "int")?;
            }
            "METADATA" => r.skip_metadata(),
            "POINT_DATA" => {
                point_count = r.count("the point-data count")?;
                in_cell_data = false;
            }
            "CELL_DATA" => {
                cell_count = r.count("the cell-data count")?;
                in_cell_data = true;
            }
            "SCALARS"
            | "VECTORS"
            | "NORMALS"
            | "TENSORS"
            | "FIELD"
            | "LOOKUP_TABLE"
            | "COLOR_SCALARS"
            | "TEXTURE_COORDINATES" => {
                let n = if in_cell_data {
                    cell_count
                } else {
                    point_count
                };
                let mut read = legacy_attribute(&mut r, &kw, n)?;
                if !in_cell_data {
                    arrays.append(&mut read);
                }
            }
            k => {
                return Err(r.err(&format!(
                    "unexpected keyword {:?} in a legacy VTK file",
                    truncate(k)
                )));
            }
        }
    }
    let points = points.ok_or_else(|| parse_error(path, None, None, "no POINTS section"))?;
    let mut f = arrays_to_frame(points, arrays).map_err(|m| parse_error(path, None, None, &m))?;
    f.read_meta_words(&title);
    f.validate(&path.display().to_string())?;
    Ok(f)
}

fn truncate(s: &str) -> String {
    s.chars().take(60).collect()
}

/// One attribute section of `n` tuples.
fn legacy_attribute(r: &mut Legacy<'_>, kw: &str, n: usize) -> Result<Vec<Array>, Error> {
    let one = |name: String, components: usize, t: &str, values: Vec<f64>| Array {
        name,
        components,
        int: legacy_type(t).is_some_and(|(_, int)| int),
        values,
    };
    Ok(match kw {
        "SCALARS" => {
            let name = r.need("the array name")?;
            let t = r.need("the data type")?;
            // The component count is optional; LOOKUP_TABLE follows.
            let save = r.pos;
            let mut comps = 1;
            match r.token() {
                Some("LOOKUP_TABLE") => {
                    r.need("the lookup table name")?;
                }
                Some(c) => {
                    comps = c
                        .parse()
                        .ok()
                        .filter(|c| (1..=4).contains(c))
                        .ok_or_else(|| r.err("SCALARS component count must be 1…4"))?;
                    let save2 = r.pos;
                    if r.token() == Some("LOOKUP_TABLE") {
                        r.need("the lookup table name")?;
                    } else {
                        r.pos = save2;
                    }
                }
                None => r.pos = save,
            }
            let v = r.values(n.saturating_mul(comps), &t)?;
            vec![one(name, comps, &t, v)]
        }
        "VECTORS" | "NORMALS" => {
            let name = r.need("the array name")?;
            let t = r.need("the data type")?;
            let v = r.values(n.saturating_mul(3), &t)?;
            vec![one(name, 3, &t, v)]
        }
        "TENSORS" => {
            let name = r.need("the array name")?;
            let t = r.need("the data type")?;
            let v = r.values(n.saturating_mul(9), &t)?;
            vec![one(name, 9, &t, v)]
        }
        "TEXTURE_COORDINATES" => {
            let name = r.need("the array name")?;
            let dim = r.count("the dimension")?.clamp(1, 3);
            let t = r.need("the data type")?;
            let v = r.values(n.saturating_mul(dim), &t)?;
            vec![one(name, dim, &t, v)]
        }
        "COLOR_SCALARS" => {
            let name = r.need("the array name")?;
            let comps = r.count("the component count")?.clamp(1, 4);
            let t = if r.binary { "unsigned_char" } else { "float" };
            let v = r.values(n.saturating_mul(comps), t)?;
            vec![one(name, comps, "float", v)]
        }
        "LOOKUP_TABLE" => {
            r.need("the table name")?;
            let size = r.count("the table size")?;
            let t = if r.binary { "unsigned_char" } else { "float" };
            r.values(size.saturating_mul(4), t)?;
            vec![]
        }
        _ => {
            // FIELD name count, then `name components tuples type` arrays.
            r.need("the field name")?;
            let k = r.count("the array count")?;
            let mut out = Vec::new();
            for _ in 0..k {
                r.skip_metadata_if_any();
                let name = r.need("an array name")?;
                let comps = r.count("the component count")?;
                let tuples = r.count("the tuple count")?;
                let t = r.need("the data type")?;
                if comps == 0 || comps > 64 {
                    return Err(r.err(&format!("field array {name} has {comps} components")));
                }
                let v = r.values(comps.saturating_mul(tuples), &t)?;
                if tuples == n {
                    out.push(one(name, comps, &t, v));
                }
            }
            out
        }
    })
}

/// Writes `frame` as a legacy `.vtk` UNSTRUCTURED_GRID of vertex cells
/// (one per point) into `out`; returns the text columns left out.
/// UNSTRUCTURED_GRID rather than POLYDATA because meshio reads only the
/// former, and VTK and ParaView read both.
pub fn write_legacy(
    frame: &Frame,
    ascii: bool,
    out: &mut impl std::io::Write,
) -> Result<Vec<String>, std::io::Error> {
    let n = frame.len();
    let title = format!("jostle {}", frame.meta_words());
    let mode = if ascii { "ASCII" } else { "BINARY" };
    write!(
        out,
        "# vtk DataFile Version 3.0\n{title}\n{mode}\nDATASET UNSTRUCTURED_GRID\nPOINTS {n} double\n"
    )?;
    let doubles = |out: &mut dyn std::io::Write, v: &mut dyn Iterator<Item = f64>| {
        if ascii {
            let mut s = String::new();
            for (k, x) in v.enumerate() {
                s.push_str(&super::frame::fmt_f64(x));
                s.push(if k % 9 == 8 { '\n' } else { ' ' });
            }
            s.push('\n');
            out.write_all(s.as_bytes())
        } else {
            let b: Vec<u8> = v.flat_map(f64::to_be_bytes).collect();
            out.write_all(&b)?;
            out.write_all(b"\n")
        }
    };
    doubles(out, &mut frame.positions.iter().flatten().copied())?;
    writeln!(out, "CELLS {n} {}", 2 * n)?;
    if ascii {
        let mut s = String::new();
        for i in 0..n {
            s.push_str(&format!("1 {i}\n"));
        }
        out.write_all(s.as_bytes())?;
    } else {
        let b: Vec<u8> = (0..n as i32)
            .flat_map(|i| [1i32.to_be_bytes(), i.to_be_bytes()])
            .flatten()
            .collect();
        out.write_all(&b)?;
        out.write_all(b"\n")?;
    }
    // VTK_VERTEX = 1 for every cell.
    writeln!(out, "CELL_TYPES {n}")?;
    if ascii {
        out.write_all("1\n".repeat(n).as_bytes())?;
    } else {
        out.write_all(&1i32.to_be_bytes().repeat(n))?;
        out.write_all(b"\n")?;
    }
    let (arrays, dropped) = frame_to_arrays(frame);
    if !arrays.is_empty() {
        write!(out, "POINT_DATA {n}\nFIELD FieldData {}\n", arrays.len())?;
        for a in &arrays {
            let fits = a.int && a.values.iter().all(|v| i32::try_from(*v as i64).is_ok());
            let t = if fits { "int" } else { "double" };
            writeln!(out, "{} {} {n} {t}", a.name, a.components)?;
            if fits && !ascii {
                let b: Vec<u8> = a
                    .values
                    .iter()
                    .flat_map(|v| (*v as i32).to_be_bytes())
                    .collect();
                out.write_all(&b)?;
                out.write_all(b"\n")?;
            } else {
                doubles(out, &mut a.values.iter().copied())?;
            }
        }
    }
    Ok(dropped)
}

// ---------------------------------------------------------------------------
// XML .vtu / .vtp

fn xml_type(t: &str) -> Option<(usize, bool)> {
    Some(match t {
        "Int8" | "UInt8" => (1, true),
        "Int16" | "UInt16" => (2, true),
        "Int32" | "UInt32" => (4, true),
        "Int64" | "UInt64" => (8, true),
        "Float32" => (4, false),
        "Float64" => (8, false),
        _ => return None,
    })
}

fn decode_le(t: &str, raw: &[u8]) -> Vec<f64> {
    let (size, _) = xml_type(t).expect("checked");
    raw.chunks_exact(size)
        .map(|c| match t {
            "Int8" => f64::from(c[0] as i8),
            "UInt8" => f64::from(c[0]),
            "Int16" => f64::from(i16::from_le_bytes([c[0], c[1]])),
            "UInt16" => f64::from(u16::from_le_bytes([c[0], c[1]])),
            "Int32" => f64::from(i32::from_le_bytes(c.try_into().expect("4"))),
            "UInt32" => f64::from(u32::from_le_bytes(c.try_into().expect("4"))),
            "Int64" => i64::from_le_bytes(c.try_into().expect("8")) as f64,
            "UInt64" => u64::from_le_bytes(c.try_into().expect("8")) as f64,
            "Float32" => f64::from(f32::from_le_bytes(c.try_into().expect("4"))),
            _ => f64::from_le_bytes(c.try_into().expect("8")),
        })
        .collect()
}

/// How a file's binary blocks are framed.
struct Framing {
    header_size: usize,
    zlib: bool,
}

impl Framing {
    fn read_header(&self, b: &[u8]) -> Option<u64> {
        match self.header_size {
            4 => Some(u64::from(u32::from_le_bytes(b.get(..4)?.try_into().ok()?))),
            _ => Some(u64::from_le_bytes(b.get(..8)?.try_into().ok()?)),
        }
    }

    /// The data of one block in raw (already base64-decoded) bytes:
    /// `[size][data]` uncompressed; `[blocks][block][last][csize…][zlib…]`
    /// compressed. Sizes beyond `max` are refused.
    fn block(&self, b: &[u8], max: usize) -> Result<Vec<u8>, String> {
        let h = self.header_size;
        let short = || "binary data block ends early (truncated file?)".to_string();
        if !self.zlib {
            let size = self.read_header(b).ok_or_else(short)? as usize;
            if size > max {
                return Err(format!(
                    "a data block claims {size} bytes, more than the {max} expected"
                ));
            }
            return Ok(b.get(h..h + size).ok_or_else(short)?.to_vec());
        }
        let blocks = self.read_header(b).ok_or_else(short)? as usize;
        if blocks > max + 1 || blocks > 1 << 24 {
            return Err(format!("a compressed array claims {blocks} blocks"));
        }
        let sizes: Vec<usize> = (0..blocks + 3)
            .map(|k| {
                self.read_header(b.get(k * h..).unwrap_or(&[]))
                    .map(|v| v as usize)
            })
            .collect::<Option<_>>()
            .ok_or_else(short)?;
        let mut out = Vec::new();
        let mut at = (blocks + 3) * h;
        for k in 0..blocks {
            let c = sizes[3 + k];
            let chunk = b.get(at..at + c).ok_or_else(short)?;
            at += c;
            let mut d =
                flate2::read::ZlibDecoder::new(chunk).take((max - out.len().min(max)) as u64 + 1);
            d.read_to_end(&mut out)
                .map_err(|e| format!("zlib data does not decompress: {e}"))?;
            if out.len() > max {
                return Err(format!(
                    "compressed data expands past the {max} bytes expected"
                ));
            }
        }
        Ok(out)
    }
}

/// Decodes base64 that may be several encodings back to back (VTK encodes
/// a block's header and its data separately, so padding can stand in the
/// middle): each run ending in padding is decoded on its own.
fn b64(s: &str) -> Result<Vec<u8>, String> {
    let clean: Vec<u8> = s.bytes().filter(|c| !c.is_ascii_whitespace()).collect();
    let mut out = Vec::with_capacity(clean.len() / 4 * 3);
    let mut start = 0;
    let mut i = 0;
    while i < clean.len() {
        let end = (i + 4).min(clean.len());
        if clean[i..end].contains(&b'=') || end == clean.len() {
            base64::engine::general_purpose::STANDARD
                .decode_vec(&clean[start..end], &mut out)
                .map_err(|e| format!("base64 data does not decode: {e}"))?;
            start = end;
        }
        i = end;
    }
    Ok(out)
}

/// Decodes an inline or appended base64 block: header and data, encoded
/// together or apart.
fn inline_block(framing: &Framing, text: &str, max: usize) -> Result<Vec<u8>, String> {
    framing.block(&b64(text)?, max)
}

/// Reads a `.vtu` / `.vtp` file.
pub fn read_xml(path: &Path) -> Result<Frame, Error> {
    let bytes = read_all(path)?;
    read_xml_bytes(path, &bytes)
}

/// [`read_xml`] on bytes in memory (a parallel file's pieces read from
/// the disk, beside `path`).
pub fn read_xml_bytes(path: &Path, bytes: &[u8]) -> Result<Frame, Error> {
    read_xml_with(path, bytes, &mut |p: &Path| read_all(p))
}

/// Loads a parallel file's piece by its path (resolved against the
/// parallel file's folder).
pub type PieceLoader<'a> = dyn FnMut(&Path) -> Result<Vec<u8>, Error> + 'a;

/// [`read_xml_bytes`], a parallel file's pieces got from `load`: the page,
/// which reads files only through the browser, fetches them first (the
/// paths [`parallel_pieces`] gives) and hands them over.
pub fn read_xml_with(
    path: &Path,
    bytes: &[u8],
    load: &mut PieceLoader<'_>,
) -> Result<Frame, Error> {
    let bad = |m: String| parse_error(path, None, None, &m);
    // Raw appended data is not XML: parse what comes before it.
    let (xml_bytes, appended) = match memchr::memmem::find(bytes, b"<AppendedData") {
        Some(at) => (&bytes[..at], Some(&bytes[at..])),
        None => (bytes, None),
    };
    let mut xml = std::str::from_utf8(xml_bytes)
        .map_err(|_| bad("not UTF-8 XML text".into()))?
        .to_string();
    let mut appended_data: Option<(bool, &[u8])> = None;
    if let Some(a) = appended {
        xml.push_str("</VTKFile>");
        let tag_end =
            memchr::memchr(b'>', a).ok_or_else(|| bad("unterminated AppendedData tag".into()))?;
        let tag = String::from_utf8_lossy(&a[..tag_end]);
        let raw = tag.contains("encoding=\"raw\"");
        let body = &a[tag_end + 1..];
        let start = memchr::memchr(b'_', body)
            .ok_or_else(|| bad("AppendedData has no `_` start mark".into()))?;
        appended_data = Some((raw, &body[start + 1..]));
    }
    let doc = roxmltree::Document::parse_with_options(
        &xml,
        roxmltree::ParsingOptions {
            allow_dtd: false,
            nodes_limit: 1 << 20,
            ..Default::default()
        },
    )
    .map_err(|e| bad(format!("not valid XML: {e}")))?;
    let root = doc.root_element();
    if root.tag_name().name() != "VTKFile" {
        return Err(bad(format!(
            "the root element is <{}>, not <VTKFile>",
            root.tag_name().name()
        )));
    }
    let kind = root.attribute("type").unwrap_or("");
    if ["PUnstructuredGrid", "PPolyData"].contains(&kind) {
        return read_parallel(path, &root, load);
    }
    if !["UnstructuredGrid", "PolyData"].contains(&kind) {
        return Err(bad(format!(
            "VTKFile type {kind:?}: jostle reads UnstructuredGrid (.vtu), PolyData (.vtp) and \
             their parallel forms (.pvtu, .pvtp)"
        )));
    }
    if root.attribute("byte_order") == Some("BigEndian") {
        return Err(bad(
            "big-endian XML VTK files are not supported; re-save little-endian".into(),
        ));
    }
    let framing = Framing {
        header_size: if root.attribute("header_type") == Some("UInt64") {
            8
        } else {
            4
        },
        zlib: match root.attribute("compressor") {
            None => false,
            Some("vtkZLibDataCompressor") => true,
            Some(c) => return Err(bad(format!("compressor {c} is not supported (zlib is)"))),
        },
    };
    let piece = root
        .descendants()
        .find(|n| n.has_tag_name("Piece"))
        .ok_or_else(|| bad("no <Piece>".into()))?;
    let n: usize = piece
        .attribute("NumberOfPoints")
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| bad("<Piece> has no NumberOfPoints".into()))?;
    if n.saturating_mul(3) > bytes.len() {
        return Err(bad(format!(
            "NumberOfPoints={n} is more than a {}-byte file can hold",
            bytes.len()
        )));
    }
    let read_array = |node: roxmltree::Node, tuples: usize| -> Result<Array, String> {
        let name = node.attribute("Name").unwrap_or("").to_string();
        let t = node.attribute("type").unwrap_or("Float32");
        let (size, int) = xml_type(t)
            .ok_or_else(|| format!("array {name} has type {t:?}, which jostle does not read"))?;
        let components: usize = node
            .attribute("NumberOfComponents")
            .map(|c| c.parse().unwrap_or(0))
            .unwrap_or(1);
        if !(1..=64).contains(&components) {
            return Err(format!("array {name} has {components} components"));
        }
        let count = tuples * components;
        let max = count * size;
        let format = node.attribute("format").unwrap_or("ascii");
        let values = match format {
            "ascii" => {
                let text = node.text().unwrap_or("");
                text.split_ascii_whitespace()
                    .map(|v| {
                        v.parse::<f64>()
                            .map_err(|_| format!("array {name}: {v:?} is not a number"))
                    })
                    .collect::<Result<Vec<_>, _>>()?
            }
            "binary" => decode_le(t, &inline_block(&framing, node.text().unwrap_or(""), max)?),
            "appended" => {
                let (raw, data) = appended_data.ok_or("format=\"appended\" but no AppendedData")?;
                let offset: usize = node
                    .attribute("offset")
                    .and_then(|o| o.parse().ok())
                    .ok_or_else(|| format!("array {name} has no offset"))?;
                let at = data
                    .get(offset..)
                    .ok_or("appended offset past the end of the file")?;
                let block = if raw {
                    framing.block(at, max)?
                } else {
                    let text = std::str::from_utf8(at).unwrap_or("");
                    let end = text
                        .find(|c: char| !(c.is_ascii_alphanumeric() || "+/=".contains(c)))
                        .unwrap_or(text.len());
                    inline_block(&framing, &text[..end], max)?
                };
                decode_le(t, &block)
            }
            f => return Err(format!("array {name} has format {f:?}")),
        };
        if values.len() < count {
            return Err(format!(
                "array {name} has {} values, expected {count}",
                values.len()
            ));
        }
        let mut values = values;
        values.truncate(count);
        Ok(Array {
            name,
            components,
            int,
            values,
        })
    };
    let points_node = piece
        .children()
        .find(|c| c.has_tag_name("Points"))
        .and_then(|p| p.children().find(|c| c.has_tag_name("DataArray")))
        .ok_or_else(|| bad("no <Points><DataArray>".into()))?;
    let points = read_array(points_node, n).map_err(&bad)?;
    if points.components != 3 {
        return Err(bad(format!(
            "points have {} components, expected 3",
            points.components
        )));
    }
    let mut arrays = Vec::new();
    if let Some(pd) = piece.children().find(|c| c.has_tag_name("PointData")) {
        for a in pd.children().filter(|c| c.has_tag_name("DataArray")) {
            arrays.push(read_array(a, n).map_err(&bad)?);
        }
    }
    let mut f = arrays_to_frame(points.values, arrays).map_err(&bad)?;
    if let Some(fd) = root.descendants().find(|c| c.has_tag_name("FieldData")) {
        for a in fd.children().filter(|c| c.has_tag_name("DataArray")) {
            let tuples = a
                .attribute("NumberOfTuples")
                .and_then(|t| t.parse().ok())
                .unwrap_or(1usize)
                .min(16);
            let Ok(arr) = read_array(a, tuples) else {
                continue;
            };
            match (arr.name.as_str(), arr.values.first()) {
                ("TimeValue", Some(v)) => f.time = Some(*v),
                ("TimeStep", Some(v)) => f.timestep = Some(*v as i64),
                _ => {}
            }
        }
    }
    f.validate(&path.display().to_string())?;
    Ok(f)
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Writes `frame` as a `.vtu` UnstructuredGrid of vertex cells into
/// `out`, arrays inline (base64 `binary`, or `ascii`); returns the text
/// columns left out.
pub fn write_vtu(
    frame: &Frame,
    ascii: bool,
    out: &mut impl std::io::Write,
) -> Result<Vec<String>, std::io::Error> {
    write_xml(frame, ascii, XmlKind::UnstructuredGrid, out)
}

/// Writes `frame` as a `.vtp` PolyData with one vertex (`Verts`) per
/// particle, as [`write_vtu`] does otherwise.
pub fn write_vtp(
    frame: &Frame,
    ascii: bool,
    out: &mut impl std::io::Write,
) -> Result<Vec<String>, std::io::Error> {
    write_xml(frame, ascii, XmlKind::PolyData, out)
}

/// The two XML dataset types jostle writes.
#[derive(Clone, Copy, PartialEq, Eq)]
enum XmlKind {
    UnstructuredGrid,
    PolyData,
}

fn write_xml(
    frame: &Frame,
    ascii: bool,
    kind: XmlKind,
    out: &mut impl std::io::Write,
) -> Result<Vec<String>, std::io::Error> {
    let n = frame.len();
    let dataset = match kind {
        XmlKind::UnstructuredGrid => "UnstructuredGrid",
        XmlKind::PolyData => "PolyData",
    };
    let format = if ascii { "ascii" } else { "binary" };
    let block = |values: &mut dyn Iterator<Item = [u8; 8]>, count: usize| -> String {
        let mut raw = Vec::with_capacity(8 + count * 8);
        raw.extend_from_slice(&((count * 8) as u64).to_le_bytes());
        for v in values {
            raw.extend_from_slice(&v);
        }
        base64::engine::general_purpose::STANDARD.encode(raw)
    };
    let floats = |v: &[f64]| -> String {
        if ascii {
            v.iter()
                .map(|x| super::frame::fmt_f64(*x))
                .collect::<Vec<_>>()
                .join(" ")
        } else {
            block(&mut v.iter().map(|x| x.to_le_bytes()), v.len())
        }
    };
    let ints = |v: &mut dyn Iterator<Item = i64>, count: usize| -> String {
        if ascii {
            v.map(|x| x.to_string()).collect::<Vec<_>>().join(" ")
        } else {
            block(&mut v.map(i64::to_le_bytes), count)
        }
    };
    let mut s = String::new();
    s.push_str(&format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"{dataset}\" version=\"1.0\" \
         byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<{dataset}>\n",
    ));
    let mut field = String::new();
    if frame.time.is_some() || frame.timestep.is_some() {
        field.push_str("<FieldData>\n");
        if let Some(t) = frame.time {
            field.push_str(&format!(
                "<DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"{format}\">{}</DataArray>\n",
                floats(&[t])
            ));
        }
        if let Some(t) = frame.timestep {
            field.push_str(&format!(
                "<DataArray type=\"Int64\" Name=\"TimeStep\" NumberOfTuples=\"1\" format=\"{format}\">{}</DataArray>\n",
                ints(&mut std::iter::once(t), 1)
            ));
        }
        field.push_str("</FieldData>\n");
    }
    let counts = match kind {
        XmlKind::UnstructuredGrid => format!("NumberOfCells=\"{n}\""),
        XmlKind::PolyData => format!(
            "NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\""
        ),
    };
    s.push_str(&format!(
        "<Piece NumberOfPoints=\"{n}\" {counts}>\n<PointData>\n"
    ));
    let (arrays, dropped) = frame_to_arrays(frame);
    for a in &arrays {
        let (t, data) = if a.int {
            (
                "Int64",
                ints(&mut a.values.iter().map(|v| *v as i64), a.values.len()),
            )
        } else {
            ("Float64", floats(&a.values))
        };
        s.push_str(&format!(
            "<DataArray type=\"{t}\" Name=\"{}\" NumberOfComponents=\"{}\" format=\"{format}\">{data}</DataArray>\n",
            xml_escape(&a.name),
            a.components
        ));
    }
    let pts: Vec<f64> = frame.positions.iter().flatten().copied().collect();
    s.push_str(&format!(
        "</PointData>\n<Points>\n<DataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\" format=\"{format}\">{}</DataArray>\n</Points>\n",
        floats(&pts)
    ));
    let cells = match kind {
        XmlKind::UnstructuredGrid => "Cells",
        XmlKind::PolyData => "Verts",
    };
    s.push_str(&format!(
        "<{cells}>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"{format}\">{}</DataArray>\n",
        ints(&mut (0..n as i64), n)
    ));
    s.push_str(&format!(
        "<DataArray type=\"Int64\" Name=\"offsets\" format=\"{format}\">{}</DataArray>\n",
        ints(&mut (1..=n as i64), n)
    ));
    if kind == XmlKind::UnstructuredGrid {
        // VTK_VERTEX = 1 for every cell.
        let types = if ascii {
            vec!["1"; n].join(" ")
        } else {
            let mut raw = (n as u64).to_le_bytes().to_vec();
            raw.extend(std::iter::repeat_n(1u8, n));
            base64::engine::general_purpose::STANDARD.encode(raw)
        };
        s.push_str(&format!(
            "<DataArray type=\"UInt8\" Name=\"types\" format=\"{format}\">{types}</DataArray>\n"
        ));
    }
    // The time goes after the piece, still in the dataset element where VTK
    // looks for it: OVITO recognises a `.vtp` of particles only when its
    // first element is the `<Piece>`.
    s.push_str(&format!(
        "</{cells}>\n</Piece>\n{field}</{dataset}>\n</VTKFile>\n"
    ));
    out.write_all(s.as_bytes())?;
    Ok(dropped)
}

// ---------------------------------------------------------------------------
// .pvtp / .pvtu: one data set in pieces (ParaView's parallel XML files)

/// Whether a VTK XML file's first bytes are a parallel file's
/// (`PPolyData`, `PUnstructuredGrid`).
fn is_parallel(bytes: &[u8]) -> bool {
    let head = String::from_utf8_lossy(&bytes[..bytes.len().min(512)]);
    head.contains("\"PPolyData\"") || head.contains("\"PUnstructuredGrid\"")
}

/// The pieces (`<Piece Source=…>`, resolved against `path`'s folder) of
/// a parallel file, in order; `None` for a serial `.vtu`/`.vtp`.
pub fn parallel_pieces(path: &Path, bytes: &[u8]) -> Result<Option<Vec<PathBuf>>, Error> {
    if !is_parallel(bytes) {
        return Ok(None);
    }
    let bad = |m: String| parse_error(path, None, None, &m);
    let text = std::str::from_utf8(bytes).map_err(|_| bad("not UTF-8 XML text".into()))?;
    let doc = roxmltree::Document::parse(text).map_err(|e| bad(format!("not valid XML: {e}")))?;
    piece_paths(path, &doc.root_element()).map(Some)
}

fn piece_paths(path: &Path, root: &roxmltree::Node) -> Result<Vec<PathBuf>, Error> {
    let bad = |m: String| parse_error(path, None, None, &m);
    let dir = path.parent().unwrap_or(Path::new("."));
    let pieces: Vec<PathBuf> = root
        .descendants()
        .filter(|n| n.has_tag_name("Piece"))
        .enumerate()
        .map(|(k, p)| {
            p.attribute("Source")
                .map(|source| dir.join(source))
                .ok_or_else(|| bad(format!("piece {k} has no Source attribute")))
        })
        .collect::<Result<_, _>>()?;
    if pieces.is_empty() {
        return Err(bad("the parallel file lists no <Piece Source=…>".into()));
    }
    Ok(pieces)
}

/// A parallel file's pieces, got from `load`, read and put one after the
/// other. Pieces are serial files: a piece that is itself parallel is
/// refused (no file can send the reader in circles).
fn read_parallel(
    path: &Path,
    root: &roxmltree::Node,
    load: &mut PieceLoader<'_>,
) -> Result<Frame, Error> {
    let bad = |m: String| parse_error(path, None, None, &m);
    let mut pieces = Vec::new();
    for (k, file) in piece_paths(path, root)?.into_iter().enumerate() {
        let bytes = load(&file)?;
        if is_parallel(&bytes) {
            return Err(bad(format!(
                "piece {k} ({}) is itself a parallel file",
                file.display()
            )));
        }
        pieces.push(read_xml_bytes(&file, &bytes)?);
    }
    Frame::concat(pieces).map_err(bad)
}

/// The `.pvtp` over the pieces `sources` (file names relative to it), each
/// written by [`write_vtp`] from a frame with the columns of `template`.
pub fn write_pvtp(
    template: &Frame,
    sources: &[String],
    out: &mut impl std::io::Write,
) -> Result<(), std::io::Error> {
    write_parallel(XmlKind::PolyData, template, sources, out)
}

/// The `.pvtu` over the pieces `sources`, each written by [`write_vtu`]
/// from a frame with the columns of `template`.
pub fn write_pvtu(
    template: &Frame,
    sources: &[String],
    out: &mut impl std::io::Write,
) -> Result<(), std::io::Error> {
    write_parallel(XmlKind::UnstructuredGrid, template, sources, out)
}

fn write_parallel(
    kind: XmlKind,
    template: &Frame,
    sources: &[String],
    out: &mut impl std::io::Write,
) -> Result<(), std::io::Error> {
    let dataset = match kind {
        XmlKind::UnstructuredGrid => "PUnstructuredGrid",
        XmlKind::PolyData => "PPolyData",
    };
    let mut s = format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"{dataset}\" version=\"1.0\" \
         byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<{dataset} GhostLevel=\"0\">\n\
         <PPointData>\n",
    );
    let (arrays, _) = frame_to_arrays(template);
    for a in &arrays {
        s.push_str(&format!(
            "<PDataArray type=\"{}\" Name=\"{}\" NumberOfComponents=\"{}\"/>\n",
            if a.int { "Int64" } else { "Float64" },
            xml_escape(&a.name),
            a.components
        ));
    }
    s.push_str(
        "</PPointData>\n<PPoints>\n<PDataArray type=\"Float64\" Name=\"Points\" \
         NumberOfComponents=\"3\"/>\n</PPoints>\n",
    );
    if kind == XmlKind::UnstructuredGrid {
        // The pieces' vertex cells, as `write_vtu` writes them.
        s.push_str(
            "<PCells>\n<PDataArray type=\"Int64\" Name=\"connectivity\"/>\n\
             <PDataArray type=\"Int64\" Name=\"offsets\"/>\n\
             <PDataArray type=\"UInt8\" Name=\"types\"/>\n</PCells>\n",
        );
    }
    for src in sources {
        s.push_str(&format!("<Piece Source=\"{}\"/>\n", xml_escape(src)));
    }
    s.push_str(&format!("</{dataset}>\n</VTKFile>\n"));
    out.write_all(s.as_bytes())
}

// ---------------------------------------------------------------------------
// .pvd series

/// One dataset of a `.pvd` collection: its time and file (resolved against
/// the `.pvd`'s folder).
#[derive(Clone, Debug, PartialEq)]
pub struct SeriesEntry {
    pub time: f64,
    pub file: PathBuf,
}

/// Largest `.pvd` read: 256 MiB of XML (some 3 million datasets).
pub const MAX_PVD: u64 = 256 << 20;

/// Reads a `.pvd` collection's datasets, in file order.
pub fn read_pvd(path: &Path) -> Result<Vec<SeriesEntry>, Error> {
    let text = super::text::read_capped(path, MAX_PVD)?;
    pvd_entries(path, &text)
}

/// [`read_pvd`] on the collection's text (`path` names it and resolves
/// its datasets).
pub fn pvd_entries(path: &Path, text: &str) -> Result<Vec<SeriesEntry>, Error> {
    let bad = |m: String| parse_error(path, None, None, &m);
    let doc = roxmltree::Document::parse(text).map_err(|e| bad(format!("not valid XML: {e}")))?;
    let root = doc.root_element();
    if root.attribute("type") != Some("Collection") {
        return Err(bad(
            "not a ParaView collection (VTKFile type=\"Collection\")".into(),
        ));
    }
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut out = Vec::new();
    for d in root.descendants().filter(|n| n.has_tag_name("DataSet")) {
        let file = d
            .attribute("file")
            .ok_or_else(|| bad(format!("DataSet {} has no file attribute", out.len())))?;
        let time = d
            .attribute("timestep")
            .map(|t| {
                t.parse::<f64>()
                    .map_err(|_| bad(format!("DataSet timestep {t:?} is not a number")))
            })
            .transpose()?
            .unwrap_or(out.len() as f64);
        out.push(SeriesEntry {
            time,
            file: dir.join(file),
        });
    }
    if out.is_empty() {
        return Err(bad("the collection lists no DataSet".into()));
    }
    Ok(out)
}

/// The text of a `.pvd` listing `entries` (file names relative to the
/// `.pvd`'s folder).
pub fn pvd_text(entries: &[(f64, String)]) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n<Collection>\n",
    );
    for (t, f) in entries {
        s.push_str(&format!(
            "<DataSet timestep=\"{}\" group=\"\" part=\"0\" file=\"{}\"/>\n",
            super::frame::fmt_f64(*t),
            xml_escape(f)
        ));
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    s
}
