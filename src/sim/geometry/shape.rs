//! The analytic shapes a wall can have, in the wall's own frame (as the
//! case file gives them, before any motion), and their contacts with a
//! sphere: for each face the sphere overlaps (or lies within the cohesion
//! reach of), the unit normal from the wall into the sphere, the overlap
//! and the contact point on the surface. Exact: no tessellation.
//!
//! `side = "in"` keeps the spheres inside the region (a drum, a hopper, a
//! box), `"out"` outside it (a solid rod, a ball, a blade). Inside a region
//! a sphere may touch several faces at once (a box's corner, a drum's rim
//! where the side meets a cap): each is a contact of its own, a facet of
//! the wall. Outside, the region is one convex solid, so a sphere has one
//! contact with it, at the closest point of its surface — never two for a
//! shared edge.

use std::sync::Arc;

use glam::Vec3;

use super::FACET_IDS;
use super::mesh::{MESH_CONTACTS, TriMesh};

/// Which side of a region's surface the spheres are on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    In,
    Out,
}

/// One contact of a sphere with a shape: the facet (a face of the shape:
/// the box's six, a drum's side and two caps), the unit normal from the
/// surface into the sphere, the overlap (r − distance; negative within
/// the cohesion reach) and the contact point on the surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Touch {
    pub facet: u32,
    pub normal: Vec3,
    pub overlap: f32,
    pub point: Vec3,
}

/// A shape in its own frame. Vectors are unit length once built
/// ([`Shape::validate`] checks, [`Shape::normalised`] makes them so).
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// The infinite plane through `point`; the spheres are on the side
    /// `normal` points to.
    Plane { point: Vec3, normal: Vec3 },
    /// The box `lo..hi` (axis-aligned in the wall's frame).
    Block { lo: Vec3, hi: Vec3 },
    /// The ball of `radius` about `centre`.
    Sphere { centre: Vec3, radius: f32 },
    /// A cylinder or a cone ([`Frustum`]).
    Axisymmetric(Frustum),
    /// A triangle surface, met from either side ([`TriMesh`]).
    Mesh(Arc<TriMesh>),
}

/// The frustum about the line through `centre` along `axis` from `lo` to
/// `hi` (distances along the axis from `centre`), radius `radius_lo` at
/// `lo` and `radius_hi` at `hi`: a cylinder when they are equal (`lo`,
/// `hi` may then be infinite: an endless tube), a cone or a hopper
/// otherwise. `caps`: whether the two ends are closed (inside: the spheres
/// meet the end discs; open, they meet the rims). Its contacts are worked
/// out in its half cross-section, the (ρ, h) plane: the side from
/// (`radius_lo`, `lo`) to (`radius_hi`, `hi`) and the end discs from the
/// axis to its two ends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frustum {
    pub centre: Vec3,
    pub axis: Vec3,
    pub lo: f32,
    pub hi: f32,
    pub radius_lo: f32,
    pub radius_hi: f32,
    pub caps: bool,
}

impl Shape {
    /// The kind's name, as a case file spells it.
    pub fn kind(&self) -> &'static str {
        match self {
            Shape::Plane { .. } => "plane",
            Shape::Block { .. } => "block",
            Shape::Sphere { .. } => "sphere",
            Shape::Axisymmetric(f) if f.is_cylinder() => "cylinder",
            Shape::Axisymmetric(_) => "cone",
            Shape::Mesh(_) => "mesh",
        }
    }

    /// Checks the numbers make a shape: finite (but a cylinder's ends),
    /// positive sizes, non-zero vectors. The message names the key.
    pub fn validate(&self) -> Result<(), String> {
        match *self {
            Shape::Plane { point, normal } => {
                finite("point", point)?;
                direction("normal", normal)
            }
            Shape::Block { lo, hi } => {
                finite("lo", lo)?;
                finite("hi", hi)?;
                if lo.cmplt(hi).all() {
                    Ok(())
                } else {
                    Err(format!(
                        "a block needs lo < hi on every axis (lo {lo}, hi {hi})"
                    ))
                }
            }
            Shape::Sphere { centre, radius } => {
                finite("centre", centre)?;
                positive("radius", radius)
            }
            Shape::Axisymmetric(f) => f.validate(),
            // Checked as it was built (`TriMesh::new`).
            Shape::Mesh(_) => Ok(()),
        }
    }

    /// The shape with its vectors scaled to unit length.
    pub fn normalised(mut self) -> Self {
        match &mut self {
            Shape::Plane { normal, .. } => *normal = normal.normalize(),
            Shape::Axisymmetric(f) => f.axis = f.axis.normalize(),
            Shape::Block { .. } | Shape::Sphere { .. } | Shape::Mesh(_) => {}
        }
        self
    }

    /// The most contacts a sphere may have with this shape at once (its
    /// facets that can be touched together, counted generously): a box
    /// seen from inside 6, a tube or a cone from inside 3, anything seen
    /// from outside, and a plane, 1.
    pub fn facets(&self, side: Side) -> u32 {
        match (self, side) {
            (Shape::Block { .. }, Side::In) => 6,
            (Shape::Axisymmetric(_), Side::In) => 3,
            (Shape::Mesh(_), _) => MESH_CONTACTS,
            _ => 1,
        }
    }

    /// Contact-history ids the shape's facets take: [`FACET_IDS`], or a
    /// mesh's [`TriMesh::ids`].
    pub fn ids(&self) -> u32 {
        match self {
            Shape::Mesh(m) => m.ids(),
            _ => FACET_IDS,
        }
    }

    /// Whether rotating the shape about the line through `point` along the
    /// unit `axis` leaves it where it is (a drum turning about its own
    /// axis, a ball about its centre, a plane about its normal): then its
    /// surface does not move, though it drags what touches it.
    pub fn turns_in_place(&self, point: Vec3, axis: Vec3) -> bool {
        let on_line = |p: Vec3, dir: Vec3| {
            let d = point - p;
            (d - dir * d.dot(dir)).length() <= 1e-5 * (1.0 + p.length())
        };
        let parallel = |a: Vec3, b: Vec3| a.cross(b).length() <= 1e-6;
        match self {
            Shape::Plane { normal, .. } => parallel(axis, *normal),
            Shape::Sphere { centre, .. } => {
                (point - *centre).length() <= 1e-5 * (1.0 + centre.length())
            }
            Shape::Axisymmetric(f) => parallel(axis, f.axis) && on_line(f.centre, f.axis),
            // A mesh's facets move as it turns, even a drum's.
            Shape::Block { .. } | Shape::Mesh(_) => false,
        }
    }

    /// The largest distance of the shape's surface from `point`; infinite
    /// for an unbounded shape (a plane, an endless tube).
    pub fn extent_from(&self, point: Vec3) -> f32 {
        match self {
            Shape::Plane { .. } => f32::INFINITY,
            Shape::Block { lo, hi } => {
                let far = (*lo - point).abs().max((*hi - point).abs());
                far.length()
            }
            Shape::Sphere { centre, radius } => (*centre - point).length() + radius,
            Shape::Axisymmetric(f) => f.extent_from(point),
            Shape::Mesh(m) => m.extent_from(point),
        }
    }

    /// Calls `f` with each contact of a sphere at `x` of radius `r` with
    /// the shape seen from `side`, where the overlap exceeds `near` (0, or
    /// minus the cohesion reach).
    #[inline]
    pub fn touches(&self, side: Side, x: Vec3, r: f32, near: f32, mut f: impl FnMut(Touch)) {
        let mut report = |facet: u32, normal: Vec3, gap: f32| {
            let overlap = r - gap;
            if overlap > near {
                f(Touch {
                    facet,
                    normal,
                    overlap,
                    point: x - normal * gap,
                });
            }
        };
        match (self, side) {
            (&Shape::Plane { point, normal }, _) => report(0, normal, (x - point).dot(normal)),
            (&Shape::Block { lo, hi }, Side::In) => {
                for a in 0..3 {
                    let e = Vec3::AXES[a];
                    report(2 * a as u32, e, x[a] - lo[a]);
                    report(2 * a as u32 + 1, -e, hi[a] - x[a]);
                }
            }
            (&Shape::Block { lo, hi }, Side::Out) => {
                let q = x.clamp(lo, hi);
                let d = x - q;
                let dist = d.length();
                if dist > 0.0 {
                    report(0, d / dist, dist);
                } else {
                    // The centre is inside the box: out through the
                    // nearest face.
                    let (a, below, depth) = (0..3)
                        .flat_map(|a| [(a, true, x[a] - lo[a]), (a, false, hi[a] - x[a])])
                        .fold(
                            (0, true, f32::INFINITY),
                            |m, c| if c.2 < m.2 { c } else { m },
                        );
                    let e = Vec3::AXES[a];
                    report(0, if below { -e } else { e }, -depth);
                }
            }
            (&Shape::Sphere { centre, radius }, side) => {
                let d = x - centre;
                let dist = d.length();
                let out = if dist > 0.0 { d / dist } else { Vec3::Y };
                match side {
                    Side::In => report(0, -out, radius - dist),
                    Side::Out => report(0, out, dist - radius),
                }
            }
            (Shape::Axisymmetric(f), side) => f.touches(side, x, report),
            (Shape::Mesh(m), _) => m.touches(x, r, near, report),
        }
    }
}

fn finite(name: &str, v: Vec3) -> Result<(), String> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(format!("{name} must be finite, not {v}"))
    }
}

fn direction(name: &str, v: Vec3) -> Result<(), String> {
    finite(name, v)?;
    if v.length() > 1e-12 {
        Ok(())
    } else {
        Err(format!("{name} has zero length: give a direction"))
    }
}

fn positive(name: &str, v: f32) -> Result<(), String> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(format!("{name} must be > 0 and finite, not {v}"))
    }
}

impl Frustum {
    /// Whether its radius is the same at both ends.
    pub fn is_cylinder(&self) -> bool {
        self.radius_lo == self.radius_hi
    }

    /// [`Shape::validate`] of a frustum.
    fn validate(&self) -> Result<(), String> {
        let Frustum {
            lo,
            hi,
            radius_lo,
            radius_hi,
            ..
        } = *self;
        finite("centre", self.centre)?;
        direction("axis", self.axis)?;
        if lo.is_nan() || hi.is_nan() || lo >= hi {
            return Err(format!("span must go up (from {lo} to {hi})"));
        }
        if self.is_cylinder() {
            return positive("radius", radius_lo);
        }
        if !(lo.is_finite() && hi.is_finite()) {
            return Err("a cone needs a finite span".into());
        }
        for (name, r) in [("radii[0]", radius_lo), ("radii[1]", radius_hi)] {
            if !(r >= 0.0 && r.is_finite()) {
                return Err(format!("{name} must be ≥ 0 and finite, not {r}"));
            }
        }
        if radius_lo.max(radius_hi) > 0.0 {
            Ok(())
        } else {
            Err("a cone needs a radius above 0 at one end".into())
        }
    }

    /// [`Shape::extent_from`] of a frustum.
    fn extent_from(&self, point: Vec3) -> f32 {
        if !(self.lo.is_finite() && self.hi.is_finite()) {
            return f32::INFINITY;
        }
        let ends = [
            (self.centre + self.axis * self.lo, self.radius_lo),
            (self.centre + self.axis * self.hi, self.radius_hi),
        ];
        ends.iter()
            .map(|&(c, r)| (c - point).length() + r)
            .fold(0.0, f32::max)
    }

    /// [`Shape::touches`] of a frustum, through its (ρ, h) cross-section:
    /// `report(facet, normal, gap)`.
    #[inline]
    fn touches(&self, side: Side, x: Vec3, mut report: impl FnMut(u32, Vec3, f32)) {
        let d = x - self.centre;
        let h = d.dot(self.axis);
        let radial = d - self.axis * h;
        let rho = radial.length();
        // The radial direction; any one on the axis itself.
        let e = if rho > 0.0 {
            radial / rho
        } else {
            self.axis.any_orthonormal_vector()
        };
        // Lifts a normal of the (ρ, h) half-plane into space.
        let lift = |(nr, nh): (f32, f32)| e * nr + self.axis * nh;
        match side {
            Side::In => self.inside(rho, h, |facet, n, gap| report(facet, lift(n), gap)),
            Side::Out => {
                let (n, gap) = self.outside(rho, h);
                report(0, lift(n), gap);
            }
        }
    }

    /// The side's unit direction (from lo to hi) and length in (ρ, h).
    fn side(&self) -> ((f32, f32), f32) {
        if self.is_cylinder() {
            return ((0.0, 1.0), self.hi - self.lo);
        }
        let (dr, dh) = (self.radius_hi - self.radius_lo, self.hi - self.lo);
        let len = dr.hypot(dh);
        ((dr / len, dh / len), len)
    }

    /// Contacts of a point (ρ, h) inside: with the side where its
    /// projection falls on it (facet 0, normal towards the axis), with the
    /// end discs where it lies over them (caps: facets 1 and 2), or with
    /// the rims of open ends (facets 1 and 2) beyond the side's ends.
    /// `f(facet, normal in (ρ, h), gap)`.
    ///
    /// Where the side meets a cap the corner is concave seen from inside,
    /// so a sphere there touches both faces, each at a point of its own;
    /// a point of the free space past the side's ends lies over a disc (for
    /// a widening end, its projection on the side is on the side), so a
    /// capped end has no rim contact to count twice.
    fn inside(&self, rho: f32, h: f32, mut f: impl FnMut(u32, (f32, f32), f32)) {
        let caps = self.caps;
        let ((tr, th), len) = self.side();
        let (dr, dh) = (rho - self.radius_lo, h - self.lo);
        // Below the lo end, above the hi end, the side's own gap.
        let (below, above, gap) = if self.is_cylinder() {
            (h < self.lo, h > self.hi, self.radius_lo - rho)
        } else {
            let u = dr * tr + dh * th;
            (u < 0.0, u > len, -dr * th + dh * tr)
        };
        if !(below || above) {
            f(0, (-th, tr), gap);
        } else if !caps {
            // Beyond an open end: its rim, a circle edge.
            let (facet, (er, eh)) = if below {
                (1, (self.radius_lo, self.lo))
            } else {
                (2, (self.radius_hi, self.hi))
            };
            let (vr, vh) = (rho - er, h - eh);
            let dist = vr.hypot(vh);
            let n = if dist > 0.0 {
                (vr / dist, vh / dist)
            } else {
                (-th, tr)
            };
            f(facet, n, dist);
        }
        if caps {
            if rho <= self.radius_lo {
                f(1, (0.0, 1.0), h - self.lo);
            }
            if rho <= self.radius_hi {
                f(2, (0.0, -1.0), self.hi - h);
            }
        }
    }

    /// The one contact of a point (ρ, h) outside the solid (the region
    /// with its ends closed): the normal from the closest point of its
    /// surface and the distance (negative inside it, out through the
    /// nearest face).
    fn outside(&self, rho: f32, h: f32) -> ((f32, f32), f32) {
        let ((tr, th), len) = self.side();
        let (lo, hi) = (self.lo, self.hi);
        let cylinder = self.is_cylinder();
        let radius_at = |h: f32| {
            if cylinder {
                self.radius_lo
            } else {
                self.radius_lo + (self.radius_hi - self.radius_lo) * ((h - lo) / (hi - lo))
            }
        };
        let inside = h >= lo && h <= hi && rho <= radius_at(h);
        // The closest point of each piece of the surface, with the
        // piece's outward normal: the side, and the end discs.
        let side = if cylinder {
            (self.radius_lo, h.clamp(lo, hi))
        } else {
            let u = ((rho - self.radius_lo) * tr + (h - lo) * th).clamp(0.0, len);
            (self.radius_lo + tr * u, lo + th * u)
        };
        let pieces = [
            Some((side, (th, -tr))),
            lo.is_finite()
                .then_some(((rho.min(self.radius_lo), lo), (0.0, -1.0))),
            hi.is_finite()
                .then_some(((rho.min(self.radius_hi), hi), (0.0, 1.0))),
        ];
        let mut best = ((0.0, 0.0), f32::INFINITY);
        for ((qr, qh), out) in pieces.into_iter().flatten() {
            let (vr, vh) = (rho - qr, h - qh);
            let dist = vr.hypot(vh);
            if dist < best.1 {
                let n = if inside || dist == 0.0 {
                    out
                } else {
                    (vr / dist, vh / dist)
                };
                best = (n, dist);
            }
        }
        let (n, dist) = best;
        (n, if inside { -dist } else { dist })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all(shape: &Shape, side: Side, x: Vec3, r: f32) -> Vec<Touch> {
        let mut v = Vec::new();
        shape.touches(side, x, r, 0.0, |t| v.push(t));
        v
    }

    /// The distance from `x` to the shape's surface by brute force: the
    /// nearest of many points sampled on it (`surface`), for comparing
    /// with the closed forms.
    fn sampled(x: Vec3, surface: &[Vec3]) -> f32 {
        surface
            .iter()
            .map(|s| (*s - x).length())
            .fold(f32::INFINITY, f32::min)
    }

    fn frustum_surface(c: Vec3, lo: f32, hi: f32, r_lo: f32, r_hi: f32, caps: bool) -> Vec<Vec3> {
        let mut v = Vec::new();
        let m = 240;
        for i in 0..=m {
            let f = i as f32 / m as f32;
            let h = lo + (hi - lo) * f;
            let r = r_lo + (r_hi - r_lo) * f;
            for k in 0..m {
                let a = std::f32::consts::TAU * k as f32 / m as f32;
                v.push(c + Vec3::new(r * a.cos(), h, r * a.sin()));
                if caps && (i == 0 || i == m) {
                    for j in 0..m / 4 {
                        let rr = r * j as f32 / (m / 4) as f32;
                        v.push(c + Vec3::new(rr * a.cos(), h, rr * a.sin()));
                    }
                }
            }
        }
        v
    }

    #[test]
    fn a_cone_from_inside_and_outside_matches_its_sampled_surface() {
        let c = Vec3::new(0.5, -1.0, 0.25);
        let (lo, hi, r_lo, r_hi) = (0.0, 2.0, 0.4, 1.5);
        let shape = Shape::Axisymmetric(Frustum {
            centre: c,
            axis: Vec3::Y,
            lo,
            hi,
            radius_lo: r_lo,
            radius_hi: r_hi,
            caps: true,
        });
        let surface = frustum_surface(c, lo, hi, r_lo, r_hi, true);
        let mut rng = 12345u32;
        let mut next = || {
            rng ^= rng << 13;
            rng ^= rng >> 17;
            rng ^= rng << 5;
            rng as f32 / u32::MAX as f32
        };
        let mut checked = [0; 2];
        for _ in 0..400 {
            let x = c + Vec3::new(4.0 * next() - 2.0, 3.0 * next() - 0.5, 4.0 * next() - 2.0);
            let truth = sampled(x, &surface);
            let h = x.y - c.y;
            let rho = (x - c).with_y(0.0).length();
            let inside =
                (lo..=hi).contains(&h) && rho <= r_lo + (r_hi - r_lo) * (h - lo) / (hi - lo);
            // Outside the solid: one contact at the surface's distance.
            let out = all(&shape, Side::Out, x, 10.0);
            assert_eq!(out.len(), 1);
            let gap = 10.0 - out[0].overlap;
            let want = if inside { -truth } else { truth };
            assert!((gap - want).abs() < 0.03, "out at {x}: {gap} vs {want}");
            // The contact point is on the surface, the normal from it to
            // the centre (outside).
            assert!(sampled(out[0].point, &surface) < 0.03);
            if !inside {
                assert!((out[0].point + out[0].normal * gap - x).length() < 1e-4);
                checked[0] += 1;
            } else {
                // Inside: the nearest face's contact is the nearest point.
                let inn = all(&shape, Side::In, x, 10.0);
                let nearest = inn
                    .iter()
                    .map(|t| 10.0 - t.overlap)
                    .fold(f32::INFINITY, f32::min);
                assert!(
                    (nearest - truth).abs() < 0.03,
                    "in at {x}: {nearest} vs {truth}"
                );
                for t in &inn {
                    assert!(10.0 - t.overlap >= truth - 0.03);
                }
                checked[1] += 1;
            }
        }
        assert!(checked[0] > 100 && checked[1] > 20, "{checked:?}");
    }

    #[test]
    fn a_sphere_inside_a_box_corner_touches_three_faces_and_outside_one() {
        let b = Shape::Block {
            lo: Vec3::ZERO,
            hi: Vec3::splat(2.0),
        };
        let t = all(&b, Side::In, Vec3::splat(0.05), 0.1);
        assert_eq!(t.len(), 3);
        for t in &t {
            assert!((t.overlap - 0.05).abs() < 1e-6);
        }
        // Outside, beyond the edge x = z = 0: one contact, on the edge.
        let t = all(&b, Side::Out, Vec3::new(-0.05, 1.0, -0.05), 0.1);
        assert_eq!(t.len(), 1);
        assert!((t[0].overlap - (0.1 - 0.05 * 2f32.sqrt())).abs() < 1e-6);
        assert!((t[0].point - Vec3::new(0.0, 1.0, 0.0)).length() < 1e-6);
        // Deep inside the solid: out through the nearest face.
        let t = all(&b, Side::Out, Vec3::new(1.0, 1.9, 1.0), 0.1);
        assert_eq!(t[0].normal, Vec3::Y);
        assert!((t[0].overlap - 0.2).abs() < 1e-6);
    }

    #[test]
    fn a_drum_pushes_towards_its_axis_and_its_caps_inwards() {
        let tube = |lo: f32, hi: f32, caps: bool| {
            Shape::Axisymmetric(Frustum {
                centre: Vec3::ZERO,
                axis: Vec3::Z,
                lo,
                hi,
                radius_lo: 2.0,
                radius_hi: 2.0,
                caps,
            })
        };
        let drum = tube(-1.0, 1.0, true);
        // At the rim: the side and one cap, both genuine contacts.
        let t = all(&drum, Side::In, Vec3::new(0.0, -1.95, 0.97), 0.1);
        assert_eq!(t.len(), 2);
        assert!(
            t.iter()
                .any(|t| t.facet == 0 && (t.normal - Vec3::Y).length() < 1e-6)
        );
        assert!(t.iter().any(|t| t.facet == 2 && t.normal == -Vec3::Z));
        // An open tube: past its end, the rim.
        let open = tube(-1.0, 1.0, false);
        let t = all(&open, Side::In, Vec3::new(0.0, -1.95, 1.05), 0.1);
        assert_eq!(t.len(), 1);
        assert_eq!(t[0].facet, 2);
        assert!((t[0].point - Vec3::new(0.0, -2.0, 1.0)).length() < 1e-6);
        // An endless one has only its side.
        let endless = tube(f32::NEG_INFINITY, f32::INFINITY, false);
        let t = all(&endless, Side::In, Vec3::new(1.95, 0.0, 1e6), 0.1);
        assert_eq!(t.len(), 1);
        assert!((t[0].overlap - 0.05).abs() < 1e-3);
        let t = all(&endless, Side::Out, Vec3::new(2.05, 0.0, -1e6), 0.1);
        assert!((t[0].overlap - 0.05).abs() < 1e-3 && (t[0].normal - Vec3::X).length() < 1e-6);
    }

    #[test]
    fn bad_shapes_are_named() {
        let bad = Shape::Axisymmetric(Frustum {
            centre: Vec3::ZERO,
            axis: Vec3::ZERO,
            lo: 0.0,
            hi: 1.0,
            radius_lo: 1.0,
            radius_hi: 1.0,
            caps: true,
        });
        assert!(bad.validate().unwrap_err().contains("axis has zero length"));
        let bad = Shape::Sphere {
            centre: Vec3::ZERO,
            radius: -1.0,
        };
        assert!(bad.validate().unwrap_err().contains("radius"));
        let bad = Shape::Block {
            lo: Vec3::ONE,
            hi: Vec3::ZERO,
        };
        assert!(bad.validate().unwrap_err().contains("lo < hi"));
    }
}
