//! Text trajectories (LAMMPS dumps, XYZ) read from byte ranges rather than
//! a file: for sources that can only be read in pieces, and not waited on,
//! such as a browser's `File` (read with `File.slice`). A multi-GB dump is
//! never held whole: [`ChunkIndex`] says which range to read next, finds
//! the frames' starts in it, and [`ChunkIndex::frame_range`] gives one
//! frame's bytes to read and [`read_frame`] parses. The same scanners and
//! parsers as [`Trajectory`](super::Trajectory), so a frame reads the same.
//! Single-frame files are read whole from their bytes ([`read_single`]).

use std::io::Cursor;
use std::path::{Path, PathBuf};

use super::text::{Lines, Scan};
use super::trajectory::FrameStart;
use super::{Format, Frame, csv_frame, lammps, ply, vtk, xyz};
use crate::Error;

/// Bytes asked for at a time while indexing; doubled while one frame does
/// not fit.
pub const CHUNK: u64 = 8 << 20;

/// The frame index of a text trajectory of `size` bytes, built from the
/// ranges it asks for.
#[derive(Debug)]
pub struct ChunkIndex {
    name: PathBuf,
    format: Format,
    size: u64,
    frames: Vec<FrameStart>,
    /// Where the next range starts: the first frame not yet known whole.
    next: FrameStart,
    chunk: u64,
    done: bool,
    problem: Option<String>,
}

impl ChunkIndex {
    /// An index of `name` (used in messages only), `size` bytes of
    /// `format`, which must be LAMMPS or XYZ.
    pub fn new(name: &Path, format: Format, size: u64) -> Result<Self, Error> {
        if !matches!(format, Format::Lammps | Format::Xyz) {
            return Err(Error::invalid(format!(
                "{}: {} is not a text trajectory (LAMMPS dump or XYZ)",
                name.display(),
                format.name()
            )));
        }
        Ok(ChunkIndex {
            name: name.to_path_buf(),
            format,
            size,
            frames: Vec::new(),
            next: FrameStart { offset: 0, line: 0 },
            chunk: CHUNK,
            done: size == 0,
            problem: None,
        })
    }

    /// The range `[start, end)` to read and pass to [`ChunkIndex::feed`],
    /// or `None` once the index is complete.
    pub fn want(&self) -> Option<(u64, u64)> {
        (!self.done).then(|| {
            let start = self.next.offset;
            (start, (start + self.chunk).min(self.size))
        })
    }

    /// Scans `bytes`, the range [`ChunkIndex::want`] gave, for whole frames.
    pub fn feed(&mut self, bytes: &[u8]) -> Result<(), Error> {
        let Some((start, end)) = self.want() else {
            return Ok(());
        };
        if bytes.len() as u64 != end - start {
            return Err(Error::invalid(format!(
                "{}: read {} bytes at {start}, {} were asked for",
                self.name.display(),
                bytes.len(),
                end - start
            )));
        }
        let last = end == self.size;
        let mut lines = Lines::new(Cursor::new(bytes), start, self.next.line);
        let before = self.frames.len();
        loop {
            let at = FrameStart {
                offset: lines.offset,
                line: lines.line,
            };
            let k = self.frames.len();
            let scan = match self.format {
                Format::Lammps => lammps::skip_frame(&mut lines, &self.name, k),
                _ => xyz::skip_frame(&mut lines, &self.name, k),
            };
            // A header cut by the range's end reads as malformed: only at
            // the file's end is it (as natively, the frames before load).
            let scan = match scan {
                Ok(scan) => scan,
                Err(e) if last => Scan::Truncated(e.to_string()),
                Err(_) => Scan::Truncated(String::new()),
            };
            match scan {
                // A frame that reaches the range's end may go on past it
                // (its last line cut): known whole only at the file's end.
                Scan::Frame if last || lines.offset < end => {
                    self.frames.push(at);
                    self.next = FrameStart {
                        offset: lines.offset,
                        line: lines.line,
                    };
                }
                Scan::End if last => {
                    self.done = true;
                    break;
                }
                Scan::Truncated(msg) if last => {
                    self.problem = Some(msg);
                    self.done = true;
                    break;
                }
                _ => {
                    if self.frames.len() == before {
                        // Not one whole frame in this range: a bigger one.
                        self.chunk = self.chunk.saturating_mul(2);
                    }
                    break;
                }
            }
        }
        if self.done && self.frames.is_empty() {
            return Err(Error::invalid(self.problem.clone().unwrap_or_else(|| {
                format!("{}: no frames (the file is empty)", self.name.display())
            })));
        }
        Ok(())
    }

    /// Frames found so far.
    pub fn frames(&self) -> usize {
        self.frames.len()
    }

    /// Whether every frame is known.
    pub fn is_done(&self) -> bool {
        self.done
    }

    /// Bytes scanned so far, of [`ChunkIndex::size`].
    pub fn scanned(&self) -> u64 {
        self.next.offset
    }

    pub fn size(&self) -> u64 {
        self.size
    }

    /// Why indexing stopped before the file's end (a truncated last frame:
    /// the frames before it load).
    pub fn problem(&self) -> Option<&str> {
        self.problem.as_deref()
    }

    /// Frame `k`'s bytes, `[start, end)`, and where it starts.
    pub fn frame_range(&self, k: usize) -> Option<(u64, u64, FrameStart)> {
        let start = *self.frames.get(k)?;
        let end = self
            .frames
            .get(k + 1)
            .map_or(self.next.offset, |s| s.offset);
        Some((start.offset, end, start))
    }

    /// Frame `k` from its bytes (the range [`ChunkIndex::frame_range`]
    /// gave).
    pub fn read_frame(&self, k: usize, bytes: &[u8]) -> Result<Frame, Error> {
        let (_, _, start) = self.frame_range(k).ok_or_else(|| {
            Error::invalid(format!(
                "{} has {} frames known: frame {k} is not one of them",
                self.name.display(),
                self.frames.len()
            ))
        })?;
        read_frame(self.format, &self.name, k, start, bytes)
    }
}

/// Parses frame `k` of a text trajectory from `bytes`, which start at
/// `start` in the file named `name`.
pub fn read_frame(
    format: Format,
    name: &Path,
    k: usize,
    start: FrameStart,
    bytes: &[u8],
) -> Result<Frame, Error> {
    let mut lines = Lines::new(Cursor::new(bytes), start.offset, start.line);
    let budget = bytes.len() as u64;
    match format {
        Format::Lammps => lammps::read_frame(&mut lines, name, k, budget),
        Format::Xyz => xyz::read_frame(&mut lines, name, k, budget),
        other => Err(Error::invalid(format!(
            "{}: {} is not a text trajectory",
            name.display(),
            other.name()
        ))),
    }
}

/// A single-frame file (PLY, legacy VTK, VTU/VTP, CSV) from its bytes, as
/// [`Trajectory`](super::Trajectory) reads it from a path (`name` names it
/// in messages). A parallel `.pvtu`/`.pvtp` names piece files, which bytes
/// alone cannot reach: it fails saying so.
pub fn read_single(name: &Path, format: Format, bytes: &[u8]) -> Result<Frame, Error> {
    match format {
        Format::Ply => ply::read_from(name, Cursor::new(bytes)),
        Format::Vtk => vtk::read_legacy_bytes(name, bytes),
        Format::Vtu | Format::Vtp => vtk::read_xml_bytes(name, bytes),
        Format::Csv => csv_frame::read_from(name, bytes),
        Format::Lammps | Format::Xyz | Format::Pvd => Err(Error::invalid(format!(
            "{}: a {} file is not one frame{}",
            name.display(),
            format.name(),
            if format == Format::Pvd {
                " but a list of files, which a single file cannot reach: open its pieces"
            } else {
                ": index it (ChunkIndex)"
            }
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dump(frames: usize, atoms: usize) -> String {
        let mut s = String::new();
        for f in 0..frames {
            s += &format!(
                "ITEM: TIMESTEP\n{f}\nITEM: NUMBER OF ATOMS\n{atoms}\nITEM: BOX BOUNDS pp pp pp\n\
                 0 1\n0 1\n0 1\nITEM: ATOMS id type x y z radius\n"
            );
            for a in 0..atoms {
                s += &format!("{} 1 {} 0.5 0.5 0.01\n", a + 1, (a + f) as f64 * 1e-3);
            }
        }
        s
    }

    fn index_all(bytes: &[u8], format: Format, chunk: u64) -> Result<ChunkIndex, Error> {
        let mut index = ChunkIndex::new(Path::new("t.dump"), format, bytes.len() as u64)?;
        index.chunk = chunk;
        while let Some((a, b)) = index.want() {
            index.feed(&bytes[a as usize..b as usize])?;
        }
        Ok(index)
    }

    #[test]
    fn frames_are_found_whatever_the_chunk_size() {
        let text = dump(7, 13);
        let whole = index_all(text.as_bytes(), Format::Lammps, 1 << 30).unwrap();
        assert_eq!(whole.frames(), 7);
        // Chunks smaller than a frame, and ones that cut frames anywhere.
        for chunk in [50, 97, 333, 1000, 4096] {
            let index = index_all(text.as_bytes(), Format::Lammps, chunk).unwrap();
            assert_eq!(index.frames, whole.frames, "chunk {chunk}");
            for k in 0..7 {
                let (a, b, _) = index.frame_range(k).unwrap();
                let frame = index
                    .read_frame(k, &text.as_bytes()[a as usize..b as usize])
                    .unwrap();
                assert_eq!(frame.len(), 13);
                assert_eq!(frame.timestep, Some(k as i64));
                assert!((frame.positions[12][0] - (12 + k) as f64 * 1e-3).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn a_truncated_last_frame_is_reported_and_the_others_load() {
        let text = dump(3, 5);
        // Whole lines missing (a cut inside the last line reads as a short
        // line, found when the frame is parsed, as natively).
        let cut = &text.as_bytes()[..text.len() - 60];
        let index = index_all(cut, Format::Lammps, 64).unwrap();
        assert_eq!(index.frames(), 2);
        assert!(
            index.problem().is_some_and(|p| p.contains("frame 2")),
            "{:?}",
            index.problem()
        );
    }

    #[test]
    fn single_frame_files_read_from_bytes_as_from_their_paths() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures");
        let mut read = 0;
        for name in [
            "plyfile.ply",
            "plyfile_ascii.ply",
            "vtk_ascii.vtu",
            "vtk_binary_zlib.vtu",
            "vtk_default.vtp",
            "vtk_legacy_binary.vtk",
            "meshio.vtk",
            "small.csv",
        ] {
            let path = dir.join(name);
            let format = Format::from_extension(&path).unwrap();
            let from_path = super::super::Trajectory::open(&path, None)
                .unwrap()
                .read(0)
                .unwrap();
            let bytes = std::fs::read(&path).unwrap();
            let from_bytes = read_single(&path, format, &bytes).unwrap();
            assert_eq!(from_bytes, from_path, "{name}");
            assert!(!from_bytes.is_empty(), "{name}");
            read += 1;
        }
        assert_eq!(read, 8);
        let e = read_single(Path::new("x.ply"), Format::Ply, b"not a ply").unwrap_err();
        assert!(e.to_string().contains("x.ply"), "{e}");
    }

    #[test]
    fn malformed_and_empty_files_are_errors_naming_the_file() {
        let e = index_all(b"ITEM: TIMESTEP\nnot a number\n", Format::Lammps, 64).unwrap_err();
        assert!(e.to_string().contains("t.dump"), "{e}");
        let e = index_all(b"", Format::Lammps, 64);
        assert!(e.is_ok_and(|i| i.frames() == 0 && i.is_done()));
        let e = ChunkIndex::new(Path::new("a.ply"), Format::Ply, 10).unwrap_err();
        assert!(e.to_string().contains("not a text trajectory"), "{e}");
    }
}
