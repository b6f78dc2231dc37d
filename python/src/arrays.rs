//! Numbers in from Python: any array-like (NumPy arrays, lists) as a flat
//! `Vec` of f32 or f64, its dtype and shape checked, with one message form
//! for the `Simulation` setters and the frame dicts alike.

use numpy::{Element, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::InvalidInputError;

/// A float type numbers come in as.
pub trait Float: Element + Copy {
    /// NumPy's name for it.
    const DTYPE: &'static str;
    /// What to give, in a dtype error.
    const ASK: &'static str;
}

impl Float for f32 {
    const DTYPE: &'static str = "float32";
    const ASK: &'static str = "give float32 (or float64, rounded to float32)";
}

impl Float for f64 {
    const DTYPE: &'static str = "float64";
    const ASK: &'static str = "give numbers";
}

/// `value` as numbers of shape (N, `columns`) (or (N,) with `None`), N
/// being `n` when given; the flat values and N. Integers and float64 are
/// converted (float64 to f32 rounds); other dtypes and shapes are an
/// `InvalidInputError` (a `ValueError`) naming `what`.
pub fn numbers<T: Float>(
    py: Python<'_>,
    what: &str,
    value: &Bound<'_, PyAny>,
    n: Option<usize>,
    columns: Option<usize>,
) -> PyResult<(Vec<T>, usize)> {
    let arr = py
        .import("numpy")?
        .call_method1("asarray", (value,))
        .map_err(|_| InvalidInputError::new_err(format!("{what}: not an array of numbers")))?;
    let dtype = arr.getattr("dtype")?;
    let kind: String = dtype.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "f" | "i" | "u") {
        return Err(InvalidInputError::new_err(format!(
            "{what} has dtype {}: {}",
            dtype.str()?,
            T::ASK
        )));
    }
    let arr = arr
        .call_method1("astype", (T::DTYPE,))?
        .cast_into::<PyArrayDyn<T>>()?;
    let shape = arr.shape().to_vec();
    let shape_ok = match columns {
        Some(c) => shape.len() == 2 && shape[1] == c,
        None => shape.len() == 1,
    } && n.is_none_or(|n| shape.first() == Some(&n));
    if !shape_ok {
        let rows = n.map_or("N".to_string(), |n| n.to_string());
        let want = match columns {
            Some(c) => format!("({rows}, {c})"),
            None => format!("({rows},)"),
        };
        return Err(InvalidInputError::new_err(format!(
            "{what} has shape {shape:?}: it must be {want}"
        )));
    }
    let ro = arr.readonly();
    Ok((ro.as_array().iter().copied().collect(), shape[0]))
}

/// Rows of three from flat values.
pub fn triples<T: Copy>(values: &[T]) -> impl Iterator<Item = [T; 3]> + '_ {
    values.chunks_exact(3).map(|c| [c[0], c[1], c[2]])
}
