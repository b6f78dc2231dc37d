//! Walls of any analytic shape that move (issue #32): the case file's
//! `[[walls]]` (`spec.rs`), the shapes and their contacts with a sphere
//! (`shape.rs`), their motion (`motion.rs`), their triangles for drawing
//! (`surface.rs`), and here the run's list of
//! them ([`Walls`]), each placed at a time ([`Placed`]) and the force and
//! torque the spheres put on each ([`WallLoad`]).
//!
//! A wall's contacts use the contact law of the ground (flat-wall
//! contact: the sphere's own radius and mass), with the wall's velocity at
//! the contact point in the relative velocity and its spin in the relative
//! rotation, so a turning drum drags what it holds. Each facet of a wall
//! (a face a sphere can touch apart from the others) is a contact partner
//! of its own in the history tables: id [`wall_id`]`(wall, facet)`.

pub mod mesh;
pub mod mesh_shapes;
mod motion;
pub mod outlet;
mod servo;
mod shape;
mod spec;
mod surface;
pub mod table;

pub use mesh::TriMesh;
pub use motion::{Motion, Pose, Rotation, Wiggle};
pub use outlet::{BoxSpec, Outlet, OutletSpec, Region, Tally};
pub use servo::{Servo, Servos};
pub use shape::{Frustum, Shape, Side, Touch};
pub use spec::{RotateSpec, ServoSpec, WallSpec, WiggleSpec};
pub use surface::Surface;

use glam::{DVec3, Vec3, Vec4, Vec4Swizzles};

use super::WallMaterial;

/// The most walls a run may have.
pub const MAX_WALLS: usize = 64;
/// History ids per analytic wall: one for each facet it may have (a mesh
/// takes [`TriMesh::ids`]).
pub const FACET_IDS: u32 = 8;
/// The first wall's first facet's id in the contact tables; the others
/// count down from it (below the ground's and the box walls'), each wall's
/// after the one before's ([`Walls::first_ids`]), down to just above
/// [`MAX_SPHERE_ID`](crate::sim::history::MAX_SPHERE_ID).
pub const FIRST_WALL_ID: u32 = u32::MAX - 16;

/// The overlap with a wall, over the sphere's radius, past which a start
/// state is refused (or its spheres removed) by [`Walls::overlapping`].
pub const START_OVERLAP: f32 = 0.1;

/// The contact-history id of facet `facet` of a wall whose ids start
/// `first` below [`FIRST_WALL_ID`].
#[inline]
pub fn wall_id(first: u32, facet: u32) -> u32 {
    FIRST_WALL_ID - (first + facet)
}

/// One wall: its shape, the side the spheres are on, how it moves, what it
/// is made of.
#[derive(Clone, Debug, PartialEq)]
pub struct Wall {
    pub name: String,
    pub shape: Shape,
    pub side: Side,
    pub motion: Motion,
    /// What it is made of; `None`: the ground's material (the run's
    /// `wall-material`).
    pub material: Option<WallMaterial>,
    /// The point its torque is reported about: the rotation's centre when
    /// it turns, else the shape's own point (`point`, `centre`, a block's
    /// middle) unless given.
    pub torque_about: Vec3,
    /// Its column of the pair table (set by [`Walls::with_bodies`]).
    pub body: u32,
    /// A servo that moves it along its normal to hold a force; none by
    /// default.
    pub servo: Option<Servo>,
}

/// The walls of a run. Empty by default: the ground and box walls only.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Walls {
    pub list: Vec<Wall>,
}

/// A wall at one time: where it is, how it moves there, whether it is
/// there at all.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placed<'a> {
    pub index: u32,
    /// Where its history ids start ([`wall_id`]).
    pub first_id: u32,
    pub wall: &'a Wall,
    pub pose: Pose,
    pub present: bool,
}

/// The force and torque the spheres put on one wall in a step, and how
/// many contacts it had (f64 sums, in the engine's fixed order).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WallLoad {
    pub force: DVec3,
    /// About the wall's `torque_about` point.
    pub torque: DVec3,
    pub contacts: u32,
}

impl WallLoad {
    /// Adds `other` to this one.
    pub fn add(&mut self, other: &WallLoad) {
        self.force += other.force;
        self.torque += other.torque;
        self.contacts += other.contacts;
    }
}

/// Sums `parts` (one slice of per-wall loads each, in a fixed order) into
/// `into`, wall by wall.
pub fn sum_loads<'a>(into: &mut [WallLoad], parts: impl IntoIterator<Item = &'a [WallLoad]>) {
    into.fill(WallLoad::default());
    for part in parts {
        for (a, b) in into.iter_mut().zip(part) {
            a.add(b);
        }
    }
}

impl Walls {
    pub fn is_empty(&self) -> bool {
        self.list.is_empty()
    }

    pub fn len(&self) -> usize {
        self.list.len()
    }

    /// Slots a sphere's history table needs for the walls: every facet
    /// it may touch at once, summed over the walls.
    pub fn slots(&self) -> usize {
        self.list
            .iter()
            .map(|w| w.shape.facets(w.side) as usize)
            .sum()
    }

    /// Whether any wall moves (by its motion or a servo) or comes and
    /// goes.
    pub fn change(&self) -> bool {
        self.list.iter().any(|w| {
            w.motion.moves()
                || w.servo.is_some()
                || w.motion.from > 0.0
                || w.motion.until.is_finite()
        })
    }

    /// Whether any wall is a triangle mesh.
    pub fn meshes(&self) -> bool {
        self.list.iter().any(|w| matches!(w.shape, Shape::Mesh(_)))
    }

    /// Whether any wall has a servo.
    pub fn servos(&self) -> bool {
        self.list.iter().any(|w| w.servo.is_some())
    }

    /// The materials of walls that have their own (not the ground's), each
    /// once, in order of first use; gives each wall its pair-table column:
    /// `types` for the ground's material, `types + 1 + k` for the k-th of
    /// these.
    pub fn with_bodies(mut self, types: u32) -> (Self, Vec<WallMaterial>) {
        let mut own: Vec<WallMaterial> = Vec::new();
        for w in &mut self.list {
            w.body = match &w.material {
                None => types,
                Some(m) => {
                    let k = own.iter().position(|o| o == m).unwrap_or_else(|| {
                        own.push(m.clone());
                        own.len() - 1
                    });
                    types + 1 + k as u32
                }
            };
        }
        (self, own)
    }

    /// Where each wall's history ids start: after the one before's
    /// ([`Shape::ids`]).
    pub fn first_ids(&self) -> impl Iterator<Item = u32> + '_ {
        self.list.iter().scan(0u32, |next, w| {
            let first = *next;
            *next = next.saturating_add(w.shape.ids());
            Some(first)
        })
    }

    /// Every wall at time `t` (s).
    pub fn at(&self, t: f64) -> Vec<Placed<'_>> {
        self.list
            .iter()
            .zip(self.first_ids())
            .enumerate()
            .map(|(k, (w, first_id))| Placed {
                index: k as u32,
                first_id,
                wall: w,
                pose: w.motion.pose(t),
                present: w.motion.present(t),
            })
            .collect()
    }

    /// Whether neighbour lists of skin `skin` built with the walls at `t0`
    /// and the servos shifted by `at_build` no longer hold at `t1`, the
    /// servos at `servos`: the spheres and walls together may have closed
    /// by the skin, each by half of it (a sphere's own half is checked as
    /// it moves), or a wall came or went. `cpu-grid`'s rule, and a
    /// distributed run's for all its processes at once.
    pub fn lists_stale(
        &self,
        (t0, t1): (f64, f64),
        servos: &Servos,
        at_build: &[f64],
        skin: f32,
    ) -> bool {
        if !self.change() {
            return false;
        }
        let (far, switched) = self.moved(t0, t1);
        let far = far + servos.moved_since(at_build);
        switched || far > 0.5 * f64::from(skin)
    }

    /// How far any wall's surface may have moved between `t0` and `t1`
    /// (s), and whether the set of walls present changed: what decides
    /// whether neighbour lists built at `t0` still hold at `t1`.
    pub fn moved(&self, t0: f64, t1: f64) -> (f64, bool) {
        let mut far: f64 = 0.0;
        let mut switched = false;
        for w in &self.list {
            let m = &w.motion;
            switched |= m.present(t0) != m.present(t1);
            if m.moves() {
                let (point, turns) = match m.turning() {
                    Some((point, axis)) => (point, w.shape.turns_in_place(point, axis)),
                    None => (Vec3::ZERO, true),
                };
                far = far.max(m.travel(t0, t1, w.shape.extent_from(point), turns));
            }
        }
        (far, switched)
    }

    /// The spheres of `state` that a wall there at time `t` overlaps by
    /// more than a tenth of their radius ([`START_OVERLAP`]), each with the
    /// first such wall and the overlap over the radius: a start that puts
    /// spheres into (or through) a wall, which would throw them out.
    pub fn overlapping(&self, state: &super::ParticleState, t: f64) -> Vec<(usize, u32, f32)> {
        let placed = self.at(t);
        let mut out = Vec::new();
        for (i, p) in state.positions.iter().enumerate() {
            'walls: for w in &placed {
                let mut deep = None;
                w.touches(*p, 0.0, |_, touch| {
                    if touch.overlap > START_OVERLAP * p.w && deep.is_none() {
                        deep = Some(touch.overlap / p.w);
                    }
                });
                if let Some(d) = deep {
                    out.push((i, w.index, d));
                    break 'walls;
                }
            }
        }
        out
    }

    /// Checks what no single wall can: the count, and that their history
    /// ids fit between the spheres' and the ground's.
    pub fn validate(&self) -> Result<(), String> {
        if self.list.len() > MAX_WALLS {
            return Err(format!(
                "{} walls: at most {MAX_WALLS} are supported",
                self.list.len()
            ));
        }
        let ids: u64 = self.list.iter().map(|w| u64::from(w.shape.ids())).sum();
        let room = u64::from(FIRST_WALL_ID - crate::sim::history::MAX_SPHERE_ID);
        if ids > room {
            return Err(format!(
                "the walls' meshes have {} smooth patches in all: at most {} are supported \
                 (a patch is a piece of surface without a crease of {}° or more)",
                ids / u64::from(mesh::MESH_CONTACTS),
                room / u64::from(mesh::MESH_CONTACTS),
                mesh::CREASE_DEGREES
            ));
        }
        Ok(())
    }

    /// What a user should hear about the walls once (zero-area triangles
    /// left out of a mesh).
    pub fn warnings(&self) -> Vec<String> {
        self.list
            .iter()
            .filter_map(|w| match &w.shape {
                Shape::Mesh(m) if m.skipped > 0 => Some(format!(
                    "wall {}: {} zero-area triangles of its mesh are left out",
                    w.name, m.skipped
                )),
                _ => None,
            })
            .collect()
    }
}

impl Placed<'_> {
    /// Calls `f(id, touch)` for each contact of a sphere at `pos` (xyz,
    /// radius) with this wall, in the world's frame, where the overlap
    /// exceeds `near` (0, or minus the cohesion reach). Nothing when the
    /// wall is not there.
    #[inline]
    pub fn touches(&self, pos: Vec4, near: f32, mut f: impl FnMut(u32, Touch)) {
        if !self.present {
            return;
        }
        let w = self.wall;
        let x = self.pose.to_local(pos.xyz());
        w.shape.touches(w.side, x, pos.w, near, |t| {
            let touch = Touch {
                normal: self.pose.rotation * t.normal,
                point: self.pose.to_world(t.point),
                ..t
            };
            f(wall_id(self.first_id, t.facet), touch);
        });
    }

    /// Whether a sphere at `pos` is within reach of this wall.
    #[inline]
    pub fn near(&self, pos: Vec4, near: f32) -> bool {
        let mut any = false;
        self.touches(pos, near, |_, _| any = true);
        any
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_turning_drum_does_not_move_its_surface_but_a_sliding_box_does() {
        let drum = Wall {
            name: "drum".into(),
            shape: Shape::Axisymmetric(Frustum {
                centre: Vec3::ZERO,
                axis: Vec3::Z,
                lo: -1.0,
                hi: 1.0,
                radius_lo: 2.0,
                radius_hi: 2.0,
                caps: true,
            }),
            side: Side::In,
            motion: Motion {
                rotation: Some(Rotation {
                    point: Vec3::new(0.0, 0.0, 5.0),
                    axis: Vec3::Z,
                    omega: 3.0,
                }),
                ..Motion::default()
            },
            material: None,
            torque_about: Vec3::ZERO,
            body: 0,
            servo: None,
        };
        let walls = Walls {
            list: vec![drum.clone()],
        };
        assert_eq!(walls.moved(0.0, 10.0), (0.0, false));
        // Its contact point moves with it: ω × r at the rim.
        let placed = walls.at(0.25);
        let mut seen = Vec::new();
        placed[0].touches(Vec4::new(0.0, -1.95, 0.0, 0.1), 0.0, |id, t| {
            seen.push((id, t))
        });
        assert_eq!(seen.len(), 1);
        assert_eq!(seen[0].0, wall_id(0, 0));
        assert_eq!(walls.first_ids().collect::<Vec<_>>(), [0]);
        let v = placed[0].pose.velocity_at(seen[0].1.point);
        assert!((v - Vec3::new(6.0, 0.0, 0.0)).length() < 1e-4, "{v}");
        // The same drum turning about another axis, and a sliding box.
        let mut off = drum.clone();
        off.motion.rotation.as_mut().unwrap().axis = Vec3::X;
        let slide = Wall {
            shape: Shape::Block {
                lo: Vec3::ZERO,
                hi: Vec3::ONE,
            },
            motion: Motion {
                velocity: Vec3::new(0.0, 0.0, -2.0),
                until: 1.0,
                ..Motion::default()
            },
            ..drum
        };
        let walls = Walls {
            list: vec![off, slide],
        };
        let (far, switched) = walls.moved(0.0, 0.5);
        assert!(far >= 1.0 && !switched);
        assert!(walls.moved(0.5, 1.5).1);
        assert_eq!(walls.slots(), 3 + 6);
    }
}
