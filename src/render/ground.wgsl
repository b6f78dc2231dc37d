// The ground plane y = h: a large quad with a faint grid of 1 m cells,
// lit like the spheres and fading into the background with distance.

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
}

// Half-size of the ground quad, metres, centred below the eye.
const EXTENT: f32 = 500.0;

@vertex
fn vs_ground(@builtin(vertex_index) corner: u32) -> VertexOut {
    let uv = vec2<f32>(f32(corner & 1u), f32(corner >> 1u)) * 2.0 - 1.0;
    let world = vec3<f32>(frame.eye.x + uv.x * EXTENT, frame.ground_height, frame.eye.z + uv.y * EXTENT);
    var out: VertexOut;
    out.clip = frame.view_proj * vec4<f32>(world, 1.0);
    out.world = world;
    return out;
}

@fragment
fn fs_ground(in: VertexOut) -> @location(0) vec4<f32> {
    let cell = abs(fract(in.world.xz + 0.5) - 0.5);
    let line = select(0.0, 0.06, min(cell.x, cell.y) < 0.01);
    let base = vec3<f32>(0.36, 0.37, 0.40) + vec3<f32>(line);
    let to_eye = normalize(frame.eye.xyz - in.world);
    let lit = shade(base, vec3<f32>(0.0, 1.0, 0.0), frame.light.xyz, to_eye);
    let fade = clamp(length(in.world - frame.eye.xyz) / (EXTENT * 0.8), 0.0, 1.0);
    return vec4<f32>(mix(lit, BACKGROUND, fade), 1.0);
}
