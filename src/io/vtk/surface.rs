//! Walls' surfaces as a `.vtp` PolyData of triangles (`Polys`), for
//! ParaView beside a run's particle frames: the points, the triangles, a
//! cell array `wall` (each triangle's wall, its index in the case's
//! `[[walls]]`) and the time as `TimeValue` field data. Written inline in
//! base64 (UInt64 headers, uncompressed), or as ascii; read back (for
//! tests and tools) from either as jostle writes them.

use glam::Vec3;

use super::xml::b64;
use super::*;
use crate::sim::geometry::Surface;

/// Writes `surface` at `time` (s) as a `.vtp`.
pub fn write_surface_vtp(
    surface: &Surface,
    time: f64,
    ascii: bool,
    out: &mut impl std::io::Write,
) -> Result<(), std::io::Error> {
    let format = if ascii { "ascii" } else { "binary" };
    let data = |bytes: Vec<u8>, text: Vec<String>| -> String {
        if ascii {
            text.join(" ")
        } else {
            let mut raw = (bytes.len() as u64).to_le_bytes().to_vec();
            raw.extend(bytes);
            base64::engine::general_purpose::STANDARD.encode(raw)
        }
    };
    let f32s = |v: &mut dyn Iterator<Item = f32>| {
        let v: Vec<f32> = v.collect();
        data(
            v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            v.iter().map(|x| x.to_string()).collect(),
        )
    };
    let i64s = |v: &mut dyn Iterator<Item = i64>| {
        let v: Vec<i64> = v.collect();
        data(
            v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            v.iter().map(|x| x.to_string()).collect(),
        )
    };
    let (np, nt) = (surface.points.len(), surface.triangles.len());
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" \
         byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<PolyData>\n",
    );
    s.push_str(&format!(
        "<FieldData>\n<DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" \
         format=\"{format}\">{}</DataArray>\n</FieldData>\n",
        data(
            time.to_le_bytes().to_vec(),
            vec![crate::io::frame::fmt_f64(time)]
        )
    ));
    s.push_str(&format!(
        "<Piece NumberOfPoints=\"{np}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" \
         NumberOfStrips=\"0\" NumberOfPolys=\"{nt}\">\n"
    ));
    s.push_str(&format!(
        "<Points>\n<DataArray type=\"Float32\" Name=\"Points\" NumberOfComponents=\"3\" \
         format=\"{format}\">{}</DataArray>\n</Points>\n",
        f32s(&mut surface.points.iter().flat_map(|p| p.to_array()))
    ));
    s.push_str(&format!(
        "<Polys>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"{format}\">{}\
         </DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"{format}\">{}\
         </DataArray>\n</Polys>\n",
        i64s(&mut surface.triangles.iter().flatten().map(|&k| i64::from(k))),
        i64s(&mut (1..=nt as i64).map(|k| 3 * k))
    ));
    s.push_str(&format!(
        "<CellData Scalars=\"wall\">\n<DataArray type=\"Int64\" Name=\"wall\" \
         format=\"{format}\">{}</DataArray>\n</CellData>\n</Piece>\n</PolyData>\n</VTKFile>\n",
        i64s(&mut surface.wall.iter().map(|&w| i64::from(w)))
    ));
    out.write_all(s.as_bytes())
}

/// Reads a `.vtp` of triangles as [`write_surface_vtp`] writes them: the
/// surface and its time.
pub fn read_surface_vtp(path: &Path) -> Result<(Surface, Option<f64>), Error> {
    let bytes = read_all(path)?;
    let bad = |m: String| parse_error(path, None, None, &m);
    let text = std::str::from_utf8(&bytes).map_err(|_| bad("not UTF-8 text".into()))?;
    let doc = roxmltree::Document::parse(text).map_err(|e| bad(format!("not valid XML: {e}")))?;
    let array = |name: &str| -> Result<Option<Vec<f64>>, Error> {
        let Some(node) = doc
            .descendants()
            .find(|n| n.has_tag_name("DataArray") && n.attribute("Name") == Some(name))
        else {
            return Ok(None);
        };
        let t = node.attribute("type").unwrap_or("");
        let (size, _) = super::xml::xml_type(t)
            .ok_or_else(|| bad(format!("array {name} has type {t:?}, not a number type")))?;
        let body = node.text().unwrap_or("");
        let values = match node.attribute("format") {
            Some("ascii") => body
                .split_ascii_whitespace()
                .map(|v| v.parse::<f64>())
                .collect::<Result<Vec<_>, _>>()
                .map_err(|_| bad(format!("array {name} holds something not a number")))?,
            Some("binary") => {
                let raw = b64(body).map_err(|m| bad(format!("array {name}: {m}")))?;
                let len = raw
                    .get(..8)
                    .map(|h| u64::from_le_bytes(h.try_into().expect("8")) as usize);
                match len {
                    Some(len) if raw.len() == 8 + len && len % size == 0 => {
                        super::xml::decode_le(t, &raw[8..])
                    }
                    _ => {
                        return Err(bad(format!(
                            "array {name}: not an uncompressed block with a UInt64 header \
                             (jostle reads back the surfaces it writes)"
                        )));
                    }
                }
            }
            other => {
                return Err(bad(format!(
                    "array {name} has format {other:?}: jostle reads back its own inline \
                     ascii or binary surfaces"
                )));
            }
        };
        Ok(Some(values))
    };
    let need = |name: &str| array(name)?.ok_or_else(|| bad(format!("no {name} array")));
    let points = need("Points")?;
    let connectivity = need("connectivity")?;
    let offsets = need("offsets")?;
    let wall = need("wall")?;
    let time = array("TimeValue")?.and_then(|t| t.first().copied());
    let nt = offsets.len();
    if points.len() % 3 != 0
        || connectivity.len() != 3 * nt
        || wall.len() != nt
        || offsets
            .iter()
            .enumerate()
            .any(|(k, &o)| o != 3.0 * (k + 1) as f64)
    {
        return Err(bad(format!(
            "not a surface of triangles: {} point values, {} corners, {nt} cells, {} walls",
            points.len(),
            connectivity.len(),
            wall.len()
        )));
    }
    let np = points.len() / 3;
    let index = |v: f64| (v >= 0.0 && v < np as f64 && v.fract() == 0.0).then_some(v as u32);
    let triangles = connectivity
        .chunks_exact(3)
        .map(|t| Some([index(t[0])?, index(t[1])?, index(t[2])?]))
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| bad(format!("a triangle names a point past the {np} there are")))?;
    let surface = Surface {
        points: points
            .chunks_exact(3)
            .map(|p| Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32))
            .collect(),
        triangles,
        wall: wall.iter().map(|&w| w as u32).collect(),
    };
    Ok((surface, time))
}

/// Walls' surfaces over a run: a `.pvd` series of them (one a saved
/// frame, as `run --walls-out` writes), or one `.vtp` for every frame.
#[derive(Clone, Debug)]
pub struct SurfaceSeries {
    path: PathBuf,
    entries: Vec<SeriesEntry>,
}

impl SurfaceSeries {
    /// Opens `path`, a `.pvd` of surfaces or a single `.vtp`.
    pub fn open(path: &Path) -> Result<Self, Error> {
        let entries = match path.extension().and_then(|e| e.to_str()) {
            Some("pvd") => read_pvd(path)?,
            Some("vtp") => vec![SeriesEntry {
                time: f64::NAN,
                file: path.to_path_buf(),
            }],
            _ => {
                return Err(Error::invalid(format!(
                    "{}: walls are read from a .pvd series of surfaces or one .vtp (what run \
                     --walls-out writes)",
                    path.display()
                )));
            }
        };
        Ok(SurfaceSeries {
            path: path.to_path_buf(),
            entries,
        })
    }

    /// How many surfaces it holds.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The surface for particle frame `k` (at `time`, if the frame says):
    /// the one nearest in time when both have times, else the `k`-th (the
    /// last past the end; a single `.vtp` for every frame). A `.pvd` is
    /// read again when the frame is past its last surface (a run still
    /// writing both).
    pub fn surface_for(&mut self, k: usize, time: Option<f64>) -> Result<Surface, Error> {
        let last = self.entries.last().map_or(f64::NAN, |e| e.time);
        let past = k >= self.entries.len() || time.is_some_and(|t| t > last);
        if past && self.path.extension().is_some_and(|e| e == "pvd") {
            self.entries = read_pvd(&self.path)?;
        }
        let by_time = time.filter(|t| t.is_finite()).and_then(|t| {
            self.entries
                .iter()
                .filter(|e| e.time.is_finite())
                .min_by(|a, b| (a.time - t).abs().total_cmp(&(b.time - t).abs()))
        });
        let entry = by_time.unwrap_or(&self.entries[k.min(self.entries.len() - 1)]);
        Ok(read_surface_vtp(&entry.file)?.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_surface_reads_back_as_written_in_ascii_and_binary() {
        let surface = Surface {
            points: vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(0.5, 0.25, -1.5e-3)],
            triangles: vec![[0, 1, 2], [1, 3, 2]],
            wall: vec![0, 3],
        };
        let dir = tempfile::tempdir().unwrap();
        for ascii in [true, false] {
            let path = dir.path().join("walls.vtp");
            let mut bytes = Vec::new();
            write_surface_vtp(&surface, 0.125, ascii, &mut bytes).unwrap();
            std::fs::write(&path, &bytes).unwrap();
            let (back, time) = read_surface_vtp(&path).unwrap();
            assert_eq!(back, surface);
            assert_eq!(time, Some(0.125));
            // A triangle naming a point that is not there is refused.
            let text = String::from_utf8(bytes).unwrap();
            if ascii {
                std::fs::write(&path, text.replace(">0 1 2 1 3 2<", ">0 1 2 1 9 2<")).unwrap();
                let e = read_surface_vtp(&path).unwrap_err().to_string();
                assert!(e.contains("past the 4"), "{e}");
            }
        }
    }
}
