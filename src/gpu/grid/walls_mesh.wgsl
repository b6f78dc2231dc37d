// Triangle-mesh walls in `gpu-grid`'s detection (appended after
// `walls.wgsl` when the run has a mesh): `sim::geometry::TriMesh::touches`
// mirrored step by step. Every mesh of the run is packed into one storage
// buffer of 16-byte rows by `gpu::grid::walls::pack_mesh`, the mesh's
// first row in its record's `c.x` (as bits): a header row pair (the bins'
// low corner and size; their dims, the triangle count and where the
// triangles, the bin starts, the bin items and the edges' ends start, in
// words), then 5 rows a triangle — (a, normal.x), (b, normal.y),
// (c, normal.z), (corner ids, patch), (edge ids ab, bc, ca, 0) — then the
// bin starts, the items and each edge's two corner ids, a word each.

@group(3) @binding(3) var<storage, read> mesh_rows: array<vec4<u32>>;

// `mesh::HITS`: the most contacts within reach one query holds before
// keeping only the deepest.
const MESH_HITS: u32 = 64u;
// `mesh::MESH_CONTACTS`.
const MESH_CONTACTS: u32 = 4u;

fn mesh_word(i: u32) -> u32 {
    return mesh_rows[i >> 2u][i & 3u];
}

struct MeshTri {
    a: vec3<f32>,
    b: vec3<f32>,
    c: vec3<f32>,
    normal: vec3<f32>,
    corners: vec3<u32>,
    patch_id: u32,
    edges: vec3<u32>,
}

fn mesh_tri(first_row: u32, k: u32) -> MeshTri {
    let r = first_row + 5u * k;
    let ra = mesh_rows[r];
    let rb = mesh_rows[r + 1u];
    let rc = mesh_rows[r + 2u];
    let rd = mesh_rows[r + 3u];
    let re = mesh_rows[r + 4u];
    var t: MeshTri;
    t.a = bitcast<vec3<f32>>(ra.xyz);
    t.b = bitcast<vec3<f32>>(rb.xyz);
    t.c = bitcast<vec3<f32>>(rc.xyz);
    t.normal = bitcast<vec3<f32>>(vec3<u32>(ra.w, rb.w, rc.w));
    t.corners = rd.xyz;
    t.patch_id = rd.w;
    t.edges = re.xyz;
    return t;
}

// Features: 0 the face, 1 an edge, 2 a corner (with its id).
struct MeshHit {
    normal: vec3<f32>,
    gap: f32,
    tri: u32,
    feature: u32,
    id: u32,
}

// `Tri::closest`: the closest point of the triangle to `p` (Ericson
// §5.1.5) and the feature it lies on, as (point, feature, id).
struct Closest {
    q: vec3<f32>,
    feature: u32,
    id: u32,
}

fn tri_closest(t: MeshTri, p: vec3<f32>) -> Closest {
    let a = t.a;
    let b = t.b;
    let c = t.c;
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = dot(ab, ap);
    let d2 = dot(ac, ap);
    if (d1 <= 0.0 && d2 <= 0.0) {
        return Closest(a, 2u, t.corners.x);
    }
    let bp = p - b;
    let d3 = dot(ab, bp);
    let d4 = dot(ac, bp);
    if (d3 >= 0.0 && d4 <= d3) {
        return Closest(b, 2u, t.corners.y);
    }
    let vc = d1 * d4 - d3 * d2;
    if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
        let v = d1 / (d1 - d3);
        return Closest(a + ab * v, 1u, t.edges.x);
    }
    let cp = p - c;
    let d5 = dot(ab, cp);
    let d6 = dot(ac, cp);
    if (d6 >= 0.0 && d5 <= d6) {
        return Closest(c, 2u, t.corners.z);
    }
    let vb = d5 * d2 - d1 * d6;
    if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
        let w = d2 / (d2 - d6);
        return Closest(a + ac * w, 1u, t.edges.z);
    }
    let va = d3 * d6 - d5 * d4;
    if (va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0) {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return Closest(b + (c - b) * w, 1u, t.edges.y);
    }
    let denom = 1.0 / (va + vb + vc);
    return Closest(a + ab * (vb * denom) + ac * (vc * denom), 0u, 0u);
}

struct MeshQuery {
    count: u32,
    hits: array<MeshHit, MESH_HITS>,
}

// `Tri::hit` of triangle `k`, kept in `query` as `TriMesh::touches` keeps
// it (a triangle once; when full, in place of the farthest if nearer).
fn mesh_consider(query: ptr<function, MeshQuery>, tris: u32, k: u32, x: vec3<f32>, reach: f32) {
    let t = mesh_tri(tris, k);
    let side = dot(x - t.a, t.normal);
    if (abs(side) >= reach) {
        return;
    }
    let cl = tri_closest(t, x);
    var normal: vec3<f32>;
    var gap: f32;
    if (cl.feature == 0u) {
        normal = t.normal * select(1.0, -1.0, side < 0.0);
        gap = abs(side);
    } else {
        let d = x - cl.q;
        gap = length(d);
        if (gap >= reach) {
            return;
        }
        normal = t.normal;
        if (gap > 0.0) {
            normal = d / gap;
        }
    }
    let n = (*query).count;
    for (var i = 0u; i < n; i++) {
        if ((*query).hits[i].tri == k) {
            return;
        }
    }
    let hit = MeshHit(normal, gap, k, cl.feature, cl.id);
    if (n < MESH_HITS) {
        (*query).hits[n] = hit;
        (*query).count = n + 1u;
        return;
    }
    // The last of the farthest (`Iterator::max_by`).
    var s = 0u;
    for (var i = 1u; i < n; i++) {
        if ((*query).hits[i].gap >= (*query).hits[s].gap) {
            s = i;
        }
    }
    if ((*query).hits[s].gap > gap) {
        (*query).hits[s] = hit;
    }
}

// Whether hit `h` stands beside the others (`kept` in `TriMesh::touches`):
// an edge unless a face on a triangle with that edge holds the sphere, a
// corner unless such a face or an edge ending there does.
fn mesh_kept(query: ptr<function, MeshQuery>, h: MeshHit, tris: u32, edge_ends: u32) -> bool {
    if (h.feature == 0u) {
        return true;
    }
    for (var i = 0u; i < (*query).count; i++) {
        let o = (*query).hits[i];
        if (o.feature == 0u) {
            let t = mesh_tri(tris, o.tri);
            if (h.feature == 1u && any(t.edges == vec3<u32>(h.id))) {
                return false;
            }
            if (h.feature == 2u && any(t.corners == vec3<u32>(h.id))) {
                return false;
            }
        } else if (o.feature == 1u && h.feature == 2u) {
            let e0 = mesh_word(edge_ends + 2u * o.id);
            let e1 = mesh_word(edge_ends + 2u * o.id + 1u);
            if (e0 == h.id || e1 == h.id) {
                return false;
            }
        }
    }
    return true;
}

// `TriMesh::touches` of the mesh of wall `w` for a sphere at `x` (the
// mesh's frame) of radius `r`.
fn mesh_touches(w: WallRecord, x: vec3<f32>, r: f32, near: f32, ts: ptr<function, Touches>) {
    let head = bitcast<u32>(w.c.x);
    let h0 = mesh_rows[head];
    let h1 = mesh_rows[head + 1u];
    let lo = bitcast<vec3<f32>>(h0.xyz);
    let size = bitcast<f32>(h0.w);
    let dims = h1.xyz;
    let tris = head + 2u;
    let starts = bitcast<u32>(w.c.y);
    let items = bitcast<u32>(w.c.z);
    let edge_ends = bitcast<u32>(w.c.w);
    let reach = r - near;
    // `Bins::visit`.
    let top = vec3<f32>(dims);
    let fa = (x - reach - lo) / size;
    let fb = (x + reach - lo) / size;
    if (any(fb < vec3<f32>(0.0)) || any(fa >= top) || !(all(abs(fa) <= vec3<f32>(0x1.fffffep+127f)) && all(abs(fb) <= vec3<f32>(0x1.fffffep+127f)))) {
        return;
    }
    let a = vec3<u32>(max(fa, vec3<f32>(0.0)));
    let b = vec3<u32>(min(fb, top - 1.0));
    var query: MeshQuery;
    query.count = 0u;
    for (var z = a.z; z <= b.z; z++) {
        for (var y = a.y; y <= b.y; y++) {
            let row = (z * dims.y + y) * dims.x;
            let s = mesh_word(starts + row + a.x);
            let e = mesh_word(starts + row + b.x + 1u);
            for (var i = s; i < e; i++) {
                mesh_consider(&query, tris, mesh_word(items + i), x, reach);
            }
        }
    }
    let n = query.count;
    if (n == 0u) {
        return;
    }
    // Deepest first, ties by triangle (insertion sort: n ≤ 64).
    for (var i = 1u; i < n; i++) {
        let h = query.hits[i];
        var j = i;
        while (j > 0u) {
            let o = query.hits[j - 1u];
            if (o.gap < h.gap || (o.gap == h.gap && o.tri < h.tri)) {
                break;
            }
            query.hits[j] = o;
            j--;
        }
        query.hits[j] = h;
    }
    let crease_cos = walls.scales.w;
    var out_patch: array<u32, MESH_CONTACTS>;
    var out_normal: array<vec3<f32>, MESH_CONTACTS>;
    var m = 0u;
    for (var i = 0u; i < n; i++) {
        if (m == MESH_CONTACTS) {
            break;
        }
        let h = query.hits[i];
        if (!mesh_kept(&query, h, tris, edge_ends)) {
            continue;
        }
        // One contact a feature: the lowest triangle's.
        if (h.feature != 0u) {
            var taken = false;
            for (var j = 0u; j < i; j++) {
                let o = query.hits[j];
                if (o.feature == h.feature && o.id == h.id && mesh_kept(&query, o, tris, edge_ends)) {
                    taken = true;
                    break;
                }
            }
            if (taken) {
                continue;
            }
        }
        let patch_id = mesh_tri(tris, h.tri).patch_id;
        var same = 0u;
        var aligned = false;
        for (var j = 0u; j < m; j++) {
            if (out_patch[j] == patch_id) {
                same++;
                aligned = aligned || dot(out_normal[j], h.normal) >= crease_cos;
            }
        }
        if (same > 0u && (h.feature != 0u || aligned)) {
            continue;
        }
        out_patch[m] = patch_id;
        out_normal[m] = h.normal;
        m++;
        report(ts, patch_id * MESH_CONTACTS + same, h.normal, h.gap, x, r, near);
    }
}
