// Walls (`render::walls`): their triangles in world space, lit on
// whichever side faces the camera, drawn over the spheres half transparent
// so that what a drum or a silo holds shows through. Depth-tested against
// the spheres, never written: a wall hides no other wall.

struct WallOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) world: vec3<f32>,
}

// Mirrors `render::walls::WALL_COLOUR` and `WALL_ALPHA`.
const WALL_COLOUR: vec3<f32> = vec3<f32>(0.62, 0.68, 0.78);
const WALL_ALPHA: f32 = 0.35;

@vertex
fn vs_walls(@location(0) world: vec3<f32>, @location(1) normal: vec3<f32>) -> WallOut {
    var out: WallOut;
    out.clip = frame.view_proj * vec4<f32>(world, 1.0);
    out.normal = normal;
    out.world = world;
    return out;
}

@fragment
fn fs_walls(in: WallOut) -> @location(0) vec4<f32> {
    let to_eye = normalize(frame.eye.xyz - in.world);
    var n = normalize(in.normal);
    if (dot(n, to_eye) < 0.0) {
        n = -n;
    }
    return vec4<f32>(shade(WALL_COLOUR, n, frame.light.xyz, to_eye), WALL_ALPHA);
}
