//! The UV-sphere mesh drawn by `instanced` and `per-draw`.

use glam::Vec3;

/// Resolution of the UV sphere: `slices` around the axis, `stacks` from
/// pole to pole. The default, 8 × 6, is the paper's mesh: 80 triangles,
/// 240 vertices (a plain triangle list, no index buffer).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MeshResolution {
    pub slices: u32,
    pub stacks: u32,
}

impl Default for MeshResolution {
    fn default() -> Self {
        MeshResolution {
            slices: 8,
            stacks: 6,
        }
    }
}

impl MeshResolution {
    /// Triangles in the mesh: a fan at each pole, two per quad between.
    pub fn triangles(&self) -> u32 {
        2 * self.slices * (self.stacks - 1)
    }
}

/// Vertices of a unit UV sphere as a triangle list; each is its own normal.
/// `slices` ≥ 3 and `stacks` ≥ 2 (checked by the caller).
pub fn uv_sphere(res: MeshResolution) -> Vec<Vec3> {
    let point = |stack: u32, slice: u32| {
        let theta = std::f32::consts::PI * stack as f32 / res.stacks as f32;
        let phi = std::f32::consts::TAU * slice as f32 / res.slices as f32;
        Vec3::new(
            theta.sin() * phi.cos(),
            theta.cos(),
            theta.sin() * phi.sin(),
        )
    };
    let mut v = Vec::with_capacity(res.triangles() as usize * 3);
    for stack in 0..res.stacks {
        for slice in 0..res.slices {
            let (a, b) = (point(stack, slice), point(stack, slice + 1));
            let (c, d) = (point(stack + 1, slice), point(stack + 1, slice + 1));
            // Counter-clockwise seen from outside.
            if stack != 0 {
                v.extend([a, b, d]);
            }
            if stack != res.stacks - 1 {
                v.extend([a, d, c]);
            }
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_mesh_is_the_papers_240_vertices_80_triangles() {
        let res = MeshResolution::default();
        let v = uv_sphere(res);
        assert_eq!((v.len(), res.triangles()), (240, 80));
        assert!(v.iter().all(|p| (p.length() - 1.0).abs() < 1e-5));
    }

    #[test]
    fn triangles_face_outwards() {
        for res in [
            MeshResolution::default(),
            MeshResolution {
                slices: 24,
                stacks: 16,
            },
        ] {
            let v = uv_sphere(res);
            for t in v.chunks_exact(3) {
                let n = (t[1] - t[0]).cross(t[2] - t[0]);
                let centre = (t[0] + t[1] + t[2]) / 3.0;
                assert!(n.dot(centre) > 0.0, "{t:?}");
            }
        }
    }
}
