// The detection stage of `gpu-brute`: every sphere against every other,
// tiled through workgroup memory (the paper's Code 4/5). With the `dem`
// response it also sums each sphere's contact forces (and the ground's and
// walls') for the integration stage, which then runs after it.
//
// Invocation i owns sphere i. The spheres are walked one workgroup-sized
// tile at a time: each invocation copies one sphere of the tile into
// `tile`, a barrier makes the whole tile visible, every invocation tests
// its own sphere against all of it, and a second barrier keeps the tile
// until everyone is done. Only one tile lives in workgroup memory at a time.
//
// Invocations past N (the last workgroup, or the spare groups of a 2D
// dispatch) still take part in every barrier, so the barriers stay in
// uniform control flow; they only load and store nothing.

@group(0) @binding(0) var<uniform> dispatch: Dispatch;
@group(0) @binding(1) var<storage, read> positions: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> colours: array<vec4<f32>>;
// This step's counters: one slot of a per-step array, chosen with a
// dynamic offset, cleared before the batch.
@group(0) @binding(3) var<storage, read_write> counters: StepCounters;
@group(0) @binding(4) var<uniform> params: SimParams;
@group(0) @binding(5) var<storage, read> velocities: array<vec4<f32>>;
// `dem`: the contact force on each sphere (w: 1 when it touches another),
// for the integration stage.
@group(0) @binding(6) var<storage, read_write> forces: array<vec4<f32>>;
// `dem`: spins, and the contact torque on each sphere.
@group(0) @binding(8) var<storage, read> omegas: array<vec4<f32>>;
@group(0) @binding(9) var<storage, read_write> torques: array<vec4<f32>>;
// The per-sphere arrays are reached through `gpu::split`'s accessors
// (`positions_get`, …), appended to this module, so they may be bound in
// parts.

var<workgroup> tile: array<vec4<f32>, WORKGROUP_SIZE>;
// `dem`: the tile's velocities (and masses) and spins beside its positions.
var<workgroup> tile_v: array<vec4<f32>, WORKGROUP_SIZE>;
var<workgroup> tile_w: array<vec4<f32>, WORKGROUP_SIZE>;
var<workgroup> group_hits: atomic<u32>;
var<workgroup> group_bad: atomic<u32>;
var<workgroup> group_overflow: atomic<u32>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn detect(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let n = dispatch.num_spheres;
    let group_first = group_index(wid, dispatch) * WORKGROUP_SIZE;
    // A workgroup with no sphere of this window's tables has nothing to
    // do (the same for every invocation of it, so before any barrier).
    if (group_first >= window.first + window.count || group_first + WORKGROUP_SIZE <= window.first) {
        return;
    }
    let i = group_first + lid;
    let owns_sphere = i < n && in_window(i);
    let dem = params.response == 1u;
    var me = vec4<f32>(0.0);
    var my_v = vec4<f32>(0.0);
    var my_w = vec4<f32>(0.0);
    if (owns_sphere) {
        me = positions_get(i);
        my_v = velocities_get(i);
        my_w = omegas_get(i);
    }
    // Contacts in partner order 0, 1, …, N−1, then ground and walls (as
    // cpu-seq sums them).
    var acc = sphere_contacts(i, me, my_v, my_w);
    if (lid == 0u) {
        atomicStore(&group_hits, 0u);
        atomicStore(&group_bad, 0u);
        atomicStore(&group_overflow, 0u);
    }
    var hit = false;
    for (var t = 0u; t < dispatch.num_groups; t++) {
        let first = t * WORKGROUP_SIZE;
        if (first + lid < n) {
            tile[lid] = positions_get(first + lid);
            if (dem) {
                tile_v[lid] = velocities_get(first + lid);
                tile_w[lid] = omegas_get(first + lid);
            }
        }
        workgroupBarrier();
        let count = min(WORKGROUP_SIZE, n - first);
        for (var k = 0u; k < count; k++) {
            let other = tile[k];
            let d = min_image(me.xyz - other.xyz, params);
            let reach = me.w + other.w;
            // JKR contacts in tension reach a little beyond touching.
            let limit = reach + params.cohesion_reach;
            let d2 = dot(d, d);
            if (d2 <= limit * limit && first + k != i) {
                hit = hit || d2 <= reach * reach;
                if (dem && owns_sphere) {
                    add_sphere(&acc, first + k, other, tile_v[k], tile_w[k]);
                }
            }
        }
        workgroupBarrier();
    }
    if (owns_sphere) {
        if (dem) {
            add_boundaries(&acc);
            forces_set(i, vec4<f32>(acc.force, select(0.0, 1.0, hit)));
            torques_set(i, vec4<f32>(acc.torque, 0.0));
            let overflow = finish_table(&acc);
            if (overflow != 0u) {
                atomicMax(&group_bad, overflow);
                atomicMax(&group_overflow, i);
            }
        }
        var c = colours_get(i);
        c.w = select(0.0, 1.0, hit);
        colours_set(i, c);
        if (!(finite4(me) && finite4(my_v) && finite4(my_w))) {
            atomicMax(&group_bad, 1u);
        }
        if (hit) {
            atomicAdd(&group_hits, 1u);
        }
    }
    // One global atomic per workgroup instead of one per colliding sphere.
    workgroupBarrier();
    if (lid == 0u) {
        let hits = atomicLoad(&group_hits);
        if (hits > 0u) {
            atomicAdd(&counters.colliding, hits);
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
