//! Triangle meshes as walls (`shape = "mesh"`): a rigid surface in the
//! wall's own frame, met by spheres from either side, moved as a whole by
//! the wall's motion (so its triangles are binned once, in that frame, and
//! never re-binned as it moves).
//!
//! **Contacts.** A sphere's candidates come from a uniform grid of bins
//! over the mesh (each triangle in every bin its bounding box overlaps).
//! For each triangle within reach the closest point (Ericson, *Real-Time
//! Collision Detection* §5.1.5) says which feature it lies on: the face,
//! an edge or a corner. A triangulated surface must not give a sphere one
//! contact per triangle where it touches a shared edge or corner, so:
//! 1. an edge contact is dropped when a triangle that has that edge gives
//!    a face contact (the face holds the sphere), a corner contact when a
//!    triangle that has that corner gives a face contact or an edge that
//!    ends there gives an edge contact;
//! 2. the contacts left on one edge or corner are one (the lowest
//!    triangle's);
//! 3. the triangles are grouped at load into **patches**, smooth pieces of
//!    the surface (neighbours across an edge whose normals differ by less
//!    than [`CREASE_DEGREES`]); per patch a sphere keeps its deepest
//!    contact, and another only on a face whose normal differs from it by
//!    the crease angle or more (a narrow groove touched on both sides):
//!    within reach of a sphere pressed into a finely meshed surface lie
//!    edges and corners of triangles that are not its neighbours', whose
//!    contacts would point anywhere.
//!
//! This is LIGGGHTS' idea (edges and corners inside a smooth surface do
//! not make contacts of their own) reached through the contacts a sphere
//! actually has, with no per-edge flags to keep: a sphere on a vertex
//! shared by six coplanar triangles feels one contact, and one rolling
//! across coplanar triangles feels one contact all the way. A patch's
//! contact keeps its history id while the sphere rolls from triangle to
//! triangle, so static friction holds on a triangulated incline; it
//! starts afresh where the sphere goes over a crease onto another patch.
//! At most [`MESH_CONTACTS`] contacts a sphere with one mesh (the deepest).

use std::collections::HashMap;

use glam::Vec3;

/// Neighbouring triangles whose normals differ by less than this lie on
/// one smooth patch (degrees).
pub const CREASE_DEGREES: f32 = 30.0;
/// The most contacts a sphere keeps with one mesh at once.
pub const MESH_CONTACTS: u32 = 4;
/// The most contacts within reach a sphere's query holds before keeping
/// only the deepest (triangles much smaller than a sphere).
pub(crate) const HITS: usize = 64;

/// One triangle: its corners, unit normal (right-handed from a, b, c),
/// the welded corner ids, its edges' ids (ab, bc, ca) and its patch.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Tri {
    a: Vec3,
    b: Vec3,
    c: Vec3,
    normal: Vec3,
    corners: [u32; 3],
    edges: [u32; 3],
    patch: u32,
}

/// Where on a triangle its closest point to a sphere lies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Feature {
    Face,
    Edge(u32),
    Corner(u32),
}

#[derive(Clone, Copy, Debug)]
struct Hit {
    tri: u32,
    feature: Feature,
    normal: Vec3,
    gap: f32,
}

/// A uniform grid over the mesh's box, each cell listing the triangles
/// whose bounding boxes overlap it (compressed rows).
#[derive(Clone, Debug, PartialEq)]
struct Bins {
    lo: Vec3,
    size: f32,
    dims: [u32; 3],
    start: Vec<u32>,
    items: Vec<u32>,
}

/// A triangle as [`TriMesh::parts`] gives it: corners, unit normal,
/// corner ids, edge ids (ab, bc, ca), patch.
pub(crate) type TriPart = ([Vec3; 3], Vec3, [u32; 3], [u32; 3], u32);

/// A mesh's insides for a GPU engine ([`TriMesh::parts`]): its triangles,
/// edges and bins (each bin `z·dy·dx + y·dx + x` lists the triangles
/// `items[start[b]..start[b + 1]]`).
pub(crate) struct MeshParts<'a> {
    pub triangles: Vec<TriPart>,
    pub edge_ends: &'a [[u32; 2]],
    pub bins_lo: Vec3,
    pub bin_size: f32,
    pub bin_dims: [u32; 3],
    pub bin_start: &'a [u32],
    pub bin_items: &'a [u32],
}

/// A welded, binned triangle surface.
#[derive(Clone, PartialEq)]
pub struct TriMesh {
    tris: Vec<Tri>,
    /// Each edge's two corner ids.
    edge_ends: Vec<[u32; 2]>,
    /// The welded corners.
    pub corners: Vec<Vec3>,
    pub patches: u32,
    /// Zero-area triangles left out at load.
    pub skipped: usize,
    pub lo: Vec3,
    pub hi: Vec3,
    bins: Bins,
}

impl std::fmt::Debug for TriMesh {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "TriMesh {{ {} triangles, {} corners, {} patches, box {}..{} }}",
            self.tris.len(),
            self.corners.len(),
            self.patches,
            self.lo,
            self.hi
        )
    }
}

impl TriMesh {
    /// Welds and bins `triangles` (corners as given). Refuses a corner
    /// that is not finite (naming the triangle, from 1) and a mesh with no
    /// triangle of non-zero area; leaves out zero-area triangles, counting
    /// them in [`TriMesh::skipped`].
    pub fn new(triangles: &[[Vec3; 3]]) -> Result<Self, String> {
        if let Some(k) = triangles
            .iter()
            .position(|t| t.iter().any(|v| !v.is_finite()))
        {
            return Err(format!(
                "triangle {} has a corner that is not a finite number: {:?}",
                k + 1,
                triangles[k]
            ));
        }
        let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for v in triangles.iter().flatten() {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
        let diagonal = (hi - lo).length();
        let tiny = (1e-12 * diagonal * diagonal).max(f32::MIN_POSITIVE);
        let mut corner_of: HashMap<[u32; 3], u32> = HashMap::new();
        let mut corners = Vec::new();
        let mut weld = |v: Vec3| {
            *corner_of
                .entry(v.to_array().map(f32::to_bits))
                .or_insert_with(|| {
                    corners.push(v);
                    corners.len() as u32 - 1
                })
        };
        let mut edge_of: HashMap<[u32; 2], (u32, u32)> = HashMap::new();
        let mut edge_ends = Vec::new();
        let mut tris = Vec::new();
        let mut skipped = 0;
        // Union–find over triangles across smooth edges.
        let mut parent: Vec<u32> = Vec::new();
        fn root(parent: &mut [u32], mut i: u32) -> u32 {
            while parent[i as usize] != i {
                parent[i as usize] = parent[parent[i as usize] as usize];
                i = parent[i as usize];
            }
            i
        }
        let smooth = CREASE_DEGREES.to_radians().cos();
        for t in triangles {
            let [a, b, c] = *t;
            let cross = (b - a).cross(c - a);
            if cross.length() <= tiny {
                skipped += 1;
                continue;
            }
            let normal = cross.normalize();
            let ids = [weld(a), weld(b), weld(c)];
            let k = tris.len() as u32;
            parent.push(k);
            let mut edges = [0; 3];
            for (e, (i, j)) in [(0, 1), (1, 2), (2, 0)].into_iter().enumerate() {
                let key = [ids[i].min(ids[j]), ids[i].max(ids[j])];
                let (id, first) = *edge_of.entry(key).or_insert_with(|| {
                    edge_ends.push(key);
                    (edge_ends.len() as u32 - 1, k)
                });
                edges[e] = id;
                if first != k {
                    let other: &Tri = &tris[first as usize];
                    if normal.dot(other.normal).abs() >= smooth {
                        let (x, y) = (root(&mut parent, first), root(&mut parent, k));
                        parent[x.max(y) as usize] = x.min(y);
                    }
                }
            }
            tris.push(Tri {
                a,
                b,
                c,
                normal,
                corners: ids,
                edges,
                patch: 0,
            });
        }
        if tris.is_empty() {
            return Err(format!("all {} triangles have zero area", triangles.len()));
        }
        let mut patch_of: HashMap<u32, u32> = HashMap::new();
        for (k, t) in tris.iter_mut().enumerate() {
            let r = root(&mut parent, k as u32);
            let next = patch_of.len() as u32;
            t.patch = *patch_of.entry(r).or_insert(next);
        }
        let patches = patch_of.len() as u32;
        let (lo, hi) = tris.iter().fold(
            (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
            |(lo, hi), t| (lo.min(t.a.min(t.b).min(t.c)), hi.max(t.a.max(t.b).max(t.c))),
        );
        let bins = Bins::new(&tris, lo, hi);
        Ok(TriMesh {
            tris,
            edge_ends,
            corners,
            patches,
            skipped,
            lo,
            hi,
            bins,
        })
    }

    /// Its triangles' count.
    pub fn triangles(&self) -> usize {
        self.tris.len()
    }

    /// History ids the mesh needs: [`MESH_CONTACTS`] per patch.
    pub fn ids(&self) -> u32 {
        self.patches * MESH_CONTACTS
    }

    /// The largest distance of a corner from `point`.
    pub fn extent_from(&self, point: Vec3) -> f32 {
        self.corners
            .iter()
            .map(|c| (*c - point).length())
            .fold(0.0, f32::max)
    }

    /// Each triangle's corners, for drawing and output.
    pub fn triangle_corners(&self) -> impl Iterator<Item = [Vec3; 3]> + '_ {
        self.tris.iter().map(|t| [t.a, t.b, t.c])
    }

    /// What a GPU engine needs to query the mesh as [`TriMesh::touches`]
    /// does (`gpu::grid::walls`): each triangle's corners, unit normal,
    /// welded corner ids, edge ids and patch, in order; each edge's two
    /// corner ids; and the bins.
    pub(crate) fn parts(&self) -> MeshParts<'_> {
        MeshParts {
            triangles: self
                .tris
                .iter()
                .map(|t| ([t.a, t.b, t.c], t.normal, t.corners, t.edges, t.patch))
                .collect(),
            edge_ends: &self.edge_ends,
            bins_lo: self.bins.lo,
            bin_size: self.bins.size,
            bin_dims: self.bins.dims,
            bin_start: &self.bins.start,
            bin_items: &self.bins.items,
        }
    }

    /// Calls `report(facet, normal, gap)` for each contact of a sphere at
    /// `x` of radius `r` whose overlap (r − gap) exceeds `near`: the unit
    /// normal from the surface into the sphere, the distance from the
    /// surface, `facet` the contact's history slot (its patch, and which
    /// of the patch's contacts it is). See the module's notes.
    #[inline]
    pub fn touches(&self, x: Vec3, r: f32, near: f32, mut report: impl FnMut(u32, Vec3, f32)) {
        let reach = r - near;
        let mut hits = [Hit {
            tri: 0,
            feature: Feature::Face,
            normal: Vec3::ZERO,
            gap: 0.0,
        }; HITS];
        let mut n = 0;
        self.bins.visit(x, reach, |k| {
            // The cheap test first (most triangles a query visits are out
            // of reach), then whether another bin gave this one already.
            let t = &self.tris[k as usize];
            let Some(hit) = t.hit(x, reach, k) else {
                return;
            };
            if hits[..n].iter().any(|h| h.tri == k) {
                return;
            }
            if n < HITS {
                hits[n] = hit;
                n += 1;
            } else if let Some(s) = (0..n).max_by(|&i, &j| hits[i].gap.total_cmp(&hits[j].gap))
                && hits[s].gap > hit.gap
            {
                hits[s] = hit;
            }
        });
        if n == 0 {
            return;
        }
        let hits = &mut hits[..n];
        // Deepest first; ties by triangle, so the choice is the same
        // whichever bin found them first.
        hits.sort_unstable_by(|a, b| a.gap.total_cmp(&b.gap).then(a.tri.cmp(&b.tri)));
        let kept = |h: &Hit, all: &[Hit]| -> bool {
            let tri = |h: &Hit| &self.tris[h.tri as usize];
            match h.feature {
                Feature::Face => true,
                Feature::Edge(e) => !all
                    .iter()
                    .any(|o| o.feature == Feature::Face && tri(o).edges.contains(&e)),
                Feature::Corner(v) => !all.iter().any(|o| match o.feature {
                    Feature::Face => tri(o).corners.contains(&v),
                    Feature::Edge(e) => self.edge_ends[e as usize].contains(&v),
                    Feature::Corner(_) => false,
                }),
            }
        };
        let smooth = CREASE_DEGREES.to_radians().cos();
        // (patch, normal) of the contacts reported so far.
        let mut out: [(u32, Vec3); MESH_CONTACTS as usize] =
            [(0, Vec3::ZERO); MESH_CONTACTS as usize];
        let mut m = 0;
        for (i, h) in hits.iter().enumerate() {
            if m == MESH_CONTACTS as usize {
                break;
            }
            if !kept(h, hits) {
                continue;
            }
            // One contact a feature: the lowest triangle's (the deepest
            // ties first, and equal gaps sort by triangle).
            if h.feature != Feature::Face
                && hits[..i]
                    .iter()
                    .any(|o| o.feature == h.feature && kept(o, hits))
            {
                continue;
            }
            let patch = self.tris[h.tri as usize].patch;
            let mut same = out[..m].iter().filter(|(p, _)| *p == patch).peekable();
            // A patch's deepest contact stands; another only on a face
            // turned away from it by the crease angle (an edge or a corner
            // of the same smooth surface within reach points anywhere).
            if same.peek().is_some()
                && (h.feature != Feature::Face
                    || same.clone().any(|(_, n)| n.dot(h.normal) >= smooth))
            {
                continue;
            }
            let k = same.count() as u32;
            out[m] = (patch, h.normal);
            m += 1;
            report(patch * MESH_CONTACTS + k, h.normal, h.gap);
        }
    }
}

impl Tri {
    /// The triangle's contact with a sphere at `x` if its closest point is
    /// within `reach`.
    #[inline]
    fn hit(&self, x: Vec3, reach: f32, k: u32) -> Option<Hit> {
        let side = (x - self.a).dot(self.normal);
        if side.abs() >= reach {
            return None;
        }
        let (q, feature) = self.closest(x);
        let d = x - q;
        let (normal, gap) = match feature {
            // Across the face the plane's own normal and distance: exact,
            // and the same on every triangle of a flat surface.
            Feature::Face => (
                self.normal * if side < 0.0 { -1.0 } else { 1.0 },
                side.abs(),
            ),
            _ => {
                let gap = d.length();
                if gap >= reach {
                    return None;
                }
                let normal = if gap > 0.0 { d / gap } else { self.normal };
                (normal, gap)
            }
        };
        Some(Hit {
            tri: k,
            feature,
            normal,
            gap,
        })
    }

    /// The closest point of the triangle to `p`, and the feature it lies
    /// on (Ericson §5.1.5, by the Voronoi regions of corners, edges and
    /// the face).
    #[inline]
    fn closest(&self, p: Vec3) -> (Vec3, Feature) {
        let (a, b, c) = (self.a, self.b, self.c);
        let [ea, eb, ec] = self.corners;
        let [ab_id, bc_id, ca_id] = self.edges;
        let ab = b - a;
        let ac = c - a;
        let ap = p - a;
        let d1 = ab.dot(ap);
        let d2 = ac.dot(ap);
        if d1 <= 0.0 && d2 <= 0.0 {
            return (a, Feature::Corner(ea));
        }
        let bp = p - b;
        let d3 = ab.dot(bp);
        let d4 = ac.dot(bp);
        if d3 >= 0.0 && d4 <= d3 {
            return (b, Feature::Corner(eb));
        }
        let vc = d1 * d4 - d3 * d2;
        if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
            let v = d1 / (d1 - d3);
            return (a + ab * v, Feature::Edge(ab_id));
        }
        let cp = p - c;
        let d5 = ab.dot(cp);
        let d6 = ac.dot(cp);
        if d6 >= 0.0 && d5 <= d6 {
            return (c, Feature::Corner(ec));
        }
        let vb = d5 * d2 - d1 * d6;
        if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
            let w = d2 / (d2 - d6);
            return (a + ac * w, Feature::Edge(ca_id));
        }
        let va = d3 * d6 - d5 * d4;
        if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
            let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
            return (b + (c - b) * w, Feature::Edge(bc_id));
        }
        let denom = 1.0 / (va + vb + vc);
        (a + ab * (vb * denom) + ac * (vc * denom), Feature::Face)
    }
}

impl Bins {
    /// Bins about as large as the median triangle, coarser if that would
    /// make more than eight bins a triangle.
    fn new(tris: &[Tri], lo: Vec3, hi: Vec3) -> Self {
        let extent = |t: &Tri| (t.a.max(t.b).max(t.c) - t.a.min(t.b).min(t.c)).max_element();
        let mut sizes: Vec<f32> = tris.iter().map(extent).collect();
        let mid = sizes.len() / 2;
        let median = *sizes.select_nth_unstable_by(mid, f32::total_cmp).1;
        let span = hi - lo;
        let mut size = median.max(1e-6 * span.max_element()).max(f32::MIN_POSITIVE);
        let budget = 8 * tris.len() as u64 + 64;
        let dims = |size: f32| (span / size).floor().as_uvec3() + 1;
        while {
            let d = dims(size);
            u64::from(d.x) * u64::from(d.y) * u64::from(d.z) > budget
        } {
            size *= 1.25;
        }
        let d = dims(size);
        let dims = [d.x, d.y, d.z];
        let cells = (d.x * d.y * d.z) as usize;
        let cell_range = |t: &Tri| {
            let a = ((t.a.min(t.b).min(t.c) - lo) / size)
                .floor()
                .as_uvec3()
                .min(d - 1);
            let b = ((t.a.max(t.b).max(t.c) - lo) / size)
                .floor()
                .as_uvec3()
                .min(d - 1);
            (a, b)
        };
        let mut count = vec![0u32; cells + 1];
        let index = |x: u32, y: u32, z: u32| ((z * d.y + y) * d.x + x) as usize;
        for t in tris {
            let (a, b) = cell_range(t);
            for z in a.z..=b.z {
                for y in a.y..=b.y {
                    for x in a.x..=b.x {
                        count[index(x, y, z) + 1] += 1;
                    }
                }
            }
        }
        for k in 1..=cells {
            count[k] += count[k - 1];
        }
        let mut fill = count.clone();
        let mut items = vec![0u32; count[cells] as usize];
        for (k, t) in tris.iter().enumerate() {
            let (a, b) = cell_range(t);
            for z in a.z..=b.z {
                for y in a.y..=b.y {
                    for x in a.x..=b.x {
                        let c = index(x, y, z);
                        items[fill[c] as usize] = k as u32;
                        fill[c] += 1;
                    }
                }
            }
        }
        Bins {
            lo,
            size,
            dims,
            start: count,
            items,
        }
    }

    /// Calls `f` with every triangle binned within `reach` of `x` (some
    /// more than once where a triangle spans bins).
    #[inline]
    fn visit(&self, x: Vec3, reach: f32, mut f: impl FnMut(u32)) {
        let top = Vec3::new(
            self.dims[0] as f32,
            self.dims[1] as f32,
            self.dims[2] as f32,
        );
        let a = (x - reach - self.lo) / self.size;
        let b = (x + reach - self.lo) / self.size;
        if b.cmplt(Vec3::ZERO).any() || a.cmpge(top).any() || !(a.is_finite() && b.is_finite()) {
            return;
        }
        let a = a.max(Vec3::ZERO).as_uvec3();
        let b = b.min(top - 1.0).as_uvec3();
        let [dx, dy, _] = self.dims;
        for z in a.z..=b.z {
            for y in a.y..=b.y {
                let row = ((z * dy + y) * dx) as usize;
                let (s, e) = (
                    self.start[row + a.x as usize] as usize,
                    self.start[row + b.x as usize + 1] as usize,
                );
                for &k in &self.items[s..e] {
                    f(k);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn contacts(m: &TriMesh, x: Vec3, r: f32) -> Vec<(u32, Vec3, f32)> {
        let mut out = Vec::new();
        m.touches(x, r, 0.0, |f, n, g| out.push((f, n, g)));
        out
    }

    #[test]
    fn a_flat_grid_gives_one_contact_anywhere_on_it_with_the_planes_normal_and_gap() {
        let tris = super::super::mesh_shapes::grid_square([-1.0, -1.0], [1.0, 1.0], 0.0, 8);
        let m = TriMesh::new(&tris).unwrap();
        assert_eq!((m.triangles(), m.patches, m.skipped), (128, 1, 0));
        assert_eq!(m.corners.len(), 81);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        // Random points, and the grid's own corners and edges exactly
        // (a corner shared by six triangles, an edge by two).
        let mut points: Vec<Vec3> = (0..400)
            .map(|_| {
                Vec3::new(
                    rng.random_range(-0.9..0.9),
                    0.0,
                    rng.random_range(-0.9..0.9),
                )
            })
            .collect();
        points.extend([
            Vec3::ZERO,
            Vec3::new(0.25, 0.0, 0.0),
            Vec3::new(0.125, 0.0, 0.25),
        ]);
        points.extend([Vec3::new(0.25, 0.0, 0.1), Vec3::new(0.1, 0.0, 0.1)]);
        for p in points {
            for (r, h) in [(0.05, 0.049), (0.3, 0.29), (0.01, -0.005)] {
                let c = contacts(&m, p + Vec3::Y * h, r);
                assert_eq!(c.len(), 1, "at {p} r {r}: {c:?}");
                let (f, n, g) = c[0];
                assert_eq!(f, 0);
                let want = if h < 0.0 { -Vec3::Y } else { Vec3::Y };
                assert!(
                    (n - want).length() < 1e-6 && (g - h.abs()).abs() < 1e-6,
                    "{c:?}"
                );
            }
        }
        // Beyond the edge of the square, the rim: a contact along the
        // line to the edge.
        let c = contacts(&m, Vec3::new(1.03, 0.01, 0.0), 0.05);
        assert_eq!(c.len(), 1);
        assert!((c[0].2 - (0.03f32.hypot(0.01))).abs() < 1e-6);
        assert!(contacts(&m, Vec3::new(1.2, 0.0, 0.0), 0.05).is_empty());
        assert!(contacts(&m, Vec3::new(0.0, 0.06, 0.0), 0.05).is_empty());
    }

    #[test]
    fn a_closed_box_gives_a_contact_per_face_touched_and_one_at_an_edge_or_corner() {
        // The unit cube, two triangles a face, normals out.
        let v = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
        let quad = |a: Vec3, b: Vec3, c: Vec3, d: Vec3| [[a, b, c], [a, c, d]];
        let mut tris = Vec::new();
        for q in [
            quad(v(0., 0., 0.), v(0., 1., 0.), v(1., 1., 0.), v(1., 0., 0.)),
            quad(v(0., 0., 1.), v(1., 0., 1.), v(1., 1., 1.), v(0., 1., 1.)),
            quad(v(0., 0., 0.), v(1., 0., 0.), v(1., 0., 1.), v(0., 0., 1.)),
            quad(v(0., 1., 0.), v(0., 1., 1.), v(1., 1., 1.), v(1., 1., 0.)),
            quad(v(0., 0., 0.), v(0., 0., 1.), v(0., 1., 1.), v(0., 1., 0.)),
            quad(v(1., 0., 0.), v(1., 1., 0.), v(1., 1., 1.), v(1., 0., 1.)),
        ] {
            tris.extend(q);
        }
        let m = TriMesh::new(&tris).unwrap();
        assert_eq!(m.patches, 6);
        // Inside, in a corner: three faces.
        let c = contacts(&m, v(0.05, 0.05, 0.05), 0.1);
        assert_eq!(c.len(), 3, "{c:?}");
        let facets: Vec<u32> = c.iter().map(|t| t.0).collect();
        assert!(facets.iter().all(|f| f % MESH_CONTACTS == 0));
        // Outside, over an edge and over a corner: one contact each,
        // along the line to the edge or corner.
        let c = contacts(&m, v(1.05, 1.05, 0.5), 0.1);
        assert_eq!(c.len(), 1, "{c:?}");
        assert!((c[0].1 - v(1., 1., 0.).normalize()).length() < 1e-6);
        let c = contacts(&m, v(1.04, 1.04, 1.04), 0.1);
        assert_eq!(c.len(), 1, "{c:?}");
        assert!((c[0].2 - 0.04 * 3f32.sqrt()).abs() < 1e-6);
        // Outside over a face near an edge: the face only.
        let c = contacts(&m, v(0.98, 1.05, 0.5), 0.1);
        assert_eq!(c.len(), 1, "{c:?}");
        assert!((c[0].1 - Vec3::Y).length() < 1e-6);
    }

    #[test]
    fn a_valley_and_a_fine_curve_keep_one_contact_a_side() {
        // Two planes meeting at 90° along the z axis (a V open upwards):
        // a sphere down in it touches both, one on either side touches one.
        let s = std::f32::consts::FRAC_1_SQRT_2;
        let left = [v3(0., 0., -1.), v3(-s, s, -1.), v3(0., 0., 1.)];
        let left2 = [v3(-s, s, -1.), v3(-s, s, 1.), v3(0., 0., 1.)];
        let right = [v3(0., 0., -1.), v3(0., 0., 1.), v3(s, s, -1.)];
        let right2 = [v3(s, s, -1.), v3(0., 0., 1.), v3(s, s, 1.)];
        let m = TriMesh::new(&[left, left2, right, right2]).unwrap();
        assert_eq!(m.patches, 2);
        assert_eq!(contacts(&m, v3(0., 0.12, 0.), 0.1).len(), 2);
        assert_eq!(contacts(&m, v3(-0.3, 0.36, 0.), 0.1).len(), 1);
        // The inside of a fine 200-sided tube (one patch): one contact,
        // as deep as the analytic cylinder's within the sagitta.
        let n = 200;
        let ring = |k: usize, z: f32| {
            let a = std::f32::consts::TAU * k as f32 / n as f32;
            v3(a.cos(), a.sin(), z)
        };
        let mut tube = Vec::new();
        for k in 0..n {
            let (a0, a1, b0, b1) = (ring(k, -1.), ring(k + 1, -1.), ring(k, 1.), ring(k + 1, 1.));
            tube.push([a0, a1, b1]);
            tube.push([a0, b1, b0]);
        }
        let m = TriMesh::new(&tube).unwrap();
        assert_eq!(m.patches, 1);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let sagitta = 1.0 - (std::f32::consts::PI / n as f32).cos();
        for _ in 0..200 {
            let a: f32 = rng.random_range(0.0..std::f32::consts::TAU);
            let x = v3(0.95 * a.cos(), 0.95 * a.sin(), rng.random_range(-0.5..0.5));
            let c = contacts(&m, x, 0.06);
            assert_eq!(c.len(), 1, "{c:?}");
            assert!((c[0].2 - 0.05).abs() <= sagitta + 1e-5, "{c:?}");
        }
    }

    fn v3(x: f32, y: f32, z: f32) -> Vec3 {
        Vec3::new(x, y, z)
    }

    #[test]
    fn bad_triangles_are_refused_or_left_out_and_counted() {
        let good = [Vec3::ZERO, Vec3::X, Vec3::Z];
        let flat = [Vec3::ZERO, Vec3::X, Vec3::X * 2.0];
        let m = TriMesh::new(&[good, flat, flat]).unwrap();
        assert_eq!((m.triangles(), m.skipped), (1, 2));
        let e = TriMesh::new(&[good, [Vec3::ZERO, Vec3::NAN, Vec3::X]]).unwrap_err();
        assert!(
            e.starts_with("triangle 2 has a corner that is not a finite"),
            "{e}"
        );
        let e = TriMesh::new(&[flat]).unwrap_err();
        assert!(e.contains("zero area"), "{e}");
    }

    #[test]
    fn the_closest_point_is_the_brute_force_one() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for _ in 0..50 {
            let mut p = || {
                v3(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                )
            };
            let (a, b, c) = (p(), p(), p());
            let x = p() * 2.0;
            let m = TriMesh::new(&[[a, b, c]]).unwrap();
            let (q, _) = m.tris[0].closest(x);
            // Sampled over the triangle's barycentric coordinates.
            let mut best = f32::MAX;
            let steps = 300;
            for i in 0..=steps {
                for j in 0..=steps - i {
                    let (u, v) = (i as f32 / steps as f32, j as f32 / steps as f32);
                    best = best.min((a + (b - a) * u + (c - a) * v - x).length());
                }
            }
            let d = (q - x).length();
            assert!(
                d <= best + 1e-5 && d >= best - 0.02 * (b - a).length().max((c - a).length()),
                "{d} {best}"
            );
        }
    }
}
