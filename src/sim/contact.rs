//! The `dem` contact law: one stateless function per sub-model (normal,
//! tangential, rolling), composed per contact, and the per-sphere contact
//! tables that carry history from step to step.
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
//! ## Contact tables
//!
//! With history (a tangential spring, or rolling resistance), each sphere
//! owns a table of `contact_slots` slots: the partner's id (a sphere's
//! original index, or one of the wall ids below) and two `vec4`s, tangential
//! and rolling displacement. Tables are double-buffered: a step reads the
//! previous step's table ([`TableRead`]), finds each current contact's
//! history by partner id (zero for a new contact) and writes the updated
//! entries, packed, into the other table ([`TableWrite`]); a contact that
//! has opened is simply not written, so its history is dropped. A sphere
//! with more contacts than slots is counted, never silently cut: the
//! engines stop with an error naming it.
//!
//! A table's contacts are its first `used` slots; the slots after them are
//! ignored inside [`ContactTables`] (a step writes only its contacts, so a
//! sphere without any costs a 4-byte count, not its whole table), and are
//! `EMPTY`, with zero history, in what leaves it ([`ContactHistory`]), so
//! every engine hands over the same tables.

use glam::{Vec3, Vec4, Vec4Swizzles};

use super::{DampingForm, DampingMode, NormalModel, ParticleState, SimParams, TangentialModel};

/// A free slot of a contact table.
pub const EMPTY: u32 = u32::MAX;
/// Partner id of the ground plane.
pub const GROUND: u32 = u32::MAX - 1;
/// Partner ids of the walls at x = +L, x = −L, z = +L, z = −L.
pub const WALLS: [u32; 4] = [u32::MAX - 2, u32::MAX - 3, u32::MAX - 4, u32::MAX - 5];

/// The largest sphere id a table can name (the wall ids sit above it).
pub const MAX_SPHERE_ID: u32 = u32::MAX - 16;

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

/// A sphere's table from the previous step: its contacts' partner `ids`
/// and `hist` (two `vec4`s each), only the slots in use. Empty slices when
/// the run keeps no history.
#[derive(Clone, Copy, Debug)]
pub struct TableRead<'a> {
    pub ids: &'a [u32],
    pub hist: &'a [Vec4],
}

impl TableRead<'_> {
    /// The history of the contact with `partner`, zero when it is new.
    #[inline]
    pub fn find(&self, partner: u32) -> History {
        for (k, &id) in self.ids.iter().enumerate() {
            if id == partner {
                return History {
                    tangential: self.hist[2 * k].xyz(),
                    rolling: self.hist[2 * k + 1].xyz(),
                    twist: self.hist[2 * k].w,
                };
            }
        }
        History::default()
    }
}

/// A sphere's table for this step, filled in contact order.
#[derive(Debug)]
pub struct TableWrite<'a> {
    pub ids: &'a mut [u32],
    pub hist: &'a mut [Vec4],
    /// Contacts pushed so far (may exceed the slots: overflow).
    pub count: u32,
    /// Where [`finish`](Self::finish) stores the slots in use (none for a
    /// writer that keeps nothing).
    pub used: Option<&'a mut u32>,
}

impl TableWrite<'_> {
    /// Stores `h` for `partner` in the next slot, if there is one.
    #[inline]
    pub fn push(&mut self, partner: u32, h: &History) {
        let k = self.count as usize;
        if k < self.ids.len() {
            self.ids[k] = partner;
            self.hist[2 * k] = h.tangential.extend(h.twist);
            self.hist[2 * k + 1] = h.rolling.extend(0.0);
        }
        self.count += 1;
    }

    /// Records how many slots hold contacts (the rest are ignored: nothing
    /// is written to them); returns the contact count.
    #[inline]
    pub fn finish(self) -> u32 {
        if let Some(used) = self.used {
            *used = self.count.min(self.ids.len() as u32);
        }
        self.count
    }
}

/// Sums the contacts of one sphere (its force, torque and whether it
/// touches another sphere), reading its history from `old` and writing it
/// to `new`. Every engine walks its candidates through this.
#[derive(Debug)]
pub struct SphereContacts<'a> {
    pub position: Vec4,
    pub velocity: Vec4,
    pub omega: Vec4,
    pub old: TableRead<'a>,
    pub new: TableWrite<'a>,
    pub force: Vec3,
    pub torque: Vec3,
    /// Whether it overlaps another sphere (detection's flag).
    pub hit: bool,
}

impl<'a> SphereContacts<'a> {
    pub fn new(
        position: Vec4,
        velocity: Vec4,
        omega: Vec4,
        old: TableRead<'a>,
        new: TableWrite<'a>,
    ) -> Self {
        SphereContacts {
            position,
            velocity,
            omega,
            old,
            new,
            force: Vec3::ZERO,
            torque: Vec3::ZERO,
            hit: false,
        }
    }

    #[inline]
    fn add(&mut self, partner: u32, c: &Contact, p: &SimParams) {
        let mut h = self.old.find(partner);
        let (f, t) = contact_force(c, p, &mut h);
        self.force += f;
        self.torque += t;
        self.new.push(partner, &h);
    }

    /// Adds sphere `id` (not this sphere) if it overlaps.
    #[inline]
    pub fn add_sphere(&mut self, id: u32, pb: Vec4, vb: Vec4, wb: Vec4, p: &SimParams) {
        if let Some(c) = sphere_contact(self.position, self.velocity, self.omega, pb, vb, wb, p) {
            self.hit = true;
            self.add(id, &c, p);
        }
    }

    /// Adds the ground and, when set, the walls at |x| = |z| = L (not along
    /// a periodic axis).
    #[inline]
    pub fn add_boundaries(&mut self, p: &SimParams) {
        let (pos, v, w) = (self.position, self.velocity, self.omega);
        for_each_boundary(pos, p, |id, n, overlap| {
            let c = wall_contact(pos, v, w, n, overlap);
            self.add(id, &c, p);
        });
    }

    /// Force, torque, sphere–sphere flag, and the number of contacts
    /// (overflow when above the table's slots).
    pub fn finish(self) -> (Vec3, Vec3, bool, u32) {
        let count = self.new.finish();
        (self.force, self.torque, self.hit, count)
    }
}

/// Calls `f(id, normal, overlap)` for each boundary a sphere at `pos`
/// overlaps: the ground and, when set, the walls at |x| = |z| = L (not
/// along a periodic axis); normals point into the sphere.
#[inline]
pub fn for_each_boundary(pos: Vec4, p: &SimParams, mut f: impl FnMut(u32, Vec3, f32)) {
    let r = pos.w;
    let ground = r - (pos.y - p.ground_height);
    if ground > 0.0 {
        f(GROUND, Vec3::Y, ground);
    }
    let l = p.wall_half_extent;
    if l > 0.0 {
        let walls = [
            (-Vec3::X, r - (l - pos.x)),
            (Vec3::X, r - (pos.x + l)),
            (-Vec3::Z, r - (l - pos.z)),
            (Vec3::Z, r - (pos.z + l)),
        ];
        for (k, (n, overlap)) in walls.into_iter().enumerate() {
            let axis = if k < 2 { 0 } else { 2 };
            if overlap > 0.0 && p.period_of(axis).is_none() {
                f(WALLS[k], n, overlap);
            }
        }
    }
}

/// Whether a sphere at `pos` overlaps the ground or a wall
/// ([`for_each_boundary`]).
#[inline]
pub fn touches_boundary(pos: Vec4, p: &SimParams) -> bool {
    let mut any = false;
    for_each_boundary(pos, p, |_, _, _| any = true);
    any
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

/// The contact history of N spheres in their original order, K slots a
/// sphere laid out as one buffer of [`ContactTables`]: what moves between
/// engines (insertion rebuilds an engine; checkpoints keep it). Empty
/// (K = 0) for runs without history.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ContactHistory {
    pub slots: usize,
    pub ids: Vec<u32>,
    pub hist: Vec<Vec4>,
}

impl ContactHistory {
    /// Spheres it holds tables for (0 without history).
    pub fn spheres(&self) -> usize {
        self.ids.len().checked_div(self.slots).unwrap_or(0)
    }

    /// Ends each table at its first `EMPTY` slot: every slot after it
    /// becomes `EMPTY` too, with zero history (the GPU engines' tables end
    /// there and leave stale slots after it).
    pub fn end_at_first_empty(&mut self) {
        self.free_past(|_, ids| ids.iter().position(|&id| id == EMPTY).unwrap_or(ids.len()));
    }

    /// Frees the slots of table i from `end(i, its ids)` on: `EMPTY`, with
    /// zero history. Zeros are written only where something else is, so
    /// pages never touched stay so.
    fn free_past(&mut self, end: impl Fn(usize, &[u32]) -> usize + Sync) {
        use rayon::prelude::*;
        let k = self.slots;
        if k == 0 {
            return;
        }
        self.ids
            .par_chunks_mut(k)
            .zip(self.hist.par_chunks_mut(2 * k))
            .enumerate()
            .with_min_len(1024)
            .for_each(|(i, (ids, hist))| {
                let from = end(i, ids);
                ids[from..].fill(EMPTY);
                for v in &mut hist[2 * from..] {
                    if *v != Vec4::ZERO {
                        *v = Vec4::ZERO;
                    }
                }
            });
    }

    /// Adds empty tables for `n` more spheres.
    pub fn extend_empty(&mut self, n: usize) {
        self.ids.extend(std::iter::repeat_n(EMPTY, n * self.slots));
        self.hist
            .extend(std::iter::repeat_n(Vec4::ZERO, 2 * n * self.slots));
    }

    /// Checks it fits `n` spheres under `params` (same slots, same count).
    pub fn check_for(&self, n: usize, params: &SimParams) -> Result<(), crate::Error> {
        let slots = if params.needs_history() {
            params.contact_slots as usize
        } else {
            0
        };
        if self.slots != slots
            || (slots > 0 && self.spheres() != n)
            || self.hist.len() != 2 * self.ids.len()
        {
            return Err(crate::Error::invalid(format!(
                "contact history for {} spheres of {} slots does not fit {n} spheres of {slots} \
                 slots (the run's --contact-slots or model changed)",
                self.spheres(),
                self.slots
            )));
        }
        Ok(())
    }

    /// The history with its spheres in another order: sphere k of the
    /// result is sphere `order[k]` (partner ids are left as they are).
    pub fn gathered(&self, order: &[u32]) -> Self {
        let k = self.slots;
        ContactHistory {
            slots: k,
            ids: order
                .iter()
                .flat_map(|&i| {
                    self.ids[i as usize * k..(i as usize + 1) * k]
                        .iter()
                        .copied()
                })
                .collect(),
            hist: order
                .iter()
                .flat_map(|&i| {
                    self.hist[2 * i as usize * k..2 * (i as usize + 1) * k]
                        .iter()
                        .copied()
                })
                .collect(),
        }
    }
}

/// Keeps, in place and in order, the spheres `r` of `state` for which
/// `keep(r)` holds, with their entries of `ids` (one per sphere) and their
/// tables in `history` (if it has slots): a compaction without copies of
/// what stays where it is.
pub fn retain_spheres(
    state: &mut ParticleState,
    ids: &mut Vec<u32>,
    history: &mut ContactHistory,
    mut keep: impl FnMut(usize) -> bool,
) {
    let k = history.slots;
    let mut w = 0;
    for r in 0..ids.len() {
        if keep(r) {
            if w != r {
                state.positions[w] = state.positions[r];
                state.velocities[w] = state.velocities[r];
                state.colours[w] = state.colours[r];
                state.omegas[w] = state.omegas[r];
                ids[w] = ids[r];
                history.ids.copy_within(r * k..(r + 1) * k, w * k);
                history
                    .hist
                    .copy_within(2 * r * k..2 * (r + 1) * k, 2 * w * k);
            }
            w += 1;
        }
    }
    for v in [
        &mut state.positions,
        &mut state.velocities,
        &mut state.colours,
        &mut state.omegas,
    ] {
        v.truncate(w);
    }
    ids.truncate(w);
    history.ids.truncate(w * k);
    history.hist.truncate(2 * w * k);
}

/// The contact tables of N spheres, double-buffered (see the module docs).
/// Slot k of sphere i is `ids[i·K + k]`, `hist[2(i·K + k)]` and `+1`; sphere
/// i's contacts are its first `used[i]` slots, and the slots after them are
/// ignored (they may hold stale entries: a step writes only its contacts and
/// a sort moves only those, so a sphere without contacts costs 4 bytes a
/// step, not its whole table). What leaves the tables ([`ContactHistory`])
/// has every slot past the contacts `EMPTY` with zero history. Empty (K =
/// 0) when the run keeps no history.
#[derive(Clone, Debug, Default)]
pub struct ContactTables {
    /// Slots per sphere, K.
    pub slots: usize,
    pub ids: [Vec<u32>; 2],
    pub hist: [Vec<Vec4>; 2],
    /// Slots in use per sphere.
    pub used: [Vec<u32>; 2],
    /// Which of the two holds the latest tables.
    pub current: usize,
}

impl ContactTables {
    /// Tables for `n` spheres starting from `history` (checked to fit).
    pub fn with_history(
        n: usize,
        params: &SimParams,
        history: Option<&ContactHistory>,
    ) -> Result<Self, crate::Error> {
        use rayon::prelude::*;
        let mut t = ContactTables::new(n, params);
        let Some(h) = history else {
            return Ok(t);
        };
        h.check_for(n, params)?;
        let k = t.slots;
        if k == 0 {
            return Ok(t);
        }
        // Only each table's contacts are copied (up to its first EMPTY):
        // the free slots' pages stay untouched.
        t.ids[0]
            .par_chunks_mut(k)
            .zip(t.hist[0].par_chunks_mut(2 * k))
            .zip(t.used[0].par_iter_mut())
            .zip(h.ids.par_chunks(k).zip(h.hist.par_chunks(2 * k)))
            .with_min_len(256)
            .for_each(|(((ids, hist), used), (from_ids, from_hist))| {
                let u = from_ids.iter().take_while(|&&id| id != EMPTY).count();
                ids[..u].copy_from_slice(&from_ids[..u]);
                hist[..2 * u].copy_from_slice(&from_hist[..2 * u]);
                *used = u as u32;
            });
        Ok(t)
    }

    /// Tables for `n` spheres that take `history` over (no copy; checked
    /// to fit). A table's contacts are its slots up to the first `EMPTY`.
    pub fn from_history(
        n: usize,
        params: &SimParams,
        history: ContactHistory,
    ) -> Result<Self, crate::Error> {
        if !params.needs_history() {
            return Ok(ContactTables::new(n, params));
        }
        history.check_for(n, params)?;
        let slots = history.slots;
        let used = history
            .ids
            .chunks(slots)
            .map(|t| t.iter().take_while(|&&id| id != EMPTY).count() as u32)
            .collect();
        Ok(ContactTables {
            slots,
            ids: [history.ids, vec![EMPTY; n * slots]],
            hist: [history.hist, bytemuck::zeroed_vec(2 * n * slots)],
            used: [used, vec![0; n]],
            current: 0,
        })
    }

    /// The latest tables moved out (no copy); the engine must not step
    /// with these tables again.
    pub fn take_latest(&mut self) -> ContactHistory {
        let c = self.current;
        let mut h = ContactHistory {
            slots: self.slots,
            ids: std::mem::take(&mut self.ids[c]),
            hist: std::mem::take(&mut self.hist[c]),
        };
        // Tables as they leave: past each one's contacts, free.
        let used = &self.used[c];
        h.free_past(|i, _| used[i] as usize);
        h
    }

    /// The latest tables, in the engine's own slot order.
    pub fn history(&self) -> ContactHistory {
        self.export(None)
    }

    /// The latest tables with sphere k of the result the table of slot
    /// `order[k]`: [`ContactTables::history`] then
    /// [`ContactHistory::gathered`] in one copy.
    pub fn history_gathered(&self, order: &[u32]) -> ContactHistory {
        self.export(Some(order))
    }

    /// The latest tables, as they leave (free slots `EMPTY` and zero), in
    /// `order` or their own. One copy; the free slots' pages are never
    /// written.
    fn export(&self, order: Option<&[u32]>) -> ContactHistory {
        use rayon::prelude::*;
        let (c, k) = (self.current, self.slots);
        if k == 0 {
            return ContactHistory::default();
        }
        let n = order.map_or(self.used[c].len(), <[u32]>::len);
        let mut out = ContactHistory {
            slots: k,
            ids: vec![EMPTY; n * k],
            hist: bytemuck::zeroed_vec(2 * n * k),
        };
        let set = TableSet {
            slots: k,
            ids: &self.ids[c],
            hist: &self.hist[c],
            used: &self.used[c],
        };
        out.ids
            .par_chunks_mut(k)
            .zip(out.hist.par_chunks_mut(2 * k))
            .enumerate()
            .with_min_len(256)
            .for_each(|(slot, (ids, hist))| {
                let from = set.get(order.map_or(slot, |o| o[slot] as usize));
                ids[..from.ids.len()].copy_from_slice(from.ids);
                hist[..from.hist.len()].copy_from_slice(from.hist);
            });
        out
    }

    /// Tables for `n` spheres under `params` (none without history).
    pub fn new(n: usize, params: &SimParams) -> Self {
        let slots = if params.needs_history() {
            params.contact_slots as usize
        } else {
            0
        };
        let spheres = if slots > 0 { n } else { 0 };
        // Zeroed by the allocator: pages are touched when first written.
        ContactTables {
            slots,
            ids: [vec![EMPTY; n * slots], vec![EMPTY; n * slots]],
            hist: [
                bytemuck::zeroed_vec(2 * n * slots),
                bytemuck::zeroed_vec(2 * n * slots),
            ],
            used: [vec![0; spheres], vec![0; spheres]],
            current: 0,
        }
    }

    /// The latest table of the sphere in slot `i`.
    pub fn read(&self, i: usize) -> TableRead<'_> {
        let c = self.current;
        TableSet {
            slots: self.slots,
            ids: &self.ids[c],
            hist: &self.hist[c],
            used: &self.used[c],
        }
        .get(i)
    }

    /// The latest tables and the buffers the next step writes, split.
    pub fn split(&mut self) -> (TableSet<'_>, TableSetMut<'_>) {
        let c = self.current;
        let [ids_0, ids_1] = &mut self.ids;
        let [hist_0, hist_1] = &mut self.hist;
        let [used_0, used_1] = &mut self.used;
        let ((old_ids, new_ids), (old_hist, new_hist), (old_used, new_used)) = if c == 0 {
            ((ids_0, ids_1), (hist_0, hist_1), (used_0, used_1))
        } else {
            ((ids_1, ids_0), (hist_1, hist_0), (used_1, used_0))
        };
        (
            TableSet {
                slots: self.slots,
                ids: old_ids,
                hist: old_hist,
                used: old_used,
            },
            TableSetMut {
                slots: self.slots,
                ids: new_ids,
                hist: new_hist,
                used: new_used,
            },
        )
    }

    /// Makes the tables written by the last step the latest.
    pub fn swap(&mut self) {
        self.current = 1 - self.current;
    }

    /// Reorders the latest tables: slot k gets the table of slot
    /// `order[k]` (the grid engines' sort).
    pub fn gather(&mut self, order: &[u32]) {
        use rayon::prelude::*;
        let k = self.slots;
        if k == 0 {
            return;
        }
        // Into the other buffer (the next step overwrites it anyway), in
        // parallel, without allocating; then that one is the latest. Only
        // the contacts move.
        let (old, new) = self.split();
        new.ids
            .par_chunks_mut(k)
            .zip(new.hist.par_chunks_mut(2 * k))
            .zip(new.used.par_iter_mut())
            .zip(order.par_iter())
            .with_min_len(256)
            .for_each(|(((ids, hist), used), &i)| {
                let from = old.get(i as usize);
                ids[..from.ids.len()].copy_from_slice(from.ids);
                hist[..from.hist.len()].copy_from_slice(from.hist);
                *used = from.ids.len() as u32;
            });
        self.swap();
    }

    /// Contacts held in the latest tables (each sphere–sphere contact is
    /// held twice, once per side).
    pub fn held(&self) -> usize {
        self.used[self.current].iter().map(|&u| u as usize).sum()
    }
}

/// Read-only view of one buffer of tables.
#[derive(Clone, Copy, Debug)]
pub struct TableSet<'a> {
    pub slots: usize,
    pub ids: &'a [u32],
    pub hist: &'a [Vec4],
    pub used: &'a [u32],
}

impl<'a> TableSet<'a> {
    /// The contacts of sphere `i` (none without history).
    #[inline]
    pub fn get(&self, i: usize) -> TableRead<'a> {
        let Some(&used) = self.used.get(i) else {
            return TableRead {
                ids: &[],
                hist: &[],
            };
        };
        let (k, u) = (self.slots, used as usize);
        TableRead {
            ids: &self.ids[i * k..i * k + u],
            hist: &self.hist[2 * i * k..2 * (i * k + u)],
        }
    }
}

/// The buffer of tables a step writes.
#[derive(Debug)]
pub struct TableSetMut<'a> {
    pub slots: usize,
    pub ids: &'a mut [u32],
    pub hist: &'a mut [Vec4],
    pub used: &'a mut [u32],
}

impl<'a> TableSetMut<'a> {
    /// One writer per sphere, in order (none without history).
    pub fn writers(self) -> impl Iterator<Item = TableWrite<'a>> {
        let k = self.slots.max(1);
        self.ids
            .chunks_mut(k)
            .zip(self.hist.chunks_mut(2 * k))
            .zip(self.used.iter_mut())
            .map(|((ids, hist), used)| TableWrite {
                ids,
                hist,
                count: 0,
                used: Some(used),
            })
    }

    /// The writer of the `k`th sphere's table.
    #[inline]
    pub fn writer(&mut self, k: usize) -> TableWrite<'_> {
        let s = self.slots;
        TableWrite {
            ids: &mut self.ids[k * s..(k + 1) * s],
            hist: &mut self.hist[2 * k * s..2 * (k + 1) * s],
            count: 0,
            used: Some(&mut self.used[k]),
        }
    }

    /// The tables of blocks of `block` spheres, for a parallel loop over
    /// blocks (each then takes its [`writers`](Self::writers)).
    pub fn par_blocks(
        self,
        block: usize,
    ) -> impl rayon::iter::IndexedParallelIterator<Item = TableSetMut<'a>> {
        use rayon::prelude::*;
        let (k, slots) = (self.slots.max(1), self.slots);
        self.ids
            .par_chunks_mut(k * block)
            .zip(self.hist.par_chunks_mut(2 * k * block))
            .zip(self.used.par_chunks_mut(block))
            .map(move |((ids, hist), used)| TableSetMut {
                slots,
                ids,
                hist,
                used,
            })
    }
}

/// A writer that keeps nothing (runs without history): it only counts.
pub fn no_table<'a>() -> TableWrite<'a> {
    TableWrite {
        ids: &mut [],
        hist: &mut [],
        count: 0,
        used: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn history_params() -> SimParams {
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

    #[test]
    fn tables_find_by_id_and_drop_what_is_not_pushed() {
        let mut ids = [EMPTY; 4];
        let mut hist = [Vec4::ZERO; 8];
        let mut used = 0;
        let mut w = TableWrite {
            ids: &mut ids,
            hist: &mut hist,
            count: 0,
            used: Some(&mut used),
        };
        let h = History {
            tangential: Vec3::X,
            rolling: Vec3::Z,
            twist: 0.25,
        };
        w.push(7, &h);
        w.push(GROUND, &History::default());
        assert_eq!(w.finish(), 2);
        assert_eq!(used, 2);
        let r = TableRead {
            ids: &ids[..2],
            hist: &hist[..4],
        };
        assert_eq!(r.find(7), h);
        assert_eq!(r.find(8), History::default());
        let mut ids2 = [EMPTY; 1];
        let mut hist2 = [Vec4::ZERO; 2];
        let mut used = 0;
        let mut w = TableWrite {
            ids: &mut ids2,
            hist: &mut hist2,
            count: 0,
            used: Some(&mut used),
        };
        w.push(1, &h);
        w.push(2, &h);
        assert_eq!(w.finish(), 2, "overflow is counted, not hidden");
        assert_eq!(used, 1, "only the slots there are are in use");
    }

    #[test]
    fn slots_past_a_tables_contacts_are_ignored_and_leave_as_empty() {
        let params = SimParams {
            contact_slots: 3,
            ..history_params()
        };
        let mut t = ContactTables::new(2, &params);
        let h = |x: f32| History {
            tangential: Vec3::splat(x),
            rolling: Vec3::ZERO,
            twist: 0.0,
        };
        // Step 1: sphere 0 touches 5, 6, 7; sphere 1 touches 9.
        let step = |t: &mut ContactTables, contacts: [&[u32]; 2]| {
            let (_, new) = t.split();
            for (mut w, c) in new.writers().zip(contacts) {
                for &id in c {
                    w.push(id, &h(id as f32));
                }
                w.finish();
            }
            t.swap();
        };
        step(&mut t, [&[5, 6, 7], &[9]]);
        // Steps 2 and 3: sphere 0 keeps only 6; its buffer of step 1 is
        // written again in step 3 and still holds 5, 6, 7 past slot 0.
        step(&mut t, [&[5, 6], &[]]);
        step(&mut t, [&[6], &[]]);
        assert_eq!(t.held(), 1);
        assert_eq!(t.read(0).find(6), h(6.0));
        assert_eq!(
            t.read(0).find(7),
            History::default(),
            "a stale slot was read"
        );
        let out = t.history();
        assert_eq!(out.ids, [6, EMPTY, EMPTY, EMPTY, EMPTY, EMPTY]);
        // The sort moves the contacts; the history says the same after it,
        // and tables made from it hold the same contacts.
        t.gather(&[1, 0]);
        assert_eq!(t.history().ids, [EMPTY, EMPTY, EMPTY, 6, EMPTY, EMPTY]);
        assert_eq!(t.read(1).find(6), h(6.0));
        // In original order again, in one copy: the same contacts.
        let g = t.history_gathered(&[1, 0]);
        assert_eq!(g.ids, [6, EMPTY, EMPTY, EMPTY, EMPTY, EMPTY]);
        assert_eq!(g.hist[0], h(6.0).tangential.extend(0.0));
        let back = ContactTables::from_history(2, &params, t.history()).unwrap();
        assert_eq!(back.held(), 1);
        assert_eq!(back.read(1).find(6), h(6.0));
        assert_eq!(t.take_latest(), back.history());
    }
}
