//! A case file's `[[walls]]` entry as written ([`WallSpec`]: every key
//! optional, snake_case like every case-file key, unknown keys refused) and its check into a
//! [`Wall`]: the keys a shape needs, none it does not use, every default
//! stated here.
//!
//! ```toml
//! [[walls]]
//! name = "drum"
//! shape = "cylinder"     # plane | block | sphere | cylinder | cone
//! side = "in"            # in (default) | out; a plane has no side
//! centre = [0, 0, 0]     # a point on the axis
//! axis = [0, 0, 1]
//! radius = 0.1
//! span = [-0.05, 0.05]   # along the axis from the centre; default endless
//! caps = true            # closed ends (default: true when the span is finite)
//! rotate = { axis = [0, 0, 1], point = [0, 0, 0], period = 2.0 }
//!
//! [[walls]]
//! name = "press"
//! shape = "plane"
//! point = [0, 0.1, 0]
//! normal = [0, -1, 0]
//! table = { file = "press.csv" }   # t, y (and x, z, angle with axis): linear between rows
//!
//! [[walls]]
//! name = "chute"
//! shape = "mesh"
//! file = "chute.stl"     # .stl (binary or ASCII) or .obj, relative to the case file
//! scale = 0.001          # on load, first: millimetres to metres (default 1)
//! orient = { axis = [1, 0, 0], degrees = -90 }   # then about the origin (default none)
//! translate = [0, 0.2, 0]                        # then moved (default none)
//! ```

use std::path::PathBuf;
use std::sync::Arc;

use glam::{Quat, Vec3};
use serde::{Deserialize, Serialize};

use super::table::MotionTable;
use super::{Frustum, Motion, Rotation, Servo, Shape, Side, TriMesh, Wall, Wiggle};
use crate::sim::WallMaterial;

/// One `[[walls]]` entry.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    /// Its name in the wall-force output. Default `wall K` (K from 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// `plane`, `block`, `sphere`, `cylinder`, `cone` or `mesh`. Required.
    #[serde(default)]
    pub shape: String,
    /// `in` (the spheres are inside: a drum, a hopper, a box) or `out`
    /// (outside: a rod, a ball, a blade). Default `in`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub side: Option<String>,
    /// `rigid`, `particles` or a material's name. Default: the run's
    /// `wall-material`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub material: Option<WallMaterial>,
    /// plane: a point on it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point: Option<[f32; 3]>,
    /// plane: the side the spheres are on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normal: Option<[f32; 3]>,
    /// plane: bounded to a rectangle of these sides (m) centred on
    /// `point`, met from either side (a plate: two triangles, exact).
    /// Default endless.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size: Option<[f32; 2]>,
    /// plane with `size`: the direction of its first side (in the plane).
    /// Default the x axis projected onto the plane (z where the normal is
    /// along x).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub edge: Option<[f32; 3]>,
    /// block: its low and high corners.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lo: Option<[f32; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hi: Option<[f32; 3]>,
    /// sphere: its centre; cylinder, cone: a point on the axis.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub centre: Option<[f32; 3]>,
    /// cylinder, cone: the axis direction.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axis: Option<[f32; 3]>,
    /// sphere, cylinder: the radius.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f32>,
    /// cone: the radii at the span's two ends.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radii: Option<[f32; 2]>,
    /// cylinder, cone: from where to where along the axis, measured from
    /// the centre. Default (cylinder only): endless.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub span: Option<[f32; 2]>,
    /// cylinder, cone: closed ends. Default true for a finite span.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub caps: Option<bool>,
    /// mesh: the file, `.stl` (binary or ASCII) or `.obj` (relative to
    /// the case file).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<PathBuf>,
    /// mesh: a factor its coordinates are multiplied by on load, first.
    /// Default 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<f32>,
    /// mesh: a rotation about the origin on load, after the scale.
    /// Default none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orient: Option<OrientSpec>,
    /// mesh: a displacement on load, last. Default none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub translate: Option<[f32; 3]>,
    /// Steady velocity, m/s. Default still.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<[f32; 3]>,
    /// A rotation about an axis. Default none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotate: Option<RotateSpec>,
    /// A sinusoidal displacement. Default none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wiggle: Option<WiggleSpec>,
    /// There from this time on, s. Default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from: Option<f64>,
    /// … until this time, s (then removed). Default never.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub until: Option<f64>,
    /// The point its torque is reported about. Default: the rotation's
    /// point, else the shape's own (its point, centre, a block's middle).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torque_about: Option<[f32; 3]>,
    /// plane: move along the normal to hold a force. Default none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub servo: Option<ServoSpec>,
    /// Displacements and angles at given times from a CSV file. Default
    /// none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub table: Option<TableSpec>,
}

/// `table = { file = "lid.csv", axis = [0, 1, 0], point = [0, 0, 0] }`:
/// the wall's displacement (columns `x`, `y`, `z`, m) and rotation angle
/// (`angle`, rad, about `axis` through `point`, default the origin) at the
/// times of column `t` (s), linear between rows, held before the first
/// and after the last (`sim::geometry::table`). `axis` is needed with an
/// `angle` column and used only then.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableSpec {
    /// The CSV file (relative to the case file).
    pub file: PathBuf,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axis: Option<[f32; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point: Option<[f32; 3]>,
}

/// `servo = { force = F, max_speed = v }` (or `pressure = P, area = A`
/// for F = P·A): the plane moves along its normal at
/// gain·(F − the spheres' push), at most `max_speed` (m/s) either way;
/// `gain` (m/(s·N)) defaults to max_speed / F.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoSpec {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pressure: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub area: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_speed: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gain: Option<f64>,
}

impl ServoSpec {
    fn servo(&self) -> Result<Servo, String> {
        let force = match (self.force, self.pressure, self.area) {
            (Some(f), None, None) => f,
            (None, Some(p), Some(a)) => p * a,
            (None, Some(_), None) => {
                return Err("servo: a pressure needs the area it acts on".into());
            }
            (None, None, _) => {
                return Err("servo: give the target force (or pressure and area)".into());
            }
            _ => return Err("servo: give force, or pressure and area, not both".into()),
        };
        let max_speed = self.max_speed.ok_or("servo: give max_speed (m/s)")?;
        Ok(Servo {
            force,
            max_speed,
            gain: self.gain.unwrap_or(f64::from(max_speed) / force),
        })
    }
}

/// `rotate = { … }`: about the line through `point` (default the origin)
/// along `axis`, at `omega` rad/s or one turn per `period` s (one of the
/// two; negative turns the other way).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotateSpec {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point: Option<[f32; 3]>,
    pub axis: [f32; 3],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub omega: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub period: Option<f32>,
}

/// `orient = { axis = [x, y, z], degrees = a }`: a mesh turned on load by
/// `a` degrees about `axis` through the origin (right-handed).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OrientSpec {
    pub axis: [f32; 3],
    pub degrees: f32,
}

/// `wiggle = { amplitude = [ax, ay, az], period = T }`: A·sin(2πt/T).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WiggleSpec {
    pub amplitude: [f32; 3],
    pub period: f32,
}

impl WallSpec {
    /// The wall this entry describes (`k`: its place in the list, from 0,
    /// for the default name), or a message naming it and the key.
    pub fn wall(&self, k: usize) -> Result<Wall, String> {
        let name = self
            .name
            .clone()
            .unwrap_or_else(|| format!("wall {}", k + 1));
        self.build(name.clone())
            .map_err(|e| format!("[[walls]] {} ({name}): {e}", k + 1))
    }

    fn build(&self, name: String) -> Result<Wall, String> {
        let v = |a: Option<[f32; 3]>| a.map(Vec3::from);
        let need = |key: &str, a: Option<[f32; 3]>| {
            v(a).ok_or_else(|| format!("a {} needs {key}", self.shape))
        };
        // Keys each shape reads; any other shape key given is a mistake.
        let uses: &[&str] = match self.shape.as_str() {
            "plane" => &["point", "normal", "size", "edge"],
            "block" => &["lo", "hi"],
            "sphere" => &["centre", "radius"],
            "cylinder" => &["centre", "axis", "radius", "span", "caps"],
            "cone" => &["centre", "axis", "radii", "span", "caps"],
            "mesh" => &["file", "scale", "orient", "translate"],
            "" => {
                return Err(
                    "shape is missing: plane, block, sphere, cylinder, cone or mesh".into(),
                );
            }
            other => {
                return Err(format!(
                    "unknown shape {other}: plane, block, sphere, cylinder, cone or mesh"
                ));
            }
        };
        let given = [
            ("point", self.point.is_some()),
            ("normal", self.normal.is_some()),
            ("size", self.size.is_some()),
            ("edge", self.edge.is_some()),
            ("lo", self.lo.is_some()),
            ("hi", self.hi.is_some()),
            ("centre", self.centre.is_some()),
            ("axis", self.axis.is_some()),
            ("radius", self.radius.is_some()),
            ("radii", self.radii.is_some()),
            ("span", self.span.is_some()),
            ("caps", self.caps.is_some()),
            ("file", self.file.is_some()),
            ("scale", self.scale.is_some()),
            ("orient", self.orient.is_some()),
            ("translate", self.translate.is_some()),
        ];
        if let Some((key, _)) = given.iter().find(|(k, g)| *g && !uses.contains(k)) {
            return Err(format!(
                "a {} has no {key} (its keys: {})",
                self.shape,
                uses.join(", ")
            ));
        }
        let side = match (self.shape.as_str(), self.side.as_deref()) {
            ("plane", Some(_)) if self.size.is_some() => {
                return Err("a bounded plane has no side: spheres meet it from either side".into());
            }
            ("plane", Some(_)) => {
                return Err("a plane has no side: its normal points to the spheres".into());
            }
            ("mesh", Some(_)) => {
                return Err("a mesh has no side: spheres meet it from either side".into());
            }
            (_, None | Some("in")) => Side::In,
            (_, Some("out")) => Side::Out,
            (_, Some(s)) => return Err(format!("side is in or out, not {s}")),
        };
        let span = |endless: bool| -> Result<(f32, f32), String> {
            match self.span {
                Some([lo, hi]) => Ok((lo, hi)),
                None if endless => Ok((f32::NEG_INFINITY, f32::INFINITY)),
                None => Err(format!("a {} needs span = [from, to]", self.shape)),
            }
        };
        if self.edge.is_some() && self.size.is_none() {
            return Err("edge orients a bounded plane: give its size too".into());
        }
        let shape = match self.shape.as_str() {
            "plane" if self.size.is_some() => {
                if self.servo.is_some() {
                    return Err(
                        "a bounded plane (size) takes no servo yet: leave size out for an \
                         endless servo plane"
                            .into(),
                    );
                }
                let corners = rectangle(
                    need("point", self.point)?,
                    need("normal", self.normal)?,
                    self.size.expect("checked"),
                    v(self.edge),
                )?;
                let [a, b, c, d] = corners;
                Shape::Mesh(Arc::new(TriMesh::new(&[[a, b, c], [a, c, d]])?))
            }
            "plane" => Shape::Plane {
                point: need("point", self.point)?,
                normal: need("normal", self.normal)?,
            },
            "block" => Shape::Block {
                lo: need("lo", self.lo)?,
                hi: need("hi", self.hi)?,
            },
            "sphere" => Shape::Sphere {
                centre: need("centre", self.centre)?,
                radius: self.radius.ok_or("a sphere needs radius")?,
            },
            "mesh" => Shape::Mesh(Arc::new(self.mesh()?)),
            kind => {
                let cylinder = kind == "cylinder";
                let (lo, hi) = span(cylinder)?;
                let [radius_lo, radius_hi] = if cylinder {
                    [self.radius.ok_or("a cylinder needs radius")?; 2]
                } else {
                    self.radii.ok_or("a cone needs radii = [at from, at to]")?
                };
                if !cylinder && radius_lo == radius_hi {
                    return Err("a cone's two radii are equal: make it a cylinder".into());
                }
                let finite = lo.is_finite() && hi.is_finite();
                let caps = self.caps.unwrap_or(finite);
                if caps && !finite {
                    return Err("an endless cylinder has no caps: give span".into());
                }
                Shape::Axisymmetric(Frustum {
                    centre: need("centre", self.centre)?,
                    axis: need("axis", self.axis)?,
                    lo,
                    hi,
                    radius_lo,
                    radius_hi,
                    caps,
                })
            }
        };
        shape.validate()?;
        let shape = shape.normalised();
        let rotation = match &self.rotate {
            None => None,
            Some(r) => {
                let axis = Vec3::from(r.axis);
                if !(axis.is_finite() && axis.length() > 1e-12) {
                    return Err("rotate: the axis has zero length: give a direction".into());
                }
                let omega = match (r.omega, r.period) {
                    (Some(w), None) => w,
                    (None, Some(t)) if t != 0.0 && t.is_finite() => std::f32::consts::TAU / t,
                    (None, Some(t)) => return Err(format!("rotate: period must be ≠ 0, not {t}")),
                    _ => return Err("rotate: give omega (rad/s) or period (s), one of them".into()),
                };
                Some(Rotation {
                    point: v(r.point).unwrap_or(Vec3::ZERO),
                    axis: axis.normalize(),
                    omega,
                })
            }
        };
        let motion = Motion {
            velocity: v(self.velocity).unwrap_or(Vec3::ZERO),
            rotation,
            wiggle: self.wiggle.as_ref().map(|w| Wiggle {
                amplitude: Vec3::from(w.amplitude),
                period: w.period,
            }),
            table: self.table.as_ref().map(TableSpec::table).transpose()?,
            from: self.from.unwrap_or(0.0),
            until: self.until.unwrap_or(f64::INFINITY),
        };
        motion.validate()?;
        let own_point = match &shape {
            &Shape::Plane { point, .. } => point,
            &Shape::Block { lo, hi } => 0.5 * (lo + hi),
            &Shape::Sphere { centre, .. } | &Shape::Axisymmetric(Frustum { centre, .. }) => centre,
            Shape::Mesh(m) => 0.5 * (m.lo + m.hi),
        };
        let torque_about = v(self.torque_about)
            .or(rotation.map(|r| r.point))
            .unwrap_or(own_point);
        if !torque_about.is_finite() {
            return Err("torque_about must be finite".into());
        }
        let servo = self.servo.as_ref().map(ServoSpec::servo).transpose()?;
        if let Some(s) = &servo {
            s.validate(&shape)?;
        }
        Ok(Wall {
            name,
            shape,
            side,
            motion,
            material: self.material.clone(),
            torque_about,
            body: 0,
            servo,
        })
    }
}

/// The corners, in turn, of a rectangle of sides `size` centred on
/// `point` in the plane of `normal`, its first side along `edge` (default
/// x, or z where the normal is along x) projected onto the plane.
fn rectangle(
    point: Vec3,
    normal: Vec3,
    size: [f32; 2],
    edge: Option<Vec3>,
) -> Result<[Vec3; 4], String> {
    if !(normal.is_finite() && normal.length() > 1e-12) {
        return Err("the normal has zero length: give a direction".into());
    }
    let [w, h] = size;
    if !(w > 0.0 && h > 0.0 && w.is_finite() && h.is_finite()) {
        return Err(format!(
            "size = [{w}, {h}]: both sides must be > 0 and finite"
        ));
    }
    let n = normal.normalize();
    let guess = edge.unwrap_or(if n.x.abs() > 0.9 { Vec3::Z } else { Vec3::X });
    let e1 = guess - n * guess.dot(n);
    if !(e1.is_finite() && e1.length() > 1e-6 * guess.length().max(1e-30)) {
        return Err(format!(
            "edge = {guess}: it lies along the normal; give a direction in the plane"
        ));
    }
    let e1 = e1.normalize() * (0.5 * w);
    let e2 = n.cross(e1.normalize()) * (0.5 * h);
    Ok([
        point - e1 - e2,
        point + e1 - e2,
        point + e1 + e2,
        point - e1 + e2,
    ])
}

impl TableSpec {
    /// The table read.
    fn table(&self) -> Result<Arc<MotionTable>, String> {
        let axis = self.axis.map(Vec3::from);
        let point = Vec3::from(self.point.unwrap_or([0.0; 3]));
        let t = MotionTable::read(&self.file, axis.unwrap_or(Vec3::Z), point)?;
        if t.angles.is_some() && axis.is_none() {
            return Err(format!(
                "table: {} has an angle column: give the axis it turns about \
                 (table = {{ file = …, axis = [x, y, z] }})",
                self.file.display()
            ));
        }
        Ok(Arc::new(t))
    }
}

impl WallSpec {
    /// A mesh entry's triangles, read, transformed (scale, orient,
    /// translate) and welded.
    fn mesh(&self) -> Result<TriMesh, String> {
        let path = self
            .file
            .as_ref()
            .ok_or("a mesh needs file = \"….stl\" or \"….obj\"")?;
        let scale = self.scale.unwrap_or(1.0);
        if !(scale > 0.0 && scale.is_finite()) {
            return Err(format!("scale must be > 0 and finite, not {scale}"));
        }
        let turn = match &self.orient {
            None => Quat::IDENTITY,
            Some(o) => {
                let axis = Vec3::from(o.axis);
                if !(axis.is_finite() && axis.length() > 1e-12) {
                    return Err("orient: the axis has zero length: give a direction".into());
                }
                if !o.degrees.is_finite() {
                    return Err(format!("orient: degrees must be finite, not {}", o.degrees));
                }
                Quat::from_axis_angle(axis.normalize(), o.degrees.to_radians())
            }
        };
        let shift = Vec3::from(self.translate.unwrap_or([0.0; 3]));
        if !shift.is_finite() {
            return Err("translate must be finite".into());
        }
        let triangles: Vec<[Vec3; 3]> = crate::io::mesh_file::read_triangles(path)?
            .into_iter()
            .map(|t| t.map(|v| turn * (v * scale) + shift))
            .collect();
        TriMesh::new(&triangles).map_err(|e| format!("mesh {}: {e}", path.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> WallSpec {
        toml::from_str(s).unwrap()
    }

    #[test]
    fn a_drum_entry_becomes_a_capped_turning_cylinder() {
        let w = parse(
            "shape = 'cylinder'\ncentre = [0, 0, 0]\naxis = [0, 0, 2]\nradius = 0.1\n\
             span = [-0.05, 0.05]\nrotate = { axis = [0, 0, 1], period = 2.0 }",
        )
        .wall(0)
        .unwrap();
        assert_eq!(w.name, "wall 1");
        assert!(matches!(w.shape, Shape::Axisymmetric(f) if f.caps && f.axis == Vec3::Z));
        let r = w.motion.rotation.unwrap();
        assert!((r.omega - std::f32::consts::PI).abs() < 1e-6);
        assert!(w.shape.turns_in_place(r.point, r.axis));
    }

    #[test]
    fn mistakes_are_named_with_the_wall() {
        let cases = [
            (
                "shape = 'plane'\npoint = [0, 0, 0]\nnormal = [0, 1, 0]\nradius = 1",
                "a plane has no radius",
            ),
            (
                "shape = 'cylinder'\ncentre = [0, 0, 0]\naxis = [0, 0, 0]\nradius = 1",
                "axis has zero length",
            ),
            (
                "shape = 'cone'\ncentre = [0, 0, 0]\naxis = [0, 1, 0]\nradii = [1, 2]",
                "needs span",
            ),
            ("shape = 'blob'", "unknown shape blob"),
            (
                "shape = 'sphere'\ncentre = [0, 0, 0]\nradius = 1\nrotate = { axis = [0, 1, 0] }",
                "give omega",
            ),
            (
                "name = 'lid'\nshape = 'block'\nlo = [0, 0, 0]\nhi = [1, 1, 1]\nfrom = 2\nuntil = 1",
                "from must be before until",
            ),
        ];
        for (text, want) in cases {
            let e = parse(text).wall(2).unwrap_err();
            assert!(e.contains(want) && e.starts_with("[[walls]] 3 ("), "{e}");
        }
        assert!(toml::from_str::<WallSpec>("shape = 'plane'\nradious = 1").is_err());
    }
}
