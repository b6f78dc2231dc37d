// Line segments in world space (the simulation box's edges), unlit.

struct LineOut {
    @builtin(position) clip: vec4<f32>,
}

@vertex
fn vs_lines(@location(0) world: vec3<f32>) -> LineOut {
    var out: LineOut;
    out.clip = frame.view_proj * vec4<f32>(world, 1.0);
    return out;
}

@fragment
fn fs_lines() -> @location(0) vec4<f32> {
    return vec4<f32>(0.55, 0.58, 0.62, 1.0);
}
