//! The energy of contacts: what a contact's dissipative parts take out in a
//! step ([`Spent`], computed by the law beside each force, summed over a
//! run into a [`Ledger`]), what a moving wall puts in ([`wall_work`]), and
//! the elastic energy a contact holds ([`stored`]).
//!
//! The power a contact takes from the bodies it joins is −(Fn·vn + Ft·vt +
//! Fr·vr + τtw·ωtw) (force on the receiver, velocities of the receiver
//! relative to the other body; the module docs of [`super`]). Its springs
//! store part of it; the rest is dissipated, by mechanism:
//!
//! - **normal damping**: the dashpot's part of the normal force d
//!   ([`super::Normal::dashpot`]) working on vn: −d·vn·dt;
//! - **tangential damping**: while the contact sticks, the dashpot's
//!   γt·|vt|²·dt;
//! - **friction**: when it slips, the work of the capped force on the slip
//!   plus what the spring gave up ([`super::tangential::slip_loss`]; the
//!   viscous model: −Ft·vt·dt while the cap holds it);
//! - **rolling**, **twisting**: the same for their springs;
//! - when a contact opens, what its tangential spring still held is
//!   counted as friction ([`Ledger::opened`]);
//! - hertz's tangential stiffness kt = 8G*a changes with the overlap, so
//!   its spring gains or loses energy with no work done while it sticks:
//!   the books keep that apart ([`Spent::stiffening`]).
//!
//! Each is zero when its mechanism is off (no dashpot, no friction limit
//! reached, no rolling or twisting resistance). The velocities are those
//! the law sees (the start of the step); the springs' energies are
//! ½k·|h|² at this step's stiffness. Cohesion's surface energy is not
//! counted.

use glam::Vec3;

use super::{Contact, History, PairCoeffs, normal, tangential};
use crate::sim::{SimParams, TangentialModel};

/// The energy a contact's dissipative parts took out in one step, J, by
/// mechanism (see the module docs), and what its springs (tangential,
/// rolling, twisting) hold after it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Spent {
    pub normal: f32,
    pub tangential: f32,
    pub friction: f32,
    pub rolling: f32,
    pub twisting: f32,
    /// ½kt·|h|² of the tangential spring after the step, J: kept in the
    /// contact's history (the rolling entry's fourth component) while the
    /// books are kept, for the next step's slip, and counted as friction
    /// when the contact opens ([`Ledger::opened`]).
    pub held: f32,
    /// What the tangential spring gained while it stuck from its stiffness
    /// changing with the overlap (hertz's kt = 8G*a; zero for hooke), J:
    /// Mindlin's spring is not conservative, and the books say by how much.
    pub stiffening: f32,
}

/// A run's energy books so far, J: the energy dissipated by each
/// mechanism ([`Spent`] summed over contacts and steps, in f64) and the
/// work the moving walls did on the spheres.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Ledger {
    pub normal: f64,
    pub tangential: f64,
    pub friction: f64,
    pub rolling: f64,
    pub twisting: f64,
    /// Work of the walls of any shape on the spheres ([`wall_work`]).
    pub walls: f64,
    /// [`Spent::stiffening`] summed, J.
    pub stiffening: f64,
    /// What spheres put in or taken out of the run brought, J (their
    /// kinetic and potential energy, [`energy_of`]): a pour's new spheres
    /// add theirs; an outlet's removed spheres take theirs away and its
    /// reinserted ones change theirs. (The elastic energy of a removed
    /// sphere's contacts is not counted.)
    pub exchanged: f64,
}

impl Ledger {
    /// Adds `share` of a contact's step (½ for each side of a sphere–sphere
    /// contact that both spheres compute, 1 otherwise).
    #[inline]
    pub fn add(&mut self, s: &Spent, share: f64) {
        self.normal += f64::from(s.normal) * share;
        self.tangential += f64::from(s.tangential) * share;
        self.friction += f64::from(s.friction) * share;
        self.rolling += f64::from(s.rolling) * share;
        self.twisting += f64::from(s.twisting) * share;
        self.stiffening += f64::from(s.stiffening) * share;
    }

    /// A contact with history has opened: what its tangential spring held
    /// ([`Spent::held`], `share` of it) is lost, counted as friction (as
    /// the load goes to zero the spring slips free). (What the rolling and
    /// twisting springs held is not counted: their stiffness scales with
    /// μr² and the contact radius, so it is small.)
    #[inline]
    pub fn opened(&mut self, held: f32, share: f64) {
        self.friction += f64::from(held) * share;
    }

    /// Adds another ledger's sums.
    pub fn merge(&mut self, o: &Ledger) {
        self.normal += o.normal;
        self.tangential += o.tangential;
        self.friction += o.friction;
        self.rolling += o.rolling;
        self.twisting += o.twisting;
        self.walls += o.walls;
        self.stiffening += o.stiffening;
        self.exchanged += o.exchanged;
    }

    /// Everything dissipated, J.
    pub fn dissipated(&self) -> f64 {
        self.normal + self.tangential + self.friction + self.rolling + self.twisting
    }
}

/// The work a wall moving at `v_wall` at the contact point and spinning at
/// `w_wall` does in a step of `dt` on a sphere it pushes with `force` and
/// turns with the `couple` (the rolling and twisting torques): the power
/// it delivers, F·v_wall + couple·ω_wall (the tangential force acts at the
/// contact point, so it has no couple there).
#[inline]
pub fn wall_work(force: Vec3, couple: Vec3, (v_wall, w_wall): (Vec3, Vec3), dt: f32) -> f64 {
    (f64::from(force.dot(v_wall)) + f64::from(couple.dot(w_wall))) * f64::from(dt)
}

/// The kinetic (translation and rotation, I = 2/5·m·r²) and gravitational
/// potential energy (−m·g·x, x as the state holds it) of spheres `range` of
/// `state`, J, summed in f64.
pub fn energy_of(
    state: &crate::sim::ParticleState,
    range: std::ops::RangeFrom<usize>,
    p: &SimParams,
) -> f64 {
    let g = p.gravity().as_dvec3();
    let (pos, vel, omg) = (
        &state.positions[range.clone()],
        &state.velocities[range.clone()],
        &state.omegas[range],
    );
    pos.iter()
        .zip(vel)
        .zip(omg)
        .map(|((x, v), w)| {
            let (m, r) = (f64::from(v.w), f64::from(x.w));
            let (x, v, w) = (
                x.truncate().as_dvec3(),
                v.truncate().as_dvec3(),
                w.truncate().as_dvec3(),
            );
            0.5 * m * v.length_squared() + 0.2 * m * r * r * w.length_squared() - m * g.dot(x)
        })
        .sum()
}

/// The elastic energy a contact holds, J, by spring.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stored {
    /// ∫Fn dδ: ½k·δ² (hooke), 2/5·kn·δ² = 8/15·E*·√R*·δ^{5/2} (hertz).
    pub normal: f64,
    /// ½·kt·|h|².
    pub tangential: f64,
    /// ½·kr·|hr|².
    pub rolling: f64,
    /// ½·ktw·θ².
    pub twisting: f64,
}

impl Stored {
    /// All four, J.
    pub fn total(&self) -> f64 {
        self.normal + self.tangential + self.rolling + self.twisting
    }

    /// Adds another contact's.
    pub fn add(&mut self, o: &Stored) {
        self.normal += o.normal;
        self.tangential += o.tangential;
        self.rolling += o.rolling;
        self.twisting += o.twisting;
    }
}

/// The elastic energy contact `c` of pair `k` holds with history `h`, its
/// stiffnesses as the law takes them at this overlap (zero in tension and
/// for the JKR curve's surface term, which is not counted).
pub fn stored(c: &Contact, p: &SimParams, k: &PairCoeffs, h: &History) -> Stored {
    if c.overlap <= 0.0 {
        return Stored::default();
    }
    let (elastic, kn, _, a) = normal::normal_elastic(c, p, k);
    let delta = f64::from(c.overlap);
    let normal = if super::cohesion::is_jkr(p, k) {
        // The JKR curve's elastic part alone: the Hertz energy of its radius.
        0.4 * f64::from(kn) * delta * delta
    } else {
        match p.normal_model() {
            super::NormalModel::Hooke => 0.5 * f64::from(elastic) * delta,
            super::NormalModel::Hertz => 0.4 * f64::from(elastic) * delta,
        }
    };
    let (kt, _) = tangential::tangential_coefficients(c, p, k, a);
    let spring = |k: f32, x2: f32| 0.5 * f64::from(k) * f64::from(x2);
    let tangential = if p.tangential_model() == TangentialModel::History {
        spring(kt, h.tangential.length_squared())
    } else {
        0.0
    };
    let rolling = if k.rolling_friction > 0.0 {
        let kr = if k.rolling_stiffness > 0.0 {
            k.rolling_stiffness
        } else {
            2.25 * k.rolling_friction * k.rolling_friction * kn
        };
        spring(kr, h.rolling.length_squared())
    } else {
        0.0
    };
    let twisting = if k.twisting_friction > 0.0 {
        let ktw = if k.twisting_stiffness > 0.0 {
            k.twisting_stiffness
        } else {
            0.5 * kt * a * a
        };
        spring(ktw, h.twist * h.twist)
    } else {
        0.0
    };
    Stored {
        normal,
        tangential,
        rolling,
        twisting,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::contact::tests::history_params;
    use crate::sim::contact::{pair_force_spent, sphere_pair};

    /// Two spheres pressed together and let go, stepped by hand with the
    /// law: what the bodies lose is what the contact stores and spends.
    fn collide(p: &SimParams) -> (f64, f64, Ledger) {
        let k = crate::sim::PairTable::of(p).sphere(0, 0);
        let (m, r) = (1.0f32, 0.05f32);
        let mut xa = Vec3::new(0.0, 0.0, 0.0);
        let mut xb = Vec3::new(0.0995, 0.003, 0.0);
        let mut va = Vec3::new(0.4, 0.1, 0.2);
        let mut vb = Vec3::new(-0.3, -0.2, 0.0);
        let (mut wa, mut wb) = (Vec3::new(0.0, 0.0, 20.0), Vec3::new(5.0, 0.0, -3.0));
        let mut h = History::default();
        let energy = |va: Vec3, vb: Vec3, wa: Vec3, wb: Vec3| {
            let i = 0.4 * m * r * r;
            0.5 * f64::from(m * (va.length_squared() + vb.length_squared()))
                + 0.5 * f64::from(i * (wa.length_squared() + wb.length_squared()))
        };
        let start = energy(va, vb, wa, wb);
        let mut ledger = Ledger::default();
        let mut stored_now = 0.0;
        let mut held = 0.0;
        // The two spheres' contact as they stand, and b's lever.
        let contact = |(xa, va, wa): (Vec3, Vec3, Vec3), (xb, vb, wb): (Vec3, Vec3, Vec3)| {
            let (a, b) = ([xa.extend(r), va.extend(m)], [xb.extend(r), vb.extend(m)]);
            sphere_pair(a[0], a[1], wa.extend(0.0), b[0], b[1], wb.extend(0.0), p)
        };
        for _ in 0..4000 {
            let (f, ta, tb) = match contact((xa, va, wa), (xb, vb, wb)) {
                Some((c, lb)) => {
                    let (f, ta, tb, spent) = pair_force_spent(&c, lb, p, &k, &mut h, held);
                    ledger.add(&spent, 1.0);
                    held = spent.held;
                    (f, ta, tb)
                }
                None => {
                    h = History::default();
                    ledger.opened(held, 1.0);
                    held = 0.0;
                    (Vec3::ZERO, Vec3::ZERO, Vec3::ZERO)
                }
            };
            let i = 0.4 * m * r * r;
            va += f / m * p.dt;
            vb -= f / m * p.dt;
            wa += ta / i * p.dt;
            wb += tb / i * p.dt;
            xa += va * p.dt;
            xb += vb * p.dt;
            stored_now = match contact((xa, va, wa), (xb, vb, wb)) {
                Some((c, _)) => stored(&c, p, &k, &h).total(),
                None => 0.0,
            };
        }
        (start, energy(va, vb, wa, wb) + stored_now, ledger)
    }

    /// A stiff hooke contact with every dashpot, friction, rolling and
    /// twisting resistance, dt 20 µs.
    fn every_mechanism() -> SimParams {
        SimParams {
            stiffness: 1e4,
            damping: 5.0,
            tangential_damping: 2.0,
            friction: 0.3,
            rolling_friction: 0.1,
            twisting_friction: 0.1,
            dt: 2e-5,
            ..history_params()
        }
    }

    #[test]
    fn a_collision_loses_what_its_contact_spends() {
        let base = every_mechanism();
        for (name, p) in [
            ("hooke, history", base),
            (
                "hertz, history",
                SimParams {
                    normal_model: 1,
                    youngs: 1e7,
                    ..base
                },
            ),
            (
                "viscous",
                SimParams {
                    tangential_model: 0,
                    ..base
                },
            ),
        ] {
            let (start, end, ledger) = collide(&p);
            let lost = start - end;
            // Hertz's spring stiffening gives energy the bodies then lose.
            let spent = ledger.dissipated() - ledger.stiffening;
            assert!(
                spent > 0.05 * start,
                "{name}: something is spent: {ledger:?}"
            );
            assert!(
                (lost - spent).abs() < 0.01 * start,
                "{name}: lost {lost} J, spent {spent} J of {start} J: {ledger:?}"
            );
        }
    }

    #[test]
    fn each_mechanism_switched_off_spends_nothing() {
        let base = every_mechanism();
        let off = [
            (
                "normal",
                SimParams {
                    damping: 0.0,
                    ..base
                },
            ),
            (
                "rolling",
                SimParams {
                    rolling_friction: 0.0,
                    ..base
                },
            ),
            (
                "twisting",
                SimParams {
                    twisting_friction: 0.0,
                    ..base
                },
            ),
            // No friction: no tangential force (the spring the back-solve
            // sets against the dashpot holds energy while in contact, given
            // back as the contact opens).
            (
                "friction",
                SimParams {
                    friction: 0.0,
                    ..base
                },
            ),
        ];
        for (name, p) in off {
            let l = collide(&p).2;
            let (zero, rest) = match name {
                "normal" => (l.normal, l.tangential + l.friction),
                "rolling" => (l.rolling, l.normal),
                "twisting" => (l.twisting, l.normal),
                // The spring the back-solve sets against the dashpot holds
                // energy in contact and gives it back as the contact opens:
                // the same to rounding.
                _ => (
                    l.tangential + (l.friction.abs() - 1e-6 * l.normal).max(0.0),
                    l.normal,
                ),
            };
            assert_eq!(zero, 0.0, "{name} off: {l:?}");
            assert!(rest > 0.0, "{name} off, the others still spend: {l:?}");
        }
        // With every mechanism on, each one spends.
        let l = collide(&base).2;
        for (name, v) in [
            ("normal", l.normal),
            ("tangential", l.tangential),
            ("friction", l.friction),
            ("rolling", l.rolling),
            ("twisting", l.twisting),
        ] {
            assert!(v > 0.0, "{name}: {l:?}");
        }
    }
}
