//! Particle files opened in the page, from the browser's `File` (a file
//! picker or a drop): a text trajectory (LAMMPS dump, XYZ) is never read
//! whole — it is indexed range by range with `File.slice` and each frame
//! read when shown; a single-frame file (PLY, VTK, VTU/VTP, CSV) is read
//! once. Both through `jostle::io::chunks`, the same scanners and parsers
//! as `jostle info` and `jostle view`. A `.pvd` series or a parallel
//! `.pvtu`/`.pvtp` names other files, so it comes with them (a folder, or
//! several files picked or dropped): [`ParticleFile::open_set`] finds the
//! files it names among them, and each frame is read when shown.

use std::path::{Component, Path, PathBuf};

use jostle::io::chunks::{self, ChunkIndex};
use jostle::io::vtk::{self, SeriesEntry};
use jostle::io::{Format, Frame};
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;
use wasm_bindgen_futures::JsFuture;

use crate::js;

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
    /// A `.pvd` series' datasets (or one parallel file), each read from
    /// the files given with it when shown.
    Series(Vec<SeriesEntry>, FileSet),
}

/// Files given together, each by the path it came with (a folder's
/// `webkitRelativePath`, a dropped folder entry's path, else its name).
struct FileSet {
    files: Vec<(String, web_sys::File)>,
}

/// `path` with `.` and `..` resolved, `/`-separated.
fn normalize(path: &Path) -> String {
    let mut parts: Vec<String> = Vec::new();
    for c in path.components() {
        match c {
            Component::Normal(p) => parts.push(p.to_string_lossy().into_owned()),
            Component::ParentDir => {
                parts.pop();
            }
            _ => {}
        }
    }
    parts.join("/")
}

impl FileSet {
    /// The file at `wanted` (resolved against the file that names it): the
    /// one given with that path, else the only one with its name.
    fn find(&self, wanted: &Path, named_by: &str) -> Result<&web_sys::File, JsValue> {
        let want = normalize(wanted);
        if let Some((_, f)) = self
            .files
            .iter()
            .find(|(p, _)| normalize(Path::new(p)) == want)
        {
            return Ok(f);
        }
        let name = wanted
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let same: Vec<&(String, web_sys::File)> = self
            .files
            .iter()
            .filter(|(_, f)| f.name() == name)
            .collect();
        match same.as_slice() {
            [(_, f)] => Ok(f),
            [] => Err(js(format!(
                "{named_by} names {want}, which is not among the {} files given: open the \
                 folder that holds {named_by} (the folder button), or pick or drop it together \
                 with every file it names",
                self.files.len()
            ))),
            _ => Err(js(format!(
                "{named_by} names {want}, and {} files given are called {name}: open the \
                 folder that holds {named_by} instead",
                same.len()
            ))),
        }
    }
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
                    "{name}: a .pvd names other files, which the page cannot reach from this \
                     one: open the folder that holds it (the folder button), or pick or drop \
                     it together with the files it names"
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

    /// Opens files given together (`files`, each with its path in
    /// `paths`): a `.pvd` series and the datasets it names, or a parallel
    /// `.pvtu`/`.pvtp` and its pieces; one particle file alone is
    /// [`ParticleFile::open`]. Rejects with what is missing or ambiguous.
    pub async fn open_set(
        files: js_sys::Array,
        paths: Vec<String>,
    ) -> Result<ParticleFile, JsValue> {
        let files: Vec<web_sys::File> = files
            .iter()
            .map(|f| f.dyn_into::<web_sys::File>())
            .collect::<Result<_, _>>()
            .map_err(|_| js("open_set takes File objects"))?;
        if files.len() != paths.len() {
            return Err(js("open_set takes one path per file"));
        }
        let set = FileSet {
            files: paths.into_iter().zip(files).collect(),
        };
        let with_ext = |exts: &[&str]| -> Vec<usize> {
            (0..set.files.len())
                .filter(|&k| {
                    let ext = Path::new(&set.files[k].0)
                        .extension()
                        .map(|e| e.to_string_lossy().to_ascii_lowercase());
                    ext.is_some_and(|e| exts.contains(&e.as_str()))
                })
                .collect()
        };
        let roots = {
            let pvd = with_ext(&["pvd"]);
            if pvd.is_empty() {
                with_ext(&["pvtu", "pvtp"])
            } else {
                pvd
            }
        };
        let root = match roots.as_slice() {
            [k] => *k,
            [] => {
                let particles: Vec<usize> = (0..set.files.len())
                    .filter(|&k| Format::from_extension(Path::new(&set.files[k].0)).is_some())
                    .collect();
                return match particles.as_slice() {
                    [k] => ParticleFile::open(set.files[*k].1.clone()).await,
                    [] if set.files.len() == 1 => ParticleFile::open(set.files[0].1.clone()).await,
                    _ => Err(js(format!(
                        "{} files given, {} of them particle files, and no .pvd series among \
                         them: open one file, or a folder with one .pvd",
                        set.files.len(),
                        particles.len()
                    ))),
                };
            }
            many => {
                let names: Vec<&str> = many
                    .iter()
                    .take(5)
                    .map(|&k| set.files[k].0.as_str())
                    .collect();
                return Err(js(format!(
                    "{} series among the files given ({}{}): open a folder with one, or pick \
                     one with its files",
                    many.len(),
                    names.join(", "),
                    if many.len() > 5 { ", …" } else { "" }
                )));
            }
        };
        let (path, file) = set.files[root].clone();
        let size = file.size() as u64;
        let entries = if path.to_ascii_lowercase().ends_with(".pvd") {
            if size > vtk::MAX_PVD {
                return Err(js(format!(
                    "{path}: {size} bytes, over the {}-byte limit for a .pvd",
                    vtk::MAX_PVD
                )));
            }
            let text = String::from_utf8(read_range(&file, 0, size).await?)
                .map_err(|_| js(format!("{path}: not UTF-8 XML text")))?;
            vtk::pvd_entries(Path::new(&path), &text).map_err(js)?
        } else {
            vec![SeriesEntry {
                time: 0.0,
                file: PathBuf::from(&path),
            }]
        };
        // Every dataset is there before the first is shown.
        for e in &entries {
            set.find(&e.file, &path)?;
        }
        let opened = ParticleFile {
            file,
            format: Format::from_extension(Path::new(&path)).unwrap_or(Format::Pvd),
            name: path,
            size,
            frames: Frames::Series(entries, set),
        };
        // The first frame now, so a bad dataset is reported at open.
        opened.read(0).await?;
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
            Frames::Series(entries, set) => {
                let entry = entries.get(k).ok_or_else(missing)?;
                read_dataset(set, &entry.file, &self.name).await?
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
            Frames::Single(_) | Frames::Series(..) => (true, self.size, None),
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
            Frames::Series(entries, _) => entries.len(),
        }
    }
}

/// A series' dataset at `path` (named by `named_by`): a serial VTK file,
/// or a parallel one with its pieces, each found in `set` and read whole.
async fn read_dataset(set: &FileSet, path: &Path, named_by: &str) -> Result<Frame, JsValue> {
    let shown = path.display().to_string();
    let read_whole = |file: &web_sys::File, name: &str| {
        let size = file.size() as u64;
        let file = file.clone();
        let name = name.to_string();
        async move {
            if size > MAX_SINGLE {
                return Err(js(format!(
                    "{name}: {size} bytes; the page reads a dataset whole and takes up to \
                     {MAX_SINGLE}: `jostle view` opens it"
                )));
            }
            read_range(&file, 0, size).await
        }
    };
    let bytes = read_whole(set.find(path, named_by)?, &shown).await?;
    let format = Format::from_extension(path).ok_or_else(|| {
        js(format!(
            "{named_by} names {shown}, which is not a VTK file jostle reads (.vtu, .vtp, .pvtu, \
             .pvtp, .vtk)"
        ))
    })?;
    if !matches!(format, Format::Vtu | Format::Vtp) {
        return chunks::read_single(path, format, &bytes).map_err(js);
    }
    let Some(pieces) = vtk::parallel_pieces(path, &bytes).map_err(js)? else {
        return chunks::read_single(path, format, &bytes).map_err(js);
    };
    let mut loaded = Vec::new();
    for piece in pieces {
        let data = read_whole(set.find(&piece, &shown)?, &piece.display().to_string()).await?;
        loaded.push((piece, data));
    }
    vtk::read_xml_with(path, &bytes, &mut |p: &Path| {
        loaded
            .iter()
            .position(|(q, _)| q == p)
            .map(|k| std::mem::take(&mut loaded[k].1))
            .ok_or_else(|| jostle::Error::invalid(format!("{}: piece not loaded", p.display())))
    })
    .map_err(js)
}
