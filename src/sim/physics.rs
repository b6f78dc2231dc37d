//! The per-sphere physics of the `none` response (the paper's step),
//! written once for the CPU engines; the `dem` contact law is in
//! [`super::contact`].
//!
//! `src/gpu/common.wgsl` holds the same arithmetic in WGSL, in the same
//! order of operations; the cross-engine tests hold the two together. No
//! `mul_add` here: the CPU reference rounds after every operation.

use glam::{Vec3, Vec4, Vec4Swizzles};

use super::SimParams;

/// Advances one sphere by one explicit Euler step under gravity, then
/// applies the ground plane: `v += g·dt`, `p += v·dt`; if the sphere now
/// touches or crosses the plane (`y − r ≤ h`) it is put back on it
/// (`y = h + r`) and, when moving down, its normal velocity is reversed
/// and scaled by the restitution.
///
/// `position.w` (the radius) and `velocity.w` are left alone.
#[inline]
pub fn integrate_sphere(position: &mut Vec4, velocity: &mut Vec4, params: &SimParams) {
    let dt = params.dt;
    let mut v: Vec3 = velocity.xyz() + params.gravity() * dt;
    let mut p: Vec3 = position.xyz() + v * dt;
    let r = position.w;
    if p.y - r <= params.ground_height {
        p.y = params.ground_height + r;
        if v.y < 0.0 {
            v.y = -v.y * params.restitution;
        }
    }
    *position = p.extend(r);
    *velocity = v.extend(velocity.w);
}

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
    fn free_fall_follows_euler() {
        let params = SimParams::default();
        let mut p = Vec4::new(0.0, 10.0, 0.0, 0.05);
        let mut v = Vec4::ZERO;
        integrate_sphere(&mut p, &mut v, &params);
        let vy = -9.81 * params.dt;
        assert_eq!(v.y, vy);
        assert_eq!(p.y, 10.0 + vy * params.dt);
        assert_eq!(p.w, 0.05, "radius must survive the step");
    }

    #[test]
    fn ground_puts_sphere_back_and_reverses_normal_velocity() {
        let params = SimParams {
            restitution: 0.5,
            ..Default::default()
        };
        let mut p = Vec4::new(1.0, 0.051, 2.0, 0.05);
        let mut v = Vec4::new(0.3, -2.0, 0.0, 0.0);
        integrate_sphere(&mut p, &mut v, &params);
        assert_eq!(p.y, 0.05);
        let vy_before = -2.0 + -9.81 * params.dt;
        assert_eq!(v.y, -vy_before * 0.5);
        assert_eq!(v.x, 0.3, "tangential velocity is untouched");
    }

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
