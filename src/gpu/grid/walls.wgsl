// Walls of any analytic shape (`[[walls]]`) in `gpu-grid`'s detection,
// mirroring `sim::geometry`: each wall's shape in its own frame
// (`Shape::touches`: plane, block, ball, cylinder or cone, from either
// side), placed at the step's time by its pose (`Pose`: uploaded per step
// by `gpu::grid::walls`, so a wall is where f64 arithmetic on the time put
// it, as on the CPU), moved along its normal by its servo, and its
// contacts summed through the sphere's contact table as the ground's are
// (`SphereContacts::add_walls`). The reactions are summed per wall into
// the step's counters as 64-bit fixed point (two u32 atomics a value, the
// carry found from the low word's old value): integer sums, so the loads
// are the same whatever order the spheres come in.

const MAX_WALLS: u32 = 64u;
// `sim::geometry::FIRST_WALL_ID`: a wall's facet's history id counts down
// from it.
const FIRST_WALL_ID: u32 = 0xffffffefu;
// Words of one wall's load in the counters (`gpu::grid::walls::LOAD_WORDS`):
// force xyz and torque xyz as (low, high) pairs, the contact count, the
// servo's shift and speed (f32 bits), one spare.
const LOAD_WORDS: u32 = 16u;

// Mirrors `gpu::grid::walls::WallRecord`.
struct WallRecord {
    // x: kind (0 plane, 1 block, 2 ball, 3 frustum, 4 mesh) + 16·side (0 in, 1
    // out) + 256·flags (1 caps, 2 cylinder, 4 lo end finite, 8 hi end
    // finite); y: its pair-table body; z: its first history id; w: 1 with
    // a servo.
    info: vec4<u32>,
    // Plane: a point; block: lo; ball: centre, radius; frustum: centre, lo.
    a: vec4<f32>,
    // Plane: the normal; block: hi; frustum: the axis, hi.
    b: vec4<f32>,
    // Frustum: the radius at lo and at hi. Mesh (as bits): its first row
    // in `mesh_rows` and where its bin starts, bin items and edge ends
    // start, in words (`walls_mesh.wgsl`).
    c: vec4<f32>,
    // The point torques are taken about.
    about: vec4<f32>,
    // Servo: the target force, the fastest speed, the gain.
    servo: vec4<f32>,
}

// Mirrors `gpu::grid::walls::WallSet`.
struct WallSet {
    // x: walls; y: 1 when some wall has a servo.
    head: vec4<u32>,
    // Fixed-point scales of the force and the torque sums, dt, and the
    // cosine of a mesh's crease angle (`mesh::CREASE_DEGREES`).
    scales: vec4<f32>,
    // Each wall's servo shift along its normal (m) and speed (m/s), copied
    // in from `servo_state` after each step's servo pass.
    servo: array<vec4<f32>, MAX_WALLS>,
    walls: array<WallRecord, MAX_WALLS>,
}

// Mirrors `gpu::grid::walls::WallPose` (`sim::geometry::Pose`).
struct WallPose {
    rotation: vec4<f32>,
    // xyz: the rotation's centre; w: 1 when the wall is there.
    centre: vec4<f32>,
    offset: vec4<f32>,
    velocity: vec4<f32>,
    spin: vec4<f32>,
}

struct WallPoses {
    poses: array<WallPose, MAX_WALLS>,
}

// This step's counters with the walls' loads (`StepCounters` and the
// loads after it).
struct GridCounters {
    colliding: atomic<u32>,
    status: atomic<u32>,
    overflow_sphere: atomic<u32>,
    _pad: u32,
    loads: array<atomic<u32>>,
}

@group(3) @binding(0) var<uniform> walls: WallSet;
// This step's poses, by dynamic offset.
@group(3) @binding(1) var<uniform> poses: WallPoses;
// The servo pass's own copy of `walls.servo`, which it moves on.
@group(3) @binding(2) var<storage, read_write> servo_state: array<vec4<f32>>;

// q · v (glam's `Quat::mul_vec3`, same order).
fn quat_rotate(q: vec4<f32>, v: vec3<f32>) -> vec3<f32> {
    let b = q.xyz;
    let b2 = dot(b, b);
    return v * (q.w * q.w - b2) + b * (dot(v, b) * 2.0) + cross(b, v) * (q.w * 2.0);
}

fn quat_conjugate(q: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(-q.xyz, q.w);
}

// A contact with a shape, in its frame: `sim::geometry::Touch`.
struct Touch {
    normal: vec3<f32>,
    overlap: f32,
    point: vec3<f32>,
    facet: u32,
}

// A shape has at most 6 contacts with a sphere (a box from inside).
struct Touches {
    count: u32,
    list: array<Touch, 6>,
}

// `Shape::touches`'s `report`: a contact through `facet` at distance `gap`
// along `normal` from the surface, kept if its overlap exceeds `near`.
fn report(ts: ptr<function, Touches>, facet: u32, normal: vec3<f32>, gap: f32, x: vec3<f32>, r: f32, near: f32) {
    let overlap = r - gap;
    if (overlap > near && (*ts).count < 6u) {
        (*ts).list[(*ts).count] = Touch(normal, overlap, x - normal * gap, facet);
        (*ts).count += 1u;
    }
}

fn axis_vector(a: u32) -> vec3<f32> {
    var e = vec3<f32>(0.0);
    e[a] = 1.0;
    return e;
}

// glam's `Vec3::any_orthonormal_vector` (signum of ±0 taken as +1).
fn any_orthonormal(v: vec3<f32>) -> vec3<f32> {
    let sign = select(-1.0, 1.0, v.z >= 0.0);
    let a = -1.0 / (sign + v.z);
    let b = v.x * v.y * a;
    return vec3<f32>(b, sign + v.y * v.y * a, -v.y);
}

fn block_touches(w: WallRecord, out: bool, x: vec3<f32>, r: f32, near: f32, ts: ptr<function, Touches>) {
    let lo = w.a.xyz;
    let hi = w.b.xyz;
    if (!out) {
        for (var a = 0u; a < 3u; a++) {
            let e = axis_vector(a);
            report(ts, 2u * a, e, x[a] - lo[a], x, r, near);
            report(ts, 2u * a + 1u, -e, hi[a] - x[a], x, r, near);
        }
        return;
    }
    let q = clamp(x, lo, hi);
    let d = x - q;
    let dist = length(d);
    if (dist > 0.0) {
        report(ts, 0u, d / dist, dist, x, r, near);
        return;
    }
    // The centre is inside the box: out through the nearest face.
    var best_axis = 0u;
    var below = true;
    var depth = 0x1.fffffep+127f;
    for (var a = 0u; a < 3u; a++) {
        let dl = x[a] - lo[a];
        if (dl < depth) {
            best_axis = a;
            below = true;
            depth = dl;
        }
        let dh = hi[a] - x[a];
        if (dh < depth) {
            best_axis = a;
            below = false;
            depth = dh;
        }
    }
    let e = axis_vector(best_axis);
    report(ts, 0u, select(e, -e, below), -depth, x, r, near);
}

// The frustum's side: its unit direction (from lo to hi) in (ρ, h) and
// its length (`Frustum::side`).
fn frustum_side(w: WallRecord, cylinder: bool) -> vec3<f32> {
    if (cylinder) {
        return vec3<f32>(0.0, 1.0, w.b.w - w.a.w);
    }
    let dr = w.c.y - w.c.x;
    let dh = w.b.w - w.a.w;
    let len = sqrt(dr * dr + dh * dh);
    return vec3<f32>(dr / len, dh / len, len);
}

fn frustum_touches(w: WallRecord, out: bool, flags: u32, x: vec3<f32>, r: f32, near: f32, ts: ptr<function, Touches>) {
    let centre = w.a.xyz;
    let axis = w.b.xyz;
    let lo = w.a.w;
    let hi = w.b.w;
    let r_lo = w.c.x;
    let r_hi = w.c.y;
    let caps = (flags & 1u) != 0u;
    let cylinder = (flags & 2u) != 0u;
    let d = x - centre;
    let h = dot(d, axis);
    let radial = d - axis * h;
    let rho = length(radial);
    var e: vec3<f32>;
    if (rho > 0.0) {
        e = radial / rho;
    } else {
        e = any_orthonormal(axis);
    }
    let side = frustum_side(w, cylinder);
    let tr = side.x;
    let th = side.y;
    let len = side.z;
    if (!out) {
        // `Frustum::inside`.
        let dr = rho - r_lo;
        let dh = h - lo;
        var below: bool;
        var above: bool;
        var gap: f32;
        if (cylinder) {
            below = h < lo;
            above = h > hi;
            gap = r_lo - rho;
        } else {
            let u = dr * tr + dh * th;
            below = u < 0.0;
            above = u > len;
            gap = -dr * th + dh * tr;
        }
        if (!(below || above)) {
            report(ts, 0u, e * -th + axis * tr, gap, x, r, near);
        } else if (!caps) {
            // Beyond an open end: its rim, a circle edge.
            var facet = 2u;
            var er = r_hi;
            var eh = hi;
            if (below) {
                facet = 1u;
                er = r_lo;
                eh = lo;
            }
            let vr = rho - er;
            let vh = h - eh;
            let dist = length(vec2<f32>(vr, vh));
            var n = vec2<f32>(-th, tr);
            if (dist > 0.0) {
                n = vec2<f32>(vr / dist, vh / dist);
            }
            report(ts, facet, e * n.x + axis * n.y, dist, x, r, near);
        }
        if (caps) {
            if (rho <= r_lo) {
                report(ts, 1u, axis, h - lo, x, r, near);
            }
            if (rho <= r_hi) {
                report(ts, 2u, -axis, hi - h, x, r, near);
            }
        }
        return;
    }
    // `Frustum::outside`: the closest point of the side and the end discs.
    var radius_at = r_lo;
    if (!cylinder) {
        radius_at = r_lo + (r_hi - r_lo) * ((h - lo) / (hi - lo));
    }
    let inside = h >= lo && h <= hi && rho <= radius_at;
    var side_point: vec2<f32>;
    if (cylinder) {
        side_point = vec2<f32>(r_lo, clamp(h, lo, hi));
    } else {
        let u = clamp((rho - r_lo) * tr + (h - lo) * th, 0.0, len);
        side_point = vec2<f32>(r_lo + tr * u, lo + th * u);
    }
    var best_n = vec2<f32>(0.0);
    var best = 0x1.fffffep+127f;
    for (var piece = 0u; piece < 3u; piece++) {
        var q: vec2<f32>;
        var normal_out: vec2<f32>;
        if (piece == 0u) {
            q = side_point;
            normal_out = vec2<f32>(th, -tr);
        } else if (piece == 1u) {
            if ((flags & 4u) == 0u) {
                continue;
            }
            q = vec2<f32>(min(rho, r_lo), lo);
            normal_out = vec2<f32>(0.0, -1.0);
        } else {
            if ((flags & 8u) == 0u) {
                continue;
            }
            q = vec2<f32>(min(rho, r_hi), hi);
            normal_out = vec2<f32>(0.0, 1.0);
        }
        let v = vec2<f32>(rho - q.x, h - q.y);
        let dist = length(v);
        if (dist < best) {
            if (inside || dist == 0.0) {
                best_n = normal_out;
            } else {
                best_n = v / dist;
            }
            best = dist;
        }
    }
    report(ts, 0u, e * best_n.x + axis * best_n.y, select(best, -best, inside), x, r, near);
}

// `Shape::touches` of wall `w` for a sphere at `x` (its frame) of radius
// `r`.
fn shape_touches(w: WallRecord, x: vec3<f32>, r: f32, near: f32, ts: ptr<function, Touches>) {
    let kind = w.info.x & 15u;
    let out = ((w.info.x >> 4u) & 1u) == 1u;
    let flags = w.info.x >> 8u;
    switch kind {
        case 0u: {
            report(ts, 0u, w.b.xyz, dot(x - w.a.xyz, w.b.xyz), x, r, near);
        }
        case 1u: {
            block_touches(w, out, x, r, near, ts);
        }
        case 2u: {
            let d = x - w.a.xyz;
            let dist = length(d);
            var n = vec3<f32>(0.0, 1.0, 0.0);
            if (dist > 0.0) {
                n = d / dist;
            }
            if (out) {
                report(ts, 0u, n, dist - w.a.w, x, r, near);
            } else {
                report(ts, 0u, -n, w.a.w - dist, x, r, near);
            }
        }
        case 3u: {
            frustum_touches(w, out, flags, x, r, near, ts);
        }
        default: {
            mesh_touches(w, x, r, near, ts);
        }
    }
}

// Adds `v` × `scale` (truncated to an integer) to the 64-bit sum at words
// `at`, `at + 1` of the loads.
fn add_fixed(at: u32, v: f32, scale: f32) {
    let a = min(abs(v) * scale, 4.0e18);
    let high = floor(a / 4294967296.0);
    var lo = u32(a - high * 4294967296.0);
    var hi = u32(high);
    if (v < 0.0) {
        // Two's complement of (hi, lo).
        let borrow = select(0u, 1u, lo == 0u);
        lo = ~lo + 1u;
        hi = ~hi + borrow;
    }
    if (lo == 0u && hi == 0u) {
        return;
    }
    let old = atomicAdd(&counters.loads[at], lo);
    let carry = select(0u, 1u, old + lo < old);
    let up = hi + carry;
    if (up != 0u) {
        atomicAdd(&counters.loads[at + 1u], up);
    }
}

// The force and torque a contact puts on wall `k`, times `share`: 1 for
// an own sphere, 0 for a ghost (a distributed run's; its owner counts it).
// A product, not a branch: lavapipe leaks on some branch shapes.
fn add_load(k: u32, force: vec3<f32>, torque: vec3<f32>, share: u32) {
    let base = k * LOAD_WORDS;
    let f = f32(share);
    for (var c = 0u; c < 3u; c++) {
        add_fixed(base + 2u * c, f * force[c], walls.scales.x);
        add_fixed(base + 6u + 2u * c, f * torque[c], walls.scales.y);
    }
    atomicAdd(&counters.loads[base + 12u], share);
}

// The offset and velocity of wall `k`'s frame with its servo's shift.
fn servo_moved(k: u32, w: WallRecord, pose: WallPose) -> array<vec3<f32>, 2> {
    var offset = pose.offset.xyz;
    var velocity = pose.velocity.xyz;
    if (w.info.w != 0u) {
        let n = quat_rotate(pose.rotation, w.b.xyz);
        let s = walls.servo[k];
        offset = offset + n * s.x;
        velocity = velocity + n * s.y;
    }
    return array<vec3<f32>, 2>(offset, velocity);
}

// `SphereContacts::add_walls`: every wall there at this step, its
// contacts' reactions into its load.
fn add_walls(acc: ptr<function, SphereContacts>, share: u32) {
    let count = walls.head.x;
    let pos = (*acc).position;
    let near = -params.cohesion_reach;
    for (var k = 0u; k < count; k++) {
        let pose = poses.poses[k];
        if (pose.centre.w == 0.0) {
            continue;
        }
        let w = walls.walls[k];
        let moved = servo_moved(k, w, pose);
        let offset = moved[0];
        let centre = pose.centre.xyz;
        let q = pose.rotation;
        let x = quat_rotate(quat_conjugate(q), pos.xyz - centre - offset) + centre;
        var ts: Touches;
        ts.count = 0u;
        shape_touches(w, x, pos.w, near, &ts);
        if (ts.count == 0u) {
            continue;
        }
        let kc = pair_coeffs((*acc).ty, w.info.y);
        for (var j = 0u; j < ts.count; j++) {
            let t = ts.list[j];
            let normal = quat_rotate(q, t.normal);
            let point = quat_rotate(q, t.point - centre) + centre + offset;
            let v_wall = moved[1] + cross(pose.spin.xyz, point - centre - offset);
            var c = wall_contact(pos, (*acc).velocity, (*acc).omega, normal, t.overlap);
            c.v_rel = c.v_rel - v_wall;
            c.rel_rot = c.rel_rot - pose.spin.xyz;
            let id = FIRST_WALL_ID - (w.info.z + t.facet);
            if (t.overlap < 0.0 && !holds(c, params, kc, table_holds(acc, id))) {
                continue;
            }
            let ft = add_contact(acc, id, c, kc);
            add_load(k, -ft.force, -(cross(pos.xyz - w.about.xyz, ft.force) + ft.torque), share);
        }
    }
}

// Component `c` of wall `k`'s force sum, as a float (unscaled).
fn load_word_value(at: u32) -> f32 {
    let lo = atomicLoad(&counters.loads[at]);
    let hi = atomicLoad(&counters.loads[at + 1u]);
    return f32(bitcast<i32>(hi)) * 4294967296.0 + f32(lo);
}

// After a step's detection: each servo's speed from its wall's force, and
// its shift on by a step at it (`sim::geometry::Servos::update`), kept in
// `servo_state` and written beside the wall's load.
@compute @workgroup_size(WORKGROUP_SIZE)
fn servo_walls(@builtin(local_invocation_index) k: u32) {
    if (k >= walls.head.x) {
        return;
    }
    let w = walls.walls[k];
    if (w.info.w == 0u) {
        return;
    }
    let n = quat_rotate(poses.poses[k].rotation, w.b.xyz);
    let base = k * LOAD_WORDS;
    let f = vec3<f32>(load_word_value(base), load_word_value(base + 2u), load_word_value(base + 4u)) / walls.scales.x;
    // The spheres push the wall against its normal.
    let pushed = -dot(f, n);
    let cap = w.servo.y;
    let v = clamp(w.servo.z * (w.servo.x - pushed), -cap, cap);
    var s = servo_state[k];
    s.y = v;
    s.x = s.x + v * walls.scales.z;
    servo_state[k] = s;
    atomicStore(&counters.loads[base + 13u], bitcast<u32>(s.x));
    atomicStore(&counters.loads[base + 14u], bitcast<u32>(s.y));
}
