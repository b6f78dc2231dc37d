//! `.pvd`: ParaView's series of datasets, one a frame, for trajectories.

use super::xml::xml_escape;
use super::*;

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
    let text = crate::io::text::read_capped(path, MAX_PVD)?;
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
            crate::io::frame::fmt_f64(*t),
            xml_escape(f)
        ));
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    s
}
