//! VTK XML `.vtu` / `.vtp`: inline ascii or base64, appended raw or
//! base64, zlib-compressed or not; parsed with `roxmltree`.

use super::parallel::read_parallel;
use super::*;
use crate::io::SimBox;

pub(super) fn xml_type(t: &str) -> Option<(usize, bool)> {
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

pub(super) fn decode_le(t: &str, raw: &[u8]) -> Vec<f64> {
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
pub(super) struct Framing {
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
pub(super) fn b64(s: &str) -> Result<Vec<u8>, String> {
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
pub(super) fn inline_block(framing: &Framing, text: &str, max: usize) -> Result<Vec<u8>, String> {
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
        let mut cell: Vec<(String, Vec<f64>)> = Vec::new();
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
                ("CellOrigin" | "CellVectors" | "CellPeriodic", _) => {
                    cell.push((arr.name.clone(), arr.values.clone()));
                }
                _ => {}
            }
        }
        let get = |name: &str, len: usize| {
            cell.iter()
                .find(|(n, v)| n == name && v.len() == len && v.iter().all(|x| x.is_finite()))
                .map(|(_, v)| v.clone())
        };
        if let (Some(o), Some(c)) = (get("CellOrigin", 3), get("CellVectors", 9)) {
            let pbc = get("CellPeriodic", 3).unwrap_or_default();
            f.bbox = Some(SimBox {
                origin: [o[0], o[1], o[2]],
                cell: [[c[0], c[1], c[2]], [c[3], c[4], c[5]], [c[6], c[7], c[8]]],
                pbc: std::array::from_fn(|d| pbc.get(d).is_some_and(|&p| p != 0.0)),
            });
        }
    }
    f.validate(&path.display().to_string())?;
    Ok(f)
}

pub(super) fn xml_escape(s: &str) -> String {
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
pub(super) enum XmlKind {
    UnstructuredGrid,
    PolyData,
}

pub(super) fn write_xml(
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
                .map(|x| crate::io::frame::fmt_f64(*x))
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
    if frame.time.is_some() || frame.timestep.is_some() || frame.bbox.is_some() {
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
        // The cell (VTK has none): its origin, its three edge vectors and
        // which of them are periodic, as jostle reads them back.
        if let Some(b) = &frame.bbox {
            let cell: Vec<f64> = b.cell.iter().flatten().copied().collect();
            for (name, v) in [("CellOrigin", &b.origin[..]), ("CellVectors", &cell[..])] {
                field.push_str(&format!(
                    "<DataArray type=\"Float64\" Name=\"{name}\" NumberOfTuples=\"{}\" format=\"{format}\">{}</DataArray>\n",
                    v.len(),
                    floats(v)
                ));
            }
            field.push_str(&format!(
                "<DataArray type=\"Int64\" Name=\"CellPeriodic\" NumberOfTuples=\"3\" format=\"{format}\">{}</DataArray>\n",
                ints(&mut b.pbc.iter().map(|&p| i64::from(p)), 3)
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
