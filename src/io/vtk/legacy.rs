//! Legacy `.vtk`: POLYDATA or UNSTRUCTURED_GRID points, ASCII or
//! big-endian BINARY, read; UNSTRUCTURED_GRID written.

use super::*;

/// Bytes per value of a legacy type name, and whether it is an integer.
pub(super) fn legacy_type(t: &str) -> Option<(usize, bool)> {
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

pub(super) struct Legacy<'a> {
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

pub(super) fn truncate(s: &str) -> String {
    s.chars().take(60).collect()
}

/// One attribute section of `n` tuples.
pub(super) fn legacy_attribute(
    r: &mut Legacy<'_>,
    kw: &str,
    n: usize,
) -> Result<Vec<Array>, Error> {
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
                s.push_str(&crate::io::frame::fmt_f64(x));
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
