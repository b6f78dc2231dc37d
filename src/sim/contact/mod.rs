//! The `dem` contact law: one file per sub-model — [`normal`],
//! [`damping`], [`tangential`], [`rolling`], [`twisting`] — each a few
//! stateless functions, composed per contact by [`contact_force`] in the
//! order LAMMPS' `GranularModel` composes them (normal → damping →
//! tangential → rolling → twisting). A run's sub-models are one
//! [`ContactModel`], the same for every contact; the numbers of a contact
//! (stiffnesses, moduli, dampings, frictions) are its pair's
//! [`PairCoeffs`], looked up in the run's [`PairTable`] by the two bodies'
//! types.
//!
//! `src/gpu/common.wgsl` mirrors every function here under the same name,
//! argument order and branches, and `tests/contact_mirror.rs` runs each
//! pair of twins on the same random inputs (a WGSL harness on the GPU)
//! and compares them within a few ulp. No `mul_add` here: the CPU
//! reference rounds after every operation, as the shaders do.
//!
//! ## One contact, seen from the sphere that receives the force
//!
//! Sphere i (centre xᵢ, radius rᵢ, mass mᵢ, velocity vᵢ, spin ωᵢ) touches
//! body j (another sphere, or a wall: rⱼ = mⱼ = ∞, vⱼ = ωⱼ = 0):
//!
//! - unit normal n from j into i, overlap δ ≥ 0;
//! - R* = rᵢrⱼ/(rᵢ+rⱼ), m* = mᵢmⱼ/(mᵢ+mⱼ) (wall: rᵢ, mᵢ);
//! - lever aᵢ = rᵢ − δ/2 (wall: rᵢ − δ), the distance from the centre to the
//!   contact point, so that torques conserve angular momentum exactly;
//! - relative velocity v = vᵢ − vⱼ, vn = v·n (< 0 while closing), and the
//!   tangential slip velocity of the contact points
//!   vt = v − n·vn − (aᵢωᵢ + aⱼωⱼ) × n.
//!
//! **Normal** ([`normal::normal_force`]): elastic part k·δ (hooke) or
//! 4/3·E*·a·δ with a = √(R*δ) (hertz; E* of the pair from the two
//! materials, 1/E* = (1−νᵢ²)/Eᵢ + (1−νⱼ²)/Eⱼ, a rigid wall adding
//! nothing), minus γn·vn as [`DampingMode`] says (only while closing;
//! always; always but clamped at Fn ≥ 0). γn is
//! [`damping::damping_coefficient`] of the pair's normal damping with the
//! dashpot stiffness kd = k (hooke) or 5/3·E*·a (hertz, the Tsuji form
//! 2√(5/6)·ζ·√(Sn·m*), Sn = 2E*a).
//!
//! **Tangential** ([`tangential`]): viscous −γt·vt; or a spring on the
//! displacement h kept in the contact's history: h is first rotated into
//! the current tangent plane keeping its length
//! ([`tangential::rotate_into_plane`]), then h += vt·dt, Ft = −kt·h − γt·vt
//! with kt the pair's tangential stiffness (hooke, Cundall–Strack) or
//! 8·G*·a (hertz, Mindlin; 1/G* = 2(2−νᵢ)(1+νᵢ)/Eᵢ + the same of j). Both
//! are capped at μ·|Fn|; on slip the history is back-solved, h = −(Ft +
//! γt·vt)/kt, as LAMMPS `pair granular … tangential mindlin` does (h = 0
//! where kt = 0: a hertz contact at δ = 0 has no stiffness). The torque on
//! i is −aᵢ·(n × Ft).
//!
//! **Rolling** ([`rolling::rolling_resistance`], when the pair's μr > 0):
//! the rolling velocity vr = R*·((ωᵢ − ωⱼ) × n) accumulates into a rolling
//! displacement in the history, rotated like h; Fr = −kr·hr − γr·vr capped
//! at μr·|Fn|, kr the pair's rolling stiffness or the EPSD value
//! 2.25·μr²·kn (kn the normal secant stiffness); torque R*·(n × Fr)
//! (LAMMPS `rolling sds` layout, EPSD stiffness).
//!
//! **Twisting** ([`twisting::twisting_resistance`], when the pair's μtw >
//! 0): a spring–dashpot–slider on the relative spin about n, Marshall's
//! stiffness and damping where not given.
//!
//! Signs under i ↔ j: n, v, vt and h flip; hr and Fr do not. The
//! arithmetic is exactly antisymmetric (negations and commutative sums
//! only), so the two sides of a contact are each other's mirror bit for
//! bit: `cpu-seq` and the GPU engines compute each side and keep each
//! side's copy of the history, `cpu-grid` computes each contact once
//! ([`pair_force`]) and keeps one copy — the same numbers.
//!
//! The per-sphere sum over a sphere's contacts is in [`super::summing`],
//! the tables that carry history from step to step in [`super::history`],
//! the integration in [`super::integrate`].

use glam::{Vec3, Vec4, Vec4Swizzles};

use super::SimParams;

/// A model choice stored as a `u32` code in [`SimParams`].
macro_rules! model_enum {
    ($(#[$doc:meta])* $name:ident { $($(#[$vdoc:meta])* $variant:ident = $code:literal, $label:literal;)+ }) => {
        $(#[$doc])*
        #[derive(
            Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize,
        )]
        pub enum $name {
            $($(#[$vdoc])* #[value(name = $label)] #[serde(rename = $label)] $variant,)+
        }

        impl $name {
            /// Every value, in code order.
            pub const ALL: &'static [$name] = &[$($name::$variant,)+];

            /// The code stored in [`SimParams`](crate::sim::SimParams).
            pub fn code(self) -> u32 {
                match self {
                    $($name::$variant => $code,)+
                }
            }

            /// The value for `code`, if it is one.
            pub fn from_code(code: u32) -> Option<Self> {
                match code {
                    $($code => Some($name::$variant),)+
                    _ => None,
                }
            }

            /// The name used on the command line.
            pub fn name(self) -> &'static str {
                match self {
                    $($name::$variant => $label,)+
                }
            }
        }
    };
}

pub mod cohesion;
pub mod damping;
pub mod energy;
pub mod normal;
pub mod pair;
pub mod rolling;
pub mod tangential;
pub mod twisting;

pub use cohesion::CohesionModel;
pub use damping::{DampingForm, DampingMode};
pub use energy::{Ledger, Spent};
pub use normal::{Normal, NormalModel};
pub use pair::{MAX_MATERIALS, PairCoeffs, PairTable};
pub use tangential::TangentialModel;

/// The sub-models of a run's contacts: the same for every contact (the
/// numbers, per pair of types, are in its [`PairTable`]). The GPU sees
/// them as the codes of [`SimParams`]; [`ContactModel::of`] reads them
/// back.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ContactModel {
    /// Default `hooke`.
    pub normal: NormalModel,
    /// When the normal dashpot acts. Default `closing`.
    pub damping_mode: DampingMode,
    /// What the dampings hold. Default `absolute`.
    pub damping_form: DampingForm,
    /// Default `viscous`.
    pub tangential: TangentialModel,
    /// Default `none`.
    pub cohesion: CohesionModel,
}

impl ContactModel {
    /// The model `p`'s codes name (an unknown code, which
    /// [`SimParams::validate`] refuses, reads as the default).
    pub fn of(p: &SimParams) -> Self {
        ContactModel {
            normal: p.normal_model(),
            damping_mode: p.damping_mode(),
            damping_form: p.damping_form(),
            tangential: p.tangential_model(),
            cohesion: p.cohesion_model(),
        }
    }

    /// Whether a contact of `pair` keeps history under this model: a
    /// tangential spring, rolling or twisting resistance, JKR cohesion.
    pub fn needs_history(&self, pair: &PairCoeffs) -> bool {
        tangential::needs_history(self.tangential)
            || rolling::needs_history(pair)
            || twisting::needs_history(pair)
            || cohesion::needs_history(self.cohesion, pair)
    }
}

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
    /// Overlap δ ≥ 0, m.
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
    /// Relative spin ωᵢ − ωⱼ, for rolling and twisting.
    pub rel_rot: Vec3,
}

/// The offset from b to a (minimum image) and its squared length, if the
/// spheres overlap (touching counts) or, under JKR cohesion, lie within
/// the run's [`SimParams::cohesion_reach`] of touching:
/// [`sphere_contact`]'s test.
#[inline]
pub fn contact_offset(pa: Vec4, pb: Vec4, p: &SimParams) -> Option<(Vec3, f32)> {
    let d = super::physics::min_image(pa.xyz() - pb.xyz(), p);
    let reach = pa.w + pb.w + p.cohesion_reach;
    let d2 = d.dot(d);
    (d2 <= reach * reach).then_some((d, d2))
}

/// The contact between sphere a and sphere b, from a's side, if they
/// overlap (touching counts, as detection does; δ ≥ 0 then) or lie within
/// the cohesion reach (δ < 0: [`cohesion::holds`] decides), through the
/// minimum image along periodic axes. Positions (x, y, z, r), velocities
/// (vx, vy, vz, m), spins (ωx, ωy, ωz, type).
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
    sphere_pair(pa, va, wa, pb, vb, wb, p).map(|(c, _)| c)
}

/// [`sphere_contact`] and b's lever (the distance from b's centre to the
/// contact point), for [`pair_force`].
#[inline]
pub fn sphere_pair(
    pa: Vec4,
    va: Vec4,
    wa: Vec4,
    pb: Vec4,
    vb: Vec4,
    wb: Vec4,
    p: &SimParams,
) -> Option<(Contact, f32)> {
    let (d, d2) = contact_offset(pa, pb, p)?;
    Some(sphere_pair_at(d, d2, pa, va, wa, pb, vb, wb))
}

/// [`sphere_pair`] of spheres whose offset `d` (b to a, minimum image)
/// and its squared length `d2` passed [`contact_offset`]'s test.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn sphere_pair_at(
    d: Vec3,
    d2: f32,
    pa: Vec4,
    va: Vec4,
    wa: Vec4,
    pb: Vec4,
    vb: Vec4,
    wb: Vec4,
) -> (Contact, f32) {
    let reach = pa.w + pb.w;
    let dist = d2.sqrt();
    // Coincident centres: push apart along y rather than divide by zero.
    let n = if dist > 0.0 { d / dist } else { Vec3::Y };
    // Touching by the squared test is δ ≥ 0, even where √ rounds up.
    let overlap = if d2 <= reach * reach {
        (reach - dist).max(0.0)
    } else {
        reach - dist
    };
    let la = pa.w - 0.5 * overlap;
    let lb = pb.w - 0.5 * overlap;
    let c = Contact {
        n,
        overlap,
        r_eff: pa.w * pb.w / reach,
        m_eff: va.w * vb.w / (va.w + vb.w),
        lever: la,
        v_rel: va.xyz() - vb.xyz(),
        w_rel: wa.xyz() * la + wb.xyz() * lb,
        rel_rot: wa.xyz() - wb.xyz(),
    };
    (c, lb)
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
    }
}

/// [`wall_contact`] with a wall whose surface moves at `v_wall` at the
/// contact point and spins at `w_wall`: the relative velocity and rotation
/// are the sphere's less the wall's.
#[inline]
pub fn moving_wall_contact(
    pa: Vec4,
    va: Vec4,
    wa: Vec4,
    n: Vec3,
    overlap: f32,
    (v_wall, w_wall): (Vec3, Vec3),
) -> Contact {
    let mut c = wall_contact(pa, va, wa, n, overlap);
    c.v_rel -= v_wall;
    c.rel_rot -= w_wall;
    c
}

/// Force and torque on the receiver of contact `c` between bodies whose
/// pair is `k`, history `h` updated.
#[inline]
pub fn contact_force(c: &Contact, p: &SimParams, k: &PairCoeffs, h: &mut History) -> (Vec3, Vec3) {
    let (force, torque, _) = contact_force_parts(c, p, k, h, 0.0);
    (force, torque)
}

/// [`contact_force`] and what the energy ledger needs: the couple (the
/// rolling and twisting torques, which a moving wall works against) and
/// the energy the contact's dissipative parts took out this step; `held`
/// is what its springs held after the last step ([`Spent::held`], as
/// recorded in its history).
#[inline]
pub fn contact_force_spent(
    c: &Contact,
    p: &SimParams,
    k: &PairCoeffs,
    h: &mut History,
    held: f32,
) -> (Vec3, Vec3, Vec3, Spent) {
    let (force, torque, parts) = contact_force_parts(c, p, k, h, held);
    let couple = parts.rolling.unwrap_or(Vec3::ZERO) + parts.twisting.unwrap_or(Vec3::ZERO);
    (force, torque, couple, parts.spent)
}

#[inline(always)]
fn contact_force_parts(
    c: &Contact,
    p: &SimParams,
    k: &PairCoeffs,
    h: &mut History,
    held: f32,
) -> (Vec3, Vec3, Parts) {
    let parts = contact_parts(c, p, k, h, held);
    let mut torque = parts.n_ft * -c.lever;
    if let Some(t) = parts.rolling {
        torque += t;
    }
    if let Some(t) = parts.twisting {
        torque += t;
    }
    (parts.force, torque, parts)
}

/// A sphere–sphere contact computed once for both spheres: the force and
/// torque on a ([`contact_force`] of `c`, a's side, history `h` from a's
/// side) and the torque on b, whose lever is `lever_b` (the force on b is
/// minus a's). The same bits as b's own [`contact_force`] with its mirror
/// history: the arithmetic is exactly antisymmetric (the module docs), so
/// n × Ft is the same from both sides and the rolling and twisting
/// torques are exact opposites.
#[inline(always)]
pub fn pair_force(
    c: &Contact,
    lever_b: f32,
    p: &SimParams,
    k: &PairCoeffs,
    h: &mut History,
) -> (Vec3, Vec3, Vec3) {
    let (f, ta, tb, _) = pair_force_spent(c, lever_b, p, k, h, 0.0);
    (f, ta, tb)
}

/// [`pair_force`] and the energy the contact's dissipative parts took out
/// this step (`held`: as for [`contact_force_spent`]).
#[inline(always)]
pub fn pair_force_spent(
    c: &Contact,
    lever_b: f32,
    p: &SimParams,
    k: &PairCoeffs,
    h: &mut History,
    held: f32,
) -> (Vec3, Vec3, Vec3, Spent) {
    let parts = contact_parts(c, p, k, h, held);
    let mut ta = parts.n_ft * -c.lever;
    let mut tb = parts.n_ft * -lever_b;
    if let Some(t) = parts.rolling {
        ta += t;
        tb += -t;
    }
    if let Some(t) = parts.twisting {
        ta += t;
        tb += -t;
    }
    (parts.force, ta, tb, parts.spent)
}

/// What [`contact_force`] and [`pair_force`] put together: the force on
/// the receiver, n × Ft (its tangential torque over minus its lever), the
/// rolling and twisting torques where the pair has them, and the energy
/// the dissipative parts took out (dropped, unused, where no ledger is
/// kept: the functions are inlined).
struct Parts {
    force: Vec3,
    n_ft: Vec3,
    rolling: Option<Vec3>,
    twisting: Option<Vec3>,
    spent: Spent,
}

#[inline(always)]
fn contact_parts(c: &Contact, p: &SimParams, k: &PairCoeffs, h: &mut History, held: f32) -> Parts {
    let normal = normal::normal_force(c, p, k);
    let vn = c.v_rel.dot(c.n);
    let vt = c.v_rel - c.n * vn - c.w_rel.cross(c.n);
    let fn_abs = normal.load;
    let (kt, gamma_t) = tangential::tangential_coefficients(c, p, k, normal.radius);
    let rolling = (k.rolling_friction > 0.0)
        .then(|| rolling::rolling_resistance_spent(c, &normal, p, k, &mut h.rolling));
    let twisting = (k.twisting_friction > 0.0)
        .then(|| twisting::twisting_resistance_spent(c, &normal, kt, gamma_t, p, k, &mut h.twist));
    // Half the step's change of the slip velocity per newton of the
    // tangential force, as far as that force alone changes it: 7/2 over m*
    // (a solid sphere's tangential mass, its spin included), × dt/2.
    let kick = 1.75 * p.dt / c.m_eff;
    let (ft, [tangential, friction, held_after, stiffening]) = match p.tangential_model() {
        TangentialModel::Viscous => {
            tangential::tangential_viscous_spent(vt, fn_abs, gamma_t, k, (p.dt, kick))
        }
        TangentialModel::History => tangential::tangential_history_spent(
            c.n,
            vt,
            fn_abs,
            kt,
            gamma_t,
            p,
            k,
            &mut h.tangential,
            (held, kick),
        ),
    };
    Parts {
        force: c.n * normal.force + ft,
        n_ft: c.n.cross(ft),
        rolling: rolling.map(|r| r.0),
        twisting: twisting.map(|t| t.0),
        spent: Spent {
            // The dashpot on vn half way through the step, as far as the
            // normal force changes it: vn + Fn·dt/(2m*).
            normal: -normal.dashpot * (vn + normal.force * (0.5 * p.dt / c.m_eff)) * p.dt,
            tangential,
            friction,
            rolling: rolling.map_or(0.0, |r| r.1),
            twisting: twisting.map_or(0.0, |t| t.1),
            held: held_after,
            stiffening,
        },
    }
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
    fn the_two_sides_of_a_contact_are_exact_mirrors() {
        let p = SimParams {
            rolling_friction: 0.2,
            twisting_friction: 0.3,
            normal_model: 1,
            youngs: 1e6,
            ..history_params()
        };
        let k = PairTable::of(&p).sphere(0, 0);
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
            let (fa, ta) = contact_force(&ca, &p, &k, &mut ha);
            let (fb, tb) = contact_force(&cb, &p, &k, &mut hb);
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

    #[test]
    fn a_pair_computed_once_gives_both_sides_bit_for_bit() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(31);
        let hertz = SimParams {
            normal_model: 1,
            youngs: 1e6,
            ..history_params()
        };
        let models = [
            history_params(),
            SimParams {
                tangential_model: 0,
                ..history_params()
            },
            SimParams {
                rolling_friction: 0.2,
                twisting_friction: 0.3,
                ..hertz
            },
            SimParams {
                cohesion_model: 1,
                surface_energy: 0.5,
                rolling_friction: 0.1,
                ..hertz
            },
            SimParams {
                damping_mode: 1,
                twisting_friction: 0.2,
                ..history_params()
            },
        ];
        let mut v3 = |s: f32| Vec3::new(rng.random(), rng.random(), rng.random()) * 2.0 * s - s;
        let mut checked = 0;
        for p in models {
            let k = PairTable::of(&p).sphere(0, 0);
            for _ in 0..400 {
                let (ra, rb) = (0.05 + v3(0.02).x.abs(), 0.05 + v3(0.02).y.abs());
                let d = v3(1.0).normalize_or(Vec3::X) * (ra + rb) * (0.97 + 0.04 * v3(1.0).x);
                let pa = v3(1.0).extend(ra);
                let pb = (pa.xyz() - d).extend(rb);
                let (va, vb) = (v3(0.5).extend(1.0 + ra), v3(0.5).extend(0.5 + rb));
                let (wa, wb) = (v3(5.0).extend(0.0), v3(5.0).extend(0.0));
                let Some((ca, lb)) = sphere_pair(pa, va, wa, pb, vb, wb, &p) else {
                    continue;
                };
                let cb = sphere_contact(pb, vb, wb, pa, va, wa, &p).unwrap();
                assert_eq!(cb.lever, lb);
                let mut ha = History {
                    tangential: v3(1e-3),
                    rolling: v3(1e-4),
                    twist: v3(0.05).x,
                };
                let mut hb = History {
                    tangential: -ha.tangential,
                    ..ha
                };
                let mut h_own = ha;
                let (f, ta, tb) = pair_force(&ca, lb, &p, &k, &mut ha);
                assert_eq!(contact_force(&ca, &p, &k, &mut h_own), (f, ta));
                assert_eq!(h_own, ha);
                let (fb, tb_own) = contact_force(&cb, &p, &k, &mut hb);
                assert_eq!((-f, tb), (fb, tb_own), "{p:?}");
                assert_eq!(-ha.tangential, hb.tangential);
                assert_eq!((ha.rolling, ha.twist), (hb.rolling, hb.twist));
                checked += 1;
            }
        }
        assert!(checked > 1500, "{checked} contacts checked");
    }

    #[test]
    fn a_hertz_contact_at_zero_overlap_keeps_finite_history() {
        // δ = 0 counts as touching; under hertz a = 0 there, so kt = kr =
        // 0: the slip back-solve must not divide by them.
        let p = SimParams {
            normal_model: 1,
            rolling_friction: 0.2,
            twisting_friction: 0.3,
            ..history_params()
        };
        let k = PairTable::of(&p).sphere(0, 0);
        let pa = Vec4::new(0.0, 0.0, 0.0, 0.1);
        let pb = Vec4::new(0.2, 0.0, 0.0, 0.1);
        let v = Vec4::new(0.0, 0.3, 0.0, 1.0);
        let w = Vec4::new(0.0, 0.0, 2.0, 0.0);
        let c = sphere_contact(pa, v, w, pb, Vec4::W, Vec4::ZERO, &p).unwrap();
        assert_eq!(c.overlap, 0.0);
        let mut h = History {
            tangential: Vec3::new(0.0, 1e-4, 0.0),
            rolling: Vec3::new(0.0, 1e-5, 0.0),
            twist: 0.01,
        };
        let (f, t) = contact_force(&c, &p, &k, &mut h);
        assert!(f.is_finite() && t.is_finite(), "{f} {t}");
        assert!(
            h.tangential.is_finite() && h.rolling.is_finite() && h.twist.is_finite(),
            "{h:?}"
        );
    }

    #[test]
    fn history_is_needed_for_each_sub_model_that_keeps_it() {
        let base = SimParams {
            response: 1,
            ..Default::default()
        };
        let cases = [
            (base, false),
            (history_params(), true),
            (
                SimParams {
                    rolling_friction: 0.1,
                    ..base
                },
                true,
            ),
            (
                SimParams {
                    twisting_friction: 0.1,
                    ..base
                },
                true,
            ),
        ];
        for (p, expected) in cases {
            assert_eq!(p.needs_history(), expected, "{p:?}");
            assert_eq!(PairTable::of(&p).history, u32::from(expected), "{p:?}");
        }
    }
}
