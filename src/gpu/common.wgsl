// Declarations every jostle compute shader shares. The Rust side prepends
// this file to each shader (see `gpu::shaders`), so it holds no entry point.

// Mirrors `sim::SimParams` field for field (a test checks the offsets).
struct SimParams {
    gravity: vec3<f32>,
    dt: f32,
    ground_height: f32,
    restitution: f32,
    radius: f32,
    workgroup_size: u32,
    seed: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

// Mirrors `gpu::Dispatch`: how the spheres map onto a (possibly 2D) grid of
// workgroups.
struct Dispatch {
    // N, the number of spheres.
    num_spheres: u32,
    // Workgroups per row of the dispatch grid (x dimension).
    groups_x: u32,
    // m = ceil(N / WORKGROUP_SIZE): workgroups holding real spheres, and
    // the number of tiles the brute-force detection walks.
    num_groups: u32,
    _pad: u32,
}

// Invocations per workgroup; set per pipeline from `SimParams::workgroup_size`.
override WORKGROUP_SIZE: u32 = 64u;

// Linear index of a workgroup in a 2D dispatch grid of `groups_x` columns.
fn group_index(wid: vec3<u32>, d: Dispatch) -> u32 {
    return wid.x + wid.y * d.groups_x;
}

// Same arithmetic, same order, as `sim::physics::integrate_sphere`.
fn integrate_sphere(position: ptr<function, vec4<f32>>, velocity: ptr<function, vec4<f32>>, p: SimParams) {
    var v = (*velocity).xyz + p.gravity * p.dt;
    var c = (*position).xyz + v * p.dt;
    let r = (*position).w;
    if (c.y - r <= p.ground_height) {
        c.y = p.ground_height + r;
        if (v.y < 0.0) {
            v.y = -v.y * p.restitution;
        }
    }
    *position = vec4<f32>(c, r);
    *velocity = vec4<f32>(v, (*velocity).w);
}
