//! Comparing two engines' states: same colliding spheres, positions and
//! velocities within a stated tolerance.

use glam::Vec4;

use super::ParticleState;
use super::physics::{contact_margin, spheres_overlap};

/// How close two states must be to agree.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerance {
    /// A component a of the reference and b of the candidate agree when
    /// |a − b| ≤ `abs + rel · max(|a|, |b|)` (positions and velocities).
    pub abs: f32,
    pub rel: f32,
    /// Pairs whose [`contact_margin`] is at most this are *ambiguous*:
    /// engines that round differently (a fused multiply-add on the GPU, a
    /// different summation order in `dot`) or whose positions drifted by a
    /// few ulps may decide them either way. A sphere whose only contacts
    /// are ambiguous is left out of the flag comparison.
    pub contact_epsilon: f32,
    /// Whether the flags describe the positions being compared (the `none`
    /// response, which detects after integrating), so they can be checked
    /// against what those positions say. Under `dem` detection comes first,
    /// so the flags describe the step's start: they are then compared
    /// between the engines (ambiguous spheres still left out).
    pub flags_match_positions: bool,
    /// Periods along x, y, z (0: not periodic): positions are compared,
    /// and contacts found, through the minimum image.
    pub period: [f32; 3],
}

impl Tolerance {
    /// For states that started equal `steps` steps ago. fp32 rounding adds
    /// up to about one ulp per operation per step; `rel` allows 4e-7 per
    /// step (≈ 3.4 ulp) on top of a floor of 1e-6, and the contact epsilon
    /// covers the resulting drift for spheres of radius ≥ 0.01 m.
    pub fn after_steps(steps: u32) -> Self {
        let drift = 4e-7 * steps.max(1) as f32;
        Tolerance {
            abs: 1e-6 + drift,
            rel: drift,
            contact_epsilon: 1e-5 + 200.0 * drift,
            flags_match_positions: true,
            period: [0.0; 3],
        }
    }

    /// The same tolerance for states in `params`' periodic domain.
    pub fn with_period(self, params: &super::SimParams) -> Self {
        Tolerance {
            period: [
                params.period_of(0).unwrap_or(0.0),
                0.0,
                params.period_of(2).unwrap_or(0.0),
            ],
            ..self
        }
    }

    /// `a − b` through the minimum image along the periodic axes.
    fn diff(&self, a: Vec4, b: Vec4) -> Vec4 {
        let mut d = a - b;
        for axis in 0..3 {
            let l = self.period[axis];
            if l > 0.0 {
                d[axis] -= l * (d[axis] / l + 0.5).floor();
            }
        }
        d
    }

    /// As [`Tolerance::after_steps`], for states of `params`' response
    /// (under `dem` the flags describe the positions one step earlier, so
    /// contacts moved by one step's travel are ambiguous too).
    pub fn for_response(steps: u32, response: super::Response) -> Self {
        let t = Tolerance::after_steps(steps);
        match response {
            super::Response::None => t,
            super::Response::Dem => Tolerance {
                contact_epsilon: t.contact_epsilon.max(1e-2),
                flags_match_positions: false,
                ..t
            },
        }
    }
}

/// The outcome of [`compare_states`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Comparison {
    /// Number of spheres compared.
    pub len: usize,
    /// Largest |Δ| over all position components (x, y, z, r).
    pub max_position_diff: f32,
    /// Largest |Δ| over all velocity components.
    pub max_velocity_diff: f32,
    /// Spheres whose position or velocity is outside the tolerance.
    pub out_of_tolerance: Vec<usize>,
    /// Spheres whose collided flag differs where the answer is clear.
    pub flag_mismatches: Vec<usize>,
    /// Spheres left out of the flag check: all their contacts ambiguous.
    pub ambiguous: usize,
    /// Colliding counts of the reference and the candidate.
    pub colliding: (u32, u32),
    /// Set when the two states differ in length (nothing else compared).
    pub length_mismatch: Option<(usize, usize)>,
}

impl Comparison {
    /// True when everything checked agrees.
    pub fn agrees(&self) -> bool {
        self.length_mismatch.is_none()
            && self.out_of_tolerance.is_empty()
            && self.flag_mismatches.is_empty()
    }
}

/// Compares `candidate` with `reference`. Colliding flags are checked
/// against what the reference positions clearly say (O(N²)), so the check
/// does not trust the reference engine's own flags either.
pub fn compare_states(
    reference: &ParticleState,
    candidate: &ParticleState,
    tol: Tolerance,
) -> Comparison {
    let n = reference.len();
    let mut out = Comparison {
        len: n,
        colliding: (reference.colliding_count(), candidate.colliding_count()),
        ..Default::default()
    };
    if candidate.len() != n {
        out.length_mismatch = Some((n, candidate.len()));
        return out;
    }
    let close = |a: f32, b: f32| (a - b).abs() <= tol.abs + tol.rel * a.abs().max(b.abs());
    for i in 0..n {
        let (pa, pb) = (reference.positions[i], candidate.positions[i]);
        let (va, vb) = (reference.velocities[i], candidate.velocities[i]);
        let dp = tol.diff(pa, pb);
        out.max_position_diff = out.max_position_diff.max(dp.abs().max_element());
        out.max_velocity_diff = out.max_velocity_diff.max((va - vb).abs().max_element());
        // The candidate's position as the image nearest the reference's.
        let pb = pa - dp;
        let ok = pa
            .to_array()
            .iter()
            .zip(pb.to_array())
            .all(|(&a, b)| close(a, b))
            && va
                .to_array()
                .iter()
                .zip(vb.to_array())
                .all(|(&a, b)| close(a, b));
        if !ok {
            out.out_of_tolerance.push(i);
        }
    }
    for i in 0..n {
        match clear_answer(reference, i, &tol) {
            Some(expected) => {
                let wrong = if tol.flags_match_positions {
                    reference.collided(i) != expected || candidate.collided(i) != expected
                } else {
                    reference.collided(i) != candidate.collided(i)
                };
                if wrong {
                    out.flag_mismatches.push(i);
                }
            }
            None => out.ambiguous += 1,
        }
    }
    out
}

/// Whether sphere `i` clearly collides (`Some(true)`: a contact with margin
/// above `eps`), clearly does not (`Some(false)`: no pair within margin
/// `eps` of touching, none overlapping), or is ambiguous (`None`).
fn clear_answer(state: &ParticleState, i: usize, tol: &Tolerance) -> Option<bool> {
    let eps = tol.contact_epsilon;
    let a = state.positions[i];
    let mut near = false;
    for (j, &b) in state.positions.iter().enumerate() {
        if j == i {
            continue;
        }
        // The image of b nearest a.
        let b = a - tol.diff(a, b);
        let clear = contact_margin(a, b) > eps;
        if spheres_overlap(a, b) && clear {
            return Some(true);
        }
        near |= !clear;
    }
    if near { None } else { Some(false) }
}
