// Contact tables and the per-sphere contact sum, shared by the detection
// shaders of both GPU engines (prepended after `common.wgsl`). Mirrors
// `sim::summing::{TableRead, TableWrite, SphereContacts}`: each sphere
// reads its table of the previous step from `old_*`, finds each current
// contact's history by partner id (zero for a new one) and writes the
// updated entries, packed, into `new_*`; contacts that opened are not
// written. Tables are indexed by the sphere's original id, so they need no
// reordering when the grid sorts the state. The detecting shader declares
// `params: SimParams`.
//
// The tables may be larger than one storage binding may be: the spheres'
// ids are then cut into windows, each bound (as ranges of the same
// buffers) in its own bind group, and detection is dispatched once per
// window; a sphere is summed only in the dispatch of its window
// (`in_window`), and indexes its table from the window's first id.

// Slot k of a sphere's table is two vec4<u32>: (tangential.xyz, twist) and
// (rolling.xyz, partner id), the floats as their bits (`bitcast`, exact).
// The ids ride in the second word's w rather than in a buffer of their
// own, so a table is one binding: browsers give a shader stage as few as
// 8 or 10 storage buffers.
@group(2) @binding(0) var<storage, read> old_table: array<vec4<u32>>;
@group(2) @binding(1) var<storage, read_write> new_table: array<vec4<u32>>;

// Mirrors `gpu::contact::TableWindow`.
struct TableWindow {
    first: u32,
    count: u32,
    _pad0: u32,
    _pad1: u32,
}
@group(2) @binding(2) var<uniform> window: TableWindow;

// The run's pair coefficients (`sim::contact::PairTable`), beside the
// tables: a uniform, as the storage buffers a browser allows are spent.
@group(2) @binding(3) var<uniform> pairs: PairTable;

// The coefficients between a sphere of type `i` and body `j`.
fn pair_coeffs(i: u32, j: u32) -> PairCoeffs {
    return pairs.entries[i * pairs.bodies + j];
}

// Whether sphere `id` is summed in this dispatch (unsigned wrap: ids
// below the window's first are far above its count).
fn in_window(id: u32) -> bool {
    return id - window.first < window.count;
}

const EMPTY: u32 = 0xffffffffu;
const GROUND: u32 = 0xfffffffeu;
// Walls at x = +L, x = −L, z = +L, z = −L.
const WALL_X_HIGH: u32 = 0xfffffffdu;
const WALL_X_LOW: u32 = 0xfffffffcu;
const WALL_Z_HIGH: u32 = 0xfffffffbu;
const WALL_Z_LOW: u32 = 0xfffffffau;

struct SphereContacts {
    position: vec4<f32>,
    velocity: vec4<f32>,
    omega: vec4<f32>,
    // The sphere's type: its row of `pairs`.
    ty: u32,
    force: vec3<f32>,
    torque: vec3<f32>,
    hit: bool,
    count: u32,
    // First slot of this sphere's table, and its length (0 without history).
    base: u32,
    slots: u32,
}

fn sphere_contacts(id: u32, position: vec4<f32>, velocity: vec4<f32>, omega: vec4<f32>) -> SphereContacts {
    var acc: SphereContacts;
    acc.position = position;
    acc.velocity = velocity;
    acc.omega = omega;
    acc.ty = type_of(omega.w, pairs.types);
    acc.slots = select(0u, params.contact_slots, pairs.history != 0u);
    acc.base = (id - window.first) * acc.slots;
    return acc;
}

fn table_find(acc: ptr<function, SphereContacts>, partner: u32) -> History {
    var h: History;
    for (var k = 0u; k < (*acc).slots; k++) {
        let s = 2u * ((*acc).base + k);
        let second = old_table[s + 1u];
        if (second.w == EMPTY) {
            break;
        }
        if (second.w == partner) {
            let first = old_table[s];
            h.tangential = bitcast<vec3<f32>>(first.xyz);
            h.twist = bitcast<f32>(first.w);
            h.rolling = bitcast<vec3<f32>>(second.xyz);
            break;
        }
    }
    return h;
}

// Whether there was a contact with `partner` (`sim::summing::TableRead::holds`).
fn table_holds(acc: ptr<function, SphereContacts>, partner: u32) -> bool {
    for (var k = 0u; k < (*acc).slots; k++) {
        let id = old_table[2u * ((*acc).base + k) + 1u].w;
        if (id == EMPTY) {
            break;
        }
        if (id == partner) {
            return true;
        }
    }
    return false;
}

fn table_push(acc: ptr<function, SphereContacts>, partner: u32, h: History) {
    let k = (*acc).count;
    if (k < (*acc).slots) {
        let s = 2u * ((*acc).base + k);
        new_table[s] = vec4<u32>(bitcast<vec3<u32>>(h.tangential), bitcast<u32>(h.twist));
        new_table[s + 1u] = vec4<u32>(bitcast<vec3<u32>>(h.rolling), partner);
    }
    (*acc).count = k + 1u;
}

// Adds contact `c` with `partner`, its history read and written; returns
// the force and torque it put on this sphere.
fn add_contact(acc: ptr<function, SphereContacts>, partner: u32, c: Contact, k: PairCoeffs) -> ForceTorque {
    var h = table_find(acc, partner);
    let ft = contact_force(c, params, k, &h);
    (*acc).force = (*acc).force + ft.force;
    (*acc).torque = (*acc).torque + ft.torque;
    table_push(acc, partner, h);
    return ft;
}

fn add_sphere(acc: ptr<function, SphereContacts>, id: u32, pb: vec4<f32>, vb: vec4<f32>, wb: vec4<f32>) {
    let c = sphere_contact((*acc).position, (*acc).velocity, (*acc).omega, pb, vb, wb, params);
    if (c.touching) {
        let k = pair_coeffs((*acc).ty, type_of(wb.w, pairs.types));
        if (c.overlap < 0.0 && !holds(c, params, k, table_holds(acc, id))) {
            return;
        }
        (*acc).hit = (*acc).hit || c.overlap >= 0.0;
        add_contact(acc, id, c, k);
    }
}

// A boundary contact at `overlap` (within the cohesion reach), if it holds.
fn add_wall(acc: ptr<function, SphereContacts>, id: u32, n: vec3<f32>, overlap: f32, k: PairCoeffs) {
    let c = wall_contact((*acc).position, (*acc).velocity, (*acc).omega, n, overlap);
    if (overlap < 0.0 && !holds(c, params, k, table_holds(acc, id))) {
        return;
    }
    add_contact(acc, id, c, k);
}

fn add_boundaries(acc: ptr<function, SphereContacts>) {
    let pos = (*acc).position;
    let r = pos.w;
    let k = pair_coeffs((*acc).ty, pairs.types);
    let near = -params.cohesion_reach;
    let ground = r - (pos.y - params.ground_height);
    if (ground > near) {
        add_wall(acc, GROUND, vec3<f32>(0.0, 1.0, 0.0), ground, k);
    }
    let l = params.wall_half_extent;
    // No walls along a periodic axis.
    let x_walls = (params.periodic & 1u) == 0u;
    let z_walls = (params.periodic & 2u) == 0u;
    if (l > 0.0) {
        let hx = r - (l - pos.x);
        if (hx > near && x_walls) { add_wall(acc, WALL_X_HIGH, vec3<f32>(-1.0, 0.0, 0.0), hx, k); }
        let lx = r - (pos.x + l);
        if (lx > near && x_walls) { add_wall(acc, WALL_X_LOW, vec3<f32>(1.0, 0.0, 0.0), lx, k); }
        let hz = r - (l - pos.z);
        if (hz > near && z_walls) { add_wall(acc, WALL_Z_HIGH, vec3<f32>(0.0, 0.0, -1.0), hz, k); }
        let lz = r - (pos.z + l);
        if (lz > near && z_walls) { add_wall(acc, WALL_Z_LOW, vec3<f32>(0.0, 0.0, 1.0), lz, k); }
    }
}

// Ends the table after the last contact: one EMPTY id in the next slot, if
// there is one (`table_find` stops there; the slots after it are stale and
// ignored, and `gpu::contact` clears them when the tables are read back),
// so a sphere without contacts writes one word, not its whole table.
// Returns 0, or the status word that reports an overflow: bit 31 and the
// count (8 bits); the caller records the sphere's id in
// `StepCounters::overflow_sphere`.
fn finish_table(acc: ptr<function, SphereContacts>) -> u32 {
    if ((*acc).count < (*acc).slots) {
        new_table[2u * ((*acc).base + (*acc).count) + 1u].w = EMPTY;
    }
    if ((*acc).slots > 0u && (*acc).count > (*acc).slots) {
        return 0x80000000u | min((*acc).count, 255u);
    }
    return 0u;
}
