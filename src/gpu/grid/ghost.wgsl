// The ghost exchange of one process's part of a distributed gpu-grid run
// (`dist`; `gpu::grid::ghost`). The state is sorted by cell every step, so
// after a step `index` finds each original sphere's slot, and whether an
// own sphere has moved half the skin from where it was when the ghosts
// were chosen (then every process rebuilds); `gather` copies the rows the
// neighbouring processes hold as ghosts into `packed`, which goes back to
// the host; `scatter` writes the ghosts' new rows, from their owners, into
// their slots. Original indices: own spheres 0..owned, ghosts owned..n.

struct GhostParams {
    n: u32,
    owned: u32,
    // Rows to gather (own spheres the neighbours hold as ghosts).
    sends: u32,
    // Workgroups per row of the 2D dispatch grid.
    groups_x: u32,
    // (Half the skin)², the move that makes the ghosts stale.
    limit: f32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

override WORKGROUP_SIZE: u32 = 64u;

@group(0) @binding(0) var<uniform> gp: GhostParams;
@group(0) @binding(1) var<storage, read> ids: array<u32>;
@group(0) @binding(2) var<storage, read_write> positions: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> velocities: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> omegas: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> slot_of: array<u32>;
@group(0) @binding(6) var<storage, read> anchors: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read> sends: array<u32>;
@group(0) @binding(8) var<storage, read_write> packed: array<vec4<f32>>;
@group(0) @binding(9) var<storage, read> ghost_rows: array<vec4<f32>>;
@group(0) @binding(10) var<storage, read_write> moved: atomic<u32>;

fn thread_index(wid: vec3<u32>, lid: u32) -> u32 {
    return (wid.x + wid.y * gp.groups_x) * WORKGROUP_SIZE + lid;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn index(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let s = thread_index(wid, lid);
    if (s >= gp.n) {
        return;
    }
    let o = ids[s];
    slot_of[o] = s;
    if (o < gp.owned) {
        let d = positions[s].xyz - anchors[o].xyz;
        // A global atomic only for the (rare) sphere that moved that far.
        if (dot(d, d) > gp.limit) {
            atomicOr(&moved, 1u);
        }
    }
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn gather(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let k = thread_index(wid, lid);
    if (k >= gp.sends) {
        return;
    }
    let s = slot_of[sends[k]];
    packed[3u * k] = positions[s];
    packed[3u * k + 1u] = velocities[s];
    packed[3u * k + 2u] = omegas[s];
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn scatter(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let k = thread_index(wid, lid);
    if (k >= gp.n - gp.owned) {
        return;
    }
    let s = slot_of[gp.owned + k];
    positions[s] = ghost_rows[3u * k];
    velocities[s] = ghost_rows[3u * k + 1u];
    omegas[s] = ghost_rows[3u * k + 2u];
}
