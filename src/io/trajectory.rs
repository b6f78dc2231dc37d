//! Trajectories: any supported file opened as a sequence of frames, and
//! frames written out one at a time.
//!
//! Text trajectories (LAMMPS dumps, XYZ) are indexed once — the byte
//! offset and line of every frame — by a background thread that skips
//! atom lines without parsing them, so a file of tens of GB opens as soon
//! as its first frame is found; frames are then read on demand. A `.pvd`
//! series is a list of files; the other formats hold one frame.

use std::fs::File;
use std::io::{BufReader, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

use super::format::Format;
use super::frame::{Frame, SimBox};
use super::text::{Lines, Scan, io_error};
use super::{csv_frame, lammps, ply, vtk, xyz};
use crate::Error;

/// Where a frame starts in a text trajectory.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameStart {
    pub offset: u64,
    /// Lines before the frame (its first line is `line + 1`).
    pub line: u64,
}

#[derive(Debug, Default)]
struct IndexState {
    frames: Vec<FrameStart>,
    done: bool,
    /// Why indexing stopped early: a truncated last frame (a warning) or a
    /// malformed header (the frames before it still load).
    problem: Option<String>,
}

/// The frame index of a text trajectory, filled by a background thread.
#[derive(Debug)]
pub struct Index {
    state: Mutex<IndexState>,
    changed: Condvar,
    /// Bytes indexed so far, and the file's size (which grows while a
    /// followed file is written).
    pub scanned: AtomicU64,
    pub total: AtomicU64,
    cancel: AtomicBool,
    /// Keep watching the file for new frames at its end.
    follow: bool,
}

impl Index {
    fn lock(&self) -> std::sync::MutexGuard<'_, IndexState> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
}

fn build_index(path: PathBuf, format: Format, index: Arc<Index>) {
    let result = (|| -> Result<(), Error> {
        let file = File::open(&path).map_err(|e| io_error(&path, e))?;
        let mut lines = Lines::new(BufReader::with_capacity(1 << 20, file), 0, 0);
        loop {
            if index.cancel.load(Ordering::Relaxed) {
                return Ok(());
            }
            let start = FrameStart {
                offset: lines.offset,
                line: lines.line,
            };
            let frame = index.lock().frames.len();
            let scan = match format {
                Format::Lammps => lammps::skip_frame(&mut lines, &path, frame)?,
                _ => xyz::skip_frame(&mut lines, &path, frame)?,
            };
            index.scanned.store(lines.offset, Ordering::Relaxed);
            match scan {
                Scan::Frame => {
                    index.lock().frames.push(start);
                    index.changed.notify_all();
                }
                Scan::End | Scan::Truncated(_) if index.follow => {
                    // The end, or a frame still being written: wait for the
                    // file to grow, then read this frame again from its start.
                    let seen = lines.offset;
                    loop {
                        if index.cancel.load(Ordering::Relaxed) {
                            return Ok(());
                        }
                        std::thread::sleep(Duration::from_millis(200));
                        let len = std::fs::metadata(&path).map_or(0, |m| m.len());
                        index.total.store(len, Ordering::Relaxed);
                        if len > seen {
                            break;
                        }
                    }
                    let mut file = File::open(&path).map_err(|e| io_error(&path, e))?;
                    file.seek(SeekFrom::Start(start.offset))
                        .map_err(|e| io_error(&path, e))?;
                    lines = Lines::new(
                        BufReader::with_capacity(1 << 20, file),
                        start.offset,
                        start.line,
                    );
                }
                Scan::End => return Ok(()),
                Scan::Truncated(msg) => {
                    index.lock().problem = Some(msg);
                    return Ok(());
                }
            }
        }
    })();
    let mut s = index.lock();
    if let Err(e) = result {
        s.problem = Some(e.to_string());
    }
    s.done = true;
    drop(s);
    index.changed.notify_all();
}

enum Source {
    Indexed(Arc<Index>),
    Series(Vec<vtk::SeriesEntry>),
    Single,
}

/// A particle file opened for reading, one frame at a time. Cheap to
/// clone and `Send`, so frames can be read on other threads (the viewer
/// reads the next frame while it shows this one); the index stops when
/// the last clone is dropped.
#[derive(Clone)]
pub struct Trajectory {
    inner: Arc<Inner>,
}

struct Inner {
    path: PathBuf,
    format: Format,
    source: Source,
    len: u64,
}

impl Drop for Inner {
    fn drop(&mut self) {
        if let Source::Indexed(i) = &self.source {
            i.cancel.store(true, Ordering::Relaxed);
        }
    }
}

impl Trajectory {
    /// Opens `path` (format from `format`, the extension, or the content)
    /// and returns once its first frame is known.
    pub fn open(path: &Path, format: Option<Format>) -> Result<Self, Error> {
        Self::open_with(path, format, false)
    }

    /// [`open`](Self::open), then keep watching a text trajectory for
    /// frames appended to it (a simulation still writing): the index never
    /// completes while the trajectory is open. Other formats open as usual.
    pub fn open_following(path: &Path, format: Option<Format>) -> Result<Self, Error> {
        Self::open_with(path, format, true)
    }

    fn open_with(path: &Path, format: Option<Format>, follow: bool) -> Result<Self, Error> {
        let meta = std::fs::metadata(path).map_err(|e| {
            Error::invalid(format!(
                "cannot open {}: {e} (check the path)",
                path.display()
            ))
        })?;
        if meta.is_dir() {
            return Err(Error::invalid(format!(
                "{} is a folder, not a particle file",
                path.display()
            )));
        }
        let format = Format::for_input(path, format)?;
        let source = match format {
            Format::Lammps | Format::Xyz => {
                let index = Arc::new(Index {
                    state: Mutex::default(),
                    changed: Condvar::new(),
                    scanned: AtomicU64::new(0),
                    total: AtomicU64::new(meta.len()),
                    cancel: AtomicBool::new(false),
                    follow,
                });
                let (p, i) = (path.to_path_buf(), index.clone());
                std::thread::Builder::new()
                    .name("jostle index".into())
                    .spawn(move || build_index(p, format, i))
                    .map_err(|e| Error::Io {
                        path: path.to_path_buf(),
                        source: e,
                    })?;
                Source::Indexed(index)
            }
            Format::Pvd => Source::Series(vtk::read_pvd(path)?),
            _ => Source::Single,
        };
        let t = Trajectory {
            inner: Arc::new(Inner {
                path: path.to_path_buf(),
                format,
                source,
                len: meta.len(),
            }),
        };
        if let Source::Indexed(index) = &t.inner.source {
            let mut s = index.lock();
            while s.frames.is_empty() && !s.done {
                s = index.changed.wait(s).unwrap_or_else(|p| p.into_inner());
            }
            if s.frames.is_empty() {
                return Err(Error::invalid(s.problem.clone().unwrap_or_else(|| {
                    format!("{}: no frames (the file is empty)", path.display())
                })));
            }
        }
        Ok(t)
    }

    pub fn path(&self) -> &Path {
        &self.inner.path
    }

    pub fn format(&self) -> Format {
        self.inner.format
    }

    /// Frames known so far (all of them once [`is_indexed`](Self::is_indexed)).
    pub fn frames_known(&self) -> usize {
        match &self.inner.source {
            Source::Indexed(i) => i.lock().frames.len(),
            Source::Series(s) => s.len(),
            Source::Single => 1,
        }
    }

    /// Whether every frame has been found.
    pub fn is_indexed(&self) -> bool {
        match &self.inner.source {
            Source::Indexed(i) => i.lock().done,
            _ => true,
        }
    }

    /// Indexing progress: bytes scanned and file size.
    pub fn index_progress(&self) -> (u64, u64) {
        match &self.inner.source {
            Source::Indexed(i) => (
                i.scanned.load(Ordering::Relaxed),
                i.total.load(Ordering::Relaxed),
            ),
            _ => (self.inner.len, self.inner.len),
        }
    }

    /// Why the index stopped before the end of the file, if it did: a
    /// truncated final frame or a malformed frame header. The frames
    /// before it load.
    pub fn problem(&self) -> Option<String> {
        match &self.inner.source {
            Source::Indexed(i) => i.lock().problem.clone(),
            _ => None,
        }
    }

    /// Waits for the whole index, with a progress bar on stderr after a
    /// moment (unless `quiet`); returns the frame count (at once, with the
    /// frames so far, for a followed file).
    pub fn wait_indexed(&self, quiet: bool) -> usize {
        let Source::Indexed(index) = &self.inner.source else {
            return self.frames_known();
        };
        if index.follow {
            // A followed file has no end to wait for.
            return self.frames_known();
        }
        let mut bar: Option<indicatif::ProgressBar> = None;
        let started = std::time::Instant::now();
        let mut s = index.lock();
        while !s.done {
            let (g, _) = index
                .changed
                .wait_timeout(s, Duration::from_millis(100))
                .unwrap_or_else(|p| p.into_inner());
            s = g;
            if !quiet && bar.is_none() && started.elapsed() > Duration::from_millis(500) {
                let b = indicatif::ProgressBar::new(index.total.load(Ordering::Relaxed));
                b.set_style(
                    indicatif::ProgressStyle::with_template(
                        "indexing {msg} [{bar:30}] {bytes}/{total_bytes} {bytes_per_sec} eta {eta}",
                    )
                    .expect("valid template")
                    .progress_chars("=> "),
                );
                b.set_message(self.inner.path.display().to_string());
                bar = Some(b);
            }
            if let Some(b) = &bar {
                b.set_position(index.scanned.load(Ordering::Relaxed));
            }
        }
        if let Some(b) = bar {
            b.finish_and_clear();
        }
        s.frames.len()
    }

    /// Reads frame `k` (waiting for the index to reach it).
    pub fn read(&self, k: usize) -> Result<Frame, Error> {
        let out_of_range = |n: usize| {
            Error::invalid(format!(
                "{} has {n} frame{}: frame {k} does not exist (frames count from 0)",
                self.inner.path.display(),
                if n == 1 { "" } else { "s" }
            ))
        };
        match &self.inner.source {
            Source::Single => {
                if k != 0 {
                    return Err(out_of_range(1));
                }
                read_single(&self.inner.path, self.inner.format)
            }
            Source::Series(entries) => {
                let e = entries.get(k).ok_or_else(|| out_of_range(entries.len()))?;
                let format = match Format::from_extension(&e.file) {
                    Some(f @ (Format::Vtk | Format::Vtp)) => f,
                    _ => Format::Vtu,
                };
                let mut f = read_single(&e.file, format).map_err(|err| {
                    Error::invalid(format!(
                        "{}: frame {k} ({}): {err}",
                        self.inner.path.display(),
                        e.file.display()
                    ))
                })?;
                f.time = f.time.or(Some(e.time));
                Ok(f)
            }
            Source::Indexed(index) => {
                let start = {
                    let mut s = index.lock();
                    while s.frames.len() <= k && !s.done {
                        s = index.changed.wait(s).unwrap_or_else(|p| p.into_inner());
                    }
                    match s.frames.get(k) {
                        Some(st) => *st,
                        None => {
                            let mut e = out_of_range(s.frames.len()).to_string();
                            if let Some(p) = &s.problem {
                                e += &format!(" ({p})");
                            }
                            return Err(Error::invalid(e));
                        }
                    }
                };
                let mut file =
                    File::open(&self.inner.path).map_err(|e| io_error(&self.inner.path, e))?;
                file.seek(SeekFrom::Start(start.offset))
                    .map_err(|e| io_error(&self.inner.path, e))?;
                // The size now: a followed file grows.
                let size = file.metadata().map_or(self.inner.len, |m| m.len());
                let budget = size.saturating_sub(start.offset);
                let mut lines = Lines::new(
                    BufReader::with_capacity(1 << 20, file),
                    start.offset,
                    start.line,
                );
                match self.inner.format {
                    Format::Lammps => lammps::read_frame(&mut lines, &self.inner.path, k, budget),
                    _ => xyz::read_frame(&mut lines, &self.inner.path, k, budget),
                }
            }
        }
    }
}

fn read_single(path: &Path, format: Format) -> Result<Frame, Error> {
    match format {
        Format::Ply => ply::read(path),
        Format::Vtk => vtk::read_legacy(path),
        Format::Vtu | Format::Vtp => vtk::read_xml(path),
        Format::Csv => csv_frame::read(path),
        // Multi-frame formats are indexed (`Source::Indexed`, `Series`);
        // series entries are VTK files.
        Format::Lammps | Format::Xyz | Format::Pvd => {
            unreachable!("{} is never read as one frame", format.name())
        }
    }
}

/// Writes one single-frame file atomically; returns the text columns the
/// format could not hold.
/// One frame written in pieces, one a process (ParaView's parallel XML:
/// a `.pvtp` over `.vtp` pieces, or a `.pvtu` over `.vtu` ones): the
/// pieces' format when `path` names such a file.
pub fn parallel_output(path: &Path) -> Option<Format> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("pvtp") => Some(Format::Vtp),
        Some("pvtu") => Some(Format::Vtu),
        _ => None,
    }
}

/// Piece `rank` of the parallel file at `path` (`.pvtp`/`.pvtu`): in the
/// folder named after it, `x/x_p{rank}.vtp` beside `x.pvtp`.
pub fn parallel_piece_path(path: &Path, rank: usize) -> PathBuf {
    let dir = path.with_extension("");
    let stem = dir
        .file_name()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "piece".into());
    let ext = parallel_output(path).unwrap_or(Format::Vtp).name();
    dir.join(format!("{stem}_p{rank}.{ext}"))
}

/// Writes piece `rank` of the parallel file at `path` (atomically); every
/// process writes its own before one lists them
/// ([`write_parallel_file`]).
pub fn write_parallel_piece(path: &Path, rank: usize, piece: &Frame) -> Result<(), Error> {
    let Some(format) = parallel_output(path) else {
        return Err(Error::invalid(format!(
            "{}: pieces belong to a .pvtp or .pvtu file",
            path.display()
        )));
    };
    piece.validate("the piece to write")?;
    let file = parallel_piece_path(path, rank);
    if let Some(dir) = file.parent() {
        std::fs::create_dir_all(dir).map_err(|e| io_error(dir, e))?;
    }
    write_file(&file, format, piece, false).map(drop)
}

/// Writes the parallel file at `path` over the `pieces` pieces the
/// processes wrote ([`write_parallel_piece`]), atomically; `template` has
/// their columns.
pub fn write_parallel_file(path: &Path, template: &Frame, pieces: usize) -> Result<(), Error> {
    let dir = path.parent().unwrap_or(Path::new(""));
    let sources: Vec<String> = (0..pieces)
        .map(|r| {
            let p = parallel_piece_path(path, r);
            p.strip_prefix(dir)
                .unwrap_or(&p)
                .to_string_lossy()
                .replace('\\', "/")
        })
        .collect();
    let mut temp = super::temp_beside(path)?;
    let w = temp.as_file_mut();
    match parallel_output(path) {
        Some(Format::Vtu) => vtk::write_pvtu(template, &sources, w),
        _ => vtk::write_pvtp(template, &sources, w),
    }
    .map_err(|e| io_error(path, e))?;
    super::persist(temp, path)
}

fn write_file(
    path: &Path,
    format: Format,
    frame: &Frame,
    ascii: bool,
) -> Result<Vec<String>, Error> {
    let mut temp = super::temp_beside(path)?;
    let io = |e: std::io::Error| io_error(path, e);
    let dropped = {
        let mut w = std::io::BufWriter::with_capacity(1 << 20, temp.as_file_mut());
        let dropped = match format {
            Format::Ply => ply::write(frame, ascii, &mut w).map_err(io)?,
            Format::Vtk => vtk::write_legacy(frame, ascii, &mut w).map_err(io)?,
            Format::Vtu => vtk::write_vtu(frame, ascii, &mut w).map_err(io)?,
            Format::Vtp => vtk::write_vtp(frame, ascii, &mut w).map_err(io)?,
            Format::Csv => {
                csv_frame::write(frame, &mut w).map_err(io)?;
                Vec::new()
            }
            _ => unreachable!("text trajectories are written by TrajectoryWriter::write"),
        };
        w.flush().map_err(io)?;
        dropped
    };
    super::persist(temp, path)?;
    Ok(dropped)
}

/// Reads frame `k` of any file (for `run --init`, say).
pub fn read_frame(path: &Path, format: Option<Format>, k: usize) -> Result<Frame, Error> {
    Trajectory::open(path, format)?.read(k)
}

/// How [`TrajectoryWriter`] commits frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Commit {
    /// Each frame is flushed to the destination as it is written, so an
    /// interrupted run keeps every finished frame (`run --save-every`).
    PerFrame,
    /// Nothing appears at the destination until [`TrajectoryWriter::finish`]
    /// (`convert`).
    AtEnd,
}

/// Options for writing.
#[derive(Clone, Copy, Debug, Default)]
pub struct WriteOptions {
    /// ASCII rather than binary, for formats with both (PLY, VTK, VTU, VTP).
    pub ascii: bool,
    /// LAMMPS dumps: write each frame's simulated time as `ITEM: TIME`
    /// (LAMMPS' `dump_modify time yes`). Off by default: MDAnalysis 2.11
    /// refuses such dumps, and OVITO, LAMMPS and jostle read them either way.
    pub dump_time: bool,
}

/// Frames written to a file one at a time.
pub struct TrajectoryWriter {
    path: PathBuf,
    format: Format,
    commit: Commit,
    options: WriteOptions,
    frames: usize,
    /// Text trajectories: the open file (a temporary one under `AtEnd`).
    file: Option<FileOut>,
    /// `.pvd`: the folder of frame files and the entries so far.
    series: Vec<(f64, String)>,
    /// Text columns a format could not hold, reported once.
    dropped: Vec<String>,
    /// Set by [`finish`](Self::finish); a writer dropped before it under
    /// [`Commit::AtEnd`] removes the `.pvd` frame files it wrote.
    finished: bool,
}

impl Drop for TrajectoryWriter {
    fn drop(&mut self) {
        if self.finished || self.commit != Commit::AtEnd || self.format != Format::Pvd {
            return;
        }
        let dir = Self::series_dir(&self.path);
        for (_, name) in &self.series {
            if let Some(file) = Path::new(name).file_name() {
                let _ = std::fs::remove_file(dir.join(file));
            }
        }
        // Only if empty: never a folder that held anything else.
        let _ = std::fs::remove_dir(&dir);
    }
}

enum FileOut {
    Direct(File),
    Temp(tempfile::NamedTempFile),
}

impl FileOut {
    fn file(&mut self) -> &mut File {
        match self {
            FileOut::Direct(f) => f,
            FileOut::Temp(t) => t.as_file_mut(),
        }
    }
}

impl TrajectoryWriter {
    /// Prepares to write `path`; fails now if its folder is missing or not
    /// writable, or the format cannot be told.
    pub fn create(
        path: &Path,
        format: Option<Format>,
        commit: Commit,
        options: WriteOptions,
    ) -> Result<Self, Error> {
        let format = Format::for_output(path, format)?;
        drop(super::temp_beside(path)?);
        Ok(TrajectoryWriter {
            path: path.to_path_buf(),
            format,
            commit,
            options,
            frames: 0,
            file: None,
            series: Vec::new(),
            dropped: Vec::new(),
            finished: false,
        })
    }

    pub fn format(&self) -> Format {
        self.format
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Frames written so far.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// The folder a `.pvd` keeps its frame files in: `NAME/` beside
    /// `NAME.pvd`.
    pub fn series_dir(path: &Path) -> PathBuf {
        path.with_extension("")
    }

    /// Writes one frame.
    pub fn write(&mut self, frame: &Frame) -> Result<(), Error> {
        frame.validate("the frame to write")?;
        match self.format {
            Format::Lammps | Format::Xyz => {
                let mut bytes = Vec::new();
                if self.format == Format::Lammps {
                    lammps::write_frame(frame, self.frames, self.options.dump_time, &mut bytes)?;
                } else {
                    xyz::write_frame(frame, &mut bytes)?;
                }
                self.append(&bytes)?;
                self.flush_frame()?;
            }
            Format::Pvd => {
                let dir = Self::series_dir(&self.path);
                std::fs::create_dir_all(&dir).map_err(|e| io_error(&dir, e))?;
                let stem = Self::series_stem(&dir);
                // PolyData pieces: ParaView reads either kind, OVITO reads
                // particles only from PolyData (its VTU reader makes meshes).
                let name = format!("{stem}_{:06}.vtp", self.frames);
                let file = dir.join(&name);
                self.write_single(&file, Format::Vtp, frame)?;
                let time = frame
                    .time
                    .or(frame.timestep.map(|t| t as f64))
                    .unwrap_or(self.frames as f64);
                self.series.push((time, format!("{stem}/{name}")));
                if self.commit == Commit::PerFrame {
                    self.write_pvd()?;
                }
            }
            single => {
                if self.frames > 0 {
                    return Err(Error::invalid(format!(
                        "{} is a {} file, which holds one frame: write trajectories as .dump, \
                         .xyz or .pvd",
                        self.path.display(),
                        single.name()
                    )));
                }
                let path = self.path.clone();
                self.write_single(&path, single, frame)?;
            }
        }
        self.frames += 1;
        Ok(())
    }

    fn write_single(&mut self, path: &Path, format: Format, frame: &Frame) -> Result<(), Error> {
        let dropped = write_file(path, format, frame, self.options.ascii)?;
        for d in dropped {
            if !self.dropped.contains(&d) {
                eprintln!(
                    "jostle: warning: {} holds numbers only: text column {d} is left out of {}",
                    format.name(),
                    path.display()
                );
                self.dropped.push(d);
            }
        }
        Ok(())
    }

    /// Appends bytes to a text trajectory (opening it first).
    fn append(&mut self, bytes: &[u8]) -> Result<(), Error> {
        let io = |e: std::io::Error| io_error(&self.path, e);
        if self.file.is_none() {
            self.file = Some(match self.commit {
                Commit::PerFrame => FileOut::Direct(File::create(&self.path).map_err(io)?),
                Commit::AtEnd => FileOut::Temp(super::temp_beside(&self.path)?),
            });
        }
        let f = self.file.as_mut().expect("just opened").file();
        f.write_all(bytes).map_err(|e| io_error(&self.path, e))
    }

    fn flush_frame(&mut self) -> Result<(), Error> {
        if self.commit == Commit::PerFrame
            && let Some(f) = self.file.as_mut()
        {
            f.file().flush().map_err(|e| io_error(&self.path, e))?;
        }
        Ok(())
    }

    /// A text trajectory's frame written by several processes, begun by
    /// rank 0: the header of the whole frame (`count` particles; for
    /// LAMMPS, the box `bounds`) and rank 0's `piece`. Each other piece
    /// follows as [`TrajectoryWriter::piece_rows`] made it
    /// ([`TrajectoryWriter::append_rows`]), then
    /// [`TrajectoryWriter::end_frame`].
    pub fn begin_frame(
        &mut self,
        piece: &Frame,
        count: usize,
        bounds: SimBox,
    ) -> Result<(), Error> {
        piece.validate("the frame to write")?;
        let mut bytes = Vec::new();
        match self.format {
            Format::Lammps => lammps::write_frame_as(
                piece,
                self.frames,
                self.options.dump_time,
                count,
                Some(bounds),
                &mut bytes,
            )?,
            Format::Xyz => xyz::write_frame_as(piece, count, &mut bytes)?,
            f => {
                return Err(Error::invalid(format!(
                    "{}: a {} file is not written in pieces",
                    self.path.display(),
                    f.name()
                )));
            }
        };
        self.append(&bytes)
    }

    /// Another process's rows of the frame begun by
    /// [`TrajectoryWriter::begin_frame`].
    pub fn append_rows(&mut self, rows: &[u8]) -> Result<(), Error> {
        self.append(rows)
    }

    /// Ends the frame begun by [`TrajectoryWriter::begin_frame`].
    pub fn end_frame(&mut self) -> Result<(), Error> {
        self.flush_frame()?;
        self.frames += 1;
        Ok(())
    }

    /// The rows of `piece` as a `format` trajectory holds them, without
    /// the frame's header: what a process other than rank 0 contributes
    /// to a frame written in pieces.
    pub fn piece_rows(format: Format, piece: &Frame) -> Result<Vec<u8>, Error> {
        piece.validate("the frame to write")?;
        let mut bytes = Vec::new();
        let header_lines = match format {
            Format::Lammps => {
                lammps::write_frame(piece, 0, false, &mut bytes)?;
                // Up to and including `ITEM: ATOMS …`.
                let text = &bytes[..];
                let at = memchr::memmem::find(text, b"ITEM: ATOMS").ok_or_else(|| {
                    Error::invalid("a LAMMPS frame without ITEM: ATOMS".to_string())
                })?;
                let end =
                    at + memchr::memchr(b'\n', &text[at..]).map_or(text.len() - at, |e| e + 1);
                return Ok(bytes.split_off(end));
            }
            Format::Xyz => {
                xyz::write_frame(piece, &mut bytes)?;
                2
            }
            f => {
                return Err(Error::invalid(format!(
                    "a {} file is not written in pieces",
                    f.name()
                )));
            }
        };
        let mut end = 0;
        for _ in 0..header_lines {
            end += memchr::memchr(b'\n', &bytes[end..]).map_or(bytes.len() - end, |e| e + 1);
        }
        Ok(bytes.split_off(end))
    }

    /// The file of piece `rank` of frame `k` of the `.pvd` at `path`: a
    /// run over several processes writes one piece a process.
    pub fn piece_path(path: &Path, k: usize, rank: usize) -> PathBuf {
        let dir = Self::series_dir(path);
        let stem = Self::series_stem(&dir);
        dir.join(format!("{stem}_{k:06}_p{rank}.vtp"))
    }

    fn series_stem(dir: &Path) -> String {
        dir.file_name()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| "frame".into())
    }

    /// Writes piece `rank` of frame `k` of the `.pvd` at `path`
    /// (atomically); every process writes its own before rank 0 lists them
    /// ([`TrajectoryWriter::write_pieces`]).
    pub fn write_piece(path: &Path, k: usize, rank: usize, piece: &Frame) -> Result<(), Error> {
        piece.validate("the piece to write")?;
        let dir = Self::series_dir(path);
        std::fs::create_dir_all(&dir).map_err(|e| io_error(&dir, e))?;
        write_file(&Self::piece_path(path, k, rank), Format::Vtp, piece, false).map(drop)
    }

    /// Rank 0 of a run over `pieces` processes: the next frame as a
    /// `.pvtp` over the pieces the processes wrote
    /// ([`TrajectoryWriter::write_piece`]), listed in the `.pvd` (ParaView's
    /// convention for data written in parallel). `template` has the
    /// pieces' columns and the frame's time.
    pub fn write_pieces(&mut self, template: &Frame, pieces: usize) -> Result<(), Error> {
        if self.format != Format::Pvd {
            return Err(Error::invalid(format!(
                "{}: only a .pvd series holds frames in pieces",
                self.path.display()
            )));
        }
        let dir = Self::series_dir(&self.path);
        let stem = Self::series_stem(&dir);
        let k = self.frames;
        let sources: Vec<String> = (0..pieces)
            .map(|r| {
                Self::piece_path(&self.path, k, r)
                    .file_name()
                    .map(|f| f.to_string_lossy().into_owned())
                    .unwrap_or_default()
            })
            .collect();
        let name = format!("{stem}_{k:06}.pvtp");
        let file = dir.join(&name);
        let mut temp = super::temp_beside(&file)?;
        vtk::write_pvtp(template, &sources, temp.as_file_mut()).map_err(|e| io_error(&file, e))?;
        super::persist(temp, &file)?;
        let time = template
            .time
            .or(template.timestep.map(|t| t as f64))
            .unwrap_or(k as f64);
        self.series.push((time, format!("{stem}/{name}")));
        if self.commit == Commit::PerFrame {
            self.write_pvd()?;
        }
        self.frames += 1;
        Ok(())
    }

    fn write_pvd(&self) -> Result<(), Error> {
        let temp = super::temp_beside(&self.path)?;
        std::fs::write(temp.path(), vtk::pvd_text(&self.series))
            .map_err(|e| io_error(&self.path, e))?;
        super::persist(temp, &self.path)
    }

    /// Finishes the file (renaming it into place under [`Commit::AtEnd`]);
    /// returns where it is.
    pub fn finish(mut self) -> Result<PathBuf, Error> {
        if self.frames == 0 {
            return Err(Error::invalid(format!(
                "no frames were written to {}",
                self.path.display()
            )));
        }
        match self.file.take() {
            Some(FileOut::Temp(t)) => super::persist(t, &self.path)?,
            Some(FileOut::Direct(f)) => f.sync_all().map_err(|e| io_error(&self.path, e))?,
            None => {}
        }
        if self.format == Format::Pvd {
            self.write_pvd()?;
        }
        self.finished = true;
        Ok(self.path.clone())
    }
}
