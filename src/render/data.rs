//! How a frame read from a file is drawn: which column colours it, what
//! radius its spheres get, and the box around it. Shared by
//! `jostle render FILE` and the file viewer.

use glam::{Vec3, Vec4};

use super::{ColorBy, Style};
use crate::Error;
use crate::io::Frame;
use crate::sim::ParticleState;

/// Where sphere radii come from.
#[derive(Clone, Debug, PartialEq)]
pub enum RadiusFrom {
    /// The file's radius column if it has one, else [`auto_radius`].
    Auto,
    /// Every sphere this radius.
    Fixed(f32),
    /// A numeric column, by name.
    Column(String),
}

/// Which of the file's axes points up on screen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum UpAxis {
    X,
    /// jostle's own convention (gravity along −y).
    #[default]
    Y,
    /// Most DEM and MD codes (LAMMPS' `fix gravity … vector 0 0 -1`).
    Z,
}

impl UpAxis {
    /// A file point in jostle's y-up world (a rotation, so shapes and
    /// handedness are kept).
    pub fn to_world(self, p: [f64; 3]) -> Vec3 {
        let [x, y, z] = p.map(|v| v as f32);
        match self {
            UpAxis::X => Vec3::new(-y, x, z),
            UpAxis::Y => Vec3::new(x, y, z),
            UpAxis::Z => Vec3::new(x, z, -y),
        }
    }
}

/// How a data set is drawn.
#[derive(Clone, Debug, PartialEq)]
pub struct DataStyle {
    /// The numeric column that colours the spheres through the colormap;
    /// `None`: the file's own `red green blue`, else a colour per `type` or
    /// `species`, else one colour.
    pub color_by: Option<String>,
    /// Range mapped onto the colormap; `None`: the column's range in the
    /// frame first drawn.
    pub range: Option<(f32, f32)>,
    pub radius: RadiusFrom,
    /// Draw the box's edges (the file's box, or the data's bounds).
    pub draw_box: bool,
    /// The file's up axis. Default y.
    pub up: UpAxis,
}

impl Default for DataStyle {
    fn default() -> Self {
        DataStyle {
            color_by: None,
            range: None,
            radius: RadiusFrom::Auto,
            draw_box: true,
            up: UpAxis::Y,
        }
    }
}

/// A radius for point data without one: a third of the mean spacing
/// (the cube root of the box volume per particle).
pub fn auto_radius(frame: &Frame) -> f32 {
    let (lo, hi) = frame.box_or_bounds().bounds();
    let side: Vec<f64> = (0..3).map(|d| (hi[d] - lo[d]).max(1e-9)).collect();
    let spacing = (side[0] * side[1] * side[2] / frame.len().max(1) as f64).cbrt();
    let r = (spacing / 3.0) as f32;
    if r.is_finite() && r > 0.0 { r } else { 1.0 }
}

/// The range of `values`, never empty.
fn range_of(values: &[f64]) -> (f32, f32) {
    let (lo, hi) = values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(*v), hi.max(*v))
        });
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let (lo, hi) = (lo as f32, hi as f32);
    if hi - lo < 1e-6 * lo.abs().max(1e-6) {
        (lo, lo + 1e-6_f32.max(lo.abs() * 1e-6))
    } else {
        (lo, hi)
    }
}

/// The spheres of `frame` as `style` draws them, and the style the
/// renderer needs (`Attribute` colouring with its range, no ground); the
/// colour column's values ride in `colour.w`. Fails naming the columns
/// there are when `style` names one that is missing or not numeric.
pub fn spheres(
    frame: &Frame,
    style: &DataStyle,
    base: &Style,
) -> Result<(ParticleState, Style), Error> {
    let n = frame.len();
    let missing = |name: &str, what: &str| {
        Error::invalid(format!(
            "there is no numeric column {name:?} to {what}; columns: {}",
            frame.numeric_columns().join(", ")
        ))
    };
    let radii: Vec<f32> = match &style.radius {
        RadiusFrom::Fixed(r) => vec![*r; n],
        RadiusFrom::Column(c) => frame
            .column_values(c)
            .ok_or_else(|| missing(c, "take radii from"))?
            .into_iter()
            .map(|r| r as f32)
            .collect(),
        RadiusFrom::Auto => match &frame.radii {
            Some(r) => r.iter().map(|r| *r as f32).collect(),
            None => vec![auto_radius(frame); n],
        },
    };
    if let Some(bad) = radii.iter().find(|r| !(r.is_finite() && **r > 0.0)) {
        return Err(Error::invalid(format!(
            "a radius of {bad}: radii must be positive (choose another --radius)"
        )));
    }
    let mut out = *base;
    out.ground = false;
    let values = match &style.color_by {
        Some(c) => {
            let v = frame
                .column_values(c)
                .ok_or_else(|| missing(c, "colour by"))?;
            out.color_by = ColorBy::Attribute;
            out.range = style.range.unwrap_or_else(|| range_of(&v));
            Some(v)
        }
        None => {
            out.color_by = ColorBy::Own;
            None
        }
    };
    let own = frame.own_colours();
    let mut state = ParticleState {
        positions: Vec::with_capacity(n),
        velocities: Vec::with_capacity(n),
        colours: Vec::with_capacity(n),
        omegas: vec![Vec4::ZERO; n],
    };
    for i in 0..n {
        let p = style.up.to_world(frame.positions[i]);
        state.positions.push(p.extend(radii[i]));
        let v = style
            .up
            .to_world(frame.velocities.as_ref().map_or([0.0; 3], |v| v[i]));
        state.velocities.push(v.extend(0.0));
        let c = own(i);
        let w = values.as_ref().map_or(0.0, |v| v[i] as f32);
        state.colours.push(Vec4::new(c[0], c[1], c[2], w));
    }
    Ok((state, out))
}

/// Walls' `surface` (in the file's axes) in the world `up` makes.
pub fn surface_to_world(
    mut surface: crate::sim::geometry::Surface,
    up: UpAxis,
) -> crate::sim::geometry::Surface {
    for p in &mut surface.points {
        *p = up.to_world(p.as_dvec3().to_array());
    }
    surface
}

/// The box's twelve edges in the world `up` makes, for
/// [`Renderer::set_lines`](super::Renderer::set_lines).
pub fn box_edges(frame: &Frame, up: UpAxis) -> Vec<[Vec3; 2]> {
    frame
        .box_or_bounds()
        .edges()
        .iter()
        .map(|[a, b]| [up.to_world(*a), up.to_world(*b)])
        .collect()
}

/// The edges of a simulation's periodic domain, for
/// [`Renderer::set_lines`](super::Renderer::set_lines): [−L/2, L/2] along
/// each periodic axis, the spheres' extent along the others, from the
/// ground to the top sphere. `None` without periodic axes.
pub fn domain_edges(
    params: &crate::sim::SimParams,
    state: &ParticleState,
) -> Option<Vec<[Vec3; 2]>> {
    if params.periodic == 0 || state.is_empty() {
        return None;
    }
    let (mut lo, hi) = sim_bounds(params, state);
    lo.y = params.ground_height;
    let f = |v: Vec3| v.as_dvec3().to_array();
    let b = crate::io::SimBox::orthogonal(f(lo), f(hi), [false; 3]);
    Some(
        b.edges()
            .iter()
            .map(|[a, b]| {
                [
                    glam::DVec3::from(*a).as_vec3(),
                    glam::DVec3::from(*b).as_vec3(),
                ]
            })
            .collect(),
    )
}

/// What a camera frames for a simulation: every sphere of `state`, down to
/// the ground, and the whole periodic domain along periodic axes.
pub fn sim_bounds(params: &crate::sim::SimParams, state: &ParticleState) -> (Vec3, Vec3) {
    let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
    for p in &state.positions {
        lo = lo.min(p.truncate() - p.w);
        hi = hi.max(p.truncate() + p.w);
    }
    lo.y = lo.y.min(params.ground_height);
    for axis in [0, 2] {
        if let Some(l) = params.period_of(axis) {
            (lo[axis], hi[axis]) = (-0.5 * l, 0.5 * l);
        }
    }
    (lo, hi)
}

/// The bounds the camera frames: the box and every sphere of `state`
/// (already in world axes).
pub fn bounds(frame: &Frame, state: &ParticleState, up: UpAxis) -> (Vec3, Vec3) {
    let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
    for c in frame.box_or_bounds().corners() {
        let w = up.to_world(c);
        lo = lo.min(w);
        hi = hi.max(w);
    }
    for p in &state.positions {
        lo = lo.min(p.truncate() - p.w);
        hi = hi.max(p.truncate() + p.w);
    }
    (lo, hi)
}
