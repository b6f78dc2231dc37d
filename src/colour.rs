//! Colour arithmetic that both file reading (`io`, a file's own colours)
//! and drawing (`render`) need, so neither depends on the other for it.

/// sRGB transfer function, inverse: an sRGB component in [0, 1] to linear.
pub fn srgb_to_linear(u: f32) -> f32 {
    if u <= 0.04045 {
        u / 12.92
    } else {
        ((u + 0.055) / 1.055).powf(2.4)
    }
}

/// sRGB transfer function: a linear component (clamped to [0, 1]) to sRGB.
pub fn linear_to_srgb(l: f32) -> f32 {
    let l = l.clamp(0.0, 1.0);
    if l <= 0.003_130_8 {
        l * 12.92
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_two_transfer_functions_invert_each_other() {
        for k in 0..=100 {
            let u = k as f32 / 100.0;
            assert!((linear_to_srgb(srgb_to_linear(u)) - u).abs() < 1e-5, "{u}");
        }
        assert_eq!(srgb_to_linear(0.0), 0.0);
        assert!((srgb_to_linear(1.0) - 1.0).abs() < 1e-6);
    }
}
