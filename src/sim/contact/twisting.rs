//! Twisting resistance: a spring–dashpot–slider about the contact normal
//! (LAMMPS `twisting sds`), Marshall's stiffness 0.5·kt·a² and damping
//! 0.5·γt·a² where none is given.

use glam::Vec3;

use super::{Contact, Normal, PairCoeffs};
use crate::sim::SimParams;

/// Whether contacts of `pair` resist twisting (and so keep history).
pub fn needs_history(pair: &PairCoeffs) -> bool {
    pair.twisting_friction > 0.0
}

/// Twisting resistance, relative twist `twist` updated in place; returns
/// the torque on the receiver. The twist rate is (ωᵢ − ωⱼ)·n; the torque
/// is capped at μtw·a·|Fn|, and on slip the spring is set back to what the
/// capped torque holds, as the tangential and rolling springs do.
#[inline]
pub fn twisting_resistance(
    c: &Contact,
    normal: &Normal,
    kt: f32,
    gamma_t: f32,
    p: &SimParams,
    k: &PairCoeffs,
    twist: &mut f32,
) -> Vec3 {
    twisting_resistance_spent(c, normal, kt, gamma_t, p, k, twist).0
}

/// [`twisting_resistance`], the energy it took out this step, J (the
/// dashpot's γ·rate²·dt while it sticks, the slip loss
/// [`super::tangential::slip_loss`] when it slips).
#[inline(always)]
pub fn twisting_resistance_spent(
    c: &Contact,
    normal: &Normal,
    kt: f32,
    gamma_t: f32,
    p: &SimParams,
    k: &PairCoeffs,
    twist: &mut f32,
) -> (Vec3, f32) {
    let a2 = normal.radius * normal.radius;
    let ktw = if k.twisting_stiffness > 0.0 {
        k.twisting_stiffness
    } else {
        0.5 * kt * a2
    };
    let gamma = if k.twisting_damping > 0.0 {
        k.twisting_damping
    } else {
        0.5 * gamma_t * a2
    };
    let rate = c.rel_rot.dot(c.n);
    let spring = *twist + rate * p.dt;
    let trial = -ktw * spring - gamma * rate;
    let limit = k.twisting_friction * normal.radius * normal.load;
    let before = *twist;
    let (torque, spent) = if trial.abs() > limit {
        let capped = limit.copysign(trial);
        *twist = if ktw > 0.0 {
            -(capped + gamma * rate) / ktw
        } else {
            0.0
        };
        let loss = super::tangential::slip_loss(
            capped * rate,
            ktw,
            before * before,
            *twist * *twist,
            p.dt,
        );
        (capped, loss)
    } else {
        *twist = spring;
        (trial, gamma * rate * rate * p.dt)
    };
    (c.n * torque, spent)
}
