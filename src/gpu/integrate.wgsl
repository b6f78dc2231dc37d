// The integration stage, one invocation per sphere, shared by every GPU
// engine: `none` — explicit Euler under gravity and the ground bounce (the
// first stage of a step); `dem` — semi-implicit Euler under the contact
// forces the detection stage computed (the second stage).

@group(0) @binding(0) var<uniform> params: SimParams;
@group(0) @binding(1) var<uniform> dispatch: Dispatch;
@group(0) @binding(2) var<storage, read_write> positions: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> velocities: array<vec4<f32>>;
// `dem` only: the contact force on each sphere (xyz) and whether it
// touches another (w), from the detection stage that runs first in that
// mode. The flag goes on into the colours' w (what `none`'s detection
// writes there directly): the grid's detection has no storage binding to
// spare for the colours in a browser.
@group(0) @binding(4) var<storage, read> forces: array<vec4<f32>>;
// `dem` only: spins, and the contact torques from the detection stage.
@group(0) @binding(5) var<storage, read_write> omegas: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read> torques: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> colours: array<vec4<f32>>;
// Each array is read and written through `gpu::split`'s accessors
// (`positions_get`, `positions_set`, …), appended to this module, so that
// it may be bound in parts.

// Two entry points, one a response (the engine picks its own): Mesa's
// lavapipe (22.3) leaked about 120 KB a dispatch of one shader holding
// both steps behind a branch on `params.response`, and either alone
// leaks nothing.
@compute @workgroup_size(WORKGROUP_SIZE)
fn integrate_none(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = group_index(wid, dispatch) * WORKGROUP_SIZE + lid;
    if (i >= dispatch.num_spheres) {
        return;
    }
    var p = positions_get(i);
    var v = velocities_get(i);
    integrate_sphere(&p, &v, params);
    positions_set(i, p);
    velocities_set(i, v);
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn integrate_dem_step(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let i = group_index(wid, dispatch) * WORKGROUP_SIZE + lid;
    if (i >= dispatch.num_spheres) {
        return;
    }
    var p = positions_get(i);
    var v = velocities_get(i);
    var w = omegas_get(i);
    let f = forces_get(i);
    integrate_dem(&p, &v, &w, f.xyz, torques_get(i).xyz, params);
    omegas_set(i, w);
    var c = colours_get(i);
    c.w = f.w;
    colours_set(i, c);
    positions_set(i, p);
    velocities_set(i, v);
}
