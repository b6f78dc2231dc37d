//! Particle files opened in the page, from the browser's `File` (a file
//! picker or a drop), never read whole: a text trajectory (LAMMPS dump,
//! XYZ) is indexed range by range with `File.slice` and each frame read
//! when shown, through `jostle::io::chunks` — the same scanners and
//! parsers as `jostle info` and `jostle view`.

use std::path::Path;

use jostle::io::chunks::ChunkIndex;
use jostle::io::{Format, Frame};
use wasm_bindgen::prelude::*;
use wasm_bindgen_futures::JsFuture;

use crate::app::js;

/// Bytes read to guess a format from the content.
const SNIFF: u64 = 4096;

/// A particle file the page has opened.
#[wasm_bindgen]
pub struct ParticleFile {
    file: web_sys::File,
    name: String,
    format: Format,
    index: ChunkIndex,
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
                         bytes): the page opens LAMMPS dumps and XYZ files"
                    ))
                })?
            }
        };
        if !matches!(format, Format::Lammps | Format::Xyz) {
            return Err(js(format!(
                "{name}: {} files do not open in the page yet, only LAMMPS dumps and XYZ \
                 trajectories; `jostle view {name}` opens it, or `jostle convert {name} \
                 out.dump` makes a dump of it",
                format.name()
            )));
        }
        let index = ChunkIndex::new(Path::new(&name), format, size).map_err(js)?;
        let mut opened = ParticleFile {
            file,
            name,
            format,
            index,
        };
        while opened.index.frames() == 0 && opened.index_more().await? {}
        if opened.index.frames() == 0 {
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
        let Some((start, end)) = self.index.want() else {
            return Ok(false);
        };
        let bytes = read_range(&self.file, start, end).await?;
        self.index.feed(&bytes).map_err(js)?;
        Ok(!self.index.is_done())
    }

    /// Reads frame `k` (counted from 0).
    pub async fn read(&self, k: usize) -> Result<FileFrame, JsValue> {
        let (start, end, _) = self.index.frame_range(k).ok_or_else(|| {
            js(format!(
                "{} has {} frames known: frame {k} is not one of them",
                self.name,
                self.index.frames()
            ))
        })?;
        let bytes = read_range(&self.file, start, end).await?;
        let frame = self.index.read_frame(k, &bytes).map_err(js)?;
        Ok(FileFrame { frame, index: k })
    }

    /// The file's state as JSON: name, format, frames known, whether
    /// indexing is done, bytes scanned of the size, and a truncated last
    /// frame's message.
    pub fn describe(&self) -> String {
        serde_json::json!({
            "name": self.name,
            "format": self.format.name(),
            "frames": self.index.frames(),
            "indexed": self.index.is_done(),
            "scanned": self.index.scanned(),
            "size": self.index.size(),
            "problem": self.index.problem(),
        })
        .to_string()
    }
}
