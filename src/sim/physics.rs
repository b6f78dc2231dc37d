//! Geometry every engine's step shares: the minimum image and wrapping
//! along periodic axes, and the sphere overlap tests. The step itself is
//! in [`super::integrate`], the `dem` contact law in [`super::contact`].
//!
//! `src/gpu/common.wgsl` holds the same arithmetic in WGSL, in the same
//! order of operations; the cross-engine tests hold the two together. No
//! `mul_add` here: the CPU reference rounds after every operation.

use glam::{Vec3, Vec4, Vec4Swizzles};

use super::SimParams;

/// `d` less whole periods along the periodic axes, so each of those
/// components lies in [−L/2, L/2] (the minimum image). `floor(x + 0.5)`
/// rather than `round` so Rust and WGSL agree (WGSL rounds half to even).
/// Antisymmetric, `min_image(−d) = −min_image(d)`, except at exactly half a
/// period, where no contact can be (periods are at least two diameters).
#[inline]
pub fn min_image(d: Vec3, params: &SimParams) -> Vec3 {
    let mut d = d;
    if params.periodic & super::params::PERIODIC_X != 0 {
        d.x = image(d.x, params.period[0]);
    }
    if params.periodic & super::params::PERIODIC_Z != 0 {
        d.z = image(d.z, params.period[1]);
    }
    d
}

/// One component of [`min_image`]: `x − L·floor(x/L + 0.5)`. Below 0.49 L
/// in magnitude that is x itself (x/L + 0.5 lies in (0.01, 0.99), whose
/// floor is 0, and x − L·0 is x, −0 included), so most calls — a pair
/// of neighbours not across the boundary, a sphere not at the domain's
/// edge — skip the division: the same bits, cheaper.
#[inline(always)]
fn image(x: f32, l: f32) -> f32 {
    if x.abs() < 0.49 * l {
        x
    } else {
        x - l * floor(x / l + 0.5)
    }
}

/// `x.floor()`, bit for bit, without a call: x86-64's baseline has no
/// rounding instruction, so `f32::floor` is a call into libm, which the
/// contact loops make for every pair of a periodic run. Below 2²³ in
/// magnitude the truncation to an integer is exact and a truncation above
/// x is one too many; from 2²³ on every f32 is an integer (and ±∞, NaN
/// are left to `floor`). Used by every engine's [`min_image`]; WGSL's
/// `floor` is the same function.
#[inline(always)]
pub fn floor(x: f32) -> f32 {
    if x.abs() < 8_388_608.0 {
        let t = x as i32 as f32;
        // copysign: −0 stays −0.
        if t > x { t - 1.0 } else { t.copysign(x) }
    } else {
        x.floor()
    }
}

/// A position wrapped into [−L/2, L/2) along the periodic axes.
#[inline]
pub fn wrap(c: Vec3, params: &SimParams) -> Vec3 {
    min_image(c, params)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floor_is_f32_floor_bit_for_bit() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(23);
        let edges = [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            0.999_999_94,
            -0.999_999_94,
            1.5,
            -1.5,
            8_388_607.5,
            -8_388_607.5,
            8_388_608.0,
            -8_388_608.0,
            1e30,
            -1e30,
            f32::MIN_POSITIVE,
            -f32::MIN_POSITIVE,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ];
        let random = (0..100_000).map(|k| {
            let scale = [1.0, 100.0, 1e6, 1e8][k % 4];
            (rng.random::<f32>() * 2.0 - 1.0) * scale
        });
        for x in edges.into_iter().chain(random) {
            assert_eq!(floor(x).to_bits(), x.floor().to_bits(), "{x}");
        }
        assert!(floor(f32::NAN).is_nan());
    }

    #[test]
    fn the_image_shortcut_is_the_formula_bit_for_bit() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(29);
        for l in [1.0f32, 1.386, 20.0, 360.0, 0.3] {
            let edges = [
                0.0,
                -0.0,
                0.49 * l,
                -0.49 * l,
                0.5 * l,
                -0.5 * l,
                l,
                -l,
                1.5 * l,
            ];
            let random = (0..20_000).map(|_| (rng.random::<f32>() * 4.0 - 2.0) * l);
            for x in edges.into_iter().chain(random) {
                let formula = x - l * (x / l + 0.5).floor();
                assert_eq!(image(x, l).to_bits(), formula.to_bits(), "{x} in {l}");
            }
        }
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
