//! Walls as triangles, for drawing and for output beside a run's frames
//! (`run --walls-out`): each wall where it is at one time, its analytic
//! shape tessellated finely enough to look round ([`AROUND`] facets about
//! a cylinder's or cone's axis, a ball [`AROUND`]/2 × [`AROUND`]), an
//! unbounded one (a plane, an endless tube) cut to a box about the run,
//! a mesh as its own triangles. The contacts never use these: they are
//! exact (`shape.rs`). Each triangle faces the spheres (its right-handed
//! normal points to the side they are on); a mesh keeps its file's order.

use glam::Vec3;

use super::{Frustum, Placed, Shape, Side};

/// Facets about the axis of a cylinder or cone, and about a ball.
pub const AROUND: u32 = 64;

/// The triangles of some walls, in the world's frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Surface {
    pub points: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
    /// Each triangle's wall: its index in the case's `[[walls]]`.
    pub wall: Vec<u32>,
}

impl Surface {
    /// Every wall of `placed` that is there, where it is; a plane cut to
    /// a square and an endless tube to a length that cover the box
    /// `lo..hi` (the run's cell, or its spheres' bounds) and the other
    /// walls.
    pub fn of_walls(placed: &[Placed<'_>], lo: Vec3, hi: Vec3) -> Surface {
        let mut s = Surface::default();
        let (mut lo, mut hi) = (lo, hi);
        for bounded in [true, false] {
            for p in placed.iter().filter(|p| p.present) {
                if p.wall.shape.extent_from(Vec3::ZERO).is_finite() != bounded {
                    continue;
                }
                // The box in the wall's own frame: its centre and half diagonal.
                let centre = p.pose.to_local(0.5 * (lo + hi));
                let half = 0.5 * (hi - lo).length().max(1e-6);
                let tris = local_triangles(&p.wall.shape, p.wall.side, centre, half);
                s.push(
                    p.index,
                    tris.into_iter().map(|t| t.map(|v| p.pose.to_world(v))),
                );
            }
            for v in &s.points {
                (lo, hi) = (lo.min(*v), hi.max(*v));
            }
        }
        s
    }

    fn push(&mut self, wall: u32, tris: impl Iterator<Item = [Vec3; 3]>) {
        for t in tris {
            let k = self.points.len() as u32;
            self.points.extend(t);
            self.triangles.push([k, k + 1, k + 2]);
            self.wall.push(wall);
        }
    }

    /// Its total area, m².
    pub fn area(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|k| self.points[k as usize].as_dvec3());
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }
}

/// The shape's triangles in its own frame, facing the spheres on `side`;
/// `centre` and `half`: the box that bounds an unbounded shape.
fn local_triangles(shape: &Shape, side: Side, centre: Vec3, half: f32) -> Vec<[Vec3; 3]> {
    let mut tris = match shape {
        Shape::Plane { point, normal } => {
            let q = centre - *normal * (centre - *point).dot(*normal);
            let u = normal.any_orthonormal_vector();
            // u × v = n: the square below faces the spheres.
            let (u, v) = (u * half, normal.cross(u) * half);
            return quad([q - u - v, q + u - v, q + u + v, q - u + v]);
        }
        Shape::Block { lo, hi } => block(*lo, *hi),
        Shape::Sphere { centre, radius } => ball(*centre, *radius),
        Shape::Axisymmetric(f) => frustum(f, centre, half),
        Shape::Mesh(m) => return m.triangle_corners().collect(),
    };
    // Built facing out of the solid; inside it the spheres see the other face.
    if side == Side::In {
        for t in &mut tris {
            t.swap(1, 2);
        }
    }
    tris
}

/// The two triangles of the quadrilateral a b c d (counter-clockwise
/// about its normal).
fn quad([a, b, c, d]: [Vec3; 4]) -> Vec<[Vec3; 3]> {
    vec![[a, b, c], [a, c, d]]
}

/// A box's twelve triangles, facing out.
fn block(lo: Vec3, hi: Vec3) -> Vec<[Vec3; 3]> {
    let mut tris = Vec::with_capacity(12);
    for a in 0..3 {
        let (b, c) = ((a + 1) % 3, (a + 2) % 3);
        for (at, out) in [(lo[a], -1.0f32), (hi[a], 1.0)] {
            let corner = |sb: f32, sc: f32| {
                let mut v = Vec3::ZERO;
                v[a] = at;
                v[b] = sb;
                v[c] = sc;
                v
            };
            let q = [
                corner(lo[b], lo[c]),
                corner(hi[b], lo[c]),
                corner(hi[b], hi[c]),
                corner(lo[b], hi[c]),
            ];
            // e_b × e_c = e_a: counter-clockwise faces +a.
            if out > 0.0 {
                tris.extend(quad(q));
            } else {
                tris.extend(quad([q[0], q[3], q[2], q[1]]));
            }
        }
    }
    tris
}

/// A ball of `AROUND / 2` rings and `AROUND` segments, facing out.
fn ball(centre: Vec3, radius: f32) -> Vec<[Vec3; 3]> {
    let (rings, around) = (AROUND / 2, AROUND);
    let at = |i: u32, j: u32| {
        let th = std::f32::consts::PI * i as f32 / rings as f32;
        let ph = std::f32::consts::TAU * j as f32 / around as f32;
        centre + radius * Vec3::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin())
    };
    let mut tris = Vec::new();
    for i in 0..rings {
        for j in 0..around {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            // Leave out the triangles that shrink to a point at the poles.
            if i + 1 < rings {
                tris.push([a, c, b]);
            }
            if i > 0 {
                tris.push([a, d, c]);
            }
        }
    }
    tris
}

/// A frustum's side and, when closed, its end discs, facing out; an
/// infinite end is cut where the box (`centre`, `half`) ends along the axis.
fn frustum(f: &Frustum, centre: Vec3, half: f32) -> Vec<[Vec3; 3]> {
    let along = (centre - f.centre).dot(f.axis);
    let lo = if f.lo.is_finite() { f.lo } else { along - half };
    let hi = if f.hi.is_finite() { f.hi } else { along + half };
    let u = f.axis.any_orthonormal_vector();
    let v = f.axis.cross(u);
    let ring = |h: f32, r: f32, j: u32| {
        let ph = std::f32::consts::TAU * j as f32 / AROUND as f32;
        f.centre + f.axis * h + r * (u * ph.cos() + v * ph.sin())
    };
    let mut tris = Vec::new();
    for j in 0..AROUND {
        let a = ring(lo, f.radius_lo, j);
        let b = ring(lo, f.radius_lo, j + 1);
        let c = ring(hi, f.radius_hi, j + 1);
        let d = ring(hi, f.radius_hi, j);
        // u × v = axis: a → b turns about the axis, so a b c d faces out.
        tris.extend(quad([a, b, c, d]).into_iter().filter(|t| area(t) > 0.0));
        if f.caps {
            let (bottom, top) = (f.centre + f.axis * lo, f.centre + f.axis * hi);
            if f.radius_lo > 0.0 {
                tris.push([bottom, b, a]);
            }
            if f.radius_hi > 0.0 {
                tris.push([top, d, c]);
            }
        }
    }
    tris
}

fn area(t: &[Vec3; 3]) -> f32 {
    0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::geometry::{Motion, Rotation, Wall, Walls};

    fn wall(shape: Shape, side: Side, motion: Motion) -> Wall {
        Wall {
            name: "w".into(),
            shape,
            side,
            motion,
            material: None,
            torque_about: Vec3::ZERO,
            body: 0,
            servo: None,
        }
    }

    /// Every corner lies on the shape's surface (gap 0 to its contact
    /// rule) and every triangle faces the side the spheres are on: a
    /// small sphere just off its middle on that side is touched with the
    /// triangle's normal.
    fn on_surface_and_facing(w: &Wall, s: &Surface) {
        let placed = Walls {
            list: vec![w.clone()],
        };
        let p = placed.at(0.0);
        for t in &s.triangles {
            let [a, b, c] = t.map(|k| s.points[k as usize]);
            let n = (b - a).cross(c - a).normalize();
            for x in [a, b, c] {
                let mut gap = f32::INFINITY;
                p[0].touches(x.extend(1e-3), -1.0, |_, t| gap = gap.min(1e-3 - t.overlap));
                assert!(gap.abs() < 2e-5, "{x}: gap {gap}");
            }
            // The middle of a flat facet of a round shape lies up to
            // 1.2e-3 inside or outside it: look from a sphere of radius
            // 0.02 centred 0.01 off it.
            let m = (a + b + c) / 3.0 + n * 0.01;
            let mut seen = None;
            p[0].touches(m.extend(0.02), 0.0, |_, t| {
                if seen.is_none_or(|(o, _): (f32, Vec3)| t.overlap > o) {
                    seen = Some((t.overlap, t.normal));
                }
            });
            let (_, normal) = seen.expect("a sphere on the facing side touches it");
            assert!(normal.dot(n) > 0.99, "normal {normal} vs facet {n}");
        }
    }

    #[test]
    fn tessellated_walls_lie_on_their_shapes_and_face_the_spheres() {
        let drum = Frustum {
            centre: Vec3::ZERO,
            axis: Vec3::Z,
            lo: -0.5,
            hi: 0.5,
            radius_lo: 1.0,
            radius_hi: 1.0,
            caps: true,
        };
        let hopper = Frustum {
            radius_lo: 0.2,
            caps: false,
            axis: Vec3::new(0.0, 1.0, 0.0),
            ..drum
        };
        let cases = [
            (Shape::Axisymmetric(drum), Side::In),
            (Shape::Axisymmetric(hopper), Side::In),
            (Shape::Axisymmetric(hopper), Side::Out),
            (
                Shape::Block {
                    lo: Vec3::new(-1.0, 0.0, -0.5),
                    hi: Vec3::new(1.0, 2.0, 0.5),
                },
                Side::In,
            ),
            (
                Shape::Sphere {
                    centre: Vec3::new(0.0, 1.0, 0.0),
                    radius: 0.7,
                },
                Side::Out,
            ),
            (
                Shape::Plane {
                    point: Vec3::new(0.0, 0.3, 0.0),
                    normal: Vec3::new(0.0, 1.0, 1.0).normalize(),
                },
                Side::In,
            ),
        ];
        for (shape, side) in cases {
            let w = wall(shape.clone(), side, Motion::default());
            let walls = Walls {
                list: vec![w.clone()],
            };
            let s = Surface::of_walls(&walls.at(0.0), Vec3::splat(-2.0), Vec3::splat(2.0));
            assert!(!s.triangles.is_empty(), "{}", shape.kind());
            on_surface_and_facing(&w, &s);
        }
        // Areas: a closed drum 2πr·h + 2πr² within the polygon's shortfall,
        // the box's six faces exactly.
        let w = wall(Shape::Axisymmetric(drum), Side::In, Motion::default());
        let s = Surface::of_walls(&Walls { list: vec![w] }.at(0.0), Vec3::ZERO, Vec3::ONE);
        let exact = std::f64::consts::TAU * (1.0 + 1.0);
        assert!((s.area() / exact - 1.0).abs() < 2e-3, "{}", s.area());
    }

    #[test]
    fn a_turning_drum_is_drawn_where_it_has_turned_and_an_absent_wall_not_at_all() {
        let square = crate::sim::geometry::mesh_shapes::grid_square([0.0; 2], [1.0; 2], 0.0, 2);
        let mesh = crate::sim::geometry::TriMesh::new(&square).unwrap();
        let shape = Shape::Mesh(std::sync::Arc::new(mesh));
        let turning = Motion {
            rotation: Some(Rotation {
                point: Vec3::ZERO,
                axis: Vec3::Z,
                omega: std::f32::consts::FRAC_PI_2,
            }),
            ..Motion::default()
        };
        let gone = Motion {
            until: 0.5,
            ..Motion::default()
        };
        let walls = Walls {
            list: vec![
                wall(shape.clone(), Side::In, turning),
                wall(shape.clone(), Side::In, gone),
            ],
        };
        let Shape::Mesh(m) = &shape else {
            unreachable!()
        };
        let at0 = Surface::of_walls(&walls.at(0.0), Vec3::ZERO, Vec3::ONE);
        assert_eq!(at0.triangles.len(), 2 * m.triangles());
        assert_eq!(at0.wall[m.triangles()], 1);
        // After 1 s a quarter turn about z: (x, y) ↦ (−y, x).
        let at1 = Surface::of_walls(&walls.at(1.0), Vec3::ZERO, Vec3::ONE);
        assert_eq!(at1.triangles.len(), m.triangles());
        for (a, b) in at0.points.iter().zip(&at1.points) {
            let want = Vec3::new(-a.y, a.x, a.z);
            assert!((*b - want).length() < 1e-5, "{b} vs {want}");
        }
    }
}
