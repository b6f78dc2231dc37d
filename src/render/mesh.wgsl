// `instanced` and `per-draw`: a UV-sphere mesh of unit radius, moved to the
// sphere's centre and scaled by its radius in the vertex shader. For a unit
// sphere the vertex position is its own normal.
//
// `vs_instanced` reads each sphere's data as instance attributes straight
// from the simulation's buffers; `vs_per_draw` reads it from a uniform slot
// the CPU filled, one draw call per sphere (the paper's slow baseline).

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) world: vec3<f32>,
    @location(2) colour: vec3<f32>,
}

fn place(unit: vec3<f32>, position: vec4<f32>, velocity: vec4<f32>, colour: vec4<f32>) -> VertexOut {
    let world = position.xyz + unit * position.w;
    var out: VertexOut;
    out.clip = frame.view_proj * vec4<f32>(world, 1.0);
    out.normal = unit;
    out.world = world;
    out.colour = sphere_colour(position, velocity, colour);
    return out;
}

@vertex
fn vs_instanced(
    @location(0) unit: vec3<f32>,
    @location(1) position: vec4<f32>,
    @location(2) colour: vec4<f32>,
    @location(3) velocity: vec4<f32>,
) -> VertexOut {
    return place(unit, position, velocity, colour);
}

// Mirrors `render::PerDrawSlot`.
struct Sphere {
    position: vec4<f32>,
    colour: vec4<f32>,
    velocity: vec4<f32>,
}

@group(1) @binding(0) var<uniform> sphere: Sphere;

@vertex
fn vs_per_draw(@location(0) unit: vec3<f32>) -> VertexOut {
    return place(unit, sphere.position, sphere.velocity, sphere.colour);
}

@fragment
fn fs_mesh(in: VertexOut) -> @location(0) vec4<f32> {
    let to_eye = normalize(frame.eye.xyz - in.world);
    return vec4<f32>(shade(in.colour, normalize(in.normal), frame.light.xyz, to_eye), 1.0);
}
