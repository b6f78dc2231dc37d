//! The file formats jostle reads and writes, told apart by extension or,
//! failing that, by their first bytes.

use std::path::Path;

use crate::Error;

/// A particle file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, clap::ValueEnum)]
pub enum Format {
    /// LAMMPS text dump (`.dump`, `.lammpstrj`), multi-frame.
    Lammps,
    /// Extended or plain XYZ (`.xyz`, `.extxyz`), multi-frame.
    Xyz,
    /// PLY point cloud (`.ply`), one frame.
    Ply,
    /// Legacy VTK (`.vtk`), one frame.
    Vtk,
    /// VTK XML unstructured grid (`.vtu`) of vertex cells, one frame.
    Vtu,
    /// VTK XML poly data (`.vtp`) with one vertex per particle, one frame:
    /// what VTK's `vtkXMLPolyDataReader` (ParaView's `.vtp` reader) expects.
    Vtp,
    /// ParaView series (`.pvd`) of `.vtp` files (one per frame; `.vtu` and `.vtk` pieces are read too), multi-frame.
    Pvd,
    /// CSV with a header row (`.csv`), one frame.
    Csv,
}

impl Format {
    pub const ALL: [Format; 8] = [
        Format::Lammps,
        Format::Xyz,
        Format::Ply,
        Format::Vtk,
        Format::Vtu,
        Format::Vtp,
        Format::Pvd,
        Format::Csv,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Format::Lammps => "lammps",
            Format::Xyz => "xyz",
            Format::Ply => "ply",
            Format::Vtk => "vtk",
            Format::Vtu => "vtu",
            Format::Vtp => "vtp",
            Format::Pvd => "pvd",
            Format::Csv => "csv",
        }
    }

    /// The extension jostle writes.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Lammps => "dump",
            f => f.name(),
        }
    }

    /// Whether a file holds many frames.
    pub fn is_trajectory(self) -> bool {
        matches!(self, Format::Lammps | Format::Xyz | Format::Pvd)
    }

    /// Whether the format can hold text columns (species names).
    pub fn keeps_text(self) -> bool {
        matches!(self, Format::Lammps | Format::Xyz | Format::Csv)
    }

    /// Whether the format keeps the simulation box (VTK XML in field
    /// data: `CellOrigin`, `CellVectors`, `CellPeriodic`).
    pub fn keeps_box(self) -> bool {
        matches!(
            self,
            Format::Lammps | Format::Xyz | Format::Vtu | Format::Vtp | Format::Pvd
        )
    }

    /// The format an extension names.
    pub fn from_extension(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        Some(match ext.as_str() {
            "dump" | "lammpstrj" | "lammps" | "lammpsdump" => Format::Lammps,
            "xyz" | "extxyz" => Format::Xyz,
            "ply" => Format::Ply,
            "vtk" => Format::Vtk,
            // The parallel forms are read through the same reader.
            "vtu" | "pvtu" => Format::Vtu,
            "vtp" | "pvtp" => Format::Vtp,
            "pvd" => Format::Pvd,
            "csv" => Format::Csv,
            _ => return None,
        })
    }

    /// The format of a file's first bytes.
    pub fn sniff(head: &[u8]) -> Option<Format> {
        let text = String::from_utf8_lossy(head);
        let t = text.trim_start();
        if t.starts_with("ITEM:") {
            Some(Format::Lammps)
        } else if head.starts_with(b"ply") {
            Some(Format::Ply)
        } else if t.starts_with("# vtk DataFile") {
            Some(Format::Vtk)
        } else if t.starts_with("<?xml") || t.starts_with("<VTKFile") {
            if t.contains("\"Collection\"") {
                Some(Format::Pvd)
            } else if t.contains("\"PolyData\"") {
                Some(Format::Vtp)
            } else {
                Some(Format::Vtu)
            }
        } else if t
            .lines()
            .next()
            .is_some_and(|l| l.trim().parse::<u64>().is_ok())
        {
            Some(Format::Xyz)
        } else if t.lines().next().is_some_and(|l| l.contains(',')) {
            Some(Format::Csv)
        } else {
            None
        }
    }

    /// The format to read `path` as: `given` if set, else by extension,
    /// else by content.
    pub fn for_input(path: &Path, given: Option<Format>) -> Result<Format, Error> {
        if let Some(f) = given {
            return Ok(f);
        }
        if let Some(f) = Format::from_extension(path) {
            return Ok(f);
        }
        use std::io::Read;
        let mut head = vec![0u8; 4096];
        let n = std::fs::File::open(path)
            .and_then(|mut f| f.read(&mut head))
            .map_err(|source| Error::Io {
                path: path.to_path_buf(),
                source,
            })?;
        Format::sniff(&head[..n]).ok_or_else(|| unknown(path))
    }

    /// The format to write `path` as: `given` if set, else by extension.
    pub fn for_output(path: &Path, given: Option<Format>) -> Result<Format, Error> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        if given.is_none() && matches!(ext.as_deref(), Some("pvtp" | "pvtu")) {
            return Err(Error::invalid(format!(
                "{}: a parallel VTK file (one piece per process) is written by `jostle run \
                 --out` alone, as a final state: name this output .vtp/.vtu (one file) or .pvd \
                 (a series)",
                path.display()
            )));
        }
        given
            .or_else(|| Format::from_extension(path))
            .ok_or_else(|| unknown(path))
    }
}

fn unknown(path: &Path) -> Error {
    Error::invalid(format!(
        "cannot tell the format of {}: name it .dump/.lammpstrj (LAMMPS), .xyz/.extxyz, .ply, \
         .vtk, .vtu/.vtp, .pvd or .csv, or name the format (--format; for `convert` --from / \
         --to, for `run --out` --out-format)",
        path.display()
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extensions_and_content_decide() {
        assert_eq!(
            Format::from_extension(Path::new("a.LAMMPSTRJ")),
            Some(Format::Lammps)
        );
        assert_eq!(
            Format::from_extension(Path::new("a.vtp")),
            Some(Format::Vtp)
        );
        assert_eq!(
            Format::sniff(b"<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\">"),
            Some(Format::Vtp)
        );
        assert_eq!(Format::from_extension(Path::new("a.txt")), None);
        assert_eq!(Format::sniff(b"ITEM: TIMESTEP\n0\n"), Some(Format::Lammps));
        assert_eq!(Format::sniff(b"3\ncomment\n"), Some(Format::Xyz));
        assert_eq!(Format::sniff(b"ply\nformat ascii 1.0\n"), Some(Format::Ply));
        assert_eq!(Format::sniff(b"x,y,z\n1,2,3\n"), Some(Format::Csv));
        assert_eq!(
            Format::sniff(b"<?xml version=\"1.0\"?><VTKFile type=\"Collection\">"),
            Some(Format::Pvd)
        );
        assert_eq!(Format::sniff(b"hello"), None);
        let e = Format::for_output(Path::new("out.bin"), None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("--format"), "{e}");
    }
}
