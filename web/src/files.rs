//! Particle files opened in the page, from the browser's `File` (a file
//! picker or a drop): a text trajectory (LAMMPS dump, XYZ) is never read
//! whole — it is indexed range by range with `File.slice` and each frame
//! read when shown; a single-frame file (PLY, VTK, VTU/VTP, CSV) is read
//! once. Both through `jostle::io::chunks`, the same scanners and parsers
//! as `jostle info` and `jostle view`.

use std::path::Path;

use jostle::io::chunks::{self, ChunkIndex};
use jostle::io::{Format, Frame};
use wasm_bindgen::prelude::*;
use wasm_bindgen_futures::JsFuture;

use crate::app::js;

/// Bytes read to guess a format from the content.
const SNIFF: u64 = 4096;

/// The largest single-frame file the page reads (whole): 1 GiB.
const MAX_SINGLE: u64 = 1 << 30;

/// How a file's frames are reached.
enum Frames {
    /// A text trajectory, indexed range by range.
    Indexed(ChunkIndex),
    /// A single-frame file, read whole at `open`.
    Single(Frame),
}

/// A particle file the page has opened.
#[wasm_bindgen]
pub struct ParticleFile {
    file: web_sys::File,
    name: String,
    format: Format,
    size: u64,
    frames: Frames,
}

/// One frame read from a [`ParticleFile`], for `App::show_frame`.
#[wasm_bindgen]
pub struct FileFrame {
    pub(crate) frame: Frame,
    pub(crate) index: usize,
}

#[wasm_bindgen]
impl FileFrame {
    /// Its numeric columns, for the colour choice.
    pub fn columns(&self) -> Vec<String> {
        self.frame.numeric_columns()
    }

    /// Particles in it.
    pub fn len(&self) -> usize {
        self.frame.len()
    }

    pub fn is_empty(&self) -> bool {
        self.frame.is_empty()
    }
}

/// `[start, end)` of `file`'s bytes.
async fn read_range(file: &web_sys::File, start: u64, end: u64) -> Result<Vec<u8>, JsValue> {
    let blob = file.slice_with_f64_and_f64(start as f64, end as f64)?;
    let buffer = JsFuture::from(blob.array_buffer()).await?;
    Ok(js_sys::Uint8Array::new(&buffer).to_vec())
}

#[wasm_bindgen]
impl ParticleFile {
    /// Opens `file` and finds its first frame. The format comes from the
    /// name's extension, else from the first bytes. Rejects with a message
    /// naming the file and the problem.
    pub async fn open(file: web_sys::File) -> Result<ParticleFile, JsValue> {
        let name = file.name();
        let size = file.size() as u64;
        let format = match Format::from_extension(Path::new(&name)) {
            Some(f) => f,
            None => {
                let head = read_range(&file, 0, size.min(SNIFF)).await?;
                Format::sniff(&head).ok_or_else(|| {
                    js(format!(
                        "{name}: not a particle file jostle knows (by its name or its first \
                         bytes): the page opens LAMMPS dumps, XYZ, PLY, VTK (.vtk, .vtu, .vtp) \
                         and CSV"
                    ))
                })?
            }
        };
        let frames = match format {
            Format::Lammps | Format::Xyz => {
                Frames::Indexed(ChunkIndex::new(Path::new(&name), format, size).map_err(js)?)
            }
            Format::Pvd => {
                return Err(js(format!(
                    "{name}: a .pvd names other files, which a page given one file cannot \
                     reach: open one of its .vtp/.vtu frames, or `jostle convert {name} \
                     out.dump` and open the dump"
                )));
            }
            _ if size > MAX_SINGLE => {
                return Err(js(format!(
                    "{name}: {size} bytes; the page reads a single-frame file whole and takes \
                     up to {MAX_SINGLE}: `jostle view {name}` opens it"
                )));
            }
            _ => {
                let bytes = read_range(&file, 0, size).await?;
                Frames::Single(chunks::read_single(Path::new(&name), format, &bytes).map_err(js)?)
            }
        };
        let mut opened = ParticleFile {
            file,
            name,
            format,
            size,
            frames,
        };
        while opened.count() == 0 && opened.index_more().await? {}
        if opened.count() == 0 {
            return Err(js(format!(
                "{}: no frames (the file is empty)",
                opened.name
            )));
        }
        Ok(opened)
    }

    /// Indexes the next range of the file; resolves to whether there is
    /// more to index.
    pub async fn index_more(&mut self) -> Result<bool, JsValue> {
        let Frames::Indexed(index) = &mut self.frames else {
            return Ok(false);
        };
        let Some((start, end)) = index.want() else {
            return Ok(false);
        };
        let bytes = read_range(&self.file, start, end).await?;
        index.feed(&bytes).map_err(js)?;
        Ok(!index.is_done())
    }

    /// Reads frame `k` (counted from 0).
    pub async fn read(&self, k: usize) -> Result<FileFrame, JsValue> {
        let missing = || {
            js(format!(
                "{} has {} frames known: frame {k} is not one of them",
                self.name,
                self.count()
            ))
        };
        let frame = match &self.frames {
            Frames::Single(frame) if k == 0 => frame.clone(),
            Frames::Single(_) => return Err(missing()),
            Frames::Indexed(index) => {
                let (start, end, _) = index.frame_range(k).ok_or_else(missing)?;
                let bytes = read_range(&self.file, start, end).await?;
                index.read_frame(k, &bytes).map_err(js)?
            }
        };
        Ok(FileFrame { frame, index: k })
    }

    /// The file's state as JSON: name, format, frames known, whether
    /// indexing is done, bytes scanned of the size, and a truncated last
    /// frame's message.
    pub fn describe(&self) -> String {
        let (indexed, scanned, problem) = match &self.frames {
            Frames::Indexed(i) => (i.is_done(), i.scanned(), i.problem()),
            Frames::Single(_) => (true, self.size, None),
        };
        serde_json::json!({
            "name": self.name,
            "format": self.format.name(),
            "frames": self.count(),
            "indexed": indexed,
            "scanned": scanned,
            "size": self.size,
            "problem": problem,
        })
        .to_string()
    }
}

impl ParticleFile {
    /// Frames known.
    fn count(&self) -> usize {
        match &self.frames {
            Frames::Indexed(i) => i.frames(),
            Frames::Single(_) => 1,
        }
    }
}
