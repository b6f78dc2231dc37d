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
    // 0 hooke, 1 hertz.
    normal_model: u32,
    // 0 viscous, 1 history.
    tangential_model: u32,
    // 0 closing, 1 always, 2 no-tension.
    damping_mode: u32,
    // 0 absolute (N·s/m), 1 per unit effective mass, 2 ratio ζ.
    damping_form: u32,
    tangential_stiffness: f32,
    youngs: f32,
    poisson: f32,
    rolling_friction: f32,
    rolling_stiffness: f32,
    rolling_damping: f32,
    contact_slots: u32,
    // Bit 1 x, bit 2 z; `period` in Rust.
    periodic: u32,
    period_x: f32,
    period_z: f32,
    twisting_friction: f32,
    twisting_stiffness: f32,
    twisting_damping: f32,
    // 0 none, 1 jkr, 2 dmt, 3 sjkr.
    cohesion_model: u32,
    surface_energy: f32,
    cohesion_energy_density: f32,
    // How far beyond touching detection looks (JKR contacts in tension).
    cohesion_reach: f32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

// Mirrors `sim::physics::min_image`: floor(x + 0.5), not round (which
// rounds half to even here and half away from zero in Rust).
fn min_image(d: vec3<f32>, p: SimParams) -> vec3<f32> {
    var m = d;
    if ((p.periodic & 1u) != 0u) {
        m.x = m.x - p.period_x * floor(m.x / p.period_x + 0.5);
    }
    if ((p.periodic & 2u) != 0u) {
        m.z = m.z - p.period_z * floor(m.z / p.period_z + 0.5);
    }
    return m;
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

// One step's counters (a slot of `gpu::batch::BatchStats`'s buffer, bound
// at a dynamic offset): the spheres touching another; the status word, 1
// when a sphere's state is not finite, bit 31 (with the most contacts at
// one sphere, up to 255, in bits 0-7) when a sphere's contacts overflow
// its table; and the highest id of a sphere that overflowed (a word of its
// own: every id fits, where 23 bits of the status word stopped at
// 8,388,607). One binding for all three: browsers give a shader stage as
// few as 8 or 10 storage buffers.
struct StepCounters {
    colliding: atomic<u32>,
    status: atomic<u32>,
    overflow_sphere: atomic<u32>,
}

// Invocations per workgroup; set per pipeline from `SimParams::workgroup_size`.
override WORKGROUP_SIZE: u32 = 64u;

// False for NaN and ±inf (every comparison with NaN is false). The largest
// finite f32 as a hex literal: exact, where the decimal 3.4028235e38 is
// just above it and Chrome's WGSL compiler (Tint) refuses it.
fn finite4(x: vec4<f32>) -> bool {
    return all(abs(x) <= vec4<f32>(0x1.fffffep+127f));
}

// Linear index of a workgroup in a 2D dispatch grid of `groups_x` columns.
fn group_index(wid: vec3<u32>, d: Dispatch) -> u32 {
    return wid.x + wid.y * d.groups_x;
}

// Same arithmetic, same order, as `sim::integrate::integrate_sphere`.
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

// The rest mirrors `sim::contact`, function by function, same names,
// same order of operations (see that module for the formulas and signs;
// `tests/contact_mirror.rs` runs each pair of twins on the same inputs).

// Mirrors `sim::contact::PairCoeffs` (64 bytes).
struct PairCoeffs {
    stiffness: f32,
    tangential_stiffness: f32,
    e_star: f32,
    g_star: f32,
    damping: f32,
    tangential_damping: f32,
    friction: f32,
    rolling_friction: f32,
    rolling_stiffness: f32,
    rolling_damping: f32,
    twisting_friction: f32,
    twisting_stiffness: f32,
    twisting_damping: f32,
    surface_energy: f32,
    cohesion_energy_density: f32,
    _pad: f32,
}

// Mirrors `sim::contact::PairTable::uniform_bytes`: the header, then
// `types × bodies` entries (row i: a sphere of type i against each body;
// body `types` is the ground and the walls), padded to
// `sim::contact::pair::TABLE_ENTRIES` = 31 × 31.
struct PairTable {
    types: u32,
    bodies: u32,
    // 1 when contacts keep history (`sim::contact::PairTable::history`).
    history: u32,
    _pad: u32,
    entries: array<PairCoeffs, 961>,
}

struct Contact {
    n: vec3<f32>,
    overlap: f32,
    r_eff: f32,
    m_eff: f32,
    lever: f32,
    v_rel: vec3<f32>,
    w_rel: vec3<f32>,
    rel_rot: vec3<f32>,
    // `sphere_contact` only: false when the spheres do not overlap.
    touching: bool,
}

struct History {
    tangential: vec3<f32>,
    rolling: vec3<f32>,
    // Relative twist about the normal, rad; in the tangential entry's w.
    twist: f32,
}

struct Normal {
    force: f32,
    stiffness: f32,
    radius: f32,
    // What caps friction, rolling and twisting.
    load: f32,
}

// The type of a sphere whose omega.w is `w`, clamped into a table of
// `types` types (`sim::contact::PairTable::type_of`).
fn type_of(w: f32, types: u32) -> u32 {
    return min(u32(max(w, 0.0)), types - 1u);
}

fn sphere_contact(pa: vec4<f32>, va: vec4<f32>, wa: vec4<f32>, pb: vec4<f32>, vb: vec4<f32>, wb: vec4<f32>, p: SimParams) -> Contact {
    var c: Contact;
    let d = min_image(pa.xyz - pb.xyz, p);
    let reach = pa.w + pb.w;
    let d2 = dot(d, d);
    let limit = reach + p.cohesion_reach;
    c.touching = d2 <= limit * limit;
    if (!c.touching) {
        return c;
    }
    let dist = sqrt(d2);
    c.n = vec3<f32>(0.0, 1.0, 0.0);
    if (dist > 0.0) {
        c.n = d / dist;
    }
    c.overlap = reach - dist;
    if (d2 <= reach * reach) {
        c.overlap = max(c.overlap, 0.0);
    }
    let la = pa.w - 0.5 * c.overlap;
    let lb = pb.w - 0.5 * c.overlap;
    c.r_eff = pa.w * pb.w / reach;
    c.m_eff = va.w * vb.w / (va.w + vb.w);
    c.lever = la;
    c.v_rel = va.xyz - vb.xyz;
    c.w_rel = wa.xyz * la + wb.xyz * lb;
    c.rel_rot = wa.xyz - wb.xyz;
    return c;
}

fn wall_contact(pa: vec4<f32>, va: vec4<f32>, wa: vec4<f32>, n: vec3<f32>, overlap: f32) -> Contact {
    var c: Contact;
    let la = pa.w - overlap;
    c.n = n;
    c.overlap = overlap;
    c.r_eff = pa.w;
    c.m_eff = va.w;
    c.lever = la;
    c.v_rel = va.xyz;
    c.w_rel = wa.xyz * la;
    c.rel_rot = wa.xyz;
    c.touching = true;
    return c;
}

// Mirrors `sim::contact::damping`.
fn damping_coefficient(value: f32, p: SimParams, k: f32, m_eff: f32) -> f32 {
    if (p.damping_form == 1u) {
        return value * m_eff;
    }
    if (p.damping_form == 2u) {
        return 2.0 * value * sqrt(k * m_eff);
    }
    return value;
}

fn normal_dashpot(elastic: f32, gamma: f32, vn: f32, p: SimParams) -> f32 {
    if (p.damping_mode == 0u) {
        if (vn < 0.0) {
            return elastic - gamma * vn;
        }
        return elastic;
    }
    if (p.damping_mode == 2u) {
        return max(elastic - gamma * vn, 0.0);
    }
    return elastic - gamma * vn;
}

// Mirrors `sim::contact::cohesion`.
const PI: f32 = 3.14159265358979323846;
const JKR_STEPS: u32 = 16u;

fn jkr_c(k: PairCoeffs) -> f32 {
    return sqrt(4.0 * PI * k.surface_energy / k.e_star);
}

fn cube_root(x: f32) -> f32 {
    return pow(x, 1.0 / 3.0);
}

fn jkr_root_min(c: f32, r_eff: f32) -> f32 {
    return cube_root(0.25 * c * r_eff);
}

fn jkr_break(r_eff: f32, k: PairCoeffs) -> f32 {
    if (k.surface_energy <= 0.0) {
        return 0.0;
    }
    let c = jkr_c(k);
    return -0.75 * c * jkr_root_min(c, r_eff);
}

fn jkr_radius(delta: f32, r_eff: f32, k: PairCoeffs) -> f32 {
    let c = jkr_c(k);
    var s = sqrt(sqrt(2.0 * r_eff * max(delta, 0.0)));
    s = max(s, 2.0 * jkr_root_min(c, r_eff));
    for (var i = 0u; i < JKR_STEPS; i++) {
        let s3 = s * s * s;
        let f = s3 * s / r_eff - c * s - delta;
        let slope = 4.0 * s3 / r_eff - c;
        if (slope > 0.0) {
            s = s - f / slope;
        }
    }
    return s * s;
}

fn jkr_force(a: f32, r_eff: f32, k: PairCoeffs) -> f32 {
    let a3 = a * a * a;
    return 4.0 / 3.0 * k.e_star * a3 / r_eff - sqrt(16.0 * PI * k.surface_energy * k.e_star * a3);
}

fn is_jkr(p: SimParams, k: PairCoeffs) -> bool {
    return p.cohesion_model == 1u && k.surface_energy > 0.0;
}

// (force with cohesion, load).
fn cohesive_force(force: f32, elastic: f32, c: Contact, p: SimParams, k: PairCoeffs) -> vec2<f32> {
    if (p.cohesion_model == 1u && k.surface_energy > 0.0) {
        let pulloff = 3.0 * PI * k.surface_energy * c.r_eff;
        return vec2<f32>(force, abs(elastic + 2.0 * pulloff));
    }
    if (p.cohesion_model == 2u && k.surface_energy > 0.0) {
        let pulloff = 4.0 * PI * k.surface_energy * c.r_eff;
        return vec2<f32>(force - pulloff, abs(elastic + pulloff));
    }
    if (p.cohesion_model == 3u) {
        return vec2<f32>(force - k.cohesion_energy_density * (2.0 * PI * c.r_eff * c.overlap), abs(force));
    }
    return vec2<f32>(force, abs(force));
}

fn holds(c: Contact, p: SimParams, k: PairCoeffs, existed: bool) -> bool {
    return c.overlap >= 0.0 || (existed && is_jkr(p, k) && c.overlap > jkr_break(c.r_eff, k));
}

// Mirrors `sim::contact::normal`: (elastic force, secant stiffness,
// dashpot stiffness, contact radius).
fn normal_elastic(c: Contact, p: SimParams, k: PairCoeffs) -> vec4<f32> {
    if (p.normal_model == 1u) {
        if (is_jkr(p, k)) {
            let a = jkr_radius(c.overlap, c.r_eff, k);
            let kn = 4.0 / 3.0 * k.e_star * a;
            return vec4<f32>(jkr_force(a, c.r_eff, k), kn, 5.0 / 3.0 * k.e_star * a, a);
        }
        let a = sqrt(c.r_eff * c.overlap);
        let kn = 4.0 / 3.0 * k.e_star * a;
        return vec4<f32>(kn * c.overlap, kn, 5.0 / 3.0 * k.e_star * a, a);
    }
    return vec4<f32>(k.stiffness * c.overlap, k.stiffness, k.stiffness, sqrt(c.r_eff * c.overlap));
}

fn normal_force(c: Contact, p: SimParams, k: PairCoeffs) -> Normal {
    let e = normal_elastic(c, p, k);
    let gamma = damping_coefficient(k.damping, p, e.z, c.m_eff);
    let vn = dot(c.v_rel, c.n);
    let fl = cohesive_force(normal_dashpot(e.x, gamma, vn, p), e.x, c, p, k);
    return Normal(fl.x, e.y, e.w, fl.y);
}

// Mirrors `sim::contact::tangential`.
fn rotate_into_plane(h: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    let hn = dot(h, n);
    if (hn == 0.0) {
        return h;
    }
    let old2 = dot(h, h);
    let projected = h - n * hn;
    let new2 = dot(projected, projected);
    if (new2 > 0.0) {
        return projected * sqrt(old2 / new2);
    }
    return vec3<f32>(0.0);
}

// The force scaled down to `cap` when longer; w = 1 when it was.
fn cap_force(f: vec3<f32>, cap: f32) -> vec4<f32> {
    let f2 = dot(f, f);
    if (f2 > cap * cap) {
        return vec4<f32>(f * (cap / sqrt(f2)), 1.0);
    }
    return vec4<f32>(f, 0.0);
}

fn back_solve(force: vec3<f32>, v: vec3<f32>, gamma: f32, k: f32) -> vec3<f32> {
    if (k > 0.0) {
        return (force + v * gamma) * (-1.0 / k);
    }
    return vec3<f32>(0.0);
}

// (kt, γt).
fn tangential_coefficients(c: Contact, p: SimParams, k: PairCoeffs, a: f32) -> vec2<f32> {
    var kt = k.tangential_stiffness;
    var kd = k.tangential_stiffness;
    if (p.normal_model == 1u) {
        kt = 8.0 * k.g_star * a;
        kd = 5.0 / 6.0 * kt;
    }
    return vec2<f32>(kt, damping_coefficient(k.tangential_damping, p, kd, c.m_eff));
}

fn tangential_viscous(vt: vec3<f32>, fn_abs: f32, gamma_t: f32, k: PairCoeffs) -> vec3<f32> {
    return cap_force(vt * -gamma_t, k.friction * fn_abs).xyz;
}

fn tangential_history(n: vec3<f32>, vt: vec3<f32>, fn_abs: f32, kt: f32, gamma_t: f32, p: SimParams, k: PairCoeffs, h: ptr<function, vec3<f32>>) -> vec3<f32> {
    let spring = rotate_into_plane(*h, n) + vt * p.dt;
    let trial = spring * -kt - vt * gamma_t;
    let capped = cap_force(trial, k.friction * fn_abs);
    if (capped.w != 0.0) {
        *h = back_solve(capped.xyz, vt, gamma_t, kt);
    } else {
        *h = spring;
    }
    return capped.xyz;
}

// Mirrors `sim::contact::rolling`.
fn rolling_resistance(c: Contact, normal: Normal, p: SimParams, k: PairCoeffs, hr: ptr<function, vec3<f32>>) -> vec3<f32> {
    let v_roll = cross(c.rel_rot, c.n) * c.r_eff;
    var kr = k.rolling_stiffness;
    if (!(kr > 0.0)) {
        kr = 2.25 * k.rolling_friction * k.rolling_friction * normal.stiffness;
    }
    let spring = rotate_into_plane(*hr, c.n) + v_roll * p.dt;
    let trial = spring * -kr - v_roll * k.rolling_damping;
    let capped = cap_force(trial, k.rolling_friction * normal.load);
    if (capped.w != 0.0) {
        *hr = back_solve(capped.xyz, v_roll, k.rolling_damping, kr);
    } else {
        *hr = spring;
    }
    return cross(c.n, capped.xyz) * c.r_eff;
}

// Mirrors `sim::contact::twisting`.
fn twisting_resistance(c: Contact, normal: Normal, kt: f32, gamma_t: f32, p: SimParams, k: PairCoeffs, twist: ptr<function, f32>) -> vec3<f32> {
    let a2 = normal.radius * normal.radius;
    var ktw = k.twisting_stiffness;
    if (!(ktw > 0.0)) {
        ktw = 0.5 * kt * a2;
    }
    var gamma = k.twisting_damping;
    if (!(gamma > 0.0)) {
        gamma = 0.5 * gamma_t * a2;
    }
    let rate = dot(c.rel_rot, c.n);
    let spring = *twist + rate * p.dt;
    let trial = -ktw * spring - gamma * rate;
    let limit = k.twisting_friction * normal.radius * normal.load;
    var torque = trial;
    if (abs(trial) > limit) {
        torque = select(-limit, limit, trial >= 0.0);
        if (ktw > 0.0) {
            *twist = -(torque + gamma * rate) / ktw;
        } else {
            *twist = 0.0;
        }
    } else {
        *twist = spring;
    }
    return c.n * torque;
}

// Force on the receiver (.force) and torque (.torque); history updated.
struct ForceTorque {
    force: vec3<f32>,
    torque: vec3<f32>,
}

fn contact_force(c: Contact, p: SimParams, k: PairCoeffs, h: ptr<function, History>) -> ForceTorque {
    let normal = normal_force(c, p, k);
    let vn = dot(c.v_rel, c.n);
    let vt = c.v_rel - c.n * vn - cross(c.w_rel, c.n);
    let fn_abs = normal.load;
    let coeff = tangential_coefficients(c, p, k, normal.radius);
    var ft: vec3<f32>;
    if (p.tangential_model == 1u) {
        var ht = (*h).tangential;
        ft = tangential_history(c.n, vt, fn_abs, coeff.x, coeff.y, p, k, &ht);
        (*h).tangential = ht;
    } else {
        ft = tangential_viscous(vt, fn_abs, coeff.y, k);
    }
    var torque = cross(c.n, ft) * -c.lever;
    if (k.rolling_friction > 0.0) {
        var hr = (*h).rolling;
        torque = torque + rolling_resistance(c, normal, p, k, &hr);
        (*h).rolling = hr;
    }
    if (k.twisting_friction > 0.0) {
        var tw = (*h).twist;
        torque = torque + twisting_resistance(c, normal, coeff.x, coeff.y, p, k, &tw);
        (*h).twist = tw;
    }
    return ForceTorque(c.n * normal.force + ft, torque);
}

// Semi-implicit Euler under force, torque and gravity; I = 2/5·m·r².
fn integrate_dem(position: ptr<function, vec4<f32>>, velocity: ptr<function, vec4<f32>>, omega: ptr<function, vec4<f32>>, force: vec3<f32>, torque: vec3<f32>, p: SimParams) {
    let m = (*velocity).w;
    let r = (*position).w;
    let v = (*velocity).xyz + (force / m + p.gravity) * p.dt;
    let c = min_image((*position).xyz + v * p.dt, p);
    let inertia = 0.4 * m * r * r;
    let w = (*omega).xyz + torque / inertia * p.dt;
    *position = vec4<f32>(c, r);
    *velocity = vec4<f32>(v, m);
    *omega = vec4<f32>(w, (*omega).w);
}
