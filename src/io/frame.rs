//! One frame of particle data as every reader produces and every writer
//! takes: positions (required), optional radii and velocities, a simulation
//! box, and any other per-particle columns as named attributes.
//!
//! Values are kept in `f64` (positions included) so that converting a
//! file between formats loses nothing; [`Frame::to_state`] narrows them to
//! the `f32` the engines and the renderer use.

use glam::Vec4;

use crate::Error;
use crate::sim::{ParticleState, SimParams};

pub use super::rows::{
    ColumnBuilder, fmt_f64, format_rows, parse_rows, push_f64, push_field, word,
};
pub use super::sim_box::SimBox;

/// The values of one per-particle column.
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    Float(Vec<f64>),
    Int(Vec<i64>),
    /// Words without white space (species names, say).
    Text(Vec<String>),
}

impl Values {
    pub fn len(&self) -> usize {
        match self {
            Values::Float(v) => v.len(),
            Values::Int(v) => v.len(),
            Values::Text(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The value at `i` as a number (`None` for text).
    pub fn number(&self, i: usize) -> Option<f64> {
        match self {
            Values::Float(v) => Some(v[i]),
            Values::Int(v) => Some(v[i] as f64),
            Values::Text(_) => None,
        }
    }

    /// The value at `i` as written in a text format.
    pub fn text(&self, i: usize) -> String {
        match self {
            Values::Float(v) => fmt_f64(v[i]),
            Values::Int(v) => v[i].to_string(),
            Values::Text(v) => v[i].clone(),
        }
    }

    /// Whether the column holds numbers.
    pub fn is_numeric(&self) -> bool {
        !matches!(self, Values::Text(_))
    }
}

/// A named per-particle column that is not one of the frame's own fields.
#[derive(Clone, Debug, PartialEq)]
pub struct Attribute {
    pub name: String,
    pub values: Values,
}

/// One frame: `positions` always; everything else optional.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Frame {
    /// The simulation step this frame was written at, where the file says.
    pub timestep: Option<i64>,
    /// Simulated time, where the file says.
    pub time: Option<f64>,
    pub bbox: Option<SimBox>,
    pub positions: Vec<[f64; 3]>,
    pub radii: Option<Vec<f64>>,
    pub velocities: Option<Vec<[f64; 3]>>,
    /// Every other column, in file order: `id`, `type` and `species` are
    /// stored here too, under those names.
    pub attributes: Vec<Attribute>,
}

impl Frame {
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// The frames one after the other, as one frame (the pieces of a
    /// parallel `.pvtp`): the same columns in every piece, the first
    /// piece's time, step and box.
    pub fn concat(pieces: Vec<Frame>) -> Result<Frame, String> {
        let mut it = pieces.into_iter();
        let Some(mut all) = it.next() else {
            return Err("no pieces".into());
        };
        for (k, p) in it.enumerate() {
            let names = |f: &Frame| {
                f.attributes
                    .iter()
                    .map(|a| a.name.clone())
                    .collect::<Vec<_>>()
            };
            if names(&p) != names(&all)
                || p.radii.is_some() != all.radii.is_some()
                || p.velocities.is_some() != all.velocities.is_some()
            {
                return Err(format!(
                    "piece {} has other columns than piece 0 ({:?} against {:?})",
                    k + 1,
                    names(&p),
                    names(&all)
                ));
            }
            all.positions.extend(p.positions);
            if let (Some(a), Some(b)) = (all.radii.as_mut(), p.radii) {
                a.extend(b);
            }
            if let (Some(a), Some(b)) = (all.velocities.as_mut(), p.velocities) {
                a.extend(b);
            }
            for (a, b) in all.attributes.iter_mut().zip(p.attributes) {
                a.values = match (
                    std::mem::replace(&mut a.values, Values::Int(Vec::new())),
                    b.values,
                ) {
                    (Values::Int(mut x), Values::Int(y)) => {
                        x.extend(y);
                        Values::Int(x)
                    }
                    (Values::Text(mut x), Values::Text(y)) => {
                        x.extend(y);
                        Values::Text(x)
                    }
                    (x, y) => {
                        let f = |v: &Values| {
                            (0..v.len())
                                .map(|i| v.number(i).unwrap_or(f64::NAN))
                                .collect::<Vec<_>>()
                        };
                        let mut x = f(&x);
                        x.extend(f(&y));
                        Values::Float(x)
                    }
                };
            }
        }
        Ok(all)
    }

    pub fn attribute(&self, name: &str) -> Option<&Values> {
        self.attributes
            .iter()
            .find(|a| a.name == name)
            .map(|a| &a.values)
    }

    /// Adds or replaces an attribute.
    pub fn set_attribute(&mut self, name: &str, values: Values) {
        match self.attributes.iter_mut().find(|a| a.name == name) {
            Some(a) => a.values = values,
            None => self.attributes.push(Attribute {
                name: name.into(),
                values,
            }),
        }
    }

    /// Every column's name and length agree, no value is NaN or infinite,
    /// radii are positive, names are unique. `what` names the frame in the
    /// error ("traj.dump frame 3").
    pub fn validate(&self, what: &str) -> Result<(), Error> {
        let n = self.len();
        let bad = |msg: String| Error::invalid(format!("{what}: {msg}"));
        if let Some(b) = &self.bbox {
            b.validate().map_err(bad)?;
        }
        let non_finite = |name: &str, i: usize, v: f64| {
            bad(format!(
                "particle {i} has a non-finite {name} ({v}); fix or drop it in the source file"
            ))
        };
        for (i, p) in self.positions.iter().enumerate() {
            for (d, v) in p.iter().enumerate() {
                if !v.is_finite() {
                    return Err(non_finite(["x", "y", "z"][d], i, *v));
                }
            }
        }
        if let Some(r) = &self.radii {
            if r.len() != n {
                return Err(bad(format!("{} radii for {n} particles", r.len())));
            }
            for (i, v) in r.iter().enumerate() {
                if !v.is_finite() {
                    return Err(non_finite("radius", i, *v));
                }
                if *v <= 0.0 {
                    return Err(bad(format!(
                        "particle {i} has radius {v}: radii must be > 0"
                    )));
                }
            }
        }
        if let Some(vel) = &self.velocities {
            if vel.len() != n {
                return Err(bad(format!("{} velocities for {n} particles", vel.len())));
            }
            for (i, p) in vel.iter().enumerate() {
                for (d, v) in p.iter().enumerate() {
                    if !v.is_finite() {
                        return Err(non_finite(["vx", "vy", "vz"][d], i, *v));
                    }
                }
            }
        }
        for (k, a) in self.attributes.iter().enumerate() {
            if a.values.len() != n {
                return Err(bad(format!(
                    "attribute {} has {} values for {n} particles",
                    a.name,
                    a.values.len()
                )));
            }
            let reserved = names::POSITION
                .iter()
                .chain(&names::VELOCITY)
                .any(|r| *r == a.name)
                || a.name == names::RADIUS;
            if reserved {
                return Err(bad(format!(
                    "attribute {} has the name of one of the frame's own columns",
                    a.name
                )));
            }
            if self.attributes[..k].iter().any(|b| b.name == a.name) {
                return Err(bad(format!("attribute {} appears twice", a.name)));
            }
            if let Values::Float(v) = &a.values
                && let Some(i) = v.iter().position(|x| !x.is_finite())
            {
                return Err(non_finite(&a.name, i, v[i]));
            }
        }
        Ok(())
    }

    /// The frame as simulation state: radii from the file or `params.radius`,
    /// velocities from the file or zero, angular velocities from `omegax
    /// omegay omegaz` (any of them; the rest zero), masses from
    /// `params.density`, colours as [`own_colours`](Frame::own_colours)
    /// gives them.
    pub fn to_state(&self, params: &SimParams) -> ParticleState {
        let n = self.len();
        let own = self.own_colours();
        let omega = names::OMEGA.map(|c| self.attribute(c).filter(|v| v.is_numeric()));
        let mut state = ParticleState {
            positions: Vec::with_capacity(n),
            velocities: Vec::with_capacity(n),
            colours: Vec::with_capacity(n),
            omegas: (0..n)
                .map(|i| {
                    let w = omega
                        .each_ref()
                        .map(|c| c.map_or(0.0, |v| v.number(i).unwrap_or(0.0) as f32));
                    Vec4::new(w[0], w[1], w[2], 0.0)
                })
                .collect(),
        };
        for i in 0..n {
            let p = self.positions[i];
            let r = self.radii.as_ref().map_or(params.radius, |r| r[i] as f32);
            state
                .positions
                .push(Vec4::new(p[0] as f32, p[1] as f32, p[2] as f32, r));
            let v = self.velocities.as_ref().map_or([0.0; 3], |v| v[i]);
            state.velocities.push(Vec4::new(
                v[0] as f32,
                v[1] as f32,
                v[2] as f32,
                params.mass_of(r),
            ));
            let c = own(i);
            state.colours.push(Vec4::new(c[0], c[1], c[2], 0.0));
        }
        state
    }

    /// [`Frame::to_state`] for a run of `materials`: each sphere's type
    /// (its `omega.w`) from the file's `type` column (type k is material
    /// k − 1, as LAMMPS numbers types from 1) or `species` (a material's
    /// name, or such a number), its mass from its material's density. With
    /// one material every sphere is of it, whatever the file says. The
    /// error names the first sphere whose type has no material.
    pub fn to_state_with(
        &self,
        params: &SimParams,
        materials: &crate::sim::Materials,
    ) -> Result<ParticleState, String> {
        let mut state = self.to_state(params);
        if materials.list.len() <= 1 {
            if let Some(m) = materials.list.first() {
                for (v, p) in state.velocities.iter_mut().zip(&state.positions) {
                    v.w = m.mass_of(p.w);
                }
            }
            return Ok(state);
        }
        let names = || {
            materials
                .list
                .iter()
                .enumerate()
                .map(|(k, m)| format!("{} = {:?}", k + 1, m.name))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let column = self
            .attribute("type")
            .map(|v| ("type", v))
            .or_else(|| self.attribute("species").map(|v| ("species", v)))
            .ok_or_else(|| {
                format!(
                    "the file has no type or species column to give its spheres one of the \
                     run's {} materials ({})",
                    materials.list.len(),
                    names()
                )
            })?;
        for i in 0..self.len() {
            let (name, v) = column;
            let t = match v.number(i) {
                Some(k) if k >= 1.0 && k.fract() == 0.0 && (k as usize) <= materials.list.len() => {
                    k as usize - 1
                }
                Some(k) => {
                    return Err(format!(
                        "sphere {i} has {name} {k}, which no material is: the run's materials \
                         are {} (add a [[materials]] entry for it)",
                        names()
                    ));
                }
                None => {
                    let text = v.text(i);
                    materials.index_of(&text).ok_or_else(|| {
                        format!(
                            "sphere {i} has {name} {text:?}, which names no material: the \
                             run's materials are {} (add a [[materials]] entry named {text:?})",
                            names()
                        )
                    })?
                }
            };
            state.omegas[i].w = t as f32;
            state.velocities[i].w = materials.list[t].mass_of(state.positions[i].w);
        }
        Ok(state)
    }

    /// A sphere's own colour: the file's `red green blue` (0–1 or 0–255),
    /// else one per `type` / `species`, else steel blue.
    pub fn own_colours(&self) -> impl Fn(usize) -> [f32; 3] + '_ {
        let frame = self;
        let rgb = ["red", "green", "blue"].map(|c| frame.attribute(c).filter(|v| v.is_numeric()));
        let rgb = match rgb {
            [Some(r), Some(g), Some(b)] => Some([r, g, b]),
            _ => None,
        };
        let scale = match &rgb {
            Some(cols)
                if cols
                    .iter()
                    .any(|v| (0..v.len()).any(|i| v.number(i).unwrap_or(0.0) > 1.0)) =>
            {
                1.0 / 255.0
            }
            _ => 1.0,
        };
        // Categories: distinct values of type or species, in order of first
        // appearance (types sorted, so type 1 is always the first colour).
        let cat = frame.attribute("type").or(frame.attribute("species"));
        let mut keys: Vec<String> = Vec::new();
        if rgb.is_none()
            && let Some(v) = cat
        {
            let mut seen = std::collections::BTreeSet::new();
            for i in 0..v.len() {
                if seen.len() > 64 {
                    break;
                }
                seen.insert(v.text(i));
            }
            keys = seen.into_iter().collect();
            keys.sort_by(|a, b| match (a.parse::<f64>(), b.parse::<f64>()) {
                (Ok(x), Ok(y)) => x.total_cmp(&y),
                _ => a.cmp(b),
            });
        }
        move |i| {
            if let Some([r, g, b]) = &rgb {
                return [r, g, b].map(|v| {
                    crate::colour::srgb_to_linear(
                        (v.number(i).unwrap_or(0.0) * scale).clamp(0.0, 1.0) as f32,
                    )
                });
            }
            if let Some(v) = cat
                && !keys.is_empty()
            {
                let t = v.text(i);
                return category(keys.iter().position(|k| *k == t).unwrap_or(keys.len()));
            }
            [0.28, 0.45, 0.70]
        }
    }

    /// A frame of `state`: radius and velocity columns, and `id`,
    /// `collided` (0/1) and `omegax omegay omegaz` as attributes.
    pub fn from_state(state: &ParticleState, timestep: Option<i64>, time: Option<f64>) -> Self {
        let f = |x: f32| f64::from(x);
        Frame {
            timestep,
            time,
            bbox: None,
            positions: state
                .positions
                .iter()
                .map(|p| [f(p.x), f(p.y), f(p.z)])
                .collect(),
            radii: Some(state.positions.iter().map(|p| f(p.w)).collect()),
            velocities: Some(
                state
                    .velocities
                    .iter()
                    .map(|v| [f(v.x), f(v.y), f(v.z)])
                    .collect(),
            ),
            attributes: vec![
                Attribute {
                    name: "id".into(),
                    values: Values::Int((1..=state.len() as i64).collect()),
                },
                Attribute {
                    name: "collided".into(),
                    values: Values::Int(
                        (0..state.len())
                            .map(|i| i64::from(state.collided(i)))
                            .collect(),
                    ),
                },
            ]
            .into_iter()
            .chain((0..3).map(|d| Attribute {
                name: names::OMEGA[d].into(),
                values: Values::Float(state.omegas.iter().map(|w| f(w[d])).collect()),
            }))
            .collect(),
        }
    }

    /// `timestep=… time=…`, for formats that keep them in a comment or
    /// title line (PLY, legacy VTK); empty when the frame has neither.
    pub fn meta_words(&self) -> String {
        let mut w = Vec::new();
        if let Some(t) = self.timestep {
            w.push(format!("timestep={t}"));
        }
        if let Some(t) = self.time {
            w.push(format!("time={}", fmt_f64(t)));
        }
        w.join(" ")
    }

    /// Takes `timestep=` and `time=` from words [`meta_words`] wrote
    /// (anything else in `text` is ignored).
    ///
    /// [`meta_words`]: Frame::meta_words
    pub fn read_meta_words(&mut self, text: &str) {
        for kv in text.split_ascii_whitespace() {
            match kv.split_once('=') {
                Some(("timestep", v)) => self.timestep = v.parse().ok(),
                Some(("time", v)) => self.time = v.parse().ok(),
                _ => {}
            }
        }
    }

    /// Gives the frame the cell of a run under `params` ([`SimBox::of_run`]
    /// over its spheres' bounds), where the run has one (periodic axes or
    /// walls); otherwise the frame's box stays as it is, and writers fall
    /// back to the bounds.
    pub fn set_run_box(&mut self, params: &SimParams) {
        if SimBox::run_has_cell(params) {
            self.bbox = Some(SimBox::of_run(self.box_or_bounds(), params));
        }
    }

    /// The box from the file, or else the bounds of the spheres (radius
    /// included), with open boundaries.
    pub fn box_or_bounds(&self) -> SimBox {
        if let Some(b) = self.bbox {
            return b;
        }
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for (i, p) in self.positions.iter().enumerate() {
            let r = self.radii.as_ref().map_or(0.0, |r| r[i]);
            for d in 0..3 {
                lo[d] = lo[d].min(p[d] - r);
                hi[d] = hi[d].max(p[d] + r);
            }
        }
        if self.is_empty() {
            (lo, hi) = ([0.0; 3], [1.0; 3]);
        }
        SimBox::orthogonal(lo, hi, [false; 3])
    }

    /// The names of every numeric column a viewer can colour by: the
    /// built-in ones first, then the attributes.
    pub fn numeric_columns(&self) -> Vec<String> {
        let mut names: Vec<String> = ["x", "y", "z"].map(String::from).to_vec();
        if self.radii.is_some() {
            names.push("radius".into());
        }
        if self.velocities.is_some() {
            names.extend(["vx", "vy", "vz", "speed"].map(String::from));
        }
        names.extend(
            self.attributes
                .iter()
                .filter(|a| a.values.is_numeric())
                .map(|a| a.name.clone()),
        );
        names
    }

    /// The values of a numeric column by name (see [`numeric_columns`]).
    ///
    /// [`numeric_columns`]: Frame::numeric_columns
    pub fn column_values(&self, name: &str) -> Option<Vec<f64>> {
        let axis = |d: usize| Some(self.positions.iter().map(|p| p[d]).collect());
        let vaxis = |d: usize| {
            self.velocities
                .as_ref()
                .map(|v| v.iter().map(|p| p[d]).collect())
        };
        match name {
            "x" => axis(0),
            "y" => axis(1),
            "z" => axis(2),
            "radius" => self.radii.clone(),
            "vx" => vaxis(0),
            "vy" => vaxis(1),
            "vz" => vaxis(2),
            "speed" => self.velocities.as_ref().map(|v| {
                v.iter()
                    .map(|p| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt())
                    .collect()
            }),
            _ => {
                let v = self.attribute(name)?;
                if !v.is_numeric() {
                    return None;
                }
                Some((0..v.len()).map(|i| v.number(i).unwrap_or(0.0)).collect())
            }
        }
    }
}

/// Ten distinct colours (Tableau 10) for types and species, linear RGB.
fn category(k: usize) -> [f32; 3] {
    let c = colorous::TABLEAU10[k % 10].as_array();
    c.map(|u| crate::colour::srgb_to_linear(f32::from(u) / 255.0))
}

/// Canonical column names, as [`Frame::to_columns`] writes them and
/// [`Frame::from_columns`] takes them.
pub mod names {
    pub const POSITION: [&str; 3] = ["x", "y", "z"];
    pub const VELOCITY: [&str; 3] = ["vx", "vy", "vz"];
    /// Angular velocity, as LAMMPS names it (kept as attributes).
    pub const OMEGA: [&str; 3] = ["omegax", "omegay", "omegaz"];
    pub const RADIUS: &str = "radius";
    /// Other spellings of the radius column that readers accept.
    pub const RADIUS_ALIASES: [&str; 3] = ["radius", "r", "radii"];
    /// A diameter column, halved into the radius.
    pub const DIAMETER: &str = "diameter";
}

impl Frame {
    /// The frame as named scalar columns: `id`, `type`, `species` first
    /// where present, then `x y z`, `radius`, `vx vy vz`, then the other
    /// attributes in order.
    pub fn to_columns(&self) -> Vec<Attribute> {
        let mut out = Vec::new();
        let col = |name: &str, values: Values| Attribute {
            name: name.into(),
            values,
        };
        for lead in ["id", "type", "species"] {
            if let Some(v) = self.attribute(lead) {
                out.push(col(lead, v.clone()));
            }
        }
        for d in 0..3 {
            out.push(col(
                names::POSITION[d],
                Values::Float(self.positions.iter().map(|p| p[d]).collect()),
            ));
        }
        if let Some(r) = &self.radii {
            out.push(col(names::RADIUS, Values::Float(r.clone())));
        }
        if let Some(v) = &self.velocities {
            for d in 0..3 {
                out.push(col(
                    names::VELOCITY[d],
                    Values::Float(v.iter().map(|p| p[d]).collect()),
                ));
            }
        }
        for a in &self.attributes {
            if !["id", "type", "species"].contains(&a.name.as_str()) {
                out.push(a.clone());
            }
        }
        out
    }

    /// A frame from named columns: `x y z` required and numeric; the
    /// radius from `radius`/`r`/`radii` (or half a `diameter`); velocities
    /// when all of `vx vy vz` are there; everything else kept as
    /// attributes. Errors say which column is missing or not numeric, and
    /// which were found.
    pub fn from_columns(columns: Vec<Attribute>) -> Result<Frame, String> {
        let names_found = || {
            columns
                .iter()
                .map(|c| c.name.as_str())
                .collect::<Vec<_>>()
                .join(" ")
        };
        let find = |name: &str| columns.iter().position(|c| c.name == name);
        let numeric = |k: usize| -> Result<Vec<f64>, String> {
            let c = &columns[k];
            match &c.values {
                Values::Float(v) => Ok(v.clone()),
                Values::Int(v) => Ok(v.iter().map(|x| *x as f64).collect()),
                Values::Text(v) => Err(format!(
                    "column {} holds text ({:?}), not numbers",
                    c.name,
                    v.first().map(String::as_str).unwrap_or("")
                )),
            }
        };
        let mut taken = vec![false; columns.len()];
        let mut pos = Vec::new();
        for name in names::POSITION {
            let k = find(name).ok_or_else(|| {
                format!(
                    "no {name} column (x, y and z are required); columns found: {}",
                    names_found()
                )
            })?;
            pos.push(numeric(k)?);
            taken[k] = true;
        }
        let n = pos[0].len();
        let positions = (0..n).map(|i| [pos[0][i], pos[1][i], pos[2][i]]).collect();
        let mut radii = None;
        if let Some(k) = names::RADIUS_ALIASES.iter().find_map(|a| find(a)) {
            radii = Some(numeric(k)?);
            taken[k] = true;
        } else if let Some(k) = find(names::DIAMETER) {
            radii = Some(numeric(k)?.into_iter().map(|d| d * 0.5).collect());
            taken[k] = true;
        }
        let mut velocities = None;
        // Any subset of vx vy vz makes velocities (as `dump custom … vz`
        // users write): the missing components are zero.
        let vk = names::VELOCITY.map(find);
        if vk.iter().any(Option::is_some) {
            let mut v = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
            for (d, k) in vk.iter().enumerate() {
                if let Some(k) = *k {
                    v[d] = numeric(k)?;
                    taken[k] = true;
                }
            }
            velocities = Some((0..n).map(|i| [v[0][i], v[1][i], v[2][i]]).collect());
        }
        let attributes = columns
            .into_iter()
            .zip(taken)
            .filter(|(_, t)| !t)
            .map(|(c, _)| c)
            .collect();
        Ok(Frame {
            positions,
            radii,
            velocities,
            attributes,
            ..Default::default()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_with_periodic_axes_or_walls_has_its_cell() {
        let mut state = ParticleState::default();
        for (p, r) in [
            (Vec4::new(-9.8, 0.25, 9.5, 0.5), 0.5),
            (Vec4::new(3.0, 4.0, -2.0, 0.25), 0.25),
        ] {
            state.positions.push(p.truncate().extend(r));
            state.velocities.push(Vec4::new(0.0, 0.0, 0.0, 1.0));
            state.colours.push(Vec4::ONE);
            state.omegas.push(Vec4::ZERO);
        }
        let frame = |params: &SimParams| {
            let mut f = Frame::from_state(&state, None, None);
            f.set_run_box(params);
            f.bbox
        };
        // Neither: no cell (the writers use the bounds).
        assert_eq!(frame(&SimParams::default()), None);
        // Periodic in x and z, 20 m: x and z from −10 to 10, periodic; y
        // the spheres' bounds, radius included, open.
        let periodic = SimParams {
            periodic: crate::sim::PERIODIC_X | crate::sim::PERIODIC_Z,
            period: [20.0, 16.0],
            ..Default::default()
        };
        let b = frame(&periodic).unwrap();
        assert_eq!(b.pbc, [true, false, true]);
        assert_eq!(b.origin, [-10.0, -0.25, -8.0]);
        assert_eq!(
            b.cell,
            [[20.0, 0.0, 0.0], [0.0, 4.5, 0.0], [0.0, 0.0, 16.0]]
        );
        // Periodic in x, walls at ±12: z spans the walls, fixed.
        let walls = SimParams {
            periodic: crate::sim::PERIODIC_X,
            wall_half_extent: 12.0,
            ..periodic
        };
        let b = frame(&walls).unwrap();
        assert_eq!(b.pbc, [true, false, false]);
        assert_eq!((b.origin[2], b.cell[2][2]), (-12.0, 24.0));
        assert_eq!((b.origin[0], b.cell[0][0]), (-10.0, 20.0));
    }

    #[test]
    fn validate_names_the_bad_particle() {
        let mut f = Frame {
            positions: vec![[0.0; 3], [1.0, f64::NAN, 0.0]],
            ..Default::default()
        };
        let e = f.validate("t.xyz frame 0").unwrap_err().to_string();
        assert!(e.contains("particle 1") && e.contains("y"), "{e}");
        f.positions[1][1] = 0.0;
        f.radii = Some(vec![0.1, -1.0]);
        let e = f.validate("t").unwrap_err().to_string();
        assert!(e.contains("radius -1"), "{e}");
    }
}
