// Exclusive prefix sums of u32 arrays, 256 elements per workgroup, in
// levels: `scan_blocks` scans each block and writes its total to `sums`;
// the totals are scanned the same way at the next level; `add_sums` adds
// each block's scanned total back. `input` and `output` are different
// buffers (the first level reads the bucket counts, writes the starts).

struct ScanParams {
    // Elements at this level.
    n: u32,
    // Workgroups per row of the dispatch grid.
    groups_x: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> sp: ScanParams;
@group(0) @binding(1) var<storage, read> input: array<u32>;
@group(0) @binding(2) var<storage, read_write> output: array<u32>;
@group(0) @binding(3) var<storage, read_write> sums: array<u32>;

var<workgroup> tmp: array<u32, 256>;

@compute @workgroup_size(256)
fn scan_blocks(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let block = wid.x + wid.y * sp.groups_x;
    let idx = block * 256u + lid;
    var v = 0u;
    if (idx < sp.n) {
        v = input[idx];
    }
    tmp[lid] = v;
    // Hillis–Steele inclusive scan of the block.
    for (var off = 1u; off < 256u; off = off * 2u) {
        workgroupBarrier();
        var t = 0u;
        if (lid >= off) {
            t = tmp[lid - off];
        }
        workgroupBarrier();
        tmp[lid] = tmp[lid] + t;
    }
    workgroupBarrier();
    if (idx < sp.n) {
        output[idx] = tmp[lid] - v;
    }
    if (lid == 255u) {
        sums[block] = tmp[255];
    }
}

// Adds the scanned block totals (`input` here) to every element of `output`.
@compute @workgroup_size(256)
fn add_sums(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let block = wid.x + wid.y * sp.groups_x;
    let idx = block * 256u + lid;
    if (idx < sp.n) {
        output[idx] = output[idx] + input[block];
    }
}
