//! `cpu-grid`'s pair law four contacts at a time: [`sphere_pair_at`] and
//! [`pair_force`] written over four lanes (`Vec4`: one SSE register a
//! quantity on x86-64), rolling resistance included, for the runs whose
//! law has no branch that lanes cannot take together — no cohesion, no
//! twisting resistance ([`fits`]); the others go through the scalar law
//! one contact at a time. Every lane does the scalar law's operations in
//! the scalar law's order (a branch becomes both sides and a select), so
//! each lane's result is the scalar law's, bit for bit (`tests`: random
//! contacts of every normal, damping, tangential and rolling model); the
//! gain is that the divisions and square roots of four contacts cost what
//! one costs.
//!
//! [`sphere_pair_at`]: crate::sim::contact::sphere_pair_at
//! [`pair_force`]: crate::sim::contact::pair_force

use glam::{BVec4A, Vec3, Vec4};

use crate::sim::contact::{DampingForm, DampingMode, PairCoeffs, Spent, TangentialModel};
use crate::sim::{NormalModel, PairTable, SimParams};

/// Contacts a batch holds.
pub(super) const LANES: usize = 4;

/// Whether the run's law goes four contacts at a time: no cohesion and no
/// pair with twisting resistance.
pub(super) fn fits(p: &SimParams, table: &PairTable) -> bool {
    p.cohesion_model == 0 && !any_pair(table, |k| k.twisting_friction > 0.0)
}

/// Whether some sphere–sphere pair of the table has `what`.
fn any_pair(table: &PairTable, what: impl Fn(&PairCoeffs) -> bool) -> bool {
    (0..table.types).any(|i| (0..table.types).any(|j| what(table.get(i, j))))
}

/// A 3-vector of four lanes.
#[derive(Clone, Copy, Debug)]
struct V3 {
    x: Vec4,
    y: Vec4,
    z: Vec4,
}

impl V3 {
    #[inline(always)]
    fn splat(v: Vec3) -> V3 {
        V3 {
            x: Vec4::splat(v.x),
            y: Vec4::splat(v.y),
            z: Vec4::splat(v.z),
        }
    }

    /// glam's `Vec3::dot`: (x·x′ + y·y′) + z·z′.
    #[inline(always)]
    fn dot(self, o: V3) -> Vec4 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }

    /// glam's `Vec3::cross`, term for term.
    #[inline(always)]
    fn cross(self, r: V3) -> V3 {
        V3 {
            x: self.y * r.z - r.y * self.z,
            y: self.z * r.x - r.z * self.x,
            z: self.x * r.y - r.x * self.y,
        }
    }

    #[inline(always)]
    fn scale(self, s: Vec4) -> V3 {
        V3 {
            x: self.x * s,
            y: self.y * s,
            z: self.z * s,
        }
    }

    #[inline(always)]
    fn add(self, o: V3) -> V3 {
        V3 {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }

    #[inline(always)]
    fn sub(self, o: V3) -> V3 {
        V3 {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }

    #[inline(always)]
    fn select(mask: BVec4A, a: V3, b: V3) -> V3 {
        V3 {
            x: Vec4::select(mask, a.x, b.x),
            y: Vec4::select(mask, a.y, b.y),
            z: Vec4::select(mask, a.z, b.z),
        }
    }
}

/// The square root of each lane (correctly rounded, as `f32::sqrt`).
#[inline(always)]
fn sqrt(v: Vec4) -> Vec4 {
    #[cfg(all(target_arch = "x86_64", target_feature = "sse"))]
    {
        // SAFETY: `_mm_sqrt_ps` needs SSE, which this code is compiled
        // with (the cfg above); it reads nothing but its argument.
        Vec4::from(unsafe { core::arch::x86_64::_mm_sqrt_ps(v.into()) })
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "sse")))]
    {
        Vec4::new(v.x.sqrt(), v.y.sqrt(), v.z.sqrt(), v.w.sqrt())
    }
}

/// `tangential::rotate_into_plane`, four lanes.
#[inline(always)]
fn rotate_into_plane(h: V3, n: V3) -> V3 {
    let hn = h.dot(n);
    let old2 = h.dot(h);
    let projected = h.sub(n.scale(hn));
    let new2 = projected.dot(projected);
    let rotated = V3::select(
        new2.cmpgt(Vec4::ZERO),
        projected.scale(sqrt(old2 / new2)),
        V3::splat(Vec3::ZERO),
    );
    V3::select(hn.cmpeq(Vec4::ZERO), h, rotated)
}

/// `tangential::cap_force`, four lanes: `f` scaled down to `cap` where
/// longer, and where it was.
#[inline(always)]
fn cap_force(f: V3, cap: Vec4) -> (V3, BVec4A) {
    let f2 = f.dot(f);
    let over = f2.cmpgt(cap * cap);
    (V3::select(over, f.scale(cap / sqrt(f2)), f), over)
}

/// `tangential::back_solve`, four lanes.
#[inline(always)]
fn back_solve(force: V3, v: V3, gamma: Vec4, k: Vec4) -> V3 {
    V3::select(
        k.cmpgt(Vec4::ZERO),
        force.add(v.scale(gamma)).scale(Vec4::splat(-1.0) / k),
        V3::splat(Vec3::ZERO),
    )
}

/// Up to four contacts, as rows (`rows[r][lane]`) that [`transpose`]
/// turns into lanes: a's position, velocity and spin, b's, the offset
/// b → a (minimum image) with its squared length in `w` (as
/// [`contact_offset`](crate::sim::contact::contact_offset) gave them),
/// the pair's tangential and rolling displacements from a's side, and
/// the first three rows of its [`PairCoeffs`].
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Batch {
    rows: [[Vec4; LANES]; 13],
}

/// Rows of a [`Batch`].
const PA: usize = 0;
const VA: usize = 1;
const WA: usize = 2;
const PB: usize = 3;
const VB: usize = 4;
const WB: usize = 5;
const D: usize = 6;
const SPRING: usize = 7;
const K0: usize = 8;
const K1: usize = 9;
const ROLL: usize = 10;
const K2: usize = 11;
const WREL: usize = 12;

impl Batch {
    /// Lane `i`'s contact.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn set(
        &mut self,
        i: usize,
        (d, d2): (Vec3, f32),
        a: [Vec4; 3],
        b: [Vec4; 3],
        k: &PairCoeffs,
        (spring, rolling, held): (Vec3, Vec3, f32),
    ) {
        let r = &mut self.rows;
        (r[PA][i], r[VA][i], r[WA][i]) = (a[0], a[1], a[2]);
        (r[PB][i], r[VB][i], r[WB][i]) = (b[0], b[1], b[2]);
        r[D][i] = d.extend(d2);
        r[SPRING][i] = spring.extend(0.0);
        r[ROLL][i] = rolling.extend(held);
        r[WREL][i] = a[2] - b[2];
        let k: &[Vec4; 4] = bytemuck::cast_ref(k);
        (r[K0][i], r[K1][i], r[K2][i]) = (k[0], k[1], k[2]);
    }

    /// Lanes `len..` as copies of lane 0, so that every lane computes
    /// something finite.
    #[inline(always)]
    pub(super) fn pad(&mut self, len: usize) {
        for row in &mut self.rows {
            for i in len..LANES {
                row[i] = row[0];
            }
        }
    }

    /// Row `r` as lanes: its x, y, z and w.
    #[inline(always)]
    fn lanes(&self, r: usize) -> [Vec4; 4] {
        transpose(self.rows[r])
    }
}

/// A 4 × 4 transpose: four rows into four columns.
#[inline(always)]
fn transpose(r: [Vec4; 4]) -> [Vec4; 4] {
    #[cfg(all(target_arch = "x86_64", target_feature = "sse"))]
    {
        use core::arch::x86_64::{_mm_movehl_ps, _mm_movelh_ps, _mm_unpackhi_ps, _mm_unpacklo_ps};
        let [a, b, c, d] = r.map(core::arch::x86_64::__m128::from);
        // SAFETY: these need SSE, which this code is compiled with (the
        // cfg above); they only shuffle their arguments' lanes.
        unsafe {
            let (t0, t1) = (_mm_unpacklo_ps(a, b), _mm_unpacklo_ps(c, d));
            let (t2, t3) = (_mm_unpackhi_ps(a, b), _mm_unpackhi_ps(c, d));
            [
                _mm_movelh_ps(t0, t1),
                _mm_movehl_ps(t1, t0),
                _mm_movelh_ps(t2, t3),
                _mm_movehl_ps(t3, t2),
            ]
            .map(Vec4::from)
        }
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "sse")))]
    {
        let [a, b, c, d] = r;
        [
            Vec4::new(a.x, b.x, c.x, d.x),
            Vec4::new(a.y, b.y, c.y, d.y),
            Vec4::new(a.z, b.z, c.z, d.z),
            Vec4::new(a.w, b.w, c.w, d.w),
        ]
    }
}

/// What the law gives each lane, as rows: the force on a, the torques on
/// a and b, and the tangential and rolling displacements after the step
/// (`w` 0).
pub(super) struct BatchOut {
    pub(super) force: [Vec4; LANES],
    pub(super) torque_a: [Vec4; LANES],
    pub(super) torque_b: [Vec4; LANES],
    pub(super) spring: [Vec4; LANES],
    pub(super) rolling: [Vec4; LANES],
    /// Each lane's energy books ([`Law::apply_with`] with `METER`; zero
    /// otherwise), the scalar law's `Spent` bit for bit.
    pub(super) spent: [Spent; LANES],
}

/// The run's law with its models read once.
#[derive(Clone, Copy, Debug)]
pub(super) struct Law {
    normal: NormalModel,
    form: DampingForm,
    mode: DampingMode,
    tangential: TangentialModel,
    /// Whether some pair resists rolling.
    rolling: bool,
    dt: Vec4,
}

impl Law {
    pub(super) fn of(p: &SimParams, table: &PairTable) -> Law {
        Law {
            normal: p.normal_model(),
            form: p.damping_form(),
            mode: p.damping_mode(),
            tangential: p.tangential_model(),
            rolling: any_pair(table, |k| k.rolling_friction > 0.0),
            dt: Vec4::splat(p.dt),
        }
    }

    /// `damping_coefficient`, four lanes.
    #[inline(always)]
    fn damping(&self, value: Vec4, k: Vec4, m_eff: Vec4) -> Vec4 {
        match self.form {
            DampingForm::Absolute => value,
            DampingForm::PerMass => value * m_eff,
            DampingForm::Ratio => Vec4::splat(2.0) * value * sqrt(k * m_eff),
        }
    }

    /// The contacts of a batch (all four lanes computed: [`Batch::pad`] a
    /// short one), as `sphere_pair_at` then `pair_force` give them one at
    /// a time without cohesion or twisting; and with `METER` each lane's
    /// energy books ([`Spent`], the scalar law's formulas in its order; the
    /// tangential spring's energy after the last step read from the ROLL
    /// row's w).
    #[inline(always)]
    pub(super) fn apply_with<const METER: bool>(&self, batch: &Batch) -> BatchOut {
        let v3 = |[x, y, z, _]: [Vec4; 4]| V3 { x, y, z };
        let [_, _, _, ra] = batch.lanes(PA);
        let [_, _, _, rb] = batch.lanes(PB);
        let [vax, vay, vaz, ma] = batch.lanes(VA);
        let [vbx, vby, vbz, mb] = batch.lanes(VB);
        let [dx, dy, dz, d2] = batch.lanes(D);
        let [kn_hooke, kt_hooke, e_star, g_star] = batch.lanes(K0);
        let [damping, damping_t, friction, mu_roll] = batch.lanes(K1);
        let d = V3 {
            x: dx,
            y: dy,
            z: dz,
        };
        // sphere_pair_at
        let reach = ra + rb;
        let dist = sqrt(d2);
        let n = V3::select(
            dist.cmpgt(Vec4::ZERO),
            V3 {
                x: d.x / dist,
                y: d.y / dist,
                z: d.z / dist,
            },
            V3::splat(Vec3::Y),
        );
        let gap = reach - dist;
        let overlap = Vec4::select(d2.cmple(reach * reach), gap.max(Vec4::ZERO), gap);
        let half = Vec4::splat(0.5) * overlap;
        let (la, lb) = (ra - half, rb - half);
        let r_eff = ra * rb / reach;
        let m_eff = ma * mb / (ma + mb);
        let v_rel = V3 {
            x: vax,
            y: vay,
            z: vaz,
        }
        .sub(V3 {
            x: vbx,
            y: vby,
            z: vbz,
        });
        let w_rel = v3(batch.lanes(WA))
            .scale(la)
            .add(v3(batch.lanes(WB)).scale(lb));
        // normal_force (no cohesion: the load is |Fn|)
        let radius = sqrt(r_eff * overlap);
        let (elastic, kn_secant, kd) = match self.normal {
            NormalModel::Hooke => (kn_hooke * overlap, kn_hooke, kn_hooke),
            NormalModel::Hertz => {
                let kn = Vec4::splat(4.0 / 3.0) * e_star * radius;
                (kn * overlap, kn, Vec4::splat(5.0 / 3.0) * e_star * radius)
            }
        };
        let gamma = self.damping(damping, kd, m_eff);
        let vn = v_rel.dot(n);
        let damped = elastic - gamma * vn;
        let normal = match self.mode {
            DampingMode::Closing => Vec4::select(vn.cmplt(Vec4::ZERO), damped, elastic),
            DampingMode::Always => damped,
            DampingMode::NoTension => damped.max(Vec4::ZERO),
        };
        let load = normal.abs();
        // contact_parts
        let vn = v_rel.dot(n);
        let vt = v_rel.sub(n.scale(vn)).sub(w_rel.cross(n));
        let (kt, kd_t) = match self.normal {
            NormalModel::Hooke => (kt_hooke, kt_hooke),
            NormalModel::Hertz => {
                let kt = Vec4::splat(8.0) * g_star * radius;
                (kt, Vec4::splat(5.0 / 6.0) * kt)
            }
        };
        let gamma_t = self.damping(damping_t, kd_t, m_eff);
        let cap = friction * load;
        // The energy books' pieces (energy.rs; unused without METER).
        let dt = self.dt;
        let kick = Vec4::splat(1.75) * self.dt / m_eff;
        let zero = Vec4::ZERO;
        let (ft, spring, [tangential, friction, held_after, stiffening]) = match self.tangential {
            TangentialModel::Viscous => {
                let (force, slipped) = cap_force(vt.scale(-gamma_t), cap);
                let work = -force.dot(vt.add(force.scale(kick))) * dt;
                let books = [
                    Vec4::select(slipped, zero, work),
                    Vec4::select(slipped, work, zero),
                    zero,
                    zero,
                ];
                (force, V3::splat(Vec3::ZERO), books)
            }
            TangentialModel::History => {
                // tangential_history
                let old = v3(batch.lanes(SPRING));
                let h = rotate_into_plane(old, n);
                let spring = h.add(vt.scale(self.dt));
                let trial = spring.scale(-kt).sub(vt.scale(gamma_t));
                let (force, slipped) = cap_force(trial, cap);
                let solved = back_solve(force, vt, gamma_t, kt);
                let new = V3::select(slipped, solved, spring);
                let books = if METER {
                    let [_, _, _, held] = batch.lanes(ROLL);
                    let half_kt = Vec4::splat(0.5) * kt;
                    let before = half_kt * old.dot(old);
                    let after = half_kt * new.dot(new);
                    let mid = vt.add(force.scale(kick));
                    let slip = -force.dot(mid) * dt + held - after;
                    let stick = gamma_t * vt.dot(mid) * dt;
                    [
                        Vec4::select(slipped, zero, stick),
                        Vec4::select(slipped, slip, zero),
                        after,
                        Vec4::select(slipped, zero, before - held),
                    ]
                } else {
                    [zero; 4]
                };
                (force, new, books)
            }
        };
        let spent_normal = if METER {
            let dashpot = normal - elastic;
            -dashpot * (vn + normal * (Vec4::splat(0.5) * self.dt / m_eff)) * dt
        } else {
            zero
        };
        let mut spent_rolling = zero;
        let force = n.scale(normal).add(ft);
        let n_ft = n.cross(ft);
        let mut ta = n_ft.scale(-la);
        let mut tb = n_ft.scale(-lb);
        let mut rolling = v3(batch.lanes(ROLL));
        if self.rolling {
            // rolling_resistance, where the pair has it
            let [kr_given, gamma_r, _, _] = batch.lanes(K2);
            let resists = mu_roll.cmpgt(Vec4::ZERO);
            let v_roll = v3(batch.lanes(WREL)).cross(n).scale(r_eff);
            let kr = Vec4::select(
                kr_given.cmpgt(Vec4::ZERO),
                kr_given,
                Vec4::splat(2.25) * mu_roll * mu_roll * kn_secant,
            );
            let h = rotate_into_plane(rolling, n);
            let spring = h.add(v_roll.scale(self.dt));
            let trial = spring.scale(-kr).sub(v_roll.scale(gamma_r));
            let (force, slipped) = cap_force(trial, mu_roll * load);
            let solved = back_solve(force, v_roll, gamma_r, kr);
            let t = n.cross(force).scale(r_eff);
            let new = V3::select(slipped, solved, spring);
            if METER {
                // rolling_resistance_spent
                let (before, after) = (rolling.dot(rolling), new.dot(new));
                let slip = -force.dot(v_roll) * dt + Vec4::splat(0.5) * kr * (before - after);
                let stick = gamma_r * v_roll.dot(v_roll) * dt;
                spent_rolling = Vec4::select(resists, Vec4::select(slipped, slip, stick), zero);
            }
            rolling = V3::select(resists, new, rolling);
            let neg = V3 {
                x: -t.x,
                y: -t.y,
                z: -t.z,
            };
            ta = V3::select(resists, ta.add(t), ta);
            tb = V3::select(resists, tb.add(neg), tb);
        }
        let rows = |v: V3| transpose([v.x, v.y, v.z, Vec4::ZERO]);
        let mut spent = [Spent::default(); LANES];
        if METER {
            for (i, s) in spent.iter_mut().enumerate() {
                *s = Spent {
                    normal: spent_normal[i],
                    tangential: tangential[i],
                    friction: friction[i],
                    rolling: spent_rolling[i],
                    twisting: 0.0,
                    held: held_after[i],
                    stiffening: stiffening[i],
                };
            }
        }
        BatchOut {
            force: rows(force),
            torque_a: rows(ta),
            torque_b: rows(tb),
            spring: rows(spring),
            rolling: rows(rolling),
            spent,
        }
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec4Swizzles;
    use rand::{Rng, SeedableRng};

    use super::*;
    use crate::sim::contact::{History, contact_offset, pair_force_spent, sphere_pair_at};

    /// Random contacts under every normal, damping and tangential model:
    /// each lane's force, torques and spring are the scalar law's, bit for
    /// bit — sticking and slipping, closing and opening, springs in and
    /// out of the contact plane, coincident centres, zero stiffness.
    #[test]
    fn four_lanes_give_the_scalar_law_bit_for_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
        let mut checked = 0;
        for normal in [0, 1] {
            for form in [0, 1, 2] {
                for mode in [0, 1, 2] {
                    for (tangential, rolling) in [(0, 0.0), (1, 0.0), (1, 0.3)] {
                        let p = SimParams {
                            response: 1,
                            normal_model: normal,
                            damping_form: form,
                            damping_mode: mode,
                            tangential_model: tangential,
                            youngs: 1e6,
                            friction: 0.4,
                            dt: 1e-4,
                            rolling_friction: rolling,
                            ..Default::default()
                        };
                        let table = PairTable::of(&p);
                        assert!(fits(&p, &table));
                        let law = Law::of(&p, &table);
                        assert_eq!(law.rolling, rolling > 0.0);
                        for round in 0..200 {
                            let lanes: [Lane; LANES] =
                                std::array::from_fn(|_| random_lane(&mut rng, &p, &table, round));
                            let mut batch = Batch::default();
                            let len = 1 + round % LANES;
                            for (i, l) in lanes[..len].iter().enumerate() {
                                batch.set(
                                    i,
                                    (l.d, l.d2),
                                    l.a,
                                    l.b,
                                    &l.k,
                                    (l.spring, l.rolling, l.held),
                                );
                            }
                            batch.pad(len);
                            // With the books: the same forces, and the
                            // scalar law's books bit for bit.
                            let out = law.apply_with::<true>(&batch);
                            for (i, l) in lanes[..len].iter().enumerate() {
                                let (c, lb) = sphere_pair_at(
                                    l.d, l.d2, l.a[0], l.a[1], l.a[2], l.b[0], l.b[1], l.b[2],
                                );
                                let mut h = History {
                                    tangential: l.spring,
                                    rolling: l.rolling,
                                    twist: 0.0,
                                };
                                let (f, ta, tb, spent) =
                                    pair_force_spent(&c, lb, &p, &l.k, &mut h, l.held);
                                let spring = if tangential == 1 {
                                    h.tangential
                                } else {
                                    Vec3::ZERO
                                };
                                let bits = |v: [Vec3; 5]| v.map(|v| v.to_array().map(f32::to_bits));
                                let got = [
                                    out.force,
                                    out.torque_a,
                                    out.torque_b,
                                    out.spring,
                                    out.rolling,
                                ]
                                .map(|r| r[i].truncate());
                                assert_eq!(
                                    bits(got),
                                    bits([f, ta, tb, spring, h.rolling]),
                                    "normal {normal}, form {form}, mode {mode}, tangential \
                                     {tangential}: {got:?} against {:?} for {l:?}",
                                    [f, ta, tb, spring, h.rolling]
                                );
                                assert!(out.spring[i].w == 0.0 && out.rolling[i].w == 0.0);
                                let books = |s: &Spent| {
                                    [
                                        s.normal,
                                        s.tangential,
                                        s.friction,
                                        s.rolling,
                                        s.twisting,
                                        s.held,
                                        s.stiffening,
                                    ]
                                    .map(f32::to_bits)
                                };
                                assert_eq!(
                                    books(&out.spent[i]),
                                    books(&spent),
                                    "books: normal {normal}, form {form}, mode {mode}, \
                                     tangential {tangential}: {:?} against {spent:?}",
                                    out.spent[i]
                                );
                                checked += 1;
                            }
                        }
                    }
                }
            }
        }
        // Batches of 1 to 4 contacts, every length equally often.
        assert_eq!(checked, 2 * 3 * 3 * 3 * 50 * (1 + 2 + 3 + 4));
    }

    /// One random contact ([`random_lane`]).
    #[derive(Clone, Copy, Debug)]
    struct Lane {
        d: Vec3,
        d2: f32,
        a: [Vec4; 3],
        b: [Vec4; 3],
        k: PairCoeffs,
        spring: Vec3,
        rolling: Vec3,
        /// What the tangential spring held after the last step.
        held: f32,
    }

    /// A contact of two random spheres: overlapping by up to a tenth of
    /// the smaller radius (every 50th at one centre), random velocities
    /// and spins, a random spring (every 7th none, every 5th in the
    /// contact plane, large ones to slip) and rolling displacement, the
    /// pair's coefficients varied (every 11th with no stiffness; rolling
    /// resistance off on every third pair where the run has it).
    fn random_lane(rng: &mut impl Rng, p: &SimParams, table: &PairTable, round: usize) -> Lane {
        let (ra, rb) = (
            rng.random_range(0.01..0.1f32),
            rng.random_range(0.01..0.1f32),
        );
        let dir = Vec3::from_array(std::array::from_fn(|_| rng.random_range(-1.0..1.0f32)))
            .normalize_or(Vec3::X);
        let dist = if round.is_multiple_of(50) {
            0.0
        } else {
            (ra + rb) - rng.random_range(0.0..0.1) * ra.min(rb)
        };
        let pb = Vec3::from_array(std::array::from_fn(|_| rng.random_range(-1.0..1.0f32)));
        let pa = pb + dir * dist;
        let rand3 = |rng: &mut dyn rand::RngCore, s: f32| {
            Vec3::from_array(std::array::from_fn(|_| rng.random_range(-s..s)))
        };
        let mass = |r: f32| p.mass_of(r);
        let a = [
            pa.extend(ra),
            rand3(rng, 1.0).extend(mass(ra)),
            rand3(rng, 20.0).extend(0.0),
        ];
        let b = [
            pb.extend(rb),
            rand3(rng, 1.0).extend(mass(rb)),
            rand3(rng, 20.0).extend(0.0),
        ];
        let (d, d2) = contact_offset(a[0], b[0], p).unwrap_or_else(|| {
            let d = a[0].xyz() - b[0].xyz();
            (d, d.dot(d))
        });
        let mut k = table.sphere(0, 0);
        k.stiffness *= rng.random_range(0.5..2.0);
        k.tangential_stiffness *= rng.random_range(0.5..2.0);
        k.damping = rng.random_range(0.0..2.0);
        k.tangential_damping = rng.random_range(0.0..2.0);
        k.friction = rng.random_range(0.1..1.0);
        if round.is_multiple_of(11) {
            (k.stiffness, k.tangential_stiffness, k.e_star, k.g_star) = (0.0, 0.0, 0.0, 0.0);
        }
        // Rolling resistance on most pairs of a run that has it, its
        // stiffness given or EPSD's.
        if k.rolling_friction > 0.0 {
            k.rolling_friction = [0.0, 0.05, 0.3][round % 3];
            k.rolling_stiffness = [0.0, 50.0][round % 2];
            k.rolling_damping = rng.random_range(0.0..0.01);
        }
        let rolling = rand3(rng, if round.is_multiple_of(4) { 1e-2 } else { 1e-5 });
        let spring = match round % 7 {
            0 => Vec3::ZERO,
            _ => {
                let s = rand3(rng, if round.is_multiple_of(3) { 1e-2 } else { 1e-5 });
                if round.is_multiple_of(5) {
                    let n = d.normalize_or(Vec3::Y);
                    s - n * s.dot(n)
                } else {
                    s
                }
            }
        };
        Lane {
            d,
            d2,
            a,
            b,
            k,
            spring,
            rolling,
            held: rng.random_range(0.0..1e-3),
        }
    }
}
