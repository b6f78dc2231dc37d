// Declarations every jostle render shader shares; prepended to each one
// (see `render::shaders`). Mirrors `render::FrameUniform` field for field.

struct Frame {
    view: mat4x4<f32>,
    proj: mat4x4<f32>,
    view_proj: mat4x4<f32>,
    // Camera position, world space (w unused).
    eye: vec4<f32>,
    // Unit direction towards the light, world space (w unused).
    light: vec4<f32>,
    // Target size in pixels.
    viewport: vec2<f32>,
    // Side of a `points` sprite, pixels.
    point_size: f32,
    ground_height: f32,
    // 0 own colour, 1 own colour with collided spheres highlighted,
    // 2 speed, 3 height, 4 collided flag, 5 a file's attribute in colour.w
    // (2–5 through the colormap).
    color_by: u32,
    range_min: f32,
    range_max: f32,
    _pad0: u32,
    highlight: vec4<f32>,
    colormap: array<vec4<f32>, 32>,
}

@group(0) @binding(0) var<uniform> frame: Frame;

// The colour a sphere is drawn in, from its per-instance data.
fn sphere_colour(position: vec4<f32>, velocity: vec4<f32>, colour: vec4<f32>) -> vec3<f32> {
    switch frame.color_by {
        case 1u: {
            if (colour.w != 0.0) {
                return frame.highlight.rgb;
            }
            return colour.rgb * 0.45 + vec3<f32>(0.2);
        }
        case 2u: { return colormap(length(velocity.xyz)); }
        case 3u: { return colormap(position.y); }
        case 4u: { return colormap(mix(frame.range_min, frame.range_max, colour.w)); }
        case 5u: { return colormap(colour.w); }
        default: { return colour.rgb; }
    }
}

// Linear interpolation in the 32-entry colormap over [range_min, range_max].
fn colormap(value: f32) -> vec3<f32> {
    let span = max(frame.range_max - frame.range_min, 1e-20);
    let t = clamp((value - frame.range_min) / span, 0.0, 1.0) * 31.0;
    let i = min(u32(t), 30u);
    return mix(frame.colormap[i].rgb, frame.colormap[i + 1u].rgb, t - f32(i));
}

// Lambert with an ambient floor and a little Blinn–Phong specular.
// `n` and `to_light` are unit vectors; `to_eye` points at the camera.
fn shade(base: vec3<f32>, n: vec3<f32>, to_light: vec3<f32>, to_eye: vec3<f32>) -> vec3<f32> {
    let diffuse = max(dot(n, to_light), 0.0);
    let h = normalize(to_light + to_eye);
    let specular = pow(max(dot(n, h), 0.0), 32.0) * select(0.0, 1.0, diffuse > 0.0);
    return base * (0.25 + 0.75 * diffuse) + vec3<f32>(0.25 * specular);
}

// The clear colour, linear RGB; `render::BACKGROUND` holds the same.
const BACKGROUND: vec3<f32> = vec3<f32>(0.09, 0.10, 0.12);
