// `gpu-grid`: a hashed uniform grid. Cells are cubes of `cell` metres (at
// least the largest diameter); cell (x, y, z), however far from the
// origin, hashes into one of `buckets` (a power of two) lists, so no sphere
// is ever outside the grid. A step: `bin` counts spheres per bucket; the
// counts are prefix-summed into bucket starts (scan.wgsl); `place` gives
// every sphere its slot in bucket order and `move_state` writes it there,
// in the other state set (so neighbours in space become neighbours in
// memory); `detect_none` or `detect_dem` tests each sphere against the
// buckets of the 27 cells around its own, visiting each distinct bucket
// once (hash collisions only add candidates, which the distance test
// rejects), and `detect_dem` sums the contact forces.
//
// Each entry point has a pipeline layout of only the bindings it uses
// (`gpu::grid`), none more than 10 storage buffers: browsers give a shader
// stage 10 (8 on some devices). That is why the sort is two passes and why
// `detect_dem` leaves the contact flag in the forces' w for the
// integration stage to copy into the colours.

struct GridParams {
    // Cell edges along x, y, z (along a periodic axis the period divided
    // into whole cells).
    cell: vec3<f32>,
    buckets: u32,
    // Cells along x and z when that axis is periodic, else 0 (unbounded).
    wrap_x: u32,
    wrap_z: u32,
    // Spheres with original index below it count as colliding: all but
    // the ghosts of a distributed run (`gpu::grid::ghost`).
    owned: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> dispatch: Dispatch;
@group(0) @binding(1) var<uniform> params: SimParams;
@group(0) @binding(2) var<uniform> grid: GridParams;
// The current state and the set its sorted copy goes to.
@group(0) @binding(3) var<storage, read> positions: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> velocities: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> colours: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read> ids: array<u32>;
@group(0) @binding(7) var<storage, read_write> sorted_positions: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read_write> sorted_velocities: array<vec4<f32>>;
@group(0) @binding(9) var<storage, read_write> sorted_colours: array<vec4<f32>>;
@group(0) @binding(10) var<storage, read_write> sorted_ids: array<u32>;
// Per sphere: its bucket (after `bin`), then its sorted slot (after
// `place`). Per bucket: count, start (`buckets` + 1 of them, the last N),
// placing cursor.
@group(0) @binding(11) var<storage, read_write> key: array<u32>;
@group(0) @binding(12) var<storage, read_write> counts: array<atomic<u32>>;
@group(0) @binding(13) var<storage, read> starts: array<u32>;
@group(0) @binding(14) var<storage, read_write> cursor: array<atomic<u32>>;
@group(0) @binding(15) var<storage, read> omegas: array<vec4<f32>>;
@group(0) @binding(16) var<storage, read_write> sorted_omegas: array<vec4<f32>>;
// `dem`: the contact force on each sorted sphere (w: 1 when it touches
// another), and the torque.
@group(1) @binding(0) var<storage, read_write> forces: array<vec4<f32>>;
@group(1) @binding(3) var<storage, read_write> torques: array<vec4<f32>>;
// This step's counters, by dynamic offset.
@group(1) @binding(1) var<storage, read_write> counters: GridCounters;
// The `vec4` arrays are reached through `gpu::split`'s accessors
// (`positions_get`, `sorted_positions_set`, …), appended to this module,
// so they may be bound in parts.

fn cell_of(p: vec3<f32>) -> vec3<i32> {
    // Clamped so a sphere flung very far still has a cell.
    var c = vec3<i32>(floor(clamp(p / grid.cell, vec3<f32>(-1e9), vec3<f32>(1e9))));
    // Periodic axes: positions lie in [−L/2, L/2); cells count from −L/2.
    // Selected rather than branched on: Mesa's lavapipe (22.3) leaked
    // memory on every dispatch of `bin` with the branches.
    let wx = clamp(i32(floor((p.x + 0.5 * params.period_x) / grid.cell.x)), 0, max(i32(grid.wrap_x) - 1, 0));
    let wz = clamp(i32(floor((p.z + 0.5 * params.period_z) / grid.cell.z)), 0, max(i32(grid.wrap_z) - 1, 0));
    c.x = select(c.x, wx, grid.wrap_x != 0u);
    c.z = select(c.z, wz, grid.wrap_z != 0u);
    return c;
}

// The neighbour of cell `c` at offset `d`, wrapped along periodic axes.
fn neighbour_cell(c: vec3<i32>, d: vec3<i32>) -> vec3<i32> {
    var n = c + d;
    if (grid.wrap_x != 0u) {
        let w = i32(grid.wrap_x);
        n.x = (n.x + w) % w;
    }
    if (grid.wrap_z != 0u) {
        let w = i32(grid.wrap_z);
        n.z = (n.z + w) % w;
    }
    return n;
}

fn bucket(c: vec3<i32>) -> u32 {
    let u = bitcast<vec3<u32>>(c);
    return ((u.x * 73856093u) ^ (u.y * 19349663u) ^ (u.z * 83492791u)) & (grid.buckets - 1u);
}

fn sphere_index(wid: vec3<u32>, lid: u32) -> u32 {
    return group_index(wid, dispatch) * WORKGROUP_SIZE + lid;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn bin(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let i = sphere_index(wid, lid);
    if (i >= dispatch.num_spheres) {
        return;
    }
    let b = bucket(cell_of(positions_get(i).xyz));
    key[i] = b;
    atomicAdd(&counts[b], 1u);
}

// Each sphere's slot in bucket order (the order within a bucket is the
// atomics' and may change from run to run); colours and ids go there.
@compute @workgroup_size(WORKGROUP_SIZE)
fn place(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let i = sphere_index(wid, lid);
    if (i >= dispatch.num_spheres) {
        return;
    }
    let b = key[i];
    let slot = starts[b] + atomicAdd(&cursor[b], 1u);
    key[i] = slot;
    sorted_colours_set(slot, colours_get(i));
    sorted_ids[slot] = ids[i];
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn move_state(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let i = sphere_index(wid, lid);
    if (i >= dispatch.num_spheres) {
        return;
    }
    let slot = key[i];
    sorted_positions_set(slot, positions_get(i));
    sorted_velocities_set(slot, velocities_get(i));
    if (params.response == 1u) {
        sorted_omegas_set(slot, omegas_get(i));
    }
}

var<workgroup> group_hits: atomic<u32>;
var<workgroup> group_bad: atomic<u32>;
var<workgroup> group_overflow: atomic<u32>;

// Tests sorted sphere `s` at `me` against the spheres of the buckets
// around its cell; under `dem` sums their contacts into `acc`. Whether it
// touches any.
fn visit_neighbours(s: u32, me: vec4<f32>, dem: bool, acc: ptr<function, SphereContacts>) -> bool {
    let c = cell_of(me.xyz);
    var seen: array<u32, 27>;
    var n_seen = 0u;
    var hit = false;
    for (var dz = -1; dz <= 1; dz++) {
        for (var dy = -1; dy <= 1; dy++) {
            for (var dx = -1; dx <= 1; dx++) {
                let b = bucket(neighbour_cell(c, vec3<i32>(dx, dy, dz)));
                var dup = false;
                for (var k = 0u; k < n_seen; k++) {
                    dup = dup || seen[k] == b;
                }
                if (dup) {
                    continue;
                }
                seen[n_seen] = b;
                n_seen++;
                let end = starts[b + 1u];
                for (var j = starts[b]; j < end; j++) {
                    let other = sorted_positions_get(j);
                    let d = min_image(me.xyz - other.xyz, params);
                    let reach = me.w + other.w;
                    // JKR contacts in tension reach a little beyond touching.
                    let limit = reach + params.cohesion_reach;
                    let d2 = dot(d, d);
                    if (j != s && d2 <= limit * limit) {
                        hit = hit || d2 <= reach * reach;
                        if (dem) {
                            add_sphere(acc, sorted_ids[j], other, sorted_velocities_get(j), sorted_omegas_get(j));
                        }
                    }
                }
            }
        }
    }
    return hit;
}

// The workgroup's totals into this step's counters (one global atomic per
// workgroup, not per sphere).
fn add_group_counts(lid: u32) {
    workgroupBarrier();
    if (lid == 0u) {
        let h = atomicLoad(&group_hits);
        if (h > 0u) {
            atomicAdd(&counters.colliding, h);
        }
        let bad = atomicLoad(&group_bad);
        if (bad != 0u) {
            atomicMax(&counters.status, bad);
        }
        if (bad >= 0x80000000u) {
            atomicMax(&counters.overflow_sphere, atomicLoad(&group_overflow));
        }
    }
}

fn clear_group_counts(lid: u32) {
    if (lid == 0u) {
        atomicStore(&group_hits, 0u);
        atomicStore(&group_bad, 0u);
        atomicStore(&group_overflow, 0u);
    }
    workgroupBarrier();
}

// `none`: the contact flag into the colours' w.
@compute @workgroup_size(WORKGROUP_SIZE)
fn detect_none(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let s = sphere_index(wid, lid);
    clear_group_counts(lid);
    if (s < dispatch.num_spheres) {
        let me = sorted_positions_get(s);
        let my_v = sorted_velocities_get(s);
        var acc = sphere_contacts(sorted_ids[s], me, my_v, vec4<f32>(0.0));
        let hit = visit_neighbours(s, me, false, &acc);
        var c = sorted_colours_get(s);
        c.w = select(0.0, 1.0, hit);
        sorted_colours_set(s, c);
        if (!(finite4(me) && finite4(my_v))) {
            atomicMax(&group_bad, 1u);
        }
        if (hit && sorted_ids[s] < grid.owned) {
            atomicAdd(&group_hits, 1u);
        }
    }
    add_group_counts(lid);
}

// `dem`, once per window of contact tables: forces and torques, the
// contact flag in the forces' w.
@compute @workgroup_size(WORKGROUP_SIZE)
fn detect_dem(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let s = sphere_index(wid, lid);
    clear_group_counts(lid);
    if (s < dispatch.num_spheres && in_window(sorted_ids[s])) {
        let me = sorted_positions_get(s);
        let my_v = sorted_velocities_get(s);
        let my_w = sorted_omegas_get(s);
        let my_id = sorted_ids[s];
        var acc = sphere_contacts(my_id, me, my_v, my_w);
        let hit = visit_neighbours(s, me, true, &acc);
        add_boundaries(&acc);
        add_walls(&acc, select(0u, 1u, my_id < grid.owned));
        forces_set(s, vec4<f32>(acc.force, select(0.0, 1.0, hit)));
        torques_set(s, vec4<f32>(acc.torque, 0.0));
        let overflow = finish_table(&acc);
        if (overflow != 0u) {
            atomicMax(&group_bad, overflow);
            atomicMax(&group_overflow, my_id);
        }
        if (!(finite4(me) && finite4(my_v) && finite4(my_w))) {
            atomicMax(&group_bad, 1u);
        }
        if (hit && sorted_ids[s] < grid.owned) {
            atomicAdd(&group_hits, 1u);
        }
    }
    add_group_counts(lid);
}
