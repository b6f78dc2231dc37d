//! Rolling resistance: a spring–dashpot–slider on the rolling
//! displacement (LAMMPS `rolling sds` layout), with the EPSD stiffness
//! 2.25·μr²·kn (Wensrich & Katterfeld 2012) where none is given.

use glam::Vec3;

use super::tangential::{back_solve, cap_force, rotate_into_plane, slip_loss};
use super::{Contact, Normal, PairCoeffs};
use crate::sim::SimParams;

/// Whether contacts of `pair` resist rolling (and so keep history).
pub fn needs_history(pair: &PairCoeffs) -> bool {
    pair.rolling_friction > 0.0
}

/// Rolling resistance, rolling displacement `hr` updated in place; returns
/// the torque on the receiver.
#[inline]
pub fn rolling_resistance(
    c: &Contact,
    normal: &Normal,
    p: &SimParams,
    k: &PairCoeffs,
    hr: &mut Vec3,
) -> Vec3 {
    rolling_resistance_spent(c, normal, p, k, hr).0
}

/// [`rolling_resistance`], the energy it took out this step, J (the
/// dashpot's γr·|vr|²·dt while it sticks, [`slip_loss`] when it slips).
#[inline(always)]
pub fn rolling_resistance_spent(
    c: &Contact,
    normal: &Normal,
    p: &SimParams,
    k: &PairCoeffs,
    hr: &mut Vec3,
) -> (Vec3, f32) {
    let v_roll = c.rel_rot.cross(c.n) * c.r_eff;
    let kr = if k.rolling_stiffness > 0.0 {
        k.rolling_stiffness
    } else {
        2.25 * k.rolling_friction * k.rolling_friction * normal.stiffness
    };
    let spring = rotate_into_plane(*hr, c.n) + v_roll * p.dt;
    let trial = spring * -kr - v_roll * k.rolling_damping;
    let (force, slipped) = cap_force(trial, k.rolling_friction * normal.load);
    let before = hr.dot(*hr);
    *hr = if slipped {
        back_solve(force, v_roll, k.rolling_damping, kr)
    } else {
        spring
    };
    let after = hr.dot(*hr);
    let spent = if slipped {
        slip_loss(force.dot(v_roll), kr, before, after, p.dt)
    } else {
        k.rolling_damping * v_roll.dot(v_roll) * p.dt
    };
    (c.n.cross(force) * c.r_eff, spent)
}
