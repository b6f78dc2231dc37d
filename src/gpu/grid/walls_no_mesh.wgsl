// `gpu-grid` without mesh walls: no mesh binding, so detection binds no
// more storage buffers than a browser allows (`walls_mesh.wgsl` is
// appended in its place when the run has a mesh).
fn mesh_touches(w: WallRecord, x: vec3<f32>, r: f32, near: f32, ts: ptr<function, Touches>) {}
