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
    // 0 none (detection only), 1 dem (contact forces).
    response: u32,
    stiffness: f32,
    damping: f32,
    tangential_damping: f32,
    friction: f32,
    density: f32,
    wall_half_extent: f32,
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

// False for NaN and ±inf (every comparison with NaN is false).
fn finite4(x: vec4<f32>) -> bool {
    return all(abs(x) <= vec4<f32>(3.4028235e38));
}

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

// The rest mirrors the `dem` functions of `sim::physics`, same order of
// operations.

// Spring–dashpot force along unit `n` into the receiving body; damping only
// while the contact closes, tangential force capped by friction.
fn contact_force(n: vec3<f32>, overlap: f32, v_rel: vec3<f32>, p: SimParams) -> vec3<f32> {
    let vn = dot(v_rel, n);
    var damping = 0.0;
    if (vn < 0.0) {
        damping = p.damping * vn;
    }
    let normal = p.stiffness * overlap - damping;
    let vt = v_rel - n * vn;
    var tangential = vt * -p.tangential_damping;
    let cap = p.friction * normal;
    let t2 = dot(tangential, tangential);
    if (t2 > cap * cap) {
        tangential = tangential * (cap / sqrt(t2));
    }
    return n * normal + tangential;
}

// Force on sphere a from sphere b; zero unless they overlap.
fn pair_force(pa: vec4<f32>, va: vec4<f32>, pb: vec4<f32>, vb: vec4<f32>, p: SimParams) -> vec3<f32> {
    let d = pa.xyz - pb.xyz;
    let reach = pa.w + pb.w;
    let d2 = dot(d, d);
    if (d2 > reach * reach) {
        return vec3<f32>(0.0);
    }
    let dist = sqrt(d2);
    var n = vec3<f32>(0.0, 1.0, 0.0);
    if (dist > 0.0) {
        n = d / dist;
    }
    return contact_force(n, reach - dist, va.xyz - vb.xyz, p);
}

// Ground plane and optional walls at |x| = |z| = wall_half_extent.
fn boundary_force(pos: vec4<f32>, vel: vec4<f32>, p: SimParams) -> vec3<f32> {
    let r = pos.w;
    var f = vec3<f32>(0.0);
    let ground = r - (pos.y - p.ground_height);
    if (ground > 0.0) {
        f = f + contact_force(vec3<f32>(0.0, 1.0, 0.0), ground, vel.xyz, p);
    }
    let l = p.wall_half_extent;
    if (l > 0.0) {
        let hx = r - (l - pos.x);
        if (hx > 0.0) { f = f + contact_force(vec3<f32>(-1.0, 0.0, 0.0), hx, vel.xyz, p); }
        let lx = r - (pos.x + l);
        if (lx > 0.0) { f = f + contact_force(vec3<f32>(1.0, 0.0, 0.0), lx, vel.xyz, p); }
        let hz = r - (l - pos.z);
        if (hz > 0.0) { f = f + contact_force(vec3<f32>(0.0, 0.0, -1.0), hz, vel.xyz, p); }
        let lz = r - (pos.z + l);
        if (lz > 0.0) { f = f + contact_force(vec3<f32>(0.0, 0.0, 1.0), lz, vel.xyz, p); }
    }
    return f;
}

// Semi-implicit Euler under `force` and gravity; the mass is velocity.w.
fn integrate_dem(position: ptr<function, vec4<f32>>, velocity: ptr<function, vec4<f32>>, force: vec3<f32>, p: SimParams) {
    let m = (*velocity).w;
    let v = (*velocity).xyz + (force / m + p.gravity) * p.dt;
    let c = (*position).xyz + v * p.dt;
    *position = vec4<f32>(c, (*position).w);
    *velocity = vec4<f32>(v, m);
}
