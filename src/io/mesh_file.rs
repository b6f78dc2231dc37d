//! Triangle surfaces from files, for mesh walls (`[[walls]] shape =
//! "mesh"`): STL, binary or ASCII (through `stl_io`), and Wavefront OBJ
//! (through `tobj`, polygons fanned into triangles). Read as a list of
//! triangles, three corners each, in the file's units and frame; welding
//! shared corners, the transform on load and the checks on each triangle
//! are the mesh's (`sim::geometry::mesh`).
//!
//! The file's own faults are refused here, naming the file: a binary STL
//! whose triangle count disagrees with its size, a corner that is not a
//! number, an OBJ face naming a vertex it does not have, an empty file.

use std::path::Path;

use glam::Vec3;

/// The triangles of the mesh file `path` (`.stl` or `.obj`, by its
/// extension in any case), or a message naming the file and the fault.
pub fn read_triangles(path: &Path) -> Result<Vec<[Vec3; 3]>, String> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let name = path.display();
    let triangles = match ext.as_deref() {
        Some("stl") => {
            let bytes =
                std::fs::read(path).map_err(|e| format!("cannot read the mesh {name}: {e}"))?;
            stl_triangles(&bytes).map_err(|e| format!("mesh {name}: {e}"))?
        }
        Some("obj") => {
            let text =
                std::fs::read(path).map_err(|e| format!("cannot read the mesh {name}: {e}"))?;
            obj_triangles(&text).map_err(|e| format!("mesh {name}: {e}"))?
        }
        _ => {
            return Err(format!(
                "mesh {name}: unknown kind of file: give an .stl (binary or ASCII) or an .obj"
            ));
        }
    };
    if triangles.is_empty() {
        return Err(format!("mesh {name} has no triangles"));
    }
    Ok(triangles)
}

/// Writes `triangles` to `path` as a binary STL (normals from the
/// corners' winding), atomically.
pub fn write_stl(path: &Path, triangles: &[[Vec3; 3]]) -> Result<(), crate::Error> {
    let list: Vec<stl_io::Triangle> = triangles
        .iter()
        .map(|t| stl_io::Triangle {
            normal: stl_io::Normal::new(
                (t[1] - t[0])
                    .cross(t[2] - t[0])
                    .normalize_or_zero()
                    .to_array(),
            ),
            vertices: t.map(|v| stl_io::Vertex::new(v.to_array())),
        })
        .collect();
    let mut bytes = Vec::new();
    stl_io::write_stl(&mut bytes, list.iter())
        .map_err(|e| crate::Error::invalid(format!("cannot write {}: {e}", path.display())))?;
    super::write_atomic(path, &bytes)
}

/// The triangles of an STL file's bytes. Binary when the size is what the
/// header's triangle count says (84 + 50 n bytes), ASCII when the file
/// starts with `solid`, else refused.
pub fn stl_triangles(bytes: &[u8]) -> Result<Vec<[Vec3; 3]>, String> {
    let count = (bytes.len() >= 84)
        .then(|| u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64);
    let binary = count.is_some_and(|n| 84 + 50 * n == bytes.len() as u64);
    let ascii = !binary && bytes.trim_ascii_start().starts_with(b"solid");
    if !binary && !ascii {
        return Err(match count {
            Some(n) => format!(
                "a binary STL whose header says {n} triangles ({} bytes) but the file has {} bytes: \
                 it is cut short or not an STL",
                84 + 50 * n,
                bytes.len()
            ),
            None => format!(
                "{} bytes: too short for a binary STL (84 bytes at least) and not ASCII (no `solid`)",
                bytes.len()
            ),
        });
    }
    let mut data = bytes.to_vec();
    if binary && data.starts_with(b"solid") {
        // Some exporters begin a binary header with "solid": blank it, so
        // the reader does not take the file for ASCII.
        data[..5].fill(b' ');
    } else if ascii {
        let skip = data.len() - data.trim_ascii_start().len();
        data.drain(..skip);
    }
    let mut cursor = std::io::Cursor::new(data);
    let reader = stl_io::create_stl_reader(&mut cursor).map_err(|e| e.to_string())?;
    let mut out = Vec::new();
    for (k, t) in reader.enumerate() {
        let t = t.map_err(|e| format!("triangle {}: {e}", k + 1))?;
        out.push(t.vertices.map(|v| Vec3::from(v.0)));
    }
    Ok(out)
}

/// The triangles of an OBJ file's bytes: every object's faces, polygons
/// fanned from their first corner; materials and texture coordinates are
/// not read.
pub fn obj_triangles(bytes: &[u8]) -> Result<Vec<[Vec3; 3]>, String> {
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ..Default::default()
    };
    let mut reader = std::io::BufReader::new(bytes);
    let (models, _) = tobj::load_obj_buf(&mut reader, &options, |_| {
        Err(tobj::LoadError::OpenFileFailed)
    })
    .map_err(|e| format!("not a readable OBJ file: {e}"))?;
    let mut out = Vec::new();
    for m in &models {
        let p = &m.mesh.positions;
        let corner = |i: u32| -> Result<Vec3, String> {
            let i = i as usize;
            p.get(3 * i..3 * i + 3)
                .map(|c| Vec3::new(c[0], c[1], c[2]))
                .ok_or_else(|| {
                    format!(
                        "object {:?}: a face names vertex {} of {}",
                        m.name,
                        i + 1,
                        p.len() / 3
                    )
                })
        };
        for f in m.mesh.indices.chunks_exact(3) {
            out.push([corner(f[0])?, corner(f[1])?, corner(f[2])?]);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn binary(triangles: &[[Vec3; 3]]) -> Vec<u8> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.stl");
        write_stl(&path, triangles).unwrap();
        std::fs::read(path).unwrap()
    }

    #[test]
    fn binary_and_ascii_stl_and_obj_give_the_same_triangles() {
        let tris = [
            [Vec3::ZERO, Vec3::X, Vec3::Y],
            [Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
        ];
        let mut bin = binary(&tris);
        assert_eq!(stl_triangles(&bin).unwrap(), tris);
        // A binary header that starts with "solid" is still binary.
        bin[..6].copy_from_slice(b"solid ");
        assert_eq!(stl_triangles(&bin).unwrap(), tris);
        let ascii = "  solid square\n\
            facet normal 0 0 1\n outer loop\n vertex 0 0 0\n vertex 1 0 0\n vertex 0 1 0\n endloop\n endfacet\n\
            facet normal 0 0 1\n outer loop\n vertex 1 0 0\n vertex 1 1 0\n vertex 0 1 0\n endloop\n endfacet\n\
            endsolid square\n";
        assert_eq!(stl_triangles(ascii.as_bytes()).unwrap(), tris);
        // A quad, fanned.
        let obj = "o square\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 4\nf 2 3 4\n";
        assert_eq!(obj_triangles(obj.as_bytes()).unwrap(), tris);
        let quad = obj_triangles(b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n").unwrap();
        assert_eq!(quad.len(), 2);
    }

    #[test]
    fn broken_files_are_refused_with_the_fault() {
        let mut bin = binary(&[[Vec3::ZERO, Vec3::X, Vec3::Y]]);
        bin.pop();
        let e = stl_triangles(&bin).unwrap_err();
        assert!(
            e.contains("header says 1 triangles (134 bytes) but the file has 133"),
            "{e}"
        );
        let e = stl_triangles(b"solid x\nfacet normal 0 0 1\n outer loop\n vertex 0 0 zero\n")
            .unwrap_err();
        assert!(e.contains("triangle 1"), "{e}");
        let e = obj_triangles(b"v 0 0 0\nv 1 0 0\nf 1 2 7\n").unwrap_err();
        assert!(e.contains("out of bounds"), "{e}");
        let dir = tempfile::tempdir().unwrap();
        let empty = dir.path().join("empty.obj");
        std::fs::write(&empty, "# nothing\n").unwrap();
        let e = read_triangles(&empty).unwrap_err();
        assert!(e.contains("empty.obj has no triangles"), "{e}");
        let e = read_triangles(&dir.path().join("part.step")).unwrap_err();
        assert!(e.contains("give an .stl"), "{e}");
        let e = read_triangles(&dir.path().join("gone.stl")).unwrap_err();
        assert!(e.contains("cannot read the mesh"), "{e}");
    }
}
