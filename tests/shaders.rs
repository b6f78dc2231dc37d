//! Every shader parses and validates with naga, without an adapter, so a
//! WGSL typo fails here in a second rather than on a device.

use std::path::{Path, PathBuf};

use naga::valid::{Capabilities, ValidationFlags, Validator};

fn validate(name: &str, source: &str) -> (naga::Module, naga::valid::ModuleInfo) {
    let module = naga::front::wgsl::parse_str(source)
        .unwrap_or_else(|e| panic!("{name} does not parse:\n{}", e.emit_to_string(source)));
    let info = Validator::new(ValidationFlags::all(), Capabilities::empty())
        .validate(&module)
        .unwrap_or_else(|e| panic!("{name} does not validate:\n{}", e.emit_to_string(source)));
    (module, info)
}

fn wgsl_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            wgsl_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "wgsl") {
            out.push(path);
        }
    }
}

/// The compute modules with their arrays in one binding and split in
/// three parts (`gpu::Split`: accessors over three bindings an array).
fn compute_shaders() -> Vec<(String, String)> {
    let three = jostle::gpu::Split {
        parts: 3,
        shift: 12,
    };
    let mut out = Vec::new();
    for (split, tag) in [(jostle::gpu::Split::ONE, ""), (three, " (3 parts)")] {
        for (name, source) in jostle::gpu::shaders(split) {
            out.push((format!("{name}{tag}"), source));
        }
    }
    out
}

/// Every composed module any part of jostle hands the device.
fn all_shaders() -> Vec<(String, String)> {
    let render = jostle::render::SHADERS
        .iter()
        .map(|(n, s)| (n.to_string(), s.to_string()));
    compute_shaders().into_iter().chain(render).collect()
}

/// Each `.wgsl` file under `src/` is either a prelude (compute or render),
/// valid on its own, or a part of some listed module (a shader, or the
/// contact-table prelude the detection shaders share) — so no file is left
/// out of the check, and every composed module holding it is validated.
#[test]
fn every_wgsl_file_validates() {
    let mut files = Vec::new();
    wgsl_files(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("src"),
        &mut files,
    );
    assert!(files.len() >= 8, "found only {files:?}");
    let preludes = [jostle::gpu::COMMON_WGSL, jostle::render::common_wgsl()];
    for path in &files {
        let text = std::fs::read_to_string(path).unwrap();
        let name = path.display().to_string();
        if preludes.contains(&text.as_str()) {
            validate(&name, &text);
            continue;
        }
        let holders: Vec<_> = all_shaders()
            .into_iter()
            .filter(|(_, src)| src.contains(&text))
            .collect();
        assert!(
            !holders.is_empty(),
            "{name} is in no shader list, so nothing compiles it"
        );
        for (module_name, source) in holders {
            validate(&module_name, &source);
        }
    }
}

/// Render modules translate to SPIR-V, as the Vulkan backend needs.
#[test]
fn render_shaders_translate_to_spirv() {
    for (name, source) in jostle::render::SHADERS {
        let (module, info) = validate(name, source);
        assert!(
            module.entry_points.len() >= 2,
            "{name}: a vertex and a fragment entry point"
        );
        naga::back::spv::write_vec(&module, &info, &Default::default(), None)
            .unwrap_or_else(|e| panic!("{name} to SPIR-V: {e}"));
    }
}

/// With the workgroup size overridden as the engines do, each module still
/// validates and translates to SPIR-V (what the Vulkan backend runs).
#[test]
fn composed_shaders_specialise_for_every_workgroup_size() {
    for (name, source) in compute_shaders() {
        let (name, source) = (name.as_str(), source.as_str());
        let (module, info) = validate(name, source);
        assert!(!module.entry_points.is_empty(), "{name} has no entry point");
        for wg in [1u32, 8, 64, 256, 1024] {
            let mut constants = naga::back::PipelineConstants::default();
            constants.insert("WORKGROUP_SIZE".to_string(), f64::from(wg));
            let (m, i) =
                naga::back::pipeline_constants::process_overrides(&module, &info, None, &constants)
                    .unwrap_or_else(|e| panic!("{name} with WORKGROUP_SIZE={wg}: {e}"));
            // The scan works on fixed 256-wide blocks; every other entry
            // point takes the engine's workgroup size.
            let want = if name.starts_with("grid/scan") {
                256
            } else {
                wg
            };
            for e in &m.entry_points {
                assert_eq!(e.workgroup_size, [want, 1, 1], "{name}::{}", e.name);
            }
            naga::back::spv::write_vec(&m, &i, &Default::default(), None)
                .unwrap_or_else(|e| panic!("{name} with WORKGROUP_SIZE={wg} to SPIR-V: {e}"));
        }
    }
}

/// The members (name, offset) and size of struct `name` in `module`.
fn struct_layout(module: &naga::Module, name: &str) -> (Vec<(String, u32)>, u32) {
    let ty = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no struct {name} in the module"))
        .1;
    match &ty.inner {
        naga::TypeInner::Struct { members, span } => (
            members
                .iter()
                .map(|m| (m.name.clone().unwrap(), m.offset))
                .collect(),
            *span,
        ),
        other => panic!("{name} is {other:?}"),
    }
}

/// The walls' uniforms in `walls.wgsl` are the sizes `gpu::grid::walls`
/// packs: `WallSet` (its servo rows and records where the rows go),
/// `WallPoses`, a record and a pose.
#[test]
fn wall_uniforms_are_laid_out_as_they_are_packed() {
    use jostle::gpu::grid::walls::{POSE_ROWS, POSES_BYTES, RECORD_ROWS, SERVO_OFFSET, SET_BYTES};
    use jostle::sim::geometry::MAX_WALLS;
    let grid = jostle::gpu::grid::grid_source_with(jostle::gpu::Split::ONE, true);
    let (module, _) = validate("grid/grid with meshes", &grid);
    let layout = |name: &str| struct_layout(&module, name);
    let (set, span) = layout("WallSet");
    assert_eq!(u64::from(span), SET_BYTES);
    assert_eq!(
        set,
        [
            ("head".to_string(), 0),
            ("scales".to_string(), 16),
            ("servo".to_string(), SERVO_OFFSET as u32),
            (
                "walls".to_string(),
                (SERVO_OFFSET as usize + 16 * MAX_WALLS) as u32
            ),
        ]
    );
    assert_eq!(layout("WallRecord").1 as usize, 16 * RECORD_ROWS);
    assert_eq!(layout("WallPose").1 as usize, 16 * POSE_ROWS);
    assert_eq!(u64::from(layout("WallPoses").1), POSES_BYTES);
    let (counters, _) = layout("GridCounters");
    assert_eq!(counters.last().unwrap(), &("loads".to_string(), 16));
}

/// `struct SimParams` and `struct Dispatch` in `common.wgsl` (and
/// `GridParams`, `Frame`) have the same fields at the same offsets as the
/// Rust structs uploaded into them.
#[test]
fn wgsl_structs_mirror_the_rust_ones() {
    use jostle::gpu::Dispatch;
    use jostle::sim::SimParams;
    use std::mem::{offset_of, size_of};
    let (module, _) = validate("common.wgsl", jostle::gpu::COMMON_WGSL);
    let (render_module, _) = validate("render/common.wgsl", jostle::render::common_wgsl());
    let grid = jostle::gpu::grid::grid_source(jostle::gpu::Split::ONE);
    let (grid_module, _) = validate("grid/grid", &grid);
    let (ghost_module, _) = validate("grid/ghost", jostle::gpu::grid::GHOST_SHADER);
    let layout = |name: &str| -> (Vec<(String, u32)>, u32) {
        let module = match name {
            "Frame" => &render_module,
            "GridParams" => &grid_module,
            "GhostParams" => &ghost_module,
            _ => &module,
        };
        struct_layout(module, name)
    };
    let sim = vec![
        ("gravity", offset_of!(SimParams, gravity)),
        ("dt", offset_of!(SimParams, dt)),
        ("ground_height", offset_of!(SimParams, ground_height)),
        ("restitution", offset_of!(SimParams, restitution)),
        ("radius", offset_of!(SimParams, radius)),
        ("workgroup_size", offset_of!(SimParams, workgroup_size)),
        ("seed", offset_of!(SimParams, seed)),
        ("response", offset_of!(SimParams, response)),
        ("stiffness", offset_of!(SimParams, stiffness)),
        ("damping", offset_of!(SimParams, damping)),
        (
            "tangential_damping",
            offset_of!(SimParams, tangential_damping),
        ),
        ("friction", offset_of!(SimParams, friction)),
        ("density", offset_of!(SimParams, density)),
        ("wall_half_extent", offset_of!(SimParams, wall_half_extent)),
        ("normal_model", offset_of!(SimParams, normal_model)),
        ("tangential_model", offset_of!(SimParams, tangential_model)),
        ("damping_mode", offset_of!(SimParams, damping_mode)),
        ("damping_form", offset_of!(SimParams, damping_form)),
        (
            "tangential_stiffness",
            offset_of!(SimParams, tangential_stiffness),
        ),
        ("youngs", offset_of!(SimParams, youngs)),
        ("poisson", offset_of!(SimParams, poisson)),
        ("rolling_friction", offset_of!(SimParams, rolling_friction)),
        (
            "rolling_stiffness",
            offset_of!(SimParams, rolling_stiffness),
        ),
        ("rolling_damping", offset_of!(SimParams, rolling_damping)),
        ("contact_slots", offset_of!(SimParams, contact_slots)),
        ("periodic", offset_of!(SimParams, periodic)),
        ("period_x", offset_of!(SimParams, period)),
        ("period_z", offset_of!(SimParams, period) + 4),
        (
            "twisting_friction",
            offset_of!(SimParams, twisting_friction),
        ),
        (
            "twisting_stiffness",
            offset_of!(SimParams, twisting_stiffness),
        ),
        ("twisting_damping", offset_of!(SimParams, twisting_damping)),
        ("cohesion_model", offset_of!(SimParams, cohesion_model)),
        ("surface_energy", offset_of!(SimParams, surface_energy)),
        (
            "cohesion_energy_density",
            offset_of!(SimParams, cohesion_energy_density),
        ),
        ("cohesion_reach", offset_of!(SimParams, cohesion_reach)),
        ("_pad0", offset_of!(SimParams, _pad)),
        ("_pad1", offset_of!(SimParams, _pad) + 4),
        ("_pad2", offset_of!(SimParams, _pad) + 8),
    ];
    let dispatch = vec![
        ("num_spheres", offset_of!(Dispatch, num_spheres)),
        ("groups_x", offset_of!(Dispatch, groups_x)),
        ("num_groups", offset_of!(Dispatch, num_groups)),
        ("_pad", offset_of!(Dispatch, _pad)),
    ];
    use jostle::render::FrameUniform as F;
    let frame = vec![
        ("view", offset_of!(F, view)),
        ("proj", offset_of!(F, proj)),
        ("view_proj", offset_of!(F, view_proj)),
        ("eye", offset_of!(F, eye)),
        ("light", offset_of!(F, light)),
        ("viewport", offset_of!(F, viewport)),
        ("point_size", offset_of!(F, point_size)),
        ("ground_height", offset_of!(F, ground_height)),
        ("color_by", offset_of!(F, color_by)),
        ("range_min", offset_of!(F, range_min)),
        ("range_max", offset_of!(F, range_max)),
        ("_pad0", offset_of!(F, _pad0)),
        ("highlight", offset_of!(F, highlight)),
        ("colormap", offset_of!(F, colormap)),
    ];
    use jostle::gpu::grid::GridParams as G;
    let grid = vec![
        ("cell", offset_of!(G, cell)),
        ("buckets", offset_of!(G, buckets)),
        ("wrap_x", offset_of!(G, wrap_x)),
        ("wrap_z", offset_of!(G, wrap_z)),
        ("owned", offset_of!(G, owned)),
        ("_pad1", offset_of!(G, _pad1)),
    ];
    use jostle::gpu::grid::GhostParams as H;
    let ghost = vec![
        ("n", offset_of!(H, n)),
        ("owned", offset_of!(H, owned)),
        ("sends", offset_of!(H, sends)),
        ("groups_x", offset_of!(H, groups_x)),
        ("limit", offset_of!(H, limit)),
        ("_pad0", offset_of!(H, _pad)),
        ("_pad1", offset_of!(H, _pad) + 4),
        ("_pad2", offset_of!(H, _pad) + 8),
    ];
    use jostle::sim::PairCoeffs as K;
    use jostle::sim::contact::pair::{PairHeader as T, TABLE_ENTRIES};
    let pair = vec![
        ("stiffness", offset_of!(K, stiffness)),
        ("tangential_stiffness", offset_of!(K, tangential_stiffness)),
        ("e_star", offset_of!(K, e_star)),
        ("g_star", offset_of!(K, g_star)),
        ("damping", offset_of!(K, damping)),
        ("tangential_damping", offset_of!(K, tangential_damping)),
        ("friction", offset_of!(K, friction)),
        ("rolling_friction", offset_of!(K, rolling_friction)),
        ("rolling_stiffness", offset_of!(K, rolling_stiffness)),
        ("rolling_damping", offset_of!(K, rolling_damping)),
        ("twisting_friction", offset_of!(K, twisting_friction)),
        ("twisting_stiffness", offset_of!(K, twisting_stiffness)),
        ("twisting_damping", offset_of!(K, twisting_damping)),
        ("surface_energy", offset_of!(K, surface_energy)),
        (
            "cohesion_energy_density",
            offset_of!(K, cohesion_energy_density),
        ),
        ("_pad", offset_of!(K, _pad)),
    ];
    // The header, then the entries: what `PairTable::uniform_bytes` writes.
    let table = vec![
        ("types", offset_of!(T, types)),
        ("bodies", offset_of!(T, bodies)),
        ("history", offset_of!(T, history)),
        ("_pad", offset_of!(T, _pad)),
        ("entries", size_of::<T>()),
    ];
    let table_bytes = jostle::sim::PairTable::of(&SimParams::default())
        .uniform_bytes()
        .len();
    assert_eq!(table_bytes, size_of::<T>() + TABLE_ENTRIES * size_of::<K>());
    for (name, rust, size) in [
        ("PairCoeffs", pair, size_of::<K>()),
        ("PairTable", table, table_bytes),
        ("GridParams", grid, size_of::<G>()),
        ("GhostParams", ghost, size_of::<H>()),
        ("SimParams", sim, size_of::<SimParams>()),
        ("Dispatch", dispatch, size_of::<Dispatch>()),
        ("Frame", frame, size_of::<F>()),
    ] {
        let (members, span) = layout(name);
        let rust: Vec<(String, u32)> = rust
            .into_iter()
            .map(|(n, o)| (n.to_string(), o as u32))
            .collect();
        assert_eq!(
            members, rust,
            "{name} fields or offsets differ between WGSL and Rust"
        );
        assert_eq!(span as usize, size, "{name} size differs");
    }
}
