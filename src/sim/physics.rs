//! Geometry every engine's step shares: the minimum image and wrapping
//! along periodic axes, and the sphere overlap tests. The step itself is
//! in [`super::integrate`], the `dem` contact law in [`super::contact`].
//!
//! `src/gpu/common.wgsl` holds the same arithmetic in WGSL, in the same
//! order of operations; the cross-engine tests hold the two together. No
//! `mul_add` here: the CPU reference rounds after every operation.

use glam::{Vec3, Vec4, Vec4Swizzles};

use super::SimParams;

/// `d` less whole periods along the periodic axes, so each of those
/// components lies in [−L/2, L/2] (the minimum image). `floor(x + 0.5)`
/// rather than `round` so Rust and WGSL agree (WGSL rounds half to even).
/// Antisymmetric, `min_image(−d) = −min_image(d)`, except at exactly half a
/// period, where no contact can be (periods are at least two diameters).
#[inline]
pub fn min_image(d: Vec3, params: &SimParams) -> Vec3 {
    let mut d = d;
    if params.periodic & super::params::PERIODIC_X != 0 {
        let l = params.period[0];
        d.x -= l * (d.x / l + 0.5).floor();
    }
    if params.periodic & super::params::PERIODIC_Z != 0 {
        let l = params.period[1];
        d.z -= l * (d.z / l + 0.5).floor();
    }
    d
}

/// A position wrapped into [−L/2, L/2) along the periodic axes.
#[inline]
pub fn wrap(c: Vec3, params: &SimParams) -> Vec3 {
    min_image(c, params)
}

/// The paper's eq. 2: spheres (Cᵢ, rᵢ) and (Cⱼ, rⱼ), packed as
/// (x, y, z, r), overlap when ‖Cᵢ − Cⱼ‖² ≤ (rᵢ + rⱼ)². Touching counts.
#[inline]
pub fn spheres_overlap(a: Vec4, b: Vec4) -> bool {
    let d = a.xyz() - b.xyz();
    let reach = a.w + b.w;
    d.dot(d) <= reach * reach
}

/// How close a pair is to the contact distance, relative to it:
/// |‖Cᵢ − Cⱼ‖² − (rᵢ + rⱼ)²| / (rᵢ + rⱼ)². Engines that round differently
/// (a GPU fusing a multiply-add, say) may disagree on pairs whose margin is
/// within a few ulps; comparisons exclude those.
#[inline]
pub fn contact_margin(a: Vec4, b: Vec4) -> f32 {
    let d = a.xyz() - b.xyz();
    let reach2 = (a.w + b.w) * (a.w + b.w);
    (d.dot(d) - reach2).abs() / reach2
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overlap_is_inclusive_and_symmetric() {
        let a = Vec4::new(0.0, 0.0, 0.0, 0.5);
        let touching = Vec4::new(1.0, 0.0, 0.0, 0.5);
        let apart = Vec4::new(1.001, 0.0, 0.0, 0.5);
        assert!(spheres_overlap(a, touching) && spheres_overlap(touching, a));
        assert!(!spheres_overlap(a, apart) && !spheres_overlap(apart, a));
        assert!(contact_margin(a, touching) == 0.0);
    }
}
