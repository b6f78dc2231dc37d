// `impostor`: a camera-facing quad per sphere, and in the fragment shader
// the exact ray–sphere intersection, with its true depth and normal, so
// spheres cut through each other correctly. Four vertices and no mesh per
// sphere: the mode for millions.
//
// The quad faces the eye and sits at the sphere's centre, with half-size
// r·d/√(d² − r²) (d: eye-to-centre distance): the cone from the eye that
// grazes the sphere cuts that plane in exactly this circle, so the quad
// covers every ray that hits the sphere.

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    // The quad point, view space; the eye is at the origin.
    @location(0) on_quad: vec3<f32>,
    @location(1) @interpolate(flat) centre: vec3<f32>,
    @location(2) @interpolate(flat) radius: f32,
    @location(3) @interpolate(flat) colour: vec3<f32>,
}

@vertex
fn vs_impostor(
    @builtin(vertex_index) corner: u32,
    @location(0) position: vec4<f32>,
    @location(1) colour: vec4<f32>,
    @location(2) velocity: vec4<f32>,
) -> VertexOut {
    var out: VertexOut;
    let c = (frame.view * vec4<f32>(position.xyz, 1.0)).xyz;
    let r = position.w;
    let d = length(c);
    out.centre = c;
    out.radius = r;
    out.colour = sphere_colour(position, velocity, colour);
    if (d <= r * 1.0001) {
        // The eye is inside the sphere: draw nothing.
        out.clip = vec4<f32>(0.0, 0.0, -2.0, 1.0);
        out.on_quad = c;
        return out;
    }
    let half = r * d / sqrt(d * d - r * r);
    let forward = c / d;
    let helper = select(vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(1.0, 0.0, 0.0), abs(forward.y) > 0.9);
    let right = normalize(cross(forward, helper));
    let up = cross(right, forward);
    let uv = vec2<f32>(f32(corner & 1u), f32(corner >> 1u)) * 2.0 - 1.0;
    let p = c + (right * uv.x + up * uv.y) * half;
    out.on_quad = p;
    out.clip = frame.proj * vec4<f32>(p, 1.0);
    return out;
}

struct FragmentOut {
    @location(0) colour: vec4<f32>,
    @builtin(frag_depth) depth: f32,
}

@fragment
fn fs_impostor(in: VertexOut) -> FragmentOut {
    let dir = normalize(in.on_quad);
    let b = dot(dir, in.centre);
    let disc = b * b - (dot(in.centre, in.centre) - in.radius * in.radius);
    if (disc < 0.0) {
        discard;
    }
    let hit = dir * (b - sqrt(disc));
    let n_view = (hit - in.centre) / in.radius;
    let clip = frame.proj * vec4<f32>(hit, 1.0);
    // Lighting in view space: bring the light direction there.
    let light_view = normalize((frame.view * vec4<f32>(frame.light.xyz, 0.0)).xyz);
    var out: FragmentOut;
    out.colour = vec4<f32>(shade(in.colour, n_view, light_view, -dir), 1.0);
    out.depth = clip.z / clip.w;
    return out;
}
