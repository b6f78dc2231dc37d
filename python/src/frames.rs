//! Frames as dicts of NumPy arrays, and the file functions: `read`,
//! `write`, `Trajectory`.
//!
//! A frame dict has `positions` (N×3 float64) always; `radii` (N) and
//! `velocities` (N×3) where the file has them; `timestep` (int or None),
//! `time` (float or None), `box` (None or a dict of `origin` (3,),
//! `cell` (3×3, the edge vectors as rows) and `pbc` (3 bools)); and every
//! other column by its name (`id`, `type`, `omegax`, `c_pe`, …): int64 or
//! float64 arrays, or lists of str for text columns (`species`).

use std::path::PathBuf;

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyFileNotFoundError, PyIndexError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use jostle::io::{
    Attribute, Commit, Format, Frame, SimBox, TrajectoryWriter, Values, WriteOptions,
};

use crate::arrays::{numbers, triples};
use crate::{InvalidInputError, to_py};

/// Keys of a frame dict that are not columns.
const RESERVED: [&str; 6] = [
    "positions",
    "radii",
    "velocities",
    "timestep",
    "time",
    "box",
];

/// `format=` by name (`lammps`, `xyz`, `ply`, `vtk`, `vtu`, `vtp`, `pvd`,
/// `csv`); `None` tells it by extension or content.
pub fn format_named(name: Option<&str>) -> PyResult<Option<Format>> {
    name.map(|n| crate::keywords::named("format", n))
        .transpose()
}

/// A missing file is Python's `FileNotFoundError` (the library calls it
/// invalid input, as the CLI's exit code 2 does).
pub fn must_exist(path: &std::path::Path) -> PyResult<()> {
    if path.exists() {
        return Ok(());
    }
    Err(PyFileNotFoundError::new_err(format!(
        "{}: no such file (check the path)",
        path.display()
    )))
}

/// A missing output folder is `FileNotFoundError` too.
pub fn folder_must_exist(path: &std::path::Path) -> PyResult<()> {
    let folder = jostle::io::folder_of(path);
    if folder.is_dir() {
        return Ok(());
    }
    Err(PyFileNotFoundError::new_err(format!(
        "cannot write {}: folder {} does not exist (create it, or choose another output)",
        path.display(),
        folder.display()
    )))
}

fn rows<'py>(py: Python<'py>, v: &[[f64; 3]]) -> Bound<'py, PyAny> {
    Array2::from_shape_vec((v.len(), 3), v.iter().flatten().copied().collect())
        .expect("3 per row")
        .into_pyarray(py)
        .into_any()
}

/// The dict of `frame` (see the module's docs).
pub fn frame_to_dict<'py>(py: Python<'py>, frame: &Frame) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("positions", rows(py, &frame.positions))?;
    if let Some(r) = &frame.radii {
        d.set_item("radii", r.clone().into_pyarray(py))?;
    }
    if let Some(v) = &frame.velocities {
        d.set_item("velocities", rows(py, v))?;
    }
    d.set_item("timestep", frame.timestep)?;
    d.set_item("time", frame.time)?;
    match &frame.bbox {
        Some(b) => {
            let bd = PyDict::new(py);
            bd.set_item("origin", b.origin.to_vec().into_pyarray(py))?;
            bd.set_item(
                "cell",
                Array2::from_shape_vec((3, 3), b.cell.iter().flatten().copied().collect())
                    .expect("3×3")
                    .into_pyarray(py),
            )?;
            bd.set_item("pbc", b.pbc.to_vec().into_pyarray(py))?;
            d.set_item("box", bd)?;
        }
        None => d.set_item("box", py.None())?,
    }
    for a in &frame.attributes {
        match &a.values {
            Values::Float(v) => d.set_item(&a.name, v.clone().into_pyarray(py))?,
            Values::Int(v) => d.set_item(&a.name, v.clone().into_pyarray(py))?,
            Values::Text(v) => d.set_item(&a.name, PyList::new(py, v)?)?,
        }
    }
    Ok(d)
}

fn bad(what: &str, msg: impl std::fmt::Display) -> PyErr {
    InvalidInputError::new_err(format!("{what}: {msg}"))
}

/// Float64 numbers of shape (N, `columns`) or (N,), and N.
fn floats(
    py: Python<'_>,
    what: &str,
    v: &Bound<'_, PyAny>,
    columns: Option<usize>,
) -> PyResult<(Vec<f64>, usize)> {
    numbers(py, what, v, None, columns)
}

fn rows_of(v: &[f64]) -> Vec<[f64; 3]> {
    triples(v).collect()
}

/// The frame a dict describes (see the module's docs), checked as every
/// writer checks frames (`Frame::validate`).
pub fn dict_to_frame(py: Python<'_>, d: &Bound<'_, PyAny>, what: &str) -> PyResult<Frame> {
    let d = d
        .cast::<PyDict>()
        .map_err(|_| bad(what, "a frame is a dict with at least \"positions\" (N×3)"))?;
    let positions = d
        .get_item("positions")?
        .ok_or_else(|| bad(what, "a frame needs \"positions\" (N×3)"))?;
    let (p, _) = floats(py, &format!("{what} positions"), &positions, Some(3))?;
    let mut frame = Frame {
        positions: rows_of(&p),
        ..Frame::default()
    };
    if let Some(r) = d.get_item("radii")?.filter(|r| !r.is_none()) {
        frame.radii = Some(floats(py, &format!("{what} radii"), &r, None)?.0);
    }
    if let Some(v) = d.get_item("velocities")?.filter(|v| !v.is_none()) {
        frame.velocities = Some(rows_of(
            &floats(py, &format!("{what} velocities"), &v, Some(3))?.0,
        ));
    }
    if let Some(t) = d.get_item("timestep")?.filter(|t| !t.is_none()) {
        frame.timestep = Some(
            t.extract()
                .map_err(|_| bad(what, "timestep must be an int"))?,
        );
    }
    if let Some(t) = d.get_item("time")?.filter(|t| !t.is_none()) {
        frame.time = Some(
            t.extract()
                .map_err(|_| bad(what, "time must be a number"))?,
        );
    }
    if let Some(b) = d.get_item("box")?.filter(|b| !b.is_none()) {
        let b = b
            .cast::<PyDict>()
            .map_err(|_| bad(what, "box must be a dict of origin, cell and pbc"))?;
        let get = |k: &str| {
            b.get_item(k)?
                .ok_or_else(|| bad(what, format!("box needs {k:?}")))
        };
        let (origin, _) = floats(py, &format!("{what} box origin"), &get("origin")?, None)?;
        let (cell, rows) = floats(py, &format!("{what} box cell"), &get("cell")?, Some(3))?;
        let pbc: Vec<bool> = get("pbc")?
            .call_method0("tolist")
            .or_else(|_| get("pbc"))?
            .extract()
            .map_err(|_| bad(what, "box pbc must be 3 bools"))?;
        if origin.len() != 3 || rows != 3 || pbc.len() != 3 {
            return Err(bad(what, "box origin is 3 numbers, cell 3×3, pbc 3 bools"));
        }
        let c = rows_of(&cell);
        frame.bbox = Some(SimBox {
            origin: [origin[0], origin[1], origin[2]],
            cell: [c[0], c[1], c[2]],
            pbc: [pbc[0], pbc[1], pbc[2]],
        });
    }
    for (k, v) in d.iter() {
        let name: String = k
            .extract()
            .map_err(|_| bad(what, "column names must be strings"))?;
        if RESERVED.contains(&name.as_str()) {
            continue;
        }
        let col = format!("{what} column {name:?}");
        let words = match v.is_instance_of::<PyList>() {
            true => v.extract::<Vec<String>>().ok(),
            false => None,
        };
        let values = if let Some(words) = words {
            Values::Text(words)
        } else {
            let arr = py
                .import("numpy")?
                .call_method1("asarray", (&v,))
                .map_err(|_| bad(&col, "not an array"))?;
            let kind: String = arr.getattr("dtype")?.getattr("kind")?.extract()?;
            match kind.as_str() {
                "i" | "u" | "b" => {
                    let a = arr
                        .call_method1("astype", ("int64",))?
                        .cast_into::<numpy::PyArrayDyn<i64>>()?;
                    if a.ndim() != 1 {
                        return Err(bad(&col, "a column is one value per particle (N,)"));
                    }
                    Values::Int(a.readonly().as_array().iter().copied().collect())
                }
                "U" | "S" | "O" => Values::Text(
                    arr.call_method0("tolist")?
                        .extract::<Vec<String>>()
                        .map_err(|_| bad(&col, "a text column is a list of str"))?,
                ),
                _ => Values::Float(floats(py, &col, &v, None)?.0),
            }
        };
        frame.attributes.push(Attribute { name, values });
    }
    frame.validate(what).map_err(crate::invalid)?;
    Ok(frame)
}

/// Frame ``frame`` (from 0; negative counts from the end) of a particle
/// file, as a dict of NumPy arrays. ``format``: lammps, xyz, ply, vtk, vtu,
/// vtp, pvd or csv; None tells it by extension or content.
#[pyfunction]
#[pyo3(signature = (path, frame = 0, *, format = None))]
pub fn read<'py>(
    py: Python<'py>,
    path: PathBuf,
    frame: isize,
    format: Option<&str>,
) -> PyResult<Bound<'py, PyDict>> {
    let t = Trajectory::open(py, path, format)?;
    t.__getitem__(py, frame)
}

/// Writes ``frames`` (one frame dict, or a list or iterator of them) to
/// ``path``, the format by its extension (or ``format``): one frame for
/// single-frame formats, every frame for .dump, .xyz and .pvd. Atomic:
/// nothing appears at ``path`` until every frame is written. ``ascii``:
/// text rather than binary for PLY and VTK; ``dump_time``: LAMMPS dumps
/// get ``ITEM: TIME``. Returns the path written.
#[pyfunction]
#[pyo3(signature = (path, frames, *, format = None, ascii = false, dump_time = false))]
pub fn write(
    py: Python<'_>,
    path: PathBuf,
    frames: &Bound<'_, PyAny>,
    format: Option<&str>,
    ascii: bool,
    dump_time: bool,
) -> PyResult<String> {
    let format = format_named(format)?;
    folder_must_exist(&path)?;
    let mut writer = TrajectoryWriter::create(
        &path,
        format,
        Commit::AtEnd,
        WriteOptions { ascii, dump_time },
    )
    .map_err(to_py)?;
    let items: Vec<Bound<'_, PyAny>> = if frames.is_instance_of::<PyDict>() {
        vec![frames.clone()]
    } else {
        frames
            .try_iter()
            .map_err(|_| bad("frames", "give a frame dict or a list of them"))?
            .collect::<PyResult<_>>()?
    };
    if items.is_empty() {
        return Err(bad("frames", "no frame to write"));
    }
    if items.len() > 1 && !writer.format().is_trajectory() {
        return Err(bad(
            "frames",
            format!(
                "{} frames, but a {} file holds one: write a .dump, .xyz or .pvd, or one frame",
                items.len(),
                writer.format().name()
            ),
        ));
    }
    for (k, item) in items.iter().enumerate() {
        let frame = dict_to_frame(py, item, &format!("frame {k}"))?;
        py.detach(|| writer.write(&frame)).map_err(to_py)?;
    }
    let done = py.detach(|| writer.finish()).map_err(to_py)?;
    Ok(done.display().to_string())
}

/// A particle file opened frame by frame: ``len(t)`` frames, ``t[k]`` a
/// frame dict (negative ``k`` from the end), iteration in order. Frames are
/// read when asked for, so a multi-GB trajectory is never read whole; text
/// trajectories are indexed in the background as they open.
#[pyclass(module = "jostle")]
pub struct Trajectory {
    inner: jostle::io::Trajectory,
    path: PathBuf,
}

/// The frame count, once the index is complete (waiting for it).
fn count(py: Python<'_>, t: &jostle::io::Trajectory) -> usize {
    py.detach(|| t.wait_indexed(true))
}

/// Frame `k` of `t` as a dict; past the end (or before the start, for
/// negative `k`, counted from the end) an `IndexError`, which also ends an
/// iteration. A frame is read as soon as the index reaches it.
fn frame_at<'py>(
    py: Python<'py>,
    t: &jostle::io::Trajectory,
    path: &std::path::Path,
    k: isize,
) -> PyResult<Bound<'py, PyDict>> {
    let k = if k < 0 {
        let n = count(py, t) as isize;
        if k + n < 0 {
            return Err(PyIndexError::new_err(format!(
                "{} has {n} frames: frame {k} does not exist",
                path.display()
            )));
        }
        (k + n) as usize
    } else {
        k as usize
    };
    match py.detach(|| t.read(k)) {
        Ok(f) => frame_to_dict(py, &f),
        Err(e) if k >= count(py, t) => Err(PyIndexError::new_err(e.to_string())),
        Err(e) => Err(to_py(e)),
    }
}

#[pymethods]
impl Trajectory {
    #[new]
    #[pyo3(signature = (path, *, format = None))]
    fn open(py: Python<'_>, path: PathBuf, format: Option<&str>) -> PyResult<Self> {
        let format = format_named(format)?;
        must_exist(&path)?;
        let inner = py
            .detach(|| jostle::io::Trajectory::open(&path, format))
            .map_err(to_py)?;
        Ok(Trajectory { inner, path })
    }

    fn __len__(&self, py: Python<'_>) -> usize {
        count(py, &self.inner)
    }

    fn __getitem__<'py>(&self, py: Python<'py>, k: isize) -> PyResult<Bound<'py, PyDict>> {
        frame_at(py, &self.inner, &self.path, k)
    }

    fn __iter__(&self) -> Frames {
        Frames {
            trajectory: self.inner.clone(),
            path: self.path.clone(),
            next: 0,
        }
    }

    /// The file.
    #[getter]
    fn path(&self) -> String {
        self.path.display().to_string()
    }

    /// Its format's name (lammps, xyz, …).
    #[getter]
    fn format(&self) -> &'static str {
        self.inner.format().name()
    }

    fn __repr__(&self) -> String {
        format!(
            "Trajectory({:?}, format={:?}, frames known={})",
            self.path.display().to_string(),
            self.inner.format().name(),
            self.inner.frames_known()
        )
    }
}

/// Iterates a trajectory's frames in order (`iter(Trajectory(...))`),
/// each read as the index reaches it.
#[pyclass(module = "jostle")]
pub struct Frames {
    trajectory: jostle::io::Trajectory,
    path: PathBuf,
    next: usize,
}

#[pymethods]
impl Frames {
    fn __iter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    fn __next__<'py>(&mut self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        match frame_at(py, &self.trajectory, &self.path, self.next as isize) {
            Ok(frame) => {
                self.next += 1;
                Ok(Some(frame))
            }
            Err(e) if e.is_instance_of::<PyIndexError>(py) => Ok(None),
            Err(e) => Err(e),
        }
    }
}
