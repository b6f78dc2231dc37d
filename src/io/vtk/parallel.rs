//! `.pvtp` / `.pvtu`: one data set in pieces (ParaView's parallel XML
//! files), as runs over MPI write their final state and frames.

use super::xml::{XmlKind, xml_escape};
use super::*;

/// Whether a VTK XML file's first bytes are a parallel file's
/// (`PPolyData`, `PUnstructuredGrid`).
pub(super) fn is_parallel(bytes: &[u8]) -> bool {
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

pub(super) fn piece_paths(path: &Path, root: &roxmltree::Node) -> Result<Vec<PathBuf>, Error> {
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
pub(super) fn read_parallel(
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

pub(super) fn write_parallel(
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
