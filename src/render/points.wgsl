// `points`: one flat screen-space square of `point_size` pixels per sphere
// (WebGPU has no point size), drawn as an instanced 4-vertex strip.

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) colour: vec3<f32>,
}

@vertex
fn vs_points(
    @builtin(vertex_index) corner: u32,
    @location(0) position: vec4<f32>,
    @location(1) colour: vec4<f32>,
    @location(2) velocity: vec4<f32>,
) -> VertexOut {
    let uv = vec2<f32>(f32(corner & 1u), f32(corner >> 1u)) * 2.0 - 1.0;
    var clip = frame.view_proj * vec4<f32>(position.xyz, 1.0);
    clip = vec4<f32>(clip.xy + uv * frame.point_size / frame.viewport * clip.w, clip.zw);
    var out: VertexOut;
    out.clip = clip;
    out.colour = sphere_colour(position, velocity, colour);
    return out;
}

@fragment
fn fs_points(in: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(in.colour, 1.0);
}
