//! How spheres are coloured: their own colour, collided spheres
//! highlighted, or an attribute through a perceptual colormap.

use glam::Vec3;

use crate::sim::ParticleState;

/// What decides a sphere's colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ColorBy {
    /// The sphere's own colour (colour.rgb).
    Own,
    /// Own colour, dimmed, with spheres that collided this step in the
    /// highlight colour (colour.w = 1).
    Collided,
    /// |velocity| through the colormap.
    Speed,
    /// Height y through the colormap.
    Height,
    /// The collided flag (0 or 1) through the colormap.
    Collisions,
    /// A file's attribute, carried in colour.w, through the colormap (set
    /// by the file viewer and `render FILE --color-by NAME`).
    #[value(skip)]
    Attribute,
}

impl ColorBy {
    /// The value the shader switches on (`Frame.color_by`).
    pub fn code(self) -> u32 {
        match self {
            ColorBy::Own => 0,
            ColorBy::Collided => 1,
            ColorBy::Speed => 2,
            ColorBy::Height => 3,
            ColorBy::Collisions => 4,
            ColorBy::Attribute => 5,
        }
    }

    /// Whether a colormap (and a legend) is involved.
    pub fn uses_colormap(self) -> bool {
        matches!(
            self,
            ColorBy::Speed | ColorBy::Height | ColorBy::Collisions | ColorBy::Attribute
        )
    }

    /// The legend's title.
    pub fn label(self) -> &'static str {
        match self {
            ColorBy::Own => "own colour",
            ColorBy::Collided => "collided",
            ColorBy::Speed => "speed (m/s)",
            ColorBy::Height => "height y (m)",
            ColorBy::Collisions => "collided (0/1)",
            ColorBy::Attribute => "attribute",
        }
    }

    /// The attribute's range over `state`: [0, max] for speed, [min, max]
    /// for height, [0, 1] for the flag. Never an empty range.
    pub fn range_of(self, state: &ParticleState) -> (f32, f32) {
        let (lo, hi) = match self {
            ColorBy::Speed => (
                0.0,
                state
                    .velocities
                    .iter()
                    .map(|v| v.truncate().length())
                    .fold(0.0, f32::max),
            ),
            ColorBy::Height => state
                .positions
                .iter()
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), p| {
                    (lo.min(p.y), hi.max(p.y))
                }),
            _ => (0.0, 1.0),
        };
        if !(lo.is_finite() && hi.is_finite()) {
            (0.0, 1.0)
        } else if hi - lo < 1e-6 {
            (lo, lo + 1e-6_f32.max(lo.abs() * 1e-6))
        } else {
            (lo, hi)
        }
    }
}

/// The perceptual colormaps jostle offers (from the `colorous` crate).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Colormap {
    Viridis,
    Magma,
    Inferno,
    Plasma,
    Cividis,
    Turbo,
}

/// Entries the shader's colormap table holds; it interpolates between them.
pub const COLORMAP_ENTRIES: usize = 32;

impl Colormap {
    fn gradient(self) -> colorous::Gradient {
        match self {
            Colormap::Viridis => colorous::VIRIDIS,
            Colormap::Magma => colorous::MAGMA,
            Colormap::Inferno => colorous::INFERNO,
            Colormap::Plasma => colorous::PLASMA,
            Colormap::Cividis => colorous::CIVIDIS,
            Colormap::Turbo => colorous::TURBO,
        }
    }

    /// sRGB colour at `t` in [0, 1].
    pub fn srgb(self, t: f32) -> [u8; 3] {
        self.gradient()
            .eval_continuous(f64::from(t.clamp(0.0, 1.0)))
            .as_array()
    }

    /// The table uploaded to the shader, in linear RGB (the render target
    /// is sRGB, so the output matches the published colormap).
    pub fn linear_table(self) -> [[f32; 4]; COLORMAP_ENTRIES] {
        std::array::from_fn(|i| {
            let c = self.srgb(i as f32 / (COLORMAP_ENTRIES - 1) as f32);
            let l = c.map(|u| srgb_to_linear(f32::from(u) / 255.0));
            [l[0], l[1], l[2], 1.0]
        })
    }
}

pub use crate::colour::{linear_to_srgb, srgb_to_linear};

/// Everything about how a frame looks, apart from the camera and mode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Style {
    pub color_by: ColorBy,
    pub colormap: Colormap,
    /// The attribute range mapped onto the colormap.
    pub range: (f32, f32),
    /// Side of a `points` sprite, pixels. Default 3.
    pub point_size: f32,
    /// Colour of collided spheres under [`ColorBy::Collided`], linear RGB.
    pub highlight: Vec3,
    /// Height of the ground plane drawn, m.
    pub ground_height: f32,
    /// Whether the ground plane is drawn. Default true.
    pub ground: bool,
}

impl Default for Style {
    fn default() -> Self {
        Style {
            color_by: ColorBy::Own,
            colormap: Colormap::Viridis,
            range: (0.0, 1.0),
            point_size: 3.0,
            highlight: Vec3::new(0.9, 0.08, 0.05),
            ground_height: 0.0,
            ground: true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_ends_are_the_published_colours() {
        assert_eq!(Colormap::Viridis.srgb(0.0), [68, 1, 84]);
        assert_eq!(Colormap::Viridis.srgb(1.0), [253, 231, 37]);
        let t = Colormap::Viridis.linear_table();
        assert!(t[0][2] > t[0][1] && t[31][1] > t[31][2]);
    }
}
