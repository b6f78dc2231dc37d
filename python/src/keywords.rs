//! Python keywords → [`Settings`]: one keyword per CLI option, named as the
//! option with `_` for `-` (`--tangential-stiffness` is
//! `tangential_stiffness=`), the [`SimParams`](jostle::sim::SimParams)
//! field names accepted where they differ (`ground_height=` for `ground=`).
//! The values are checked by the library, with the CLI's messages.

use clap::ValueEnum;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use jostle::sim::{Axis, Settings};

use crate::InvalidInputError;

/// Every keyword, in the order of `jostle run --help`.
pub const NAMES: &[&str] = &[
    "scene",
    "box",
    "dt",
    "response",
    "normal",
    "tangential",
    "stiffness",
    "tangential_stiffness",
    "youngs",
    "poisson",
    "damping",
    "tangential_damping",
    "damping_form",
    "damping_mode",
    "restitution_coeff",
    "rolling_friction",
    "rolling_stiffness",
    "rolling_damping",
    "twisting_friction",
    "twisting_stiffness",
    "twisting_damping",
    "cohesion",
    "surface_energy",
    "cohesion_energy_density",
    "periodic",
    "domain",
    "contact_slots",
    "pour_rate",
    "pour_width",
    "radius_range",
    "friction",
    "density",
    "walls",
    "strict",
    "radius",
    "restitution",
    "gravity",
    "ground",
    "workgroup_size",
    "seed",
];

/// `SimParams` field names (and one `SceneSpec` field) accepted for the
/// keyword of the same setting.
const ALIASES: &[(&str, &str)] = &[
    ("box_size", "box"),
    ("normal_model", "normal"),
    ("tangential_model", "tangential"),
    ("period", "domain"),
    ("wall_half_extent", "walls"),
    ("ground_height", "ground"),
];

/// The keyword `name` stands for, if any.
pub fn canonical(name: &str) -> Option<&'static str> {
    NAMES.iter().copied().find(|n| *n == name).or_else(|| {
        ALIASES
            .iter()
            .find(|(alias, _)| *alias == name)
            .map(|(_, n)| *n)
    })
}

/// The keyword nearest an unknown one, for "did you mean".
fn nearest(name: &str) -> Option<&'static str> {
    NAMES
        .iter()
        .chain(ALIASES.iter().map(|(a, _)| a))
        .map(|n| (strsim::jaro_winkler(name, n), *n))
        .filter(|(score, _)| *score > 0.8)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, n)| canonical(n).unwrap_or(n))
}

fn bad(key: &str, what: &str, value: &Bound<'_, PyAny>) -> PyErr {
    let shown = value
        .repr()
        .map(|r| r.to_string())
        .unwrap_or_else(|_| "?".into());
    InvalidInputError::new_err(format!("{key}={shown}: {what}"))
}

fn number(key: &str, v: &Bound<'_, PyAny>) -> PyResult<f32> {
    if v.is_instance_of::<PyString>() || v.is_instance_of::<pyo3::types::PyBool>() {
        return Err(bad(key, "give a number", v));
    }
    v.extract::<f64>()
        .map(|x| x as f32)
        .map_err(|_| bad(key, "give a number", v))
}

fn optional_number(key: &str, v: &Bound<'_, PyAny>) -> PyResult<Option<f32>> {
    if v.is_none() {
        Ok(None)
    } else {
        number(key, v).map(Some)
    }
}

fn whole(key: &str, v: &Bound<'_, PyAny>) -> PyResult<u32> {
    if v.is_instance_of::<pyo3::types::PyBool>() {
        return Err(bad(key, "give a whole number ≥ 0", v));
    }
    v.extract::<u32>()
        .map_err(|_| bad(key, "give a whole number ≥ 0 (below 2³²)", v))
}

fn numbers<const N: usize>(key: &str, v: &Bound<'_, PyAny>) -> PyResult<[f32; N]> {
    if v.is_instance_of::<PyString>() {
        return Err(bad(key, &format!("give {N} numbers"), v));
    }
    let items: Vec<f64> = v
        .extract()
        .map_err(|_| bad(key, &format!("give {N} numbers"), v))?;
    let items: Vec<f32> = items.into_iter().map(|x| x as f32).collect();
    <[f32; N]>::try_from(items.as_slice())
        .map_err(|_| bad(key, &format!("give {N} numbers, not {}", items.len()), v))
}

/// The value of enum `T` named `value` (case aside), as on the command
/// line; otherwise an error listing the names.
pub fn named<T: ValueEnum>(key: &str, value: &str) -> PyResult<T> {
    T::from_str(value, true).map_err(|_| {
        let names: Vec<String> = T::value_variants()
            .iter()
            .filter_map(|c| c.to_possible_value())
            .map(|p| p.get_name().to_string())
            .collect();
        InvalidInputError::new_err(format!("{key}={value:?}: give one of {}", names.join(", ")))
    })
}

fn choice<T: ValueEnum>(key: &str, v: &Bound<'_, PyAny>) -> PyResult<T> {
    let s: String = v
        .extract()
        .map_err(|_| bad(key, "give the name of one of the choices", v))?;
    named(key, &s)
}

/// `periodic=`: "x", "z", "x,z", a sequence of those, or the bit mask.
fn periodic(v: &Bound<'_, PyAny>) -> PyResult<Option<Vec<Axis>>> {
    const WHAT: &str = "give the periodic axes as \"x\", \"z\" or \"x,z\" (or a list of them)";
    if v.is_none() {
        return Ok(None);
    }
    let axes: Vec<String> = if let Ok(s) = v.extract::<String>() {
        s.split(',').map(|a| a.trim().to_string()).collect()
    } else if let Ok(list) = v.extract::<Vec<String>>() {
        list
    } else {
        return Err(bad("periodic", WHAT, v));
    };
    let mut out = Vec::new();
    for a in axes {
        match a.to_ascii_lowercase().as_str() {
            "x" => out.push(Axis::X),
            "z" => out.push(Axis::Z),
            "" => {}
            _ => return Err(bad("periodic", WHAT, v)),
        }
    }
    Ok((!out.is_empty()).then_some(out))
}

/// `domain=`: L (both axes) or (Lx, Lz).
fn domain(v: &Bound<'_, PyAny>) -> PyResult<Option<[f32; 2]>> {
    if v.is_none() {
        return Ok(None);
    }
    if let Ok(l) = number("domain", v) {
        return Ok(Some([l, l]));
    }
    numbers::<2>("domain", v).map(Some)
}

/// Applies one keyword (already canonical) to `s`.
fn apply(s: &mut Settings, key: &str, v: &Bound<'_, PyAny>) -> PyResult<()> {
    match key {
        "scene" => s.scene.scene = Some(choice(key, v)?),
        "box" => s.scene.box_size = optional_number(key, v)?,
        "dt" => s.model.dt = optional_number(key, v)?,
        "response" => s.model.response = Some(choice(key, v)?),
        "normal" => s.model.normal_model = Some(choice(key, v)?),
        "tangential" => s.model.tangential_model = Some(choice(key, v)?),
        "stiffness" => s.material.stiffness = Some(number(key, v)?),
        "tangential_stiffness" => s.material.tangential_stiffness = optional_number(key, v)?,
        "youngs" => s.material.youngs = Some(number(key, v)?),
        "poisson" => s.material.poisson = Some(number(key, v)?),
        "damping" => s.material.damping = optional_number(key, v)?,
        "tangential_damping" => s.material.tangential_damping = optional_number(key, v)?,
        "damping_form" => s.model.damping_form = Some(choice(key, v)?),
        "damping_mode" => s.model.damping_mode = Some(choice(key, v)?),
        "restitution_coeff" => s.material.restitution_coeff = optional_number(key, v)?,
        "rolling_friction" => s.material.rolling_friction = Some(number(key, v)?),
        "rolling_stiffness" => s.material.rolling_stiffness = Some(number(key, v)?),
        "rolling_damping" => s.material.rolling_damping = Some(number(key, v)?),
        "twisting_friction" => s.material.twisting_friction = Some(number(key, v)?),
        "twisting_stiffness" => s.material.twisting_stiffness = Some(number(key, v)?),
        "twisting_damping" => s.material.twisting_damping = Some(number(key, v)?),
        "cohesion" => s.model.cohesion_model = Some(choice(key, v)?),
        "surface_energy" => s.material.surface_energy = Some(number(key, v)?),
        "cohesion_energy_density" => s.material.cohesion_energy_density = Some(number(key, v)?),
        "periodic" => s.boundaries.periodic = periodic(v)?,
        "domain" => s.boundaries.domain = domain(v)?,
        "contact_slots" => {
            s.model.contact_slots = if v.is_none() {
                None
            } else {
                Some(whole(key, v)?)
            }
        }
        "pour_rate" => s.scene.pour_rate = optional_number(key, v)?,
        "pour_width" => s.scene.pour_width = optional_number(key, v)?,
        "radius_range" => {
            s.scene.radius_range = if v.is_none() {
                None
            } else {
                let [lo, hi] = numbers::<2>(key, v)?;
                Some((lo, hi))
            }
        }
        "friction" => s.material.friction = Some(number(key, v)?),
        "density" => s.material.density = Some(number(key, v)?),
        "walls" => s.boundaries.wall_half_extent = Some(number(key, v)?),
        "strict" => {
            s.model.strict = v
                .extract::<bool>()
                .map_err(|_| bad(key, "give True or False", v))?
        }
        "radius" => s.scene.radius = Some(number(key, v)?),
        "restitution" => s.boundaries.restitution = Some(number(key, v)?),
        "gravity" => s.model.gravity = Some(numbers::<3>(key, v)?),
        "ground" => s.boundaries.ground_height = Some(number(key, v)?),
        "workgroup_size" => s.model.workgroup_size = Some(whole(key, v)?),
        "seed" => s.scene.seed = Some(whole(key, v)?),
        other => unreachable!("keyword {other} is in NAMES but not applied"),
    }
    Ok(())
}

/// The settings the keywords give (every other one at its default). An
/// unknown keyword is a `TypeError` naming the nearest known one; a keyword
/// given twice (as itself and as its alias) too.
pub fn settings(kwargs: Option<&Bound<'_, PyDict>>, caller: &str) -> PyResult<Settings> {
    let mut s = Settings::default();
    let Some(kwargs) = kwargs else {
        return Ok(s);
    };
    let mut seen: Vec<&'static str> = Vec::new();
    for (k, v) in kwargs.iter() {
        let name: String = k.extract()?;
        let Some(key) = canonical(&name) else {
            let hint = nearest(&name)
                .map(|n| format!(" (did you mean {n}=?)"))
                .unwrap_or_default();
            return Err(PyTypeError::new_err(format!(
                "{caller}() got an unexpected keyword argument '{name}'{hint}; \
                 jostle.KEYWORDS lists them all"
            )));
        };
        if seen.contains(&key) {
            return Err(PyTypeError::new_err(format!(
                "{caller}() got the setting {key} twice ({name}= is the same setting)"
            )));
        }
        seen.push(key);
        apply(&mut s, key, &v)?;
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_and_alias_is_known() {
        for n in NAMES {
            assert_eq!(canonical(n), Some(*n));
        }
        for (a, n) in ALIASES {
            assert_eq!(canonical(a), Some(*n));
        }
        assert_eq!(nearest("stifness"), Some("stiffness"));
        assert_eq!(nearest("ground_heigth"), Some("ground"));
        assert_eq!(canonical("nonsense"), None);
    }
}
