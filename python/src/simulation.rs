//! The `Simulation` class: an engine, its parameters and the run so far.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use glam::Vec4;
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3};
use pyo3::exceptions::PyRuntimeWarning;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyTuple};

use jostle::engines::{AnyEngine, EngineKind, OutletEngine};
use jostle::gpu::GpuContext;
use jostle::io::{Checkpoint, Frame};
use jostle::measure::Thermo;
use jostle::render::{
    ColorBy, Colormap, MeshResolution, RenderMode, Snapshot, SnapshotView, Style,
};
use jostle::sim::contact::Ledger;
use jostle::sim::contact::energy::energy_of;
use jostle::sim::{ParticleState, Physics, Settings};

use crate::arrays::{numbers, triples};
use crate::keywords;
use crate::{InvalidInputError, invalid, to_py};

mod measure;

/// Most steps one call into the engine runs before the binding looks for
/// Ctrl-C (a GPU engine's batch).
const MAX_CHUNK: u32 = 64;
/// Wall time a chunk aims at: long enough that the calls cost nothing,
/// short enough that Ctrl-C answers at once.
const CHUNK_TIME: Duration = Duration::from_millis(50);

/// A simulation: N spheres on one engine (``cpu-seq``, ``cpu-grid``,
/// ``gpu-brute`` or ``gpu-grid``), stepped with :meth:`step`.
///
/// ``Simulation(n=16384, engine="auto", **settings)`` builds a scene
/// (``scene="random"``, ``"lattice"``, ``"aligned"`` or ``"pour"``) as
/// ``jostle run`` does; ``Simulation.from_arrays`` and
/// ``Simulation.from_file`` start from your own spheres. Every setting of
/// ``jostle run`` is a keyword, named as its option with ``_`` for ``-``
/// (``jostle.KEYWORDS`` lists them) and checked with the same messages
/// (``ValueError``). ``engine="auto"`` takes ``gpu-grid`` on a hardware GPU,
/// else ``cpu-grid``, as the CLI does.
#[pyclass(module = "jostle")]
pub struct Simulation {
    engine: Mutex<Box<dyn AnyEngine>>,
    kind: EngineKind,
    gpu: Option<Arc<GpuContext>>,
    params: Physics,
    steps_done: u64,
    origin: String,
    note: Option<String>,
    /// The run's case (every setting, TOML), which a checkpoint keeps:
    /// what holds its walls.
    case: Option<String>,
    /// The state read back whole, for `frame`, `render` and the setters;
    /// dropped at every step (the getters copy from the engine instead).
    cache: Mutex<Option<ParticleState>>,
    snapshot: Mutex<Option<(Arc<GpuContext>, Snapshot)>>,
    /// The time series (`step(…, thermo=K)`), once one is taken.
    thermo: Option<Thermo>,
    /// A restart's energy books, for its time series to go on with.
    books: Option<Ledger>,
}

/// How a new simulation starts.
enum Start {
    Scene(Box<jostle::sim::SceneSpec>),
    State(ParticleState, String),
}

fn engine_choice(engine: &str) -> PyResult<Option<EngineKind>> {
    if engine == "auto" {
        return Ok(None);
    }
    EngineKind::from_name(engine).map(Some).ok_or_else(|| {
        InvalidInputError::new_err(format!(
            "engine={engine:?}: give one of auto, cpu-seq, cpu-grid, gpu-brute, gpu-grid"
        ))
    })
}

fn warn(py: Python<'_>, msg: &str) -> PyResult<()> {
    let cmsg = std::ffi::CString::new(msg).unwrap_or_default();
    PyErr::warn(py, &py.get_type::<PyRuntimeWarning>(), &cmsg, 1)
}

/// Float32 numbers of shape (`n`, `columns`) or (`n`,)
/// ([`numbers`]).
fn float_array(
    py: Python<'_>,
    what: &str,
    value: &Bound<'_, PyAny>,
    n: Option<usize>,
    columns: Option<usize>,
) -> PyResult<Vec<f32>> {
    numbers(py, what, value, n, columns).map(|(v, _)| v)
}

impl Simulation {
    fn build(py: Python<'_>, start: Start, engine: &str, settings: Settings) -> PyResult<Self> {
        let params = settings.physics().map_err(to_py)?;
        let outlets = settings.outlets().map_err(to_py)?;
        let outlet_every = settings
            .run
            .outlet_every
            .unwrap_or(jostle::engines::OUTLET_EVERY);
        let want = engine_choice(engine)?;
        let chosen = py
            .detach(|| EngineKind::choose(want, None))
            .map_err(to_py)?;
        let (kind, gpu) = (chosen.kind, chosen.gpu);
        // The checks first: a scene too large is refused before it is made.
        let n = match &start {
            Start::Scene(spec) => spec.count,
            Start::State(state, _) => {
                state.validate_for(&params).map_err(invalid)?;
                state.len() as u32
            }
        };
        kind.check(gpu.as_deref(), &params, n).map_err(to_py)?;
        kind.check_memory(gpu.as_deref(), &params, u64::from(n), false)
            .map_err(to_py)?;
        let (engine, state, origin) = match start {
            Start::Scene(spec) => {
                let (engine, state) = py
                    .detach(|| kind.build_scene(gpu.as_ref(), &params, &spec))
                    .map_err(to_py)?;
                (engine, state, spec.describe(&params))
            }
            Start::State(state, origin) => {
                let engine = py
                    .detach(|| kind.build(gpu.as_ref(), &params, &state))
                    .map_err(to_py)?;
                (engine, state, origin)
            }
        };
        let engine = OutletEngine::wrap(
            kind,
            gpu.as_ref(),
            &params,
            engine,
            &outlets,
            outlet_every,
            None,
        )
        .map_err(to_py)?;
        if let Some(msg) = settings.check_dt(&params, &state).map_err(to_py)? {
            warn(py, &msg)?;
        }
        let mut settings = settings;
        for w in &mut settings.walls {
            if let Some(f) = &mut w.file {
                *f = std::path::absolute(&*f)
                    .map_err(|e| InvalidInputError::new_err(format!("{}: {e}", f.display())))?;
            }
        }
        let case = jostle::sim::case::Case::to_toml(&settings).map_err(to_py)?;
        Ok(Simulation {
            engine: Mutex::new(engine),
            kind,
            gpu,
            params,
            steps_done: 0,
            origin,
            note: chosen.note,
            case: Some(case),
            cache: Mutex::new(Some(state)),
            snapshot: Mutex::new(None),
            thermo: None,
            books: None,
        })
    }

    fn engine(&mut self) -> &mut Box<dyn AnyEngine> {
        self.engine.get_mut().unwrap_or_else(|p| p.into_inner())
    }

    /// The current state, read back from the engine once per step.
    fn state(&mut self, py: Python<'_>) -> PyResult<&ParticleState> {
        let cache = self.cache.get_mut().unwrap_or_else(|p| p.into_inner());
        if cache.is_none() {
            let engine = self.engine.get_mut().unwrap_or_else(|p| p.into_inner());
            *cache = Some(py.detach(|| engine.read_state()).map_err(to_py)?);
        }
        Ok(cache.as_ref().expect("just read"))
    }

    fn forget_state(&mut self) {
        *self.cache.get_mut().unwrap_or_else(|p| p.into_inner()) = None;
    }

    /// Writes a changed state: checked first (nothing changes when it
    /// fails), then the engine is rebuilt on it, keeping its contact
    /// history and a pour's schedule.
    fn replace_state(
        &mut self,
        py: Python<'_>,
        change: impl FnOnce(&mut ParticleState),
    ) -> PyResult<()> {
        let before = self.state(py)?.clone();
        let mut state = before.clone();
        change(&mut state);
        state.validate_for(&self.params).map_err(invalid)?;
        let (kind, params, gpu) = (self.kind, self.params.clone(), self.gpu.clone());
        let engine = self.engine();
        let rebuilt = py
            .detach(|| {
                let history = engine.read_history()?;
                let mut resume = engine.resume_data()?;
                // The positions changed: cpu-grid's lists are rebuilt.
                resume.lists = None;
                let history = (history.slots > 0).then_some(&history);
                let outlets = engine.with_outlets().map(|o| o.outlets().to_vec());
                let mut inner =
                    kind.resume(gpu.as_ref(), params.clone(), &state, history, &resume)?;
                // The books go on, with what the change brought.
                if let Some(mut l) = resume.ledger {
                    l.exchanged +=
                        energy_of(&state, 0.., &params) - energy_of(&before, 0.., &params);
                    inner.meter_energy(Some(l))?;
                }
                // The outlets go on with their looks.
                let outlets = outlets.unwrap_or_default();
                let at = resume.outlets.as_ref();
                OutletEngine::wrap(kind, gpu.as_ref(), &params, inner, &outlets, 1, at)
            })
            .map_err(to_py)?;
        *self.engine() = rebuilt;
        self.forget_state();
        Ok(())
    }
}

impl Simulation {
    /// `C` numbers per sphere of one of the state's arrays (`pick`), in
    /// original order: one copy, straight from the engine's memory on the
    /// CPU engines ([`Engine::view_state`](jostle::sim::Engine::view_state));
    /// GPU engines read their state back first.
    fn column<const C: usize>(
        &mut self,
        py: Python<'_>,
        pick: fn(&ParticleState) -> &[Vec4],
        take: fn(&Vec4) -> [f32; C],
    ) -> PyResult<Vec<f32>> {
        let engine = self.engine();
        let mut out = vec![0f32; engine.len() * C];
        let fill = &mut out;
        py.detach(move || {
            engine.view_state(&mut |v| {
                let rows = pick(v.state);
                match v.ids {
                    None => {
                        for (o, r) in fill.chunks_exact_mut(C).zip(rows) {
                            o.copy_from_slice(&take(r));
                        }
                    }
                    Some(ids) => {
                        for (r, &id) in rows.iter().zip(ids) {
                            fill[id as usize * C..][..C].copy_from_slice(&take(r));
                        }
                    }
                }
            })
        })
        .map_err(to_py)?;
        Ok(out)
    }

    fn rows3<'py>(
        &mut self,
        py: Python<'py>,
        pick: fn(&ParticleState) -> &[Vec4],
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let flat = self.column::<3>(py, pick, |v| [v.x, v.y, v.z])?;
        Ok(Array2::from_shape_vec((flat.len() / 3, 3), flat)
            .expect("3 per row")
            .into_pyarray(py))
    }

    fn ws<'py>(
        &mut self,
        py: Python<'py>,
        pick: fn(&ParticleState) -> &[Vec4],
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        Ok(self.column::<1>(py, pick, |v| [v.w])?.into_pyarray(py))
    }

    /// Writes `value` (N×3) into the xyz of one array (`pick`).
    fn set_rows3(
        &mut self,
        py: Python<'_>,
        what: &str,
        value: &Bound<'_, PyAny>,
        pick: fn(&mut ParticleState) -> &mut [Vec4],
    ) -> PyResult<()> {
        let n = self.engine().len();
        let v = float_array(py, what, value, Some(n), Some(3))?;
        self.replace_state(py, |s| {
            for (row, q) in pick(s).iter_mut().zip(triples(&v)) {
                (row.x, row.y, row.z) = (q[0], q[1], q[2]);
            }
        })
    }

    /// Writes `value` (N) into the w of one array (`pick`).
    fn set_ws(
        &mut self,
        py: Python<'_>,
        what: &str,
        value: &Bound<'_, PyAny>,
        pick: fn(&mut ParticleState) -> &mut [Vec4],
    ) -> PyResult<()> {
        let n = self.engine().len();
        let v = float_array(py, what, value, Some(n), None)?;
        self.replace_state(py, |s| {
            for (row, w) in pick(s).iter_mut().zip(v) {
                row.w = w;
            }
        })
    }
}

#[pymethods]
impl Simulation {
    /// A built-in scene of ``n`` spheres, as ``jostle run -n N --scene …``.
    #[new]
    #[pyo3(signature = (n = 16384, *, engine = "auto", **settings))]
    fn new(
        py: Python<'_>,
        n: u32,
        engine: &str,
        settings: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let s = keywords::settings(settings, "Simulation")?;
        let spec = s.scene(n).map_err(to_py)?;
        Self::build(py, Start::Scene(Box::new(spec)), engine, s)
    }

    /// Your own spheres: ``positions`` (N×3), and optionally ``radii`` (N;
    /// default the ``radius`` setting), ``velocities`` (N×3, m/s), ``omega``
    /// (N×3 angular velocities, rad/s) and ``masses`` (N, kg; default from
    /// ``density``). Arrays of float32, or float64 rounded to float32.
    #[staticmethod]
    #[pyo3(signature = (positions, radii = None, velocities = None, omega = None, masses = None, *, engine = "auto", **settings))]
    #[allow(clippy::too_many_arguments)]
    fn from_arrays(
        py: Python<'_>,
        positions: &Bound<'_, PyAny>,
        radii: Option<&Bound<'_, PyAny>>,
        velocities: Option<&Bound<'_, PyAny>>,
        omega: Option<&Bound<'_, PyAny>>,
        masses: Option<&Bound<'_, PyAny>>,
        engine: &str,
        settings: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let s = keywords::settings(settings, "from_arrays")?;
        let p = float_array(py, "positions", positions, None, Some(3))?;
        let n = p.len() / 3;
        if n == 0 {
            return Err(InvalidInputError::new_err(
                "positions has no rows (N = 0): give at least one sphere",
            ));
        }
        let r = radii
            .map(|a| float_array(py, "radii", a, Some(n), None))
            .transpose()?;
        let v = velocities
            .map(|a| float_array(py, "velocities", a, Some(n), Some(3)))
            .transpose()?;
        let o = omega
            .map(|a| float_array(py, "omega", a, Some(n), Some(3)))
            .transpose()?;
        let m = masses
            .map(|a| float_array(py, "masses", a, Some(n), None))
            .transpose()?;
        let mut frame = Frame {
            positions: triples(&p)
                .map(|[x, y, z]| [f64::from(x), f64::from(y), f64::from(z)])
                .collect(),
            radii: r.map(|r| r.into_iter().map(f64::from).collect()),
            velocities: v.map(|v| {
                triples(&v)
                    .map(|[x, y, z]| [f64::from(x), f64::from(y), f64::from(z)])
                    .collect()
            }),
            ..Frame::default()
        };
        if let Some(o) = o {
            for (k, name) in ["omegax", "omegay", "omegaz"].into_iter().enumerate() {
                let col = o.chunks_exact(3).map(|c| f64::from(c[k])).collect();
                frame.set_attribute(name, jostle::io::Values::Float(col));
            }
        }
        let mut state = frame.to_state(&s.params().map_err(to_py)?);
        if let Some(m) = m {
            for (v, m) in state.velocities.iter_mut().zip(m) {
                v.w = m;
            }
        }
        let origin = format!("arrays, N = {n}");
        Self::build(py, Start::State(state, origin), engine, s)
    }

    /// Frame ``frame`` (from 0) of a particle file (LAMMPS dump, XYZ, PLY,
    /// VTK, CSV), as ``jostle run --init FILE --init-frame K``: radii and
    /// velocities from the file where it has them.
    #[staticmethod]
    #[pyo3(signature = (path, frame = 0, *, format = None, engine = "auto", **settings))]
    fn from_file(
        py: Python<'_>,
        path: std::path::PathBuf,
        frame: usize,
        format: Option<&str>,
        engine: &str,
        settings: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let s = keywords::settings(settings, "from_file")?;
        let params = s.params().map_err(to_py)?;
        let format = crate::frames::format_named(format)?;
        crate::frames::must_exist(&path)?;
        let f = py
            .detach(|| jostle::io::read_frame(&path, format, frame))
            .map_err(to_py)?;
        if f.is_empty() {
            return Err(InvalidInputError::new_err(format!(
                "{} frame {frame} has no particles: nothing to simulate",
                path.display()
            )));
        }
        let origin = format!("{} frame {frame}", path.display());
        let materials = s.materials().map_err(to_py)?;
        let state = f
            .to_state_with(&params, &materials)
            .map_err(|e| InvalidInputError::new_err(format!("{}: {e}", path.display())))?;
        Self::build(py, Start::State(state, origin), engine, s)
    }

    /// The run a case file (TOML, as ``jostle run CASE``) describes: its
    /// ``[run]`` spheres, engine and ``init`` file, its scene, model,
    /// materials and boundaries; keywords replace the file's keys
    /// (``friction=0.3`` replaces ``[material] friction``).
    #[staticmethod]
    #[pyo3(signature = (path, *, engine = None, **settings))]
    fn from_case(
        py: Python<'_>,
        path: std::path::PathBuf,
        engine: Option<&str>,
        settings: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        crate::frames::must_exist(&path)?;
        let case = jostle::sim::case::Case::read(&path).map_err(to_py)?;
        let given = keywords::settings(settings, "from_case")?;
        let s = case.settings.over(&given).map_err(to_py)?;
        let run = s.run.clone();
        let engine = engine
            .map(str::to_string)
            .or(run.engine.clone())
            .unwrap_or_else(|| "auto".into());
        match &run.init {
            Some(init) => {
                let frame = run.init_frame.unwrap_or(0);
                let params = s.params().map_err(to_py)?;
                crate::frames::must_exist(init)?;
                let f = py
                    .detach(|| jostle::io::read_frame(init, None, frame))
                    .map_err(to_py)?;
                let materials = s.materials().map_err(to_py)?;
                let state = f
                    .to_state_with(&params, &materials)
                    .map_err(|e| InvalidInputError::new_err(format!("{}: {e}", init.display())))?;
                let origin = format!("{} frame {frame} ({})", init.display(), path.display());
                Self::build(py, Start::State(state, origin), &engine, s)
            }
            None => {
                let spec = s.scene(run.spheres.unwrap_or(16384)).map_err(to_py)?;
                Self::build(py, Start::Scene(Box::new(spec)), &engine, s)
            }
        }
    }

    /// Goes on from a checkpoint (``jostle run --checkpoint``): its state,
    /// contact history, parameters and step count, on its engine or
    /// ``engine``. Bit for bit on the CPU engines and gpu-brute.
    #[staticmethod]
    #[pyo3(signature = (path, *, engine = None))]
    fn restart(py: Python<'_>, path: std::path::PathBuf, engine: Option<&str>) -> PyResult<Self> {
        crate::frames::must_exist(&path)?;
        let c = py.detach(|| Checkpoint::read(&path)).map_err(to_py)?;
        let want = match engine {
            Some(e) => engine_choice(e)?,
            None => EngineKind::from_name(&c.engine),
        };
        let chosen = py
            .detach(|| EngineKind::choose(want, None))
            .map_err(to_py)?;
        let kind = chosen.kind;
        let (engine, _) = py
            .detach(|| kind.restart(chosen.gpu.as_ref(), &c))
            .map_err(to_py)?;
        // A run with outlets goes on with their looks.
        let outlets = c.outlets().map_err(to_py)?;
        let at = c.resume.outlets.as_ref();
        let engine = OutletEngine::wrap(
            kind,
            chosen.gpu.as_ref(),
            &c.params,
            engine,
            &outlets,
            1,
            at,
        )
        .map_err(to_py)?;
        Ok(Simulation {
            engine: Mutex::new(engine),
            kind,
            gpu: chosen.gpu,
            params: c.params.clone(),
            steps_done: c.steps,
            origin: c.origin.clone(),
            note: chosen.note,
            case: c.case.clone(),
            cache: Mutex::new(None),
            snapshot: Mutex::new(None),
            thermo: None,
            books: c.resume.ledger,
        })
    }

    /// Writes a checkpoint of everything the next step depends on (as
    /// ``jostle run --checkpoint``), atomically; returns its size in bytes.
    fn checkpoint(&mut self, py: Python<'_>, path: std::path::PathBuf) -> PyResult<u64> {
        let (params, steps, origin) = (self.params.clone(), self.steps_done, self.origin.clone());
        crate::frames::folder_must_exist(&path)?;
        let case = self.case.clone();
        let engine = self.engine();
        py.detach(|| {
            Checkpoint::of(engine.as_mut(), params, steps, &origin)?
                .with_case(case)
                .write(&path)
        })
        .map_err(to_py)
    }

    /// Advances ``steps`` steps. Returns per-step stats as NumPy arrays:
    /// ``colliding`` (uint32, spheres touching another), ``integrate`` and
    /// ``detect`` (float64 seconds, the two stages' times; GPU timestamps
    /// where the adapter has them). The GIL is released while the engine
    /// runs; Ctrl-C stops at the next batch boundary (at most 64 steps)
    /// with ``KeyboardInterrupt``, the state valid and ``steps_done``
    /// counting the steps that ran.
    ///
    /// ``thermo=K`` adds a row to :attr:`thermo` whenever ``steps_done``
    /// reaches a multiple of K (and one for the start, the first time), as
    /// ``jostle run --thermo K``; from then on the engine keeps the energy
    /// books (cpu-seq and cpu-grid; the other engines warn and leave those
    /// columns NaN).
    #[pyo3(signature = (steps = 1, *, thermo = None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        steps: u64,
        thermo: Option<u32>,
    ) -> PyResult<Bound<'py, PyDict>> {
        if thermo == Some(0) {
            return Err(InvalidInputError::new_err(
                "thermo=0: give the steps between rows of the time series, at least 1",
            ));
        }
        if thermo.is_some() && self.thermo.is_none() {
            self.start_thermo(py)?;
        }
        let mut colliding = Vec::with_capacity(steps.min(1 << 24) as usize);
        let mut integrate = Vec::with_capacity(colliding.capacity());
        let mut detect = Vec::with_capacity(colliding.capacity());
        let mut done = 0u64;
        let mut chunk = 1u32;
        while done < steps {
            let mut k = (u64::from(chunk).min(steps - done)) as u32;
            if let Some(e) = thermo {
                k = k.min(e - (self.steps_done % u64::from(e)) as u32);
            }
            let started = Instant::now();
            let engine = self.engine();
            let result = py.detach(|| engine.run(k));
            self.forget_state();
            for s in &result.map_err(to_py)? {
                colliding.push(s.colliding);
                integrate.push(s.integrate.as_secs_f64());
                detect.push(s.detect.as_secs_f64());
            }
            done += u64::from(k);
            self.steps_done += u64::from(k);
            if let Some(e) = thermo
                && self.steps_done.is_multiple_of(u64::from(e))
            {
                self.sample_thermo(py)?;
            }
            py.check_signals()?;
            let took = started.elapsed();
            if took < CHUNK_TIME / 2 && chunk < MAX_CHUNK {
                chunk *= 2;
            } else if took > CHUNK_TIME * 4 && chunk > 1 {
                chunk /= 2;
            }
        }
        let d = PyDict::new(py);
        d.set_item("colliding", colliding.into_pyarray(py))?;
        d.set_item("integrate", integrate.into_pyarray(py))?;
        d.set_item("detect", detect.into_pyarray(py))?;
        Ok(d)
    }

    /// Number of spheres N.
    #[getter]
    fn n(&mut self) -> usize {
        self.engine().len()
    }

    fn __len__(&mut self) -> usize {
        self.engine().len()
    }

    /// Steps run so far (a restart goes on counting from its checkpoint).
    #[getter]
    fn steps_done(&self) -> u64 {
        self.steps_done
    }

    /// Simulated time, s: ``steps_done · dt``.
    #[getter]
    fn time(&self) -> f64 {
        self.steps_done as f64 * f64::from(self.params.dt)
    }

    /// Every contact of the current state with its forces (as ``jostle run
    /// --contacts-out`` writes them): a dict of NumPy arrays, one entry per
    /// contact, each sphere pair once — ``a`` and ``b`` (int64 sphere
    /// indices, 0-based; ``b`` is -1 for the ground or a wall), ``body``
    /// (0 a sphere, 1 the ground, 2 a box wall, 3 + k the wall k of
    /// ``[[walls]]``), ``point`` and ``normal`` (K×3, the normal from b
    /// into a), ``overlap`` (m), ``normal_force`` and ``tangential_force``
    /// (K×3, N, on sphere a), ``sliding`` (bool). The forces are the
    /// law's at this state with the history as held: what the next step
    /// applies.
    fn contacts<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let records = self.contact_records(py)?;
        measure::contacts_dict(py, &records)
    }

    /// Each sphere's sums over its contacts in the current state (as
    /// ``jostle run --columns`` writes them): ``force`` and ``torque``
    /// (N×3 float64, N and N·m), ``contacts`` (N int64) and ``stress``
    /// (N×6 float64, Pa: its Love–Weber stress (1/V)·Σ f ⊗ l,
    /// symmetrised, as xx, yy, zz, xy, xz, yz; tension positive).
    fn sphere_sums<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let records = self.contact_records(py)?;
        let state = self.state(py)?;
        measure::sums_dict(py, state, &records)
    }

    /// The force and torque the spheres put on each wall of the case's
    /// ``[[walls]]`` in the last step, a dict per wall in their order:
    /// ``name``, ``force`` (N) and ``torque`` (N·m, about ``about``) as
    /// (x, y, z), ``contacts``. Empty without walls.
    #[getter]
    fn wall_forces<'py>(&mut self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let loads = self.engine().wall_loads();
        let walls = self.params.walls.clone();
        walls
            .list
            .iter()
            .zip(loads)
            .map(|(w, l)| {
                let d = PyDict::new(py);
                d.set_item("name", &w.name)?;
                d.set_item("force", (l.force.x, l.force.y, l.force.z))?;
                d.set_item("torque", (l.torque.x, l.torque.y, l.torque.z))?;
                let a = w.torque_about;
                d.set_item("about", (a.x, a.y, a.z))?;
                d.set_item("contacts", l.contacts)?;
                Ok(d)
            })
            .collect()
    }

    /// What left through each outlet of the case's ``[[outlets]]``, a
    /// dict per outlet in their order: ``name``, and per look (every
    /// ``outlet_every`` steps, as ``--outlet-log`` writes them) ``step``
    /// (uint64, the run's step), ``removed`` (uint32, spheres that entered
    /// it since the last look), ``mass`` (float64, kg) and ``reinserted``
    /// (uint32, how many of them were put back in). Empty without outlets.
    #[getter]
    fn outlets<'py>(&mut self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let Some(o) = self.engine().with_outlets() else {
            return Ok(Vec::new());
        };
        let looks = o.looks();
        o.outlets()
            .iter()
            .enumerate()
            .map(|(k, outlet)| {
                let d = PyDict::new(py);
                d.set_item("name", &outlet.name)?;
                let steps: Vec<u64> = looks.iter().map(|l| l.step).collect();
                let column = |f: &dyn Fn(&jostle::sim::geometry::Tally) -> f64| -> Vec<f64> {
                    looks.iter().map(|l| f(&l.tallies[k])).collect()
                };
                let counts = |f: &dyn Fn(&jostle::sim::geometry::Tally) -> u32| -> Vec<u32> {
                    looks.iter().map(|l| f(&l.tallies[k])).collect()
                };
                d.set_item("step", steps.into_pyarray(py))?;
                d.set_item("removed", counts(&|t| t.count).into_pyarray(py))?;
                d.set_item("mass", column(&|t| t.mass).into_pyarray(py))?;
                d.set_item("reinserted", counts(&|t| t.reinserted).into_pyarray(py))?;
                Ok(d)
            })
            .collect()
    }

    /// The time series taken with ``step(…, thermo=K)``: a dict of NumPy
    /// arrays, one entry per row, under the column names of ``jostle run
    /// --thermo-out`` (``step``, ``n``, ``contacts`` and ``wall_contacts``
    /// int64; the rest float64, NaN where the engine keeps no energy
    /// books: ``kinetic``, ``potential``, ``elastic_normal``, …,
    /// ``dissipated_friction``, …, ``balance``, ``px``, and
    /// ``NAME_fx`` … per wall). Empty before the first such step.
    #[getter]
    fn thermo<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        match &self.thermo {
            Some(t) => measure::thermo_dict(py, t),
            None => Ok(PyDict::new(py)),
        }
    }

    /// The engine's name (``cpu-grid``, …).
    #[getter(engine)]
    fn engine_name(&self) -> &'static str {
        self.kind.name()
    }

    /// What the engine runs on: the CPU, or the adapter and its backend.
    #[getter]
    fn device(&mut self) -> String {
        self.engine().device()
    }

    /// Why ``engine="auto"`` chose what it chose, when that needs saying.
    #[getter]
    fn note(&self) -> Option<String> {
        self.note.clone()
    }

    /// Where the run started (the scene and seed, the file and frame).
    #[getter]
    fn origin(&self) -> String {
        self.origin.clone()
    }

    /// Every parameter of the run as the engines see it (defaults filled
    /// in), by ``SimParams`` field name.
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in self.params.settings() {
            let words: Vec<&str> = v.split(' ').collect();
            let numbers: Option<Vec<f64>> = words.iter().map(|w| w.parse().ok()).collect();
            match (numbers, words.len()) {
                (Some(_), 1) if v.parse::<i64>().is_ok() => d.set_item(k, v.parse::<i64>().ok())?,
                (Some(n), 1) => d.set_item(k, n[0])?,
                (Some(n), _) => d.set_item(k, PyTuple::new(py, n)?)?,
                (None, _) => d.set_item(k, v)?,
            }
        }
        Ok(d)
    }

    /// Sphere centres, N×3 float32, m. A copy; assign an N×3 array to move
    /// the spheres (the whole array: ``sim.positions = p``).
    #[getter]
    fn get_positions<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        self.rows3(py, |s| &s.positions)
    }

    #[setter]
    fn set_positions(&mut self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set_rows3(py, "positions", value, |s| &mut s.positions)
    }

    /// Velocities, N×3 float32, m/s.
    #[getter]
    fn get_velocities<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        self.rows3(py, |s| &s.velocities)
    }

    #[setter]
    fn set_velocities(&mut self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set_rows3(py, "velocities", value, |s| &mut s.velocities)
    }

    /// Angular velocities, N×3 float32, rad/s (non-zero under
    /// ``response="dem"``, where spheres rotate).
    #[getter]
    fn get_omega<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        self.rows3(py, |s| &s.omegas)
    }

    #[setter]
    fn set_omega(&mut self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set_rows3(py, "omega", value, |s| &mut s.omegas)
    }

    /// Radii, N float32, m. Assigning radii keeps the masses; assign
    /// ``masses`` too for spheres of the same density.
    #[getter]
    fn get_radii<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f32>>> {
        self.ws(py, |s| &s.positions)
    }

    #[setter]
    fn set_radii(&mut self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set_ws(py, "radii", value, |s| &mut s.positions)
    }

    /// Masses, N float32, kg.
    #[getter]
    fn get_masses<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f32>>> {
        self.ws(py, |s| &s.velocities)
    }

    #[setter]
    fn set_masses(&mut self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set_ws(py, "masses", value, |s| &mut s.velocities)
    }

    /// Whether each sphere touched another in the last step, N bool.
    #[getter]
    fn collided<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<bool>>> {
        let flags = self.column::<1>(py, |s| &s.colours, |v| [v.w])?;
        Ok(Array1::from_iter(flags.into_iter().map(|w| w != 0.0)).into_pyarray(py))
    }

    /// The current state as a frame dict (what :func:`jostle.write` takes
    /// and :func:`jostle.read` gives), timestep and time set.
    fn frame<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let (steps, t) = (self.steps_done, self.time());
        let frame = Frame::from_state(self.state(py)?, Some(steps as i64), Some(t));
        crate::frames::frame_to_dict(py, &frame)
    }

    /// Draws the spheres offscreen, as ``jostle render``: an H×W×4 uint8
    /// RGBA array. ``mode``: impostor, instanced, per-draw or points;
    /// ``color_by``: own, collided, speed, height or collisions;
    /// ``colormap``: viridis, …; ``yaw``/``pitch`` in degrees, ``zoom`` a
    /// factor; ``walls``: draw a case's ``[[walls]]`` where they stand
    /// (they are framed either way). Needs a GPU adapter (lavapipe will
    /// do).
    #[pyo3(signature = (mode = "impostor", width = 640, height = 480, color_by = "own", colormap = "viridis", yaw = None, pitch = None, zoom = None, legend = true, walls = true))]
    #[allow(clippy::too_many_arguments)]
    fn render<'py>(
        &mut self,
        py: Python<'py>,
        mode: &str,
        width: u32,
        height: u32,
        color_by: &str,
        colormap: &str,
        yaw: Option<f32>,
        pitch: Option<f32>,
        zoom: Option<f32>,
        legend: bool,
        walls: bool,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let img = self.draw(
            py, mode, width, height, color_by, colormap, yaw, pitch, zoom, legend, walls,
        )?;
        let (w, h) = img.dimensions();
        Ok(
            numpy::ndarray::Array3::from_shape_vec((h as usize, w as usize, 4), img.into_raw())
                .expect("RGBA rows")
                .into_pyarray(py),
        )
    }

    /// A PNG of :meth:`render`'s default view, so a notebook shows the
    /// simulation.
    fn _repr_png_<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let img = self.draw(
            py, "impostor", 640, 480, "own", "viridis", None, None, None, true, true,
        )?;
        let mut png = std::io::Cursor::new(Vec::new());
        img.write_to(&mut png, image::ImageFormat::Png)
            .map_err(|e| crate::SimulationError::new_err(format!("encoding the PNG: {e}")))?;
        Ok(PyBytes::new(py, png.get_ref()))
    }

    fn __repr__(&mut self) -> String {
        format!(
            "Simulation(n={}, engine={:?}, steps_done={}, time={:.6} s, origin={:?})",
            self.engine().len(),
            self.kind.name(),
            self.steps_done,
            self.time(),
            self.origin
        )
    }
}

impl Simulation {
    #[allow(clippy::too_many_arguments)]
    fn draw(
        &mut self,
        py: Python<'_>,
        mode: &str,
        width: u32,
        height: u32,
        color_by: &str,
        colormap: &str,
        yaw: Option<f32>,
        pitch: Option<f32>,
        zoom: Option<f32>,
        legend: bool,
        draw_walls: bool,
    ) -> PyResult<image::RgbaImage> {
        let mode: RenderMode = keywords::named("mode", mode)?;
        let color_by: ColorBy = keywords::named("color_by", color_by)?;
        let colormap: Colormap = keywords::named("colormap", colormap)?;
        self.state(py)?;
        // Field by field, so the cached state is lent, not copied.
        let state = self.cache.get_mut().unwrap_or_else(|p| p.into_inner());
        let state = state.as_ref().expect("just read");
        let engine = self.engine.get_mut().unwrap_or_else(|p| p.into_inner());
        let slot = self.snapshot.get_mut().unwrap_or_else(|p| p.into_inner());
        let params = self.params.clone();
        let time = self.steps_done as f64 * f64::from(params.dt);
        let walls = jostle::render::wall_surface(&params, state, time, engine.servos().as_ref());
        // The engine's own device, else the one a first render opened.
        let ctx = match self
            .gpu
            .clone()
            .or_else(|| slot.as_ref().map(|(g, _)| g.clone()))
        {
            Some(ctx) => ctx,
            None => Arc::new(py.detach(GpuContext::new).map_err(|e| {
                crate::NoAdapterError::new_err(format!("render needs a GPU adapter: {e}"))
            })?),
        };
        let view = SnapshotView {
            mode,
            style: Style {
                color_by,
                colormap,
                ground_height: params.ground_height,
                range: color_by.range_of(state),
                ..Style::default()
            },
            camera: jostle::render::framing(&params, state, walls.as_ref(), yaw, pitch, zoom),
            size: (width, height),
            legend: legend && color_by.uses_colormap(),
        };
        py.detach(move || {
            if slot.is_none() {
                *slot = Some((ctx.clone(), Snapshot::new(&ctx, MeshResolution::default())?));
            }
            let (ctx, snapshot) = slot.as_mut().expect("just set");
            let on_gpu = engine.gpu().map(|g| g.state_buffers());
            let walls = walls.as_ref().filter(|_| draw_walls);
            snapshot.draw(ctx, &params, state, on_gpu, walls, &view)
        })
        .map_err(to_py)
    }
}
