// The harness of `tests/contact_mirror.rs`: one entry point per function
// of `src/gpu/common.wgsl`'s contact law (prepended before this file),
// each reading its arguments from invocation i's records and writing what
// the function returns (and the history it updates) to i's outputs. The
// Rust test calls each function's twin in `sim::contact` on the same
// records and compares.

// Invocation i's parameters (model codes, dt, gravity, periodic axes)
// and pair coefficients.
@group(0) @binding(0) var<storage, read> cases: array<SimParams>;
@group(0) @binding(1) var<storage, read> coeffs: array<PairCoeffs>;
// IN vec4s of arguments an invocation, OUT vec4s of results.
@group(0) @binding(2) var<storage, read> ins: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> outs: array<vec4<f32>>;
// x: the number of invocations.
@group(0) @binding(4) var<uniform> count: vec4<u32>;

const IN: u32 = 8u;
const OUT: u32 = 6u;

fn arg(i: u32, k: u32) -> vec4<f32> {
    return ins[i * IN + k];
}

fn put(i: u32, k: u32, v: vec4<f32>) {
    outs[i * OUT + k] = v;
}

// A contact from arguments k..k+3: (n, δ), (v, R*), (w, m*), (ω, lever).
fn contact_arg(i: u32, k: u32) -> Contact {
    var c: Contact;
    let a = arg(i, k);
    let b = arg(i, k + 1u);
    let d = arg(i, k + 2u);
    let e = arg(i, k + 3u);
    c.n = a.xyz;
    c.overlap = a.w;
    c.v_rel = b.xyz;
    c.r_eff = b.w;
    c.w_rel = d.xyz;
    c.m_eff = d.w;
    c.rel_rot = e.xyz;
    c.lever = e.w;
    c.touching = true;
    return c;
}

fn put_contact(i: u32, c: Contact) {
    put(i, 0u, vec4<f32>(c.n, c.overlap));
    put(i, 1u, vec4<f32>(c.v_rel, c.r_eff));
    put(i, 2u, vec4<f32>(c.w_rel, c.m_eff));
    put(i, 3u, vec4<f32>(c.rel_rot, c.lever));
    put(i, 4u, vec4<f32>(select(0.0, 1.0, c.touching), 0.0, 0.0, 0.0));
}

fn history_arg(i: u32) -> History {
    var h: History;
    h.tangential = arg(i, 4u).xyz;
    h.twist = arg(i, 4u).w;
    h.rolling = arg(i, 5u).xyz;
    return h;
}

@compute @workgroup_size(64)
fn t_min_image(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= count.x) { return; }
    put(i, 0u, vec4<f32>(min_image(arg(i, 0u).xyz, cases[i]), 0.0));
}

@compute @workgroup_size(64)
fn t_type_of(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= count.x) { return; }
    let a = arg(i, 0u);
    put(i, 0u, vec4<f32>(f32(type_of(a.x, u32(a.y))), 0.0, 0.0, 0.0));
}

@compute @workgroup_size(64)
fn t_sphere_contact(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= count.x) { return; }
    let c = sphere_contact(arg(i, 0u), arg(i, 1u), arg(i, 2u), arg(i, 3u), arg(i, 4u), arg(i, 5u), cases[i]);
    if (c.touching) {
        put_contact(i, c);
    } else {
        put(i, 4u, vec4<f32>(0.0));
    }
}

@compute @workgroup_size(64)
fn t_wall_contact(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= count.x) { return; }
    let n = arg(i, 3u);
    put_contact(i, wall_contact(arg(i, 0u), arg(i, 1u), arg(i, 2u), n.xyz, n.w));
}

@compute @workgroup_size(64)
fn t_damping_coefficient(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= count.x) { return; }
    let a = arg(i, 0u);
    put(i, 0u, vec4<f32>(damping_coefficient(a.x, cases[i], a.y, a.z), 0.0, 0.0, 0.0));
}

@compute @workgroup_size(64)
fn t_normal_dashpot(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= count.x) { return; }
    let a = arg(i, 0u);
    put(i, 0u, vec4<f32>(normal_dashpot(a.x, a.y, a.z, cases[i]), 0.0, 0.0, 0.0));
}

@compute @workgroup_size(64)
fn t_normal_elastic(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= count.x) { return; }
    put(i, 0u, normal_elastic(contact_arg(i, 0u), cases[i], coeffs[i]));
}

@compute @workgroup_size(64)
fn t_normal_force(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= count.x) { return; }
    let n = normal_force(contact_arg(i, 0u), cases[i], coeffs[i]);
    put(i, 0u, vec4<f32>(n.force, n.stiffness, n.radius, n.load));
}

@compute @workgroup_size(64)
fn t_rotate_into_plane(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= count.x) { return; }
    put(i, 0u, vec4<f32>(rotate_into_plane(arg(i, 0u).xyz, arg(i, 1u).xyz), 0.0));
}

@compute @workgroup_size(64)
fn t_cap_force(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= count.x) { return; }
    let a = arg(i, 0u);
    put(i, 0u, cap_force(a.xyz, a.w));
}

@compute @workgroup_size(64)
fn t_back_solve(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= count.x) { return; }
    let a = arg(i, 0u);
    let b = arg(i, 1u);
    put(i, 0u, vec4<f32>(back_solve(a.xyz, b.xyz, a.w, b.w), 0.0));
}

@compute @workgroup_size(64)
fn t_tangential_coefficients(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= count.x) { return; }
    put(i, 0u, vec4<f32>(tangential_coefficients(contact_arg(i, 0u), cases[i], coeffs[i], arg(i, 4u).x), 0.0, 0.0));
}

@compute @workgroup_size(64)
fn t_tangential_viscous(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= count.x) { return; }
    let a = arg(i, 0u);
    let b = arg(i, 1u);
    put(i, 0u, vec4<f32>(tangential_viscous(a.xyz, a.w, b.x, coeffs[i]), 0.0));
}

@compute @workgroup_size(64)
fn t_tangential_history(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= count.x) { return; }
    let n = arg(i, 0u);
    let vt = arg(i, 1u);
    let s = arg(i, 2u);
    var h = arg(i, 3u).xyz;
    let f = tangential_history(n.xyz, vt.xyz, vt.w, s.x, s.y, cases[i], coeffs[i], &h);
    put(i, 0u, vec4<f32>(f, 0.0));
    put(i, 1u, vec4<f32>(h, 0.0));
}

@compute @workgroup_size(64)
fn t_rolling_resistance(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= count.x) { return; }
    let a = arg(i, 4u);
    var hr = arg(i, 5u).xyz;
    let t = rolling_resistance(contact_arg(i, 0u), Normal(a.x, a.y, a.z, a.w), cases[i], coeffs[i], &hr);
    put(i, 0u, vec4<f32>(t, 0.0));
    put(i, 1u, vec4<f32>(hr, 0.0));
}

@compute @workgroup_size(64)
fn t_twisting_resistance(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= count.x) { return; }
    let a = arg(i, 4u);
    let b = arg(i, 5u);
    var tw = b.z;
    let t = twisting_resistance(contact_arg(i, 0u), Normal(a.x, a.y, a.z, a.w), b.x, b.y, cases[i], coeffs[i], &tw);
    put(i, 0u, vec4<f32>(t, 0.0));
    put(i, 1u, vec4<f32>(tw, 0.0, 0.0, 0.0));
}

@compute @workgroup_size(64)
fn t_contact_force(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= count.x) { return; }
    var h = history_arg(i);
    let ft = contact_force(contact_arg(i, 0u), cases[i], coeffs[i], &h);
    put(i, 0u, vec4<f32>(ft.force, 0.0));
    put(i, 1u, vec4<f32>(ft.torque, 0.0));
    put(i, 2u, vec4<f32>(h.tangential, h.twist));
    put(i, 3u, vec4<f32>(h.rolling, 0.0));
}

@compute @workgroup_size(64)
fn t_integrate_sphere(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= count.x) { return; }
    var p = arg(i, 0u);
    var v = arg(i, 1u);
    integrate_sphere(&p, &v, cases[i]);
    put(i, 0u, p);
    put(i, 1u, v);
}

@compute @workgroup_size(64)
fn t_integrate_dem(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= count.x) { return; }
    var p = arg(i, 0u);
    var v = arg(i, 1u);
    var w = arg(i, 2u);
    integrate_dem(&p, &v, &w, arg(i, 3u).xyz, arg(i, 4u).xyz, cases[i]);
    put(i, 0u, p);
    put(i, 1u, v);
    put(i, 2u, w);
}

// Cohesion: argument 0 is (δ, R*, force, elastic); the contact for
// `cohesive_force` and `holds` is arguments 1..4.
@compute @workgroup_size(64)
fn t_jkr(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= count.x) { return; }
    let a = arg(i, 0u);
    let k = coeffs[i];
    let radius = jkr_radius(a.x, a.y, k);
    put(i, 0u, vec4<f32>(jkr_break(a.y, k), radius, jkr_force(radius, a.y, k), 0.0));
}

@compute @workgroup_size(64)
fn t_cohesive_force(@builtin(global_invocation_id) g: vec3<u32>) {
    let i = g.x;
    if (i >= count.x) { return; }
    let a = arg(i, 0u);
    let c = contact_arg(i, 1u);
    let fl = cohesive_force(a.z, a.w, c, cases[i], coeffs[i]);
    let held = holds(c, cases[i], coeffs[i], a.x > 0.0);
    put(i, 0u, vec4<f32>(fl, select(0.0, 1.0, held), select(0.0, 1.0, is_jkr(cases[i], coeffs[i]))));
}
