//! The `Simulation`'s measurements (`jostle::measure`): its time series'
//! start and rows, the contacts of its state, and the dicts of NumPy
//! arrays they are handed out as.

use numpy::IntoPyArray;
use numpy::ndarray::Array2;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use jostle::measure::{ContactRecord, Thermo};
use jostle::sim::ParticleState;

use super::{Simulation, warn};
use crate::to_py;

impl Simulation {
    /// Starts the time series: the energy books kept where the engine can
    /// (a restart's going on), the start's row taken.
    pub(super) fn start_thermo(&mut self, py: Python<'_>) -> PyResult<()> {
        if self.params.response() == jostle::sim::Response::Dem {
            let books = Some(self.books.take().unwrap_or_default());
            let engine = self.engine();
            if let Err(e) = py.detach(|| engine.meter_energy(books)) {
                warn(py, &e.to_string())?;
            }
        }
        self.thermo = Some(Thermo::new(&self.params));
        self.sample_thermo(py)
    }

    /// The contacts of the current state with their forces.
    pub(super) fn contact_records(&mut self, py: Python<'_>) -> PyResult<Vec<ContactRecord>> {
        let params = self.params.clone();
        let step = self.steps_done;
        let state = self.state(py)?.clone();
        let engine = self.engine();
        py.detach(|| {
            let history = engine.read_history()?;
            let walls = jostle::measure::walls_at(engine.as_ref(), &params, step);
            Ok(jostle::measure::contact_list(
                &state, &history, &params, &walls,
            ))
        })
        .map_err(to_py)
    }

    /// A row of the time series, now.
    pub(super) fn sample_thermo(&mut self, py: Python<'_>) -> PyResult<()> {
        let (params, step) = (self.params.clone(), self.steps_done);
        let engine = self.engine.get_mut().unwrap_or_else(|p| p.into_inner());
        let Some(t) = self.thermo.as_mut() else {
            return Ok(());
        };
        py.detach(|| t.sample(engine.as_mut(), &params, step).map(|_| ()))
            .map_err(to_py)
    }
}

/// `sim.contacts()`: one entry per contact, under the names of its doc.
pub(super) fn contacts_dict<'py>(
    py: Python<'py>,
    records: &[ContactRecord],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let ints = |f: &dyn Fn(&ContactRecord) -> i64| -> Vec<i64> { records.iter().map(f).collect() };
    d.set_item("a", ints(&|r| i64::from(r.a)).into_pyarray(py))?;
    d.set_item("b", ints(&|r| r.b().map_or(-1, i64::from)).into_pyarray(py))?;
    d.set_item("body", ints(&|r| i64::from(r.body())).into_pyarray(py))?;
    let rows = |f: &dyn Fn(&ContactRecord) -> glam::Vec3| {
        let flat: Vec<f32> = records.iter().flat_map(|r| f(r).to_array()).collect();
        Array2::from_shape_vec((records.len(), 3), flat)
            .expect("3 per row")
            .into_pyarray(py)
    };
    d.set_item("point", rows(&|r| r.point))?;
    d.set_item("normal", rows(&|r| r.normal))?;
    d.set_item("normal_force", rows(&|r| r.normal_force))?;
    d.set_item("tangential_force", rows(&|r| r.tangential_force))?;
    let overlap: Vec<f32> = records.iter().map(|r| r.overlap).collect();
    d.set_item("overlap", overlap.into_pyarray(py))?;
    let sliding: Vec<bool> = records.iter().map(|r| r.sliding).collect();
    d.set_item("sliding", sliding.into_pyarray(py))?;
    Ok(d)
}

/// `sim.sphere_sums()`: each sphere's sums over `records`.
pub(super) fn sums_dict<'py>(
    py: Python<'py>,
    state: &ParticleState,
    records: &[ContactRecord],
) -> PyResult<Bound<'py, PyDict>> {
    let sums = jostle::measure::spheres::SphereSums::of(state, records);
    let n = state.len();
    let d = PyDict::new(py);
    let rows3 = |v: &[glam::DVec3]| {
        let flat: Vec<f64> = v.iter().flat_map(|x| x.to_array()).collect();
        Array2::from_shape_vec((n, 3), flat)
            .expect("3 per row")
            .into_pyarray(py)
    };
    d.set_item("force", rows3(&sums.force))?;
    d.set_item("torque", rows3(&sums.torque))?;
    let counts: Vec<i64> = sums.contacts.iter().map(|&c| i64::from(c)).collect();
    d.set_item("contacts", counts.into_pyarray(py))?;
    let stress: Vec<f64> = (0..n)
        .flat_map(|i| sums.stress(i, state.positions[i].w))
        .collect();
    d.set_item(
        "stress",
        Array2::from_shape_vec((n, 6), stress)
            .expect("6 per row")
            .into_pyarray(py),
    )?;
    Ok(d)
}

/// `sim.thermo`: a column per name of the CSV, the counts as int64.
pub(super) fn thermo_dict<'py>(py: Python<'py>, t: &Thermo) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let rows: Vec<Vec<f64>> = t.rows().iter().map(Thermo::values).collect();
    for (k, name) in t.columns().iter().enumerate() {
        let column: Vec<f64> = rows.iter().map(|r| r[k]).collect();
        if matches!(name.as_str(), "step" | "n" | "contacts" | "wall_contacts") {
            let ints: Vec<i64> = column.iter().map(|&v| v as i64).collect();
            d.set_item(name, ints.into_pyarray(py))?;
        } else {
            d.set_item(name, column.into_pyarray(py))?;
        }
    }
    Ok(d)
}
