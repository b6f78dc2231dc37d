//! Triangle meshes of simple shapes, for tests, benchmarks and the ready
//! cases (`jostle mesh` writes them as STL): a flat grid, a capped tube (a
//! drum), a cone (a hopper). Each is wound so that its normals point out
//! of the solid it bounds (a mesh wall is met from either side anyway).

use glam::Vec3;

/// A flat square from `lo` (x, z) to `hi` at height `y`, normal +y, cut
/// into `n × n` cells of two triangles each.
pub fn grid_square(lo: [f32; 2], hi: [f32; 2], y: f32, n: usize) -> Vec<[Vec3; 3]> {
    let at = |i: usize, j: usize| {
        let u = i as f32 / n as f32;
        let v = j as f32 / n as f32;
        Vec3::new(lo[0] + (hi[0] - lo[0]) * u, y, lo[1] + (hi[1] - lo[1]) * v)
    };
    let mut out = Vec::with_capacity(2 * n * n);
    for i in 0..n {
        for j in 0..n {
            out.push([at(i, j), at(i, j + 1), at(i + 1, j)]);
            out.push([at(i + 1, j), at(i, j + 1), at(i + 1, j + 1)]);
        }
    }
    out
}

/// The regular hexagon of `radius` about the origin in the y = 0 plane,
/// six triangles sharing the centre.
pub fn hexagon(radius: f32) -> Vec<[Vec3; 3]> {
    let rim = |k: usize| {
        let a = std::f32::consts::TAU * (k % 6) as f32 / 6.0;
        Vec3::new(radius * a.cos(), 0.0, -radius * a.sin())
    };
    (0..6).map(|k| [Vec3::ZERO, rim(k), rim(k + 1)]).collect()
}

/// A frustum about the z axis from z = `lo` (radius `radius_lo`) to z =
/// `hi` (radius `radius_hi`): `around` facets round, `along` rows along,
/// and, where `caps`, the two ends closed by fans (an end of radius 0 has
/// none). A drum when the radii are equal, a hopper when not.
pub fn frustum(
    lo: f32,
    hi: f32,
    radius_lo: f32,
    radius_hi: f32,
    around: usize,
    along: usize,
    caps: bool,
) -> Vec<[Vec3; 3]> {
    let at = |k: usize, j: usize| {
        // k % around: the last facet closes on the first corner exactly.
        let a = std::f32::consts::TAU * (k % around) as f32 / around as f32;
        let f = j as f32 / along as f32;
        let r = radius_lo + (radius_hi - radius_lo) * f;
        Vec3::new(r * a.cos(), r * a.sin(), lo + (hi - lo) * f)
    };
    let mut out = Vec::new();
    for k in 0..around {
        for j in 0..along {
            let (a, b, c, d) = (at(k, j), at(k + 1, j), at(k + 1, j + 1), at(k, j + 1));
            out.push([a, b, c]);
            out.push([a, c, d]);
        }
    }
    if caps {
        for (z, r, flip) in [(lo, radius_lo, true), (hi, radius_hi, false)] {
            if r <= 0.0 {
                continue;
            }
            let j = if flip { 0 } else { along };
            let centre = Vec3::new(0.0, 0.0, z);
            for k in 0..around {
                let (a, b) = (at(k, j), at(k + 1, j));
                out.push(if flip { [centre, b, a] } else { [centre, a, b] });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shapes_are_closed_where_they_should_be_and_face_out() {
        // A closed drum: every edge shared by two triangles, the normals'
        // area-weighted sum zero, and its volume (divergence theorem)
        // close to π r² L.
        let drum = frustum(-0.5, 0.5, 1.0, 1.0, 64, 3, true);
        let mut edges = std::collections::HashMap::new();
        let key = |v: Vec3| v.to_array().map(f32::to_bits);
        let mut volume = 0.0;
        for t in &drum {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                let (ka, kb) = (key(a), key(b));
                *edges
                    .entry(if ka < kb { (ka, kb) } else { (kb, ka) })
                    .or_insert(0) += 1;
            }
            volume += t[0].dot(t[1].cross(t[2])) / 6.0;
        }
        assert!(edges.values().all(|&n| n == 2));
        let want = std::f32::consts::PI
            * (64.0 / std::f32::consts::TAU * (std::f32::consts::TAU / 64.0).sin());
        assert!((volume - want).abs() < 1e-3 * want, "{volume} {want}");
        assert_eq!(grid_square([0.0, 0.0], [1.0, 1.0], 0.0, 4).len(), 32);
        for t in grid_square([0.0, 0.0], [1.0, 1.0], 0.0, 2)
            .iter()
            .chain(&hexagon(1.0))
        {
            assert!((t[1] - t[0]).cross(t[2] - t[0]).y > 0.0);
        }
    }
}
