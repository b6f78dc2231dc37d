//! The per-sphere physics of one step, written once for the CPU engines.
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

/// The linear spring–dashpot contact force along unit normal `n` (pointing
/// into the body that receives the force) for overlap `overlap` > 0 and
/// relative velocity `v_rel` (of the receiver, relative to the other body):
/// normal force k·δ − γn·vn while the contact closes (vn < 0), k·δ while it
/// opens, so it never pulls; tangential force −γt·vt capped at μ·Fn.
#[inline]
pub fn contact_force(n: Vec3, overlap: f32, v_rel: Vec3, params: &SimParams) -> Vec3 {
    let vn = v_rel.dot(n);
    let damping = if vn < 0.0 { params.damping * vn } else { 0.0 };
    let normal = params.stiffness * overlap - damping;
    let vt = v_rel - n * vn;
    let mut tangential = vt * -params.tangential_damping;
    let cap = params.friction * normal;
    let t2 = tangential.dot(tangential);
    if t2 > cap * cap {
        tangential *= cap / t2.sqrt();
    }
    n * normal + tangential
}

/// The contact force on sphere `a` from sphere `b` (both (x, y, z, r),
/// velocities (vx, vy, vz, m)); zero unless they overlap. Exactly
/// antisymmetric: the force on `b` from `a` is its negation.
#[inline]
pub fn pair_force(pa: Vec4, va: Vec4, pb: Vec4, vb: Vec4, params: &SimParams) -> Vec3 {
    let d = pa.xyz() - pb.xyz();
    let reach = pa.w + pb.w;
    let d2 = d.dot(d);
    if d2 > reach * reach {
        return Vec3::ZERO;
    }
    let dist = d2.sqrt();
    // Coincident centres: push apart along y rather than divide by zero.
    let n = if dist > 0.0 { d / dist } else { Vec3::Y };
    contact_force(n, reach - dist, va.xyz() - vb.xyz(), params)
}

/// Forces on a sphere from the ground plane and, when set, the box walls
/// at |x| = |z| = `wall_half_extent`.
#[inline]
pub fn boundary_force(p: Vec4, v: Vec4, params: &SimParams) -> Vec3 {
    let r = p.w;
    let vel = v.xyz();
    let mut f = Vec3::ZERO;
    let ground = r - (p.y - params.ground_height);
    if ground > 0.0 {
        f += contact_force(Vec3::Y, ground, vel, params);
    }
    let l = params.wall_half_extent;
    if l > 0.0 {
        for (axis, coord) in [(Vec3::X, p.x), (Vec3::Z, p.z)] {
            let high = r - (l - coord);
            if high > 0.0 {
                f += contact_force(-axis, high, vel, params);
            }
            let low = r - (coord + l);
            if low > 0.0 {
                f += contact_force(axis, low, vel, params);
            }
        }
    }
    f
}

/// Semi-implicit (symplectic) Euler under `force` and gravity:
/// `v += (F/m + g)·dt`, then `p += v·dt`. The mass is `velocity.w`.
#[inline]
pub fn integrate_dem(position: &mut Vec4, velocity: &mut Vec4, force: Vec3, params: &SimParams) {
    let dt = params.dt;
    let m = velocity.w;
    let v = velocity.xyz() + (force / m + params.gravity()) * dt;
    let p = position.xyz() + v * dt;
    *position = p.extend(position.w);
    *velocity = v.extend(m);
}

/// Coefficient of restitution of a head-on contact under the linear
/// spring–dashpot with damping while closing only: damped compression to
/// the turning point, undamped release. ζ = γn / (2·√(k·m_eff)).
pub fn dem_restitution(m_eff: f64, params: &SimParams) -> f64 {
    let (k, g) = (f64::from(params.stiffness), f64::from(params.damping));
    let zeta = g / (2.0 * (k * m_eff).sqrt());
    if zeta >= 1.0 {
        return 0.0;
    }
    let s = (1.0 - zeta * zeta).sqrt();
    (-zeta / s * (s / zeta).atan()).exp()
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
