// Stage 2 of a step for `gpu-brute`: every sphere against every other,
// tiled through workgroup memory (the paper's Code 4/5).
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
// This step's colliding-sphere counter: one slot of a per-step array,
// chosen with a dynamic offset, cleared before the batch.
@group(0) @binding(3) var<storage, read_write> colliding: atomic<u32>;

var<workgroup> tile: array<vec4<f32>, WORKGROUP_SIZE>;
var<workgroup> group_hits: atomic<u32>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn detect(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let n = dispatch.num_spheres;
    let i = group_index(wid, dispatch) * WORKGROUP_SIZE + lid;
    let owns_sphere = i < n;
    var me = vec4<f32>(0.0);
    if (owns_sphere) {
        me = positions[i];
    }
    if (lid == 0u) {
        atomicStore(&group_hits, 0u);
    }
    var hit = false;
    for (var t = 0u; t < dispatch.num_groups; t++) {
        let first = t * WORKGROUP_SIZE;
        if (first + lid < n) {
            tile[lid] = positions[first + lid];
        }
        workgroupBarrier();
        let count = min(WORKGROUP_SIZE, n - first);
        for (var k = 0u; k < count; k++) {
            let other = tile[k];
            let d = me.xyz - other.xyz;
            let reach = me.w + other.w;
            if (dot(d, d) <= reach * reach && first + k != i) {
                hit = true;
            }
        }
        workgroupBarrier();
    }
    if (owns_sphere) {
        colours[i].w = select(0.0, 1.0, hit);
        if (hit) {
            atomicAdd(&group_hits, 1u);
        }
    }
    // One global atomic per workgroup instead of one per colliding sphere.
    workgroupBarrier();
    if (lid == 0u) {
        let hits = atomicLoad(&group_hits);
        if (hits > 0u) {
            atomicAdd(&colliding, hits);
        }
    }
}
