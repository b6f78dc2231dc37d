// Stage 1 of a step: explicit Euler under gravity and the ground plane,
// one invocation per sphere. Shared by every GPU engine.

@group(0) @binding(0) var<uniform> params: SimParams;
@group(0) @binding(1) var<uniform> dispatch: Dispatch;
@group(0) @binding(2) var<storage, read_write> positions: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> velocities: array<vec4<f32>>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn integrate(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = group_index(wid, dispatch) * WORKGROUP_SIZE + lid;
    if (i >= dispatch.num_spheres) {
        return;
    }
    var p = positions[i];
    var v = velocities[i];
    integrate_sphere(&p, &v, params);
    positions[i] = p;
    velocities[i] = v;
}
