//! Moving spheres through one step: the paper's explicit Euler with the
//! ground bounce (`none`, [`integrate_sphere`]), and semi-implicit Euler
//! under contact forces and torques (`dem`, [`integrate_dem`], with
//! [`FreeMove`] for the spheres that touch nothing).
//!
//! `src/gpu/common.wgsl` and `src/gpu/integrate.wgsl` hold the same
//! arithmetic in WGSL, in the same order of operations. No `mul_add` here:
//! the CPU reference rounds after every operation.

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

/// Semi-implicit (symplectic) Euler under `force`, `torque` and gravity:
/// `v += (F/m + g)·dt`, `p += v·dt` (wrapped along periodic axes), `ω +=
/// τ/I·dt` with I = 2/5·m·r² (a solid sphere). The mass is `velocity.w`,
/// the radius `position.w`.
#[inline]
pub fn integrate_dem(
    position: &mut Vec4,
    velocity: &mut Vec4,
    omega: &mut Vec4,
    force: Vec3,
    torque: Vec3,
    params: &SimParams,
) {
    let dt = params.dt;
    let m = velocity.w;
    let r = position.w;
    let v = velocity.xyz() + (force / m + params.gravity()) * dt;
    let p = super::physics::wrap(position.xyz() + v * dt, params);
    let inertia = 0.4 * m * r * r;
    let w = omega.xyz() + torque / inertia * dt;
    *position = p.extend(r);
    *velocity = v.extend(m);
    *omega = w.extend(omega.w);
}

/// [`integrate_dem`] with no force and no torque, for the spheres touching
/// nothing, without its divisions and in whole `vec4` lanes, its constants
/// made once for many spheres: the same result bit for bit for the masses
/// and radii every state has (m, r > 0, so F/m and τ/I·dt are +0, added as
/// such). The fourth lanes stay: m + (+0) = m, r + m·0 = r, and the spin's
/// gets −0, which adds nothing to any value.
#[derive(Clone, Copy, Debug)]
pub struct FreeMove {
    /// (0 + g)·dt, and (dt, dt, dt, 0).
    kick: Vec4,
    drift: Vec4,
    periodic: bool,
}

impl FreeMove {
    pub fn new(params: &SimParams) -> Self {
        let dt = params.dt;
        FreeMove {
            kick: (Vec4::ZERO + params.gravity().extend(0.0)) * dt,
            drift: Vec4::new(dt, dt, dt, 0.0),
            periodic: params.periodic != 0,
        }
    }

    /// Moves one sphere touching nothing.
    #[inline]
    pub fn apply(
        &self,
        position: &mut Vec4,
        velocity: &mut Vec4,
        omega: &mut Vec4,
        params: &SimParams,
    ) {
        let v = *velocity + self.kick;
        let mut p = *position + v * self.drift;
        if self.periodic {
            p = super::physics::wrap(p.xyz(), params).extend(p.w);
        }
        *position = p;
        *velocity = v;
        *omega += Vec4::new(0.0, 0.0, 0.0, -0.0);
    }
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
}
