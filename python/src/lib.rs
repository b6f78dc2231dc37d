//! `jostle._jostle`: the Python extension module, thin over the `jostle`
//! library. Every setting is checked by the library (`sim::Settings`,
//! `SimParams::validate`), every engine is built through
//! `engines::EngineKind`, every file goes through `io`; this crate only
//! converts between Python objects and the library's types.
//!
//! - `keywords`: Python keywords → `Settings`.
//! - `simulation`: the `Simulation` class.
//! - `arrays`: array-likes in, dtype and shape checked.
//! - `frames`: frames as dicts of NumPy arrays; `read`, `write`,
//!   `Trajectory`.

mod arrays;
mod frames;
mod keywords;
mod simulation;

use pyo3::create_exception;
use pyo3::exceptions::{PyKeyboardInterrupt, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use jostle::Error;

create_exception!(
    jostle,
    InvalidInputError,
    PyValueError,
    "A setting, an array or a file jostle cannot use; the message names it and what to do."
);
create_exception!(
    jostle,
    NoAdapterError,
    PyRuntimeError,
    "No GPU adapter for a GPU engine or a render (engine=\"auto\" falls back to the CPU)."
);
create_exception!(
    jostle,
    SimulationError,
    PyRuntimeError,
    "A run that failed while stepping: a non-finite sphere, a full contact table, a GPU error."
);

/// The Python exception for a library error: invalid input is a
/// `ValueError` (`InvalidInputError`), a missing adapter `NoAdapterError`,
/// a file that cannot be read or written `OSError`, a failed run
/// `SimulationError`.
pub(crate) fn to_py(e: Error) -> PyErr {
    let msg = e.to_string();
    match e {
        Error::InvalidInput(_) => InvalidInputError::new_err(msg),
        Error::NoGpu(_) => NoAdapterError::new_err(msg),
        Error::Io { .. } => PyOSError::new_err(msg),
        Error::Interrupted { .. } => PyKeyboardInterrupt::new_err(msg),
        _ => SimulationError::new_err(msg),
    }
}

/// As [`to_py`], but every error is the caller's input (a state or a
/// frame that does not validate, non-finite numbers included): a
/// `ValueError`.
pub(crate) fn invalid(e: Error) -> PyErr {
    match e {
        Error::Io { .. } | Error::NoGpu(_) => to_py(e),
        e => InvalidInputError::new_err(e.to_string()),
    }
}

/// The GPU adapters wgpu finds, as `jostle info` lists them: one dict per
/// adapter (`name`, `backend`, `device_type`, `driver`, `driver_info`,
/// `software`, `chosen`), and for the one jostle would choose its limits
/// (`max_storage_buffer_binding_size`, `max_buffer_size`, `max_spheres`,
/// `max_invocations_per_workgroup`, `max_workgroup_storage_size`,
/// `timestamps`). Empty when there is none.
#[pyfunction]
fn adapters(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    let (adapters, chosen) = py.detach(|| {
        let adapters: Vec<_> = jostle::gpu::list_adapters()
            .iter()
            .map(|a| a.get_info())
            .collect();
        let chosen = if adapters.is_empty() {
            None
        } else {
            jostle::gpu::GpuContext::new().ok()
        };
        (adapters, chosen)
    });
    let mut out = Vec::new();
    for info in adapters {
        let d = PyDict::new(py);
        d.set_item("name", &info.name)?;
        d.set_item("backend", format!("{:?}", info.backend).to_lowercase())?;
        d.set_item("device_type", format!("{:?}", info.device_type))?;
        d.set_item("driver", &info.driver)?;
        d.set_item("driver_info", &info.driver_info)?;
        d.set_item("software", jostle::gpu::is_software_adapter(&info))?;
        let is_chosen = chosen.as_ref().is_some_and(|c| {
            c.info.name == info.name
                && c.info.backend == info.backend
                && c.info.device == info.device
        });
        d.set_item("chosen", is_chosen)?;
        if let (true, Some(ctx)) = (is_chosen, &chosen) {
            let l = ctx.limits();
            d.set_item(
                "max_storage_buffer_binding_size",
                l.max_storage_buffer_binding_size,
            )?;
            d.set_item("max_buffer_size", l.max_buffer_size)?;
            d.set_item("max_spheres", jostle::gpu::max_spheres(&l))?;
            d.set_item(
                "max_invocations_per_workgroup",
                l.max_compute_invocations_per_workgroup,
            )?;
            d.set_item(
                "max_workgroup_storage_size",
                l.max_compute_workgroup_storage_size,
            )?;
            d.set_item("timestamps", ctx.timestamps)?;
        }
        out.push(d);
    }
    Ok(out)
}

#[pymodule]
fn _jostle(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("InvalidInputError", py.get_type::<InvalidInputError>())?;
    m.add("NoAdapterError", py.get_type::<NoAdapterError>())?;
    m.add("SimulationError", py.get_type::<SimulationError>())?;
    m.add(
        "ENGINES",
        ["auto", "cpu-seq", "cpu-grid", "gpu-brute", "gpu-grid"],
    )?;
    m.add("KEYWORDS", keywords::NAMES.to_vec())?;
    m.add_class::<simulation::Simulation>()?;
    m.add_class::<frames::Trajectory>()?;
    m.add_class::<frames::Frames>()?;
    m.add_function(wrap_pyfunction!(frames::read, m)?)?;
    m.add_function(wrap_pyfunction!(frames::write, m)?)?;
    m.add_function(wrap_pyfunction!(adapters, m)?)?;
    Ok(())
}
