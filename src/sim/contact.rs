//! The `dem` contact law: one stateless function per sub-model (normal,
//! tangential, rolling, twisting), composed per contact.
//!
//! `src/gpu/common.wgsl` mirrors every function here under the same name,
//! argument order and branches; the cross-engine tests hold the two
//! together. No `mul_add` here: the CPU reference rounds after every
//! operation.
//!
//! ## One contact, seen from the sphere that receives the force
//!
//! Sphere i (centre xᵢ, radius rᵢ, mass mᵢ, velocity vᵢ, spin ωᵢ) touches
//! body j (another sphere, or a wall: rⱼ = mⱼ = ∞, vⱼ = ωⱼ = 0):
//!
//! - unit normal n from j into i, overlap δ > 0;
//! - R* = rᵢrⱼ/(rᵢ+rⱼ), m* = mᵢmⱼ/(mᵢ+mⱼ) (wall: rᵢ, mᵢ);
//! - lever aᵢ = rᵢ − δ/2 (wall: rᵢ − δ), the distance from the centre to the
//!   contact point, so that torques conserve angular momentum exactly;
//! - relative velocity v = vᵢ − vⱼ, vn = v·n (< 0 while closing), and the
//!   tangential slip velocity of the contact points
//!   vt = v − n·vn − (aᵢωᵢ + aⱼωⱼ) × n.
//!
//! **Normal** ([`normal_force`]): elastic part k·δ (hooke) or 4/3·E*·a·δ
//! with a = √(R*δ) (hertz, E* from `youngs`/`poisson`: 1/E* = 2(1−ν²)/E
//! between spheres, (1−ν²)/E against a rigid wall), minus γn·vn as
//! [`DampingMode`] says (only while closing; always; always but clamped at
//! Fn ≥ 0). γn is [`damping_coefficient`] of `damping` with the dashpot
//! stiffness kd = k (hooke) or 5/3·E*·a (hertz, the Tsuji form
//! 2√(5/6)·ζ·√(Sn·m*), Sn = 2E*a).
//!
//! **Tangential** ([`tangential_viscous`], [`tangential_history`]): viscous
//! −γt·vt; or a spring on the displacement h kept in the contact's history:
//! h is first rotated into the current tangent plane keeping its length
//! ([`rotate_into_plane`]), then h += vt·dt, Ft = −kt·h − γt·vt with kt =
//! `tangential_stiffness` (hooke, Cundall–Strack) or 8·G*·a (hertz,
//! Mindlin; 1/G* = 2(2−ν)/G between spheres, (2−ν)/G against a wall). Both
//! are capped at μ·|Fn|; on slip the history is back-solved, h = −(Ft +
//! γt·vt)/kt, as LAMMPS `pair granular … tangential mindlin` does. The
//! torque on i is −aᵢ·(n × Ft).
//!
//! **Rolling** ([`rolling_resistance`], when μr > 0): the rolling velocity
//! vr = R*·((ωᵢ − ωⱼ) × n) accumulates into a rolling displacement in the
//! history, rotated like h; Fr = −kr·hr − γr·vr capped at μr·|Fn|, kr =
//! `rolling_stiffness` or the EPSD value 2.25·μr²·kn (kn the normal secant
//! stiffness); torque R*·(n × Fr) (LAMMPS `rolling sds` layout, EPSD
//! stiffness).
//!
//! Signs under i ↔ j: n, v, vt and h flip; hr and Fr do not. Each sphere
//! computes its own side of every contact and keeps its own copy of the
//! history; the arithmetic is exactly antisymmetric (negations and
//! commutative sums only), so the two copies stay each other's mirror.
//!
//! The per-sphere sum over a sphere's contacts is in [`super::summing`],
//! the tables that carry history from step to step in [`super::history`],
//! the integration in [`super::integrate`].

use glam::{Vec3, Vec4, Vec4Swizzles};

use super::{DampingForm, DampingMode, NormalModel, SimParams, TangentialModel};

/// One contact's history as the sphere owning the table sees it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct History {
    /// Accumulated tangential displacement, m (flips under i ↔ j).
    pub tangential: Vec3,
    /// Accumulated rolling displacement, m (the same for i and j).
    pub rolling: Vec3,
    /// Accumulated relative twist about the normal, rad (the same for i
    /// and j: both the spin difference and the normal flip); kept in the
    /// tangential entry's fourth component.
    pub twist: f32,
}

/// One contact from the receiving sphere's side (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// Unit normal from the other body into the receiver.
    pub n: Vec3,
    /// Overlap δ > 0, m.
    pub overlap: f32,
    /// Effective radius R*, m.
    pub r_eff: f32,
    /// Effective mass m*, kg.
    pub m_eff: f32,
    /// Distance from the receiver's centre to the contact point, m.
    pub lever: f32,
    /// Relative velocity of the centres, vᵢ − vⱼ.
    pub v_rel: Vec3,
    /// aᵢωᵢ + aⱼωⱼ, for the slip velocity of the contact points.
    pub w_rel: Vec3,
    /// Relative spin ωᵢ − ωⱼ, for rolling.
    pub rel_rot: Vec3,
    /// Against a wall or the ground (rigid, E* and G* of one body).
    pub wall: bool,
}

/// The offset from b to a (minimum image) and its squared length, if the
/// spheres overlap (touching counts): [`sphere_contact`]'s test.
#[inline]
pub fn contact_offset(pa: Vec4, pb: Vec4, p: &SimParams) -> Option<(Vec3, f32)> {
    let d = super::physics::min_image(pa.xyz() - pb.xyz(), p);
    let reach = pa.w + pb.w;
    let d2 = d.dot(d);
    (d2 <= reach * reach).then_some((d, d2))
}

/// The contact between sphere a and sphere b, from a's side, if they
/// overlap (touching counts, as detection does), through the minimum image
/// along periodic axes. Positions (x, y, z, r), velocities (vx, vy, vz, m),
/// spins (ωx, ωy, ωz, ·).
#[inline]
pub fn sphere_contact(
    pa: Vec4,
    va: Vec4,
    wa: Vec4,
    pb: Vec4,
    vb: Vec4,
    wb: Vec4,
    p: &SimParams,
) -> Option<Contact> {
    let (d, d2) = contact_offset(pa, pb, p)?;
    let reach = pa.w + pb.w;
    let dist = d2.sqrt();
    // Coincident centres: push apart along y rather than divide by zero.
    let n = if dist > 0.0 { d / dist } else { Vec3::Y };
    let overlap = reach - dist;
    let la = pa.w - 0.5 * overlap;
    let lb = pb.w - 0.5 * overlap;
    Some(Contact {
        n,
        overlap,
        r_eff: pa.w * pb.w / reach,
        m_eff: va.w * vb.w / (va.w + vb.w),
        lever: la,
        v_rel: va.xyz() - vb.xyz(),
        w_rel: wa.xyz() * la + wb.xyz() * lb,
        rel_rot: wa.xyz() - wb.xyz(),
        wall: false,
    })
}

/// The contact of sphere a with a rigid plane whose normal `n` points into
/// the sphere, overlap `overlap` > 0.
#[inline]
pub fn wall_contact(pa: Vec4, va: Vec4, wa: Vec4, n: Vec3, overlap: f32) -> Contact {
    let la = pa.w - overlap;
    Contact {
        n,
        overlap,
        r_eff: pa.w,
        m_eff: va.w,
        lever: la,
        v_rel: va.xyz(),
        w_rel: wa.xyz() * la,
        rel_rot: wa.xyz(),
        wall: true,
    }
}

/// E* and G* of a contact: between two spheres of the material, or a
/// sphere and a rigid wall.
#[inline]
pub fn effective_moduli(p: &SimParams, wall: bool) -> (f32, f32) {
    let nu = p.poisson;
    let shear = p.youngs / (2.0 * (1.0 + nu));
    let e_star = p.youngs / (1.0 - nu * nu);
    let g_star = shear / (2.0 - nu);
    if wall {
        (e_star, g_star)
    } else {
        (0.5 * e_star, 0.5 * g_star)
    }
}

/// The dashpot coefficient, N·s/m, for `value` in `p`'s damping form, a
/// dashpot stiffness `k` and effective mass `m_eff`.
#[inline]
pub fn damping_coefficient(value: f32, p: &SimParams, k: f32, m_eff: f32) -> f32 {
    match p.damping_form() {
        DampingForm::Absolute => value,
        DampingForm::PerMass => value * m_eff,
        DampingForm::Ratio => 2.0 * value * (k * m_eff).sqrt(),
    }
}

/// The normal part of a contact force.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Normal {
    /// Total normal force along n (elastic and dashpot), N; negative only
    /// under [`DampingMode::Always`].
    pub force: f32,
    /// Secant stiffness Fe/δ, N/m (for the EPSD rolling stiffness).
    pub stiffness: f32,
    /// Contact radius a = √(R*δ), m.
    pub radius: f32,
}

/// Elastic force, secant stiffness and dashpot stiffness of the normal
/// model.
#[inline]
pub fn normal_elastic(c: &Contact, p: &SimParams) -> (f32, f32, f32) {
    match p.normal_model() {
        NormalModel::Hooke => (p.stiffness * c.overlap, p.stiffness, p.stiffness),
        NormalModel::Hertz => {
            let (e_star, _) = effective_moduli(p, c.wall);
            let a = (c.r_eff * c.overlap).sqrt();
            let k = 4.0 / 3.0 * e_star * a;
            (k * c.overlap, k, 5.0 / 3.0 * e_star * a)
        }
    }
}

/// The normal force: elastic part and dashpot as the damping mode says.
#[inline]
pub fn normal_force(c: &Contact, p: &SimParams) -> Normal {
    let (elastic, k, kd) = normal_elastic(c, p);
    let gamma = damping_coefficient(p.damping, p, kd, c.m_eff);
    let vn = c.v_rel.dot(c.n);
    let force = match p.damping_mode() {
        DampingMode::Closing => {
            if vn < 0.0 {
                elastic - gamma * vn
            } else {
                elastic
            }
        }
        DampingMode::Always => elastic - gamma * vn,
        DampingMode::NoTension => (elastic - gamma * vn).max(0.0),
    };
    Normal {
        force,
        stiffness: k,
        radius: (c.r_eff * c.overlap).sqrt(),
    }
}

/// Rotates `h` into the plane normal to `n`, keeping its length; zero when
/// the projection collapses (h along n). Unchanged when already in plane.
#[inline]
pub fn rotate_into_plane(h: Vec3, n: Vec3) -> Vec3 {
    let hn = h.dot(n);
    if hn == 0.0 {
        return h;
    }
    let old2 = h.dot(h);
    let projected = h - n * hn;
    let new2 = projected.dot(projected);
    if new2 > 0.0 {
        projected * (old2 / new2).sqrt()
    } else {
        Vec3::ZERO
    }
}

/// Scales `f` down to length `cap` when longer.
#[inline]
fn cap_force(f: Vec3, cap: f32) -> (Vec3, bool) {
    let f2 = f.dot(f);
    if f2 > cap * cap {
        (f * (cap / f2.sqrt()), true)
    } else {
        (f, false)
    }
}

/// Tangential stiffness and dashpot coefficient of a contact with contact
/// radius `a`.
#[inline]
pub fn tangential_coefficients(c: &Contact, p: &SimParams, a: f32) -> (f32, f32) {
    let (kt, kd) = match p.normal_model() {
        NormalModel::Hooke => (p.tangential_stiffness, p.tangential_stiffness),
        NormalModel::Hertz => {
            let (_, g_star) = effective_moduli(p, c.wall);
            let kt = 8.0 * g_star * a;
            (kt, 5.0 / 6.0 * kt)
        }
    };
    (
        kt,
        damping_coefficient(p.tangential_damping, p, kd, c.m_eff),
    )
}

/// Viscous tangential force −γt·vt, capped at μ·|Fn|.
#[inline]
pub fn tangential_viscous(vt: Vec3, fn_abs: f32, gamma_t: f32, p: &SimParams) -> Vec3 {
    cap_force(vt * -gamma_t, p.friction * fn_abs).0
}

/// The tangential spring with history `h` (updated in place): rotate,
/// accumulate vt·dt, Ft = −kt·h − γt·vt, cap at μ·|Fn| and back-solve h on
/// slip.
#[inline]
pub fn tangential_history(
    n: Vec3,
    vt: Vec3,
    fn_abs: f32,
    kt: f32,
    gamma_t: f32,
    p: &SimParams,
    h: &mut Vec3,
) -> Vec3 {
    let spring = rotate_into_plane(*h, n) + vt * p.dt;
    let trial = spring * -kt - vt * gamma_t;
    let (force, slipped) = cap_force(trial, p.friction * fn_abs);
    *h = if slipped {
        (force + vt * gamma_t) * (-1.0 / kt)
    } else {
        spring
    };
    force
}

/// Rolling resistance (spring–dashpot–slider with EPSD stiffness), rolling
/// displacement `hr` updated in place; returns the torque on the receiver.
#[inline]
pub fn rolling_resistance(c: &Contact, normal: &Normal, p: &SimParams, hr: &mut Vec3) -> Vec3 {
    let v_roll = c.rel_rot.cross(c.n) * c.r_eff;
    let kr = if p.rolling_stiffness > 0.0 {
        p.rolling_stiffness
    } else {
        2.25 * p.rolling_friction * p.rolling_friction * normal.stiffness
    };
    let spring = rotate_into_plane(*hr, c.n) + v_roll * p.dt;
    let trial = spring * -kr - v_roll * p.rolling_damping;
    let (force, slipped) = cap_force(trial, p.rolling_friction * normal.force.abs());
    *hr = if slipped {
        (force + v_roll * p.rolling_damping) * (-1.0 / kr)
    } else {
        spring
    };
    c.n.cross(force) * c.r_eff
}

/// Twisting resistance (spring–dashpot–slider about the contact normal,
/// LAMMPS `twisting sds`; Marshall's stiffness 0.5·kt·a² and damping
/// 0.5·γt·a² where not given), relative twist `twist` updated in place;
/// returns the torque on the receiver. The twist rate is (ωᵢ − ωⱼ)·n; the
/// torque is capped at μtw·a·|Fn|, and on slip the spring is set back to
/// what the capped torque holds, as the tangential and rolling springs do.
#[inline]
pub fn twisting_resistance(
    c: &Contact,
    normal: &Normal,
    kt: f32,
    gamma_t: f32,
    p: &SimParams,
    twist: &mut f32,
) -> Vec3 {
    let a2 = normal.radius * normal.radius;
    let k = if p.twisting_stiffness > 0.0 {
        p.twisting_stiffness
    } else {
        0.5 * kt * a2
    };
    let gamma = if p.twisting_damping > 0.0 {
        p.twisting_damping
    } else {
        0.5 * gamma_t * a2
    };
    let rate = c.rel_rot.dot(c.n);
    let spring = *twist + rate * p.dt;
    let trial = -k * spring - gamma * rate;
    let limit = p.twisting_friction * normal.radius * normal.force.abs();
    let torque = if trial.abs() > limit {
        let capped = limit.copysign(trial);
        *twist = if k > 0.0 {
            -(capped + gamma * rate) / k
        } else {
            0.0
        };
        capped
    } else {
        *twist = spring;
        trial
    };
    c.n * torque
}

/// Force and torque on the receiver of contact `c`, history `h` updated.
#[inline]
pub fn contact_force(c: &Contact, p: &SimParams, h: &mut History) -> (Vec3, Vec3) {
    let normal = normal_force(c, p);
    let vn = c.v_rel.dot(c.n);
    let vt = c.v_rel - c.n * vn - c.w_rel.cross(c.n);
    let fn_abs = normal.force.abs();
    let (kt, gamma_t) = tangential_coefficients(c, p, normal.radius);
    let ft = match p.tangential_model() {
        TangentialModel::Viscous => tangential_viscous(vt, fn_abs, gamma_t, p),
        TangentialModel::History => {
            tangential_history(c.n, vt, fn_abs, kt, gamma_t, p, &mut h.tangential)
        }
    };
    let mut torque = c.n.cross(ft) * -c.lever;
    if p.rolling_friction > 0.0 {
        torque += rolling_resistance(c, &normal, p, &mut h.rolling);
    }
    if p.twisting_friction > 0.0 {
        torque += twisting_resistance(c, &normal, kt, gamma_t, p, &mut h.twist);
    }
    (c.n * normal.force + ft, torque)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// `dem` with a tangential spring, μ = 0.5, dt = 1e-4 s.
    pub(crate) fn history_params() -> SimParams {
        SimParams {
            response: 1,
            tangential_model: 1,
            friction: 0.5,
            dt: 1e-4,
            ..Default::default()
        }
    }

    #[test]
    fn rotation_keeps_length_and_collapses_to_zero_along_n() {
        let n = Vec3::Y;
        let h = Vec3::new(3.0, 4.0, 0.0);
        let r = rotate_into_plane(h, n);
        assert!(r.dot(n).abs() < 1e-6);
        assert!((r.length() - 5.0).abs() < 1e-5);
        assert_eq!(rotate_into_plane(Vec3::new(0.0, 2.0, 0.0), n), Vec3::ZERO);
        let flat = Vec3::new(1.0, 0.0, 2.0);
        assert_eq!(rotate_into_plane(flat, n), flat);
    }

    #[test]
    fn history_spring_caps_at_coulomb_and_back_solves() {
        let p = history_params();
        let mut h = Vec3::new(1.0, 0.0, 0.0); // far past the limit
        let f = tangential_history(Vec3::Y, Vec3::ZERO, 10.0, 1000.0, 0.0, &p, &mut h);
        assert!((f.length() - p.friction * 10.0).abs() < 1e-4, "{f}");
        // Back-solved: kt·h gives exactly the capped force.
        assert!((h * -1000.0 - f).length() < 1e-4);
        // Below the limit the spring is linear.
        let mut h = Vec3::new(1e-4, 0.0, 0.0);
        let f = tangential_history(Vec3::Y, Vec3::ZERO, 10.0, 1000.0, 0.0, &p, &mut h);
        assert!((f.x + 0.1).abs() < 1e-6 && h.x == 1e-4);
    }

    #[test]
    fn zero_history_zero_slip_gives_no_tangential_force() {
        let p = history_params();
        let mut h = Vec3::ZERO;
        let f = tangential_history(Vec3::Y, Vec3::ZERO, 5.0, 1000.0, 2.0, &p, &mut h);
        assert_eq!(f, Vec3::ZERO);
        assert_eq!(h, Vec3::ZERO);
    }

    #[test]
    fn the_two_sides_of_a_contact_are_exact_mirrors() {
        let p = SimParams {
            rolling_friction: 0.2,
            twisting_friction: 0.3,
            normal_model: 1,
            youngs: 1e6,
            ..history_params()
        };
        let pa = Vec4::new(0.0, 0.0, 0.0, 0.1);
        let pb = Vec4::new(0.15, 0.05, -0.02, 0.08);
        let (va, vb) = (
            Vec4::new(0.3, -0.1, 0.2, 1.0),
            Vec4::new(-0.2, 0.4, 0.1, 0.7),
        );
        let (wa, wb) = (
            Vec4::new(1.0, -2.0, 0.5, 0.0),
            Vec4::new(0.3, 0.1, -1.0, 0.0),
        );
        let ca = sphere_contact(pa, va, wa, pb, vb, wb, &p).unwrap();
        let cb = sphere_contact(pb, vb, wb, pa, va, wa, &p).unwrap();
        let mut ha = History {
            tangential: Vec3::new(1e-4, 2e-4, -1e-4),
            rolling: Vec3::new(1e-5, 0.0, 2e-5),
            twist: 0.01,
        };
        let mut hb = History {
            tangential: -ha.tangential,
            rolling: ha.rolling,
            twist: ha.twist,
        };
        for _ in 0..5 {
            let (fa, ta) = contact_force(&ca, &p, &mut ha);
            let (fb, tb) = contact_force(&cb, &p, &mut hb);
            assert_eq!(fa, -fb, "forces");
            assert_eq!(ha.tangential, -hb.tangential);
            assert_eq!(ha.rolling, hb.rolling);
            assert_eq!(ha.twist, hb.twist);
            assert!(ha.twist != 0.01, "the twist spring moved");
            // Rolling and twisting torques are opposite; tangential torques are
            // aᵢ(n × F) on both, which with the force's lever balance.
            let moment = pa.xyz().cross(fa) + pb.xyz().cross(fb) + ta + tb;
            assert!(moment.length() < 1e-5 * fa.length(), "{moment}");
        }
    }
}
