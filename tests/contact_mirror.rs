//! The WGSL mirror of the contact law, function by function: each function
//! of `src/gpu/common.wgsl`'s law runs on the GPU (lavapipe in CI) through
//! the entry points of `tests/contact_mirror.wgsl`, and its Rust twin in
//! `jostle::sim::contact` (or `sim::physics`, `sim::integrate`) on the
//! same fresh random records; the two must agree to a few ulp.
//!
//! Every record has its own parameters: its model codes cycle through
//! every combination of normal model (2), tangential model (2), damping
//! mode (3) and damping form (3), and the inputs are drawn to reach every
//! branch: contacts at exactly δ = 0 (a hertz contact without stiffness),
//! histories that are zero, along the normal or in the tangent plane,
//! zero and non-zero rolling and twisting stiffnesses (Marshall and EPSD
//! defaults), forces far past and well below the Coulomb limit. Branches
//! are checked taken on both sides: each test counts its records that
//! slip and stick, and asserts both occur.
//!
//! Tolerance: |gpu − cpu| ≤ 16 ulp of the larger of the result and the
//! function's largest term (the GPU compiler may fuse a multiply-add or
//! sum a dot product in another order; both move a result by an ulp or
//! two of its terms, and a few of those meet in one function).

mod common;

use glam::{Vec3, Vec4, Vec4Swizzles};
use jostle::gpu::GpuContext;
use jostle::sim::contact::{self, Contact, History, Normal, cohesion, damping, normal, tangential};
use jostle::sim::{PairCoeffs, SimParams, integrate, physics};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use wgpu::util::DeviceExt;

const IN: usize = 8;
const OUT: usize = 6;
/// Records a function: every model combination 64 times.
const COMBOS: usize = 2 * 2 * 3 * 3;
const RECORDS: usize = COMBOS * 64;
const ULPS: f32 = 16.0;

/// One record's inputs.
#[derive(Clone)]
struct Record {
    p: SimParams,
    k: PairCoeffs,
    ins: [Vec4; IN],
}

/// The model codes of combination `i % COMBOS`.
fn codes(i: usize) -> (u32, u32, u32, u32) {
    let c = i % COMBOS;
    (
        (c % 2) as u32,
        (c / 2 % 2) as u32,
        (c / 4 % 3) as u32,
        (c / 12) as u32,
    )
}

fn unit(rng: &mut ChaCha8Rng) -> Vec3 {
    loop {
        let v = Vec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let l = v.length();
        if l > 0.1 && l <= 1.0 {
            return v / l;
        }
    }
}

fn vec(rng: &mut ChaCha8Rng, scale: f32) -> Vec3 {
    Vec3::new(
        rng.random_range(-scale..scale),
        rng.random_range(-scale..scale),
        rng.random_range(-scale..scale),
    )
}

/// 0 one time in `zero`, else uniform in `range`.
fn maybe(rng: &mut ChaCha8Rng, zero: u32, range: std::ops::Range<f32>) -> f32 {
    if rng.random_range(0..zero) == 0 {
        0.0
    } else {
        rng.random_range(range)
    }
}

fn params(rng: &mut ChaCha8Rng, i: usize) -> SimParams {
    let (normal, tangential, mode, form) = codes(i);
    let periodic = rng.random_range(0..4u32);
    SimParams {
        response: 1,
        normal_model: normal,
        tangential_model: tangential,
        damping_mode: mode,
        damping_form: form,
        dt: rng.random_range(1e-5..1e-3),
        gravity: vec(rng, 10.0).to_array(),
        ground_height: rng.random_range(-0.5..0.5),
        restitution: rng.random_range(0.0..1.0),
        periodic,
        period: [rng.random_range(0.5..2.0), rng.random_range(0.5..2.0)],
        cohesion_model: rng.random_range(0..4),
        cohesion_reach: maybe(rng, 2, 0.0..0.01),
        ..Default::default()
    }
}

fn coeffs(rng: &mut ChaCha8Rng) -> PairCoeffs {
    PairCoeffs {
        stiffness: rng.random_range(1e2..1e5),
        tangential_stiffness: rng.random_range(1e2..1e5),
        e_star: rng.random_range(1e5..1e9),
        g_star: rng.random_range(1e5..1e9),
        damping: rng.random_range(0.0..2.0),
        tangential_damping: rng.random_range(0.0..2.0),
        friction: maybe(rng, 8, 0.05..1.0),
        rolling_friction: maybe(rng, 4, 0.01..0.5),
        rolling_stiffness: maybe(rng, 2, 1e1..1e4),
        rolling_damping: maybe(rng, 2, 0.0..1.0),
        twisting_friction: maybe(rng, 4, 0.01..0.5),
        twisting_stiffness: maybe(rng, 2, 1e-4..1e-1),
        twisting_damping: maybe(rng, 2, 1e-6..1e-3),
        surface_energy: maybe(rng, 2, 0.01..10.0),
        cohesion_energy_density: maybe(rng, 2, 1e2..1e5),
        _pad: 0.0,
    }
}

/// A contact as four vec4s: (n, δ), (v, R*), (w, m*), (ω, lever); δ = 0
/// one time in 8.
fn contact_args(rng: &mut ChaCha8Rng) -> [Vec4; 4] {
    let r_eff = rng.random_range(0.005..0.1);
    [
        unit(rng).extend(maybe(rng, 8, 0.0..0.05 * r_eff)),
        vec(rng, 1.0).extend(r_eff),
        vec(rng, 0.2).extend(rng.random_range(1e-3..1.0)),
        vec(rng, 20.0).extend(rng.random_range(0.5..1.0) * 2.0 * r_eff),
    ]
}

fn contact_of(a: &[Vec4]) -> Contact {
    Contact {
        n: a[0].xyz(),
        overlap: a[0].w,
        v_rel: a[1].xyz(),
        r_eff: a[1].w,
        w_rel: a[2].xyz(),
        m_eff: a[2].w,
        rel_rot: a[3].xyz(),
        lever: a[3].w,
    }
}

fn contact_out(c: &Contact) -> [Vec4; OUT] {
    [
        c.n.extend(c.overlap),
        c.v_rel.extend(c.r_eff),
        c.w_rel.extend(c.m_eff),
        c.rel_rot.extend(c.lever),
        Vec4::X,
        Vec4::ZERO,
    ]
}

/// A displacement history relative to `n`: zero, along n (its rotation
/// collapses), in the tangent plane, or anywhere; scaled by `scale`.
fn history_vec(rng: &mut ChaCha8Rng, n: Vec3, scale: f32) -> Vec3 {
    match rng.random_range(0..4) {
        0 => Vec3::ZERO,
        1 => n * rng.random_range(-scale..scale),
        2 => {
            let v = vec(rng, scale);
            v - n * v.dot(n)
        }
        _ => vec(rng, scale),
    }
}

fn sphere(rng: &mut ChaCha8Rng, at: Vec3) -> [Vec4; 3] {
    [
        at.extend(rng.random_range(0.01..0.1)),
        vec(rng, 1.0).extend(rng.random_range(1e-3..1.0)),
        vec(rng, 20.0).extend(0.0),
    ]
}

/// What the GPU side computes: entry point `entry` of the harness over
/// `records`.
fn run_gpu(ctx: &GpuContext, entry: &str, records: &[Record]) -> Vec<[Vec4; OUT]> {
    let source = format!(
        "{}\n{}",
        jostle::gpu::COMMON_WGSL,
        include_str!("contact_mirror.wgsl")
    );
    let device = &ctx.device;
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("contact mirror"),
        source: wgpu::ShaderSource::Wgsl(source.as_str().into()),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(entry),
        layout: None,
        module: &module,
        entry_point: Some(entry),
        compilation_options: Default::default(),
        cache: None,
    });
    let storage = |label: &str, bytes: &[u8], usage: wgpu::BufferUsages| {
        device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: bytes,
            usage,
        })
    };
    let read = wgpu::BufferUsages::STORAGE;
    let params: Vec<SimParams> = records.iter().map(|r| r.p).collect();
    let pairs: Vec<PairCoeffs> = records.iter().map(|r| r.k).collect();
    let ins: Vec<Vec4> = records.iter().flat_map(|r| r.ins).collect();
    let out_bytes = (records.len() * OUT * 16) as u64;
    let buffers = [
        storage("cases", bytemuck::cast_slice(&params), read),
        storage("coeffs", bytemuck::cast_slice(&pairs), read),
        storage("ins", bytemuck::cast_slice(&ins), read),
        storage(
            "outs",
            &vec![0; out_bytes as usize],
            read | wgpu::BufferUsages::COPY_SRC,
        ),
        storage(
            "count",
            bytemuck::cast_slice(&[records.len() as u32, 0, 0, 0]),
            wgpu::BufferUsages::UNIFORM,
        ),
    ];
    // Entry points use only some bindings: bind those their layout has.
    let layout = pipeline.get_bind_group_layout(0);
    let used: Vec<u32> = used_bindings(&source, entry);
    let entries: Vec<wgpu::BindGroupEntry> = used
        .iter()
        .map(|&b| wgpu::BindGroupEntry {
            binding: b,
            resource: buffers[b as usize].as_entire_binding(),
        })
        .collect();
    let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(entry),
        layout: &layout,
        entries: &entries,
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let mut pass = encoder.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &group, &[]);
        pass.dispatch_workgroups(records.len().div_ceil(64) as u32, 1, 1);
    }
    ctx.queue.submit([encoder.finish()]);
    ctx.check().unwrap_or_else(|e| panic!("{entry}: {e}"));
    let bytes = ctx
        .read_buffers(&[(&buffers[3], out_bytes)])
        .unwrap_or_else(|e| panic!("{entry}: {e}"))
        .remove(0);
    let flat: Vec<Vec4> = bytemuck::pod_collect_to_vec(&bytes);
    flat.chunks_exact(OUT)
        .map(|c| std::array::from_fn(|k| c[k]))
        .collect()
}

/// The bindings an entry point of the harness reaches (a derived layout
/// holds only those): through naga's analysis of the module.
fn used_bindings(source: &str, entry: &str) -> Vec<u32> {
    let module = naga::front::wgsl::parse_str(source).expect("the harness parses");
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .expect("the harness validates");
    let index = module
        .entry_points
        .iter()
        .position(|e| e.name == entry)
        .unwrap_or_else(|| panic!("no entry point {entry}"));
    let ep = info.get_entry_point(index);
    module
        .global_variables
        .iter()
        .filter(|(h, _)| !ep[*h].is_empty())
        .filter_map(|(_, v)| v.binding.as_ref().map(|b| b.binding))
        .collect()
}

/// Compares `gpu` with `cpu` record by record; `scale(i)` is the largest
/// term of record i's function (0 where the results are its terms).
/// Returns the largest difference seen, in ulp.
fn compare(
    name: &str,
    records: &[Record],
    cpu: &[[Vec4; OUT]],
    gpu: &[[Vec4; OUT]],
    scale: impl Fn(usize) -> f32,
) -> f32 {
    let mut worst = 0.0f32;
    for (i, (c, g)) in cpu.iter().zip(gpu).enumerate() {
        for k in 0..OUT {
            for lane in 0..4 {
                let (a, b) = (c[k][lane], g[k][lane]);
                if a == b {
                    continue;
                }
                let size = a.abs().max(b.abs()).max(scale(i));
                let ulps = (a - b).abs() / (f32::EPSILON * size);
                assert!(
                    ulps <= ULPS,
                    "{name}, record {i} (codes {:?}), output {k}.{lane}: cpu {a:e}, gpu {b:e} \
                     ({ulps:.1} ulp of {size:e})\ncpu {c:?}\ngpu {g:?}\ninputs {:?}\npair {:?}",
                    codes(i),
                    records[i].ins,
                    records[i].k
                );
                worst = worst.max(ulps);
            }
        }
    }
    eprintln!("{name}: {} records, worst {worst:.2} ulp", records.len());
    worst
}

/// Records for one function: parameters and coefficients drawn for each,
/// its arguments from `args`.
fn records(
    rng: &mut ChaCha8Rng,
    mut args: impl FnMut(&mut ChaCha8Rng) -> [Vec4; IN],
) -> Vec<Record> {
    (0..RECORDS)
        .map(|i| Record {
            p: params(rng, i),
            k: coeffs(rng),
            ins: args(rng),
        })
        .collect()
}

fn pad<const K: usize>(a: [Vec4; K]) -> [Vec4; IN] {
    std::array::from_fn(|k| if k < K { a[k] } else { Vec4::ZERO })
}

fn out(v: &[Vec4]) -> [Vec4; OUT] {
    std::array::from_fn(|k| v.get(k).copied().unwrap_or(Vec4::ZERO))
}

/// Runs one function on both sides and compares.
fn check(
    ctx: &GpuContext,
    name: &str,
    records: &[Record],
    twin: impl Fn(&Record) -> [Vec4; OUT],
    scale: impl Fn(usize) -> f32,
) {
    let cpu: Vec<[Vec4; OUT]> = records.iter().map(&twin).collect();
    let gpu = run_gpu(ctx, &format!("t_{name}"), records);
    compare(name, records, &cpu, &gpu, scale);
}

/// The terms of a contact's cohesion (which may cancel each other and the
/// Hertz force): the JKR curve's two, the pull-off forces, the SJKR force.
fn cohesion_terms(c: &Contact, p: &SimParams, k: &PairCoeffs) -> f32 {
    let a = if cohesion::is_jkr(p, k) {
        cohesion::jkr_radius(c.overlap, c.r_eff, k)
    } else {
        (c.r_eff * c.overlap.max(0.0)).sqrt()
    };
    let a3 = a * a * a;
    let pi = std::f32::consts::PI;
    [
        4.0 / 3.0 * k.e_star * a3 / c.r_eff,
        (16.0 * pi * k.surface_energy * k.e_star * a3).sqrt(),
        8.0 * pi * k.surface_energy * c.r_eff,
        k.cohesion_energy_density * 2.0 * pi * c.r_eff * c.overlap.abs(),
    ]
    .into_iter()
    .fold(0.0, f32::max)
}

fn max_abs(vs: &[Vec3]) -> f32 {
    vs.iter().map(|v| v.abs().max_element()).fold(0.0, f32::max)
}

#[test]
fn geometry_and_integration_twins_agree() {
    let ctx = common::gpu();
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("contact_mirror geometry"));

    let recs = records(&mut rng, |r| pad([vec(r, 3.0).extend(0.0)]));
    check(
        &ctx,
        "min_image",
        &recs,
        |r| out(&[physics::min_image(r.ins[0].xyz(), &r.p).extend(0.0)]),
        |i| recs[i].ins[0].abs().max_element(),
    );

    let recs = records(&mut rng, |r| {
        pad([Vec4::new(
            r.random_range(-2.0..40.0),
            r.random_range(1..40) as f32,
            0.0,
            0.0,
        )])
    });
    check(
        &ctx,
        "type_of",
        &recs,
        |r| {
            let t = (r.ins[0].x.max(0.0) as u32).min(r.ins[0].y as u32 - 1);
            let table = jostle::sim::PairTable::of(&r.p);
            // The table's own clamp, for a one-type table.
            assert_eq!(table.type_of(r.ins[0].x), 0);
            out(&[Vec4::new(t as f32, 0.0, 0.0, 0.0)])
        },
        |_| 0.0,
    );

    // Pairs near touching: some apart, some overlapping, some at exactly
    // the sum of their radii, some across a periodic boundary.
    let mut touching = 0;
    let recs = records(&mut rng, |r| {
        let at = vec(r, 0.5);
        let a = sphere(r, at);
        let dir = unit(r);
        let mut b = sphere(r, Vec3::ZERO);
        let reach = a[0].w + b[0].w;
        let dist = match r.random_range(0..4) {
            0 => reach,
            1 => 0.0,
            _ => reach * r.random_range(0.8..1.2),
        };
        let shift = if r.random_range(0..4) == 0 { 1.0 } else { 0.0 };
        b[0] = (a[0].xyz() + dir * dist + Vec3::X * shift).extend(b[0].w);
        [a[0], a[1], a[2], b[0], b[1], b[2], Vec4::ZERO, Vec4::ZERO]
    });
    check(
        &ctx,
        "sphere_contact",
        &recs,
        |r| {
            let i = &r.ins;
            match contact::sphere_contact(i[0], i[1], i[2], i[3], i[4], i[5], &r.p) {
                Some(c) => contact_out(&c),
                None => [Vec4::ZERO; OUT],
            }
        },
        |i| {
            let r = &recs[i].ins;
            max_abs(&[r[0].xyz(), r[3].xyz(), r[1].xyz(), r[2].xyz() * r[0].w]).max(r[0].w)
        },
    );
    for r in &recs {
        let i = &r.ins;
        touching += usize::from(
            contact::sphere_contact(i[0], i[1], i[2], i[3], i[4], i[5], &r.p).is_some(),
        );
    }
    assert!(
        touching > RECORDS / 4 && touching < RECORDS,
        "{touching} touching"
    );

    let recs = records(&mut rng, |r| {
        let at = vec(r, 0.5);
        let a = sphere(r, at);
        pad([a[0], a[1], a[2], unit(r).extend(r.random_range(0.0..0.01))])
    });
    check(
        &ctx,
        "wall_contact",
        &recs,
        |r| {
            let i = &r.ins;
            contact_out(&contact::wall_contact(i[0], i[1], i[2], i[3].xyz(), i[3].w))
        },
        |i| recs[i].ins[0].w * recs[i].ins[2].abs().max_element(),
    );

    let recs = records(&mut rng, |r| {
        pad([
            vec(r, 1.0).extend(r.random_range(0.01..0.1)),
            vec(r, 2.0).extend(r.random_range(1e-3..1.0)),
        ])
    });
    check(
        &ctx,
        "integrate_sphere",
        &recs,
        |r| {
            let (mut p, mut v) = (r.ins[0], r.ins[1]);
            integrate::integrate_sphere(&mut p, &mut v, &r.p);
            out(&[p, v])
        },
        |i| 2.0 + recs[i].ins[1].abs().max_element(),
    );

    let recs = records(&mut rng, |r| {
        let at = vec(r, 1.0);
        let s = sphere(r, at);
        pad([
            s[0],
            s[1],
            s[2],
            vec(r, 10.0).extend(0.0),
            vec(r, 0.1).extend(0.0),
        ])
    });
    check(
        &ctx,
        "integrate_dem",
        &recs,
        |r| {
            let (mut p, mut v, mut w) = (r.ins[0], r.ins[1], r.ins[2]);
            integrate::integrate_dem(&mut p, &mut v, &mut w, r.ins[3].xyz(), r.ins[4].xyz(), &r.p);
            out(&[p, v, w])
        },
        |i| {
            let r = &recs[i];
            let m = r.ins[1].w;
            let inertia = 0.4 * m * r.ins[0].w * r.ins[0].w;
            max_abs(&[r.ins[0].xyz(), r.ins[1].xyz(), r.ins[2].xyz()])
                .max(r.ins[3].abs().max_element() / m * r.p.dt)
                .max(r.ins[4].abs().max_element() / inertia * r.p.dt)
                .max(10.0)
        },
    );
}

#[test]
fn normal_and_damping_twins_agree() {
    let ctx = common::gpu();
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("contact_mirror normal"));

    let recs = records(&mut rng, |r| {
        pad([Vec4::new(
            r.random_range(0.0..2.0),
            r.random_range(1e2..1e6),
            r.random_range(1e-3..1.0),
            0.0,
        )])
    });
    check(
        &ctx,
        "damping_coefficient",
        &recs,
        |r| {
            let a = r.ins[0];
            out(&[Vec4::new(
                damping::damping_coefficient(a.x, &r.p, a.y, a.z),
                0.0,
                0.0,
                0.0,
            )])
        },
        |_| 0.0,
    );

    let recs = records(&mut rng, |r| {
        pad([Vec4::new(
            r.random_range(0.0..100.0),
            r.random_range(0.0..100.0),
            r.random_range(-2.0..2.0),
            0.0,
        )])
    });
    check(
        &ctx,
        "normal_dashpot",
        &recs,
        |r| {
            let a = r.ins[0];
            out(&[Vec4::new(
                damping::normal_dashpot(a.x, a.y, a.z, &r.p),
                0.0,
                0.0,
                0.0,
            )])
        },
        |i| {
            let a = recs[i].ins[0];
            a.x.abs().max((a.y * a.z).abs())
        },
    );

    let recs = records(&mut rng, |r| pad(contact_args(r)));
    check(
        &ctx,
        "normal_elastic",
        &recs,
        |r| {
            let (f, k, kd, a) = normal::normal_elastic(&contact_of(&r.ins), &r.p, &r.k);
            out(&[Vec4::new(f, k, kd, a)])
        },
        |i| cohesion_terms(&contact_of(&recs[i].ins), &recs[i].p, &recs[i].k),
    );
    check(
        &ctx,
        "normal_force",
        &recs,
        |r| {
            let n = normal::normal_force(&contact_of(&r.ins), &r.p, &r.k);
            out(&[Vec4::new(n.force, n.stiffness, n.radius, n.load)])
        },
        |i| {
            // The elastic force, the dashpot's and cohesion's, which may
            // cancel.
            let r = &recs[i];
            let c = contact_of(&r.ins);
            let (f, _, kd, _) = normal::normal_elastic(&c, &r.p, &r.k);
            let gamma = damping::damping_coefficient(r.k.damping, &r.p, kd, c.m_eff);
            f.abs()
                .max((gamma * c.v_rel.dot(c.n)).abs())
                .max(cohesion_terms(&c, &r.p, &r.k))
        },
    );
}

#[test]
fn tangential_rolling_and_twisting_twins_agree() {
    let ctx = common::gpu();
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("contact_mirror tangential"));

    let recs = records(&mut rng, |r| {
        let n = unit(r);
        pad([history_vec(r, n, 1e-3).extend(0.0), n.extend(0.0)])
    });
    check(
        &ctx,
        "rotate_into_plane",
        &recs,
        |r| out(&[tangential::rotate_into_plane(r.ins[0].xyz(), r.ins[1].xyz()).extend(0.0)]),
        |i| recs[i].ins[0].abs().max_element(),
    );

    let recs = records(&mut rng, |r| {
        let f = vec(r, 10.0);
        let cap = match r.random_range(0..3) {
            0 => f.length(),
            1 => 0.0,
            _ => r.random_range(0.0..20.0),
        };
        pad([f.extend(cap)])
    });
    check(
        &ctx,
        "cap_force",
        &recs,
        |r| {
            let (f, capped) = tangential::cap_force(r.ins[0].xyz(), r.ins[0].w);
            out(&[f.extend(if capped { 1.0 } else { 0.0 })])
        },
        |i| recs[i].ins[0].abs().max_element(),
    );

    let recs = records(&mut rng, |r| {
        pad([
            vec(r, 10.0).extend(r.random_range(0.0..2.0)),
            vec(r, 1.0).extend(maybe(r, 3, 1e2..1e5)),
        ])
    });
    check(
        &ctx,
        "back_solve",
        &recs,
        |r| {
            let (a, b) = (r.ins[0], r.ins[1]);
            out(&[tangential::back_solve(a.xyz(), b.xyz(), a.w, b.w).extend(0.0)])
        },
        |i| {
            let (a, b) = (recs[i].ins[0], recs[i].ins[1]);
            if b.w > 0.0 {
                (a.abs().max_element() + b.abs().max_element() * a.w) / b.w
            } else {
                0.0
            }
        },
    );

    let recs = records(&mut rng, |r| {
        let c = contact_args(r);
        let a = (c[1].w * c[0].w).sqrt();
        [
            c[0],
            c[1],
            c[2],
            c[3],
            Vec4::new(a, 0.0, 0.0, 0.0),
            Vec4::ZERO,
            Vec4::ZERO,
            Vec4::ZERO,
        ]
    });
    check(
        &ctx,
        "tangential_coefficients",
        &recs,
        |r| {
            let (kt, g) =
                tangential::tangential_coefficients(&contact_of(&r.ins), &r.p, &r.k, r.ins[4].x);
            out(&[Vec4::new(kt, g, 0.0, 0.0)])
        },
        |_| 0.0,
    );

    let recs = records(&mut rng, |r| {
        pad([
            vec(r, 1.0).extend(r.random_range(0.0..10.0)),
            Vec4::new(r.random_range(0.0..20.0), 0.0, 0.0, 0.0),
        ])
    });
    check(
        &ctx,
        "tangential_viscous",
        &recs,
        |r| {
            out(&[
                tangential::tangential_viscous(r.ins[0].xyz(), r.ins[0].w, r.ins[1].x, &r.k)
                    .extend(0.0),
            ])
        },
        |i| recs[i].ins[0].abs().max_element() * recs[i].ins[1].x,
    );

    // The spring: kt·h and γ·vt spanning the Coulomb limit μ·|Fn| (and kt
    // = 0 now and then, a hertz contact at δ = 0).
    let (mut slipped, mut stuck) = (0, 0);
    let recs = records(&mut rng, |r| {
        let n = unit(r);
        let vt = {
            let v = vec(r, 0.5);
            v - n * v.dot(n)
        };
        let kt = maybe(r, 8, 1e2..1e5);
        pad([
            n.extend(0.0),
            vt.extend(r.random_range(0.0..5.0)),
            Vec4::new(kt, r.random_range(0.0..2.0), 0.0, 0.0),
            history_vec(r, n, 1e-3).extend(0.0),
        ])
    });
    // (force, updated history) of record r.
    let spring = |r: &Record| {
        let i = &r.ins;
        let mut h = i[3].xyz();
        let f = tangential::tangential_history(
            i[0].xyz(),
            i[1].xyz(),
            i[1].w,
            i[2].x,
            i[2].y,
            &r.p,
            &r.k,
            &mut h,
        );
        (f, h)
    };
    check(
        &ctx,
        "tangential_history",
        &recs,
        |r| {
            let (f, h) = spring(r);
            out(&[f.extend(0.0), h.extend(0.0)])
        },
        |j| {
            let i = &recs[j].ins;
            let (kt, g) = (i[2].x, i[2].y);
            let h = i[3].abs().max_element() + i[1].abs().max_element() * recs[j].p.dt;
            let terms = kt * h + g * i[1].abs().max_element();
            // The back-solved history: its terms over kt.
            terms.max(if kt > 0.0 { terms / kt } else { 0.0 }).max(h)
        },
    );
    for r in &recs {
        let i = &r.ins;
        let (f, _) = spring(r);
        let trial = (tangential::rotate_into_plane(i[3].xyz(), i[0].xyz()) + i[1].xyz() * r.p.dt)
            * -i[2].x
            - i[1].xyz() * i[2].y;
        if f != trial {
            slipped += 1;
        } else {
            stuck += 1;
        }
    }
    assert!(
        slipped > RECORDS / 10 && stuck > RECORDS / 10,
        "{slipped} slipped, {stuck} stuck"
    );

    let normal_args = |r: &mut ChaCha8Rng, c: &[Vec4; 4]| {
        let a = (c[1].w * c[0].w).sqrt();
        Vec4::new(
            r.random_range(-5.0..50.0),
            r.random_range(0.0..1e5),
            a,
            r.random_range(0.0..50.0),
        )
    };
    let recs = records(&mut rng, |r| {
        let c = contact_args(r);
        let nrm = normal_args(r, &c);
        let hr = history_vec(r, c[0].xyz(), 1e-4);
        [
            c[0],
            c[1],
            c[2],
            c[3],
            nrm,
            hr.extend(0.0),
            Vec4::ZERO,
            Vec4::ZERO,
        ]
    });
    // The dashpot's part is the energy books' only (no WGSL twin).
    let normal_of = |a: Vec4| Normal {
        force: a.x,
        stiffness: a.y,
        radius: a.z,
        load: a.w,
        dashpot: 0.0,
    };
    check(
        &ctx,
        "rolling_resistance",
        &recs,
        |r| {
            let mut hr = r.ins[5].xyz();
            let t = contact::rolling::rolling_resistance(
                &contact_of(&r.ins),
                &normal_of(r.ins[4]),
                &r.p,
                &r.k,
                &mut hr,
            );
            out(&[t.extend(0.0), hr.extend(0.0)])
        },
        |i| {
            let r = &recs[i];
            let c = contact_of(&r.ins);
            let kr =
                r.k.rolling_stiffness
                    .max(2.25 * r.k.rolling_friction.powi(2) * r.ins[4].y);
            let v = c.rel_rot.abs().max_element() * c.r_eff;
            let h = r.ins[5].abs().max_element() + v * r.p.dt;
            let f = kr * h + r.k.rolling_damping * v;
            (f * c.r_eff)
                .max(if kr > 0.0 { f / kr } else { 0.0 })
                .max(h)
        },
    );

    let recs = records(&mut rng, |r| {
        let c = contact_args(r);
        let nrm = normal_args(r, &c);
        let b = Vec4::new(
            maybe(r, 8, 1e2..1e5),
            r.random_range(0.0..2.0),
            r.random_range(-0.1..0.1),
            0.0,
        );
        [c[0], c[1], c[2], c[3], nrm, b, Vec4::ZERO, Vec4::ZERO]
    });
    check(
        &ctx,
        "twisting_resistance",
        &recs,
        |r| {
            let mut tw = r.ins[5].z;
            let t = contact::twisting::twisting_resistance(
                &contact_of(&r.ins),
                &normal_of(r.ins[4]),
                r.ins[5].x,
                r.ins[5].y,
                &r.p,
                &r.k,
                &mut tw,
            );
            out(&[t.extend(0.0), Vec4::new(tw, 0.0, 0.0, 0.0)])
        },
        |i| {
            let r = &recs[i];
            let c = contact_of(&r.ins);
            let a2 = r.ins[4].z * r.ins[4].z;
            let k = r.k.twisting_stiffness.max(0.5 * r.ins[5].x * a2);
            let g = r.k.twisting_damping.max(0.5 * r.ins[5].y * a2);
            let rate = c.rel_rot.abs().max_element();
            let s = r.ins[5].z.abs() + rate * r.p.dt;
            let t = k * s + g * rate;
            t.max(if k > 0.0 { t / k } else { 0.0 }).max(s)
        },
    );
}

#[test]
fn the_composed_contact_force_agrees() {
    let ctx = common::gpu();
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("contact_mirror contact_force"));
    let mut recs = records(&mut rng, |r| {
        let c = contact_args(r);
        let n = c[0].xyz();
        [
            c[0],
            c[1],
            c[2],
            c[3],
            history_vec(r, n, 1e-3).extend(r.random_range(-0.05..0.05)),
            history_vec(r, n, 1e-4).extend(0.0),
            Vec4::ZERO,
            Vec4::ZERO,
        ]
    });
    // JKR contacts in tension, a quarter of them.
    for r in &mut recs {
        if r.p.normal_model == 1 && cohesion::is_jkr(&r.p, &r.k) && rng.random_range(0..4) == 0 {
            r.ins[0].w = cohesion::jkr_break(r.ins[1].w, &r.k) * rng.random_range(0.0..0.9);
        }
    }
    let force = |r: &Record| {
        let mut h = History {
            tangential: r.ins[4].xyz(),
            twist: r.ins[4].w,
            rolling: r.ins[5].xyz(),
        };
        let (f, t) = contact::contact_force(&contact_of(&r.ins), &r.p, &r.k, &mut h);
        (f, t, h)
    };
    check(
        &ctx,
        "contact_force",
        &recs,
        |r| {
            let (f, t, h) = force(r);
            out(&[
                f.extend(0.0),
                t.extend(0.0),
                h.tangential.extend(h.twist),
                h.rolling.extend(0.0),
            ])
        },
        |i| {
            // The sub-models' terms: their forces, torques and springs
            // (of which the composed results are sums, and the
            // back-solved springs quotients).
            let r = &recs[i];
            let c = contact_of(&r.ins);
            let n = normal::normal_force(&c, &r.p, &r.k);
            let (kt, g) = tangential::tangential_coefficients(&c, &r.p, &r.k, n.radius);
            let v = c.v_rel.abs().max_element() + c.w_rel.abs().max_element();
            let h = r.ins[4].abs().max_element() + r.ins[5].abs().max_element() + v * r.p.dt;
            let kr =
                r.k.rolling_stiffness
                    .max(2.25 * r.k.rolling_friction.powi(2) * n.stiffness);
            let spin = c.rel_rot.abs().max_element();
            let terms = [
                n.force.abs(),
                cohesion_terms(&c, &r.p, &r.k),
                (n.stiffness * c.overlap).abs(),
                kt * h + g * v,
                (kt * h + g * v) * c.lever,
                (kr * h + r.k.rolling_damping * spin * c.r_eff) * c.r_eff,
                r.k.twisting_stiffness.max(0.5 * kt * n.radius * n.radius) * (h + spin * r.p.dt),
                r.k.twisting_damping.max(0.5 * g * n.radius * n.radius) * spin,
            ];
            let big = terms.into_iter().fold(0.0, f32::max);
            let stiff = [
                kt,
                kr,
                r.k.twisting_stiffness.max(0.5 * kt * n.radius * n.radius),
            ]
            .into_iter()
            .filter(|&k| k > 0.0)
            .fold(f32::INFINITY, f32::min);
            big.max(if stiff.is_finite() { big / stiff } else { 0.0 })
                .max(h)
        },
    );
    // Both sides of the tangential cap, and history kept by rolling and
    // twisting, occur among the records.
    let (mut rolled, mut twisted) = (0, 0);
    for r in &recs {
        let (_, _, h) = force(r);
        rolled += usize::from(r.k.rolling_friction > 0.0 && h.rolling != Vec3::ZERO);
        twisted += usize::from(r.k.twisting_friction > 0.0 && h.twist != r.ins[4].w);
    }
    assert!(
        rolled > RECORDS / 4 && twisted > RECORDS / 4,
        "{rolled} rolled, {twisted} twisted"
    );
}

/// An overlap for a cohesive pair: touching (δ ≥ 0) or in tension, short
/// of the JKR snap but not within its last tenth (where the root is
/// double and f32 resolves the contact radius to √ε only), or past it.
fn cohesive_overlap(r: &mut ChaCha8Rng, r_eff: f32, k: &PairCoeffs) -> f32 {
    let snap = cohesion::jkr_break(r_eff, k);
    match r.random_range(0..4) {
        0 if snap < 0.0 => snap * r.random_range(0.0..0.9),
        1 if snap < 0.0 => snap * r.random_range(1.1..2.0),
        _ => maybe(r, 8, 0.0..0.05 * r_eff),
    }
}

#[test]
fn the_cohesion_twins_agree() {
    let ctx = common::gpu();
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("contact_mirror cohesion"));
    // The JKR curve: snap, contact radius and force, where it holds.
    let mut recs = records(&mut rng, |_| [Vec4::ZERO; IN]);
    for r in &mut recs {
        r.k.surface_energy = rng.random_range(0.01..10.0);
        let r_eff = rng.random_range(0.005..0.1);
        let snap = cohesion::jkr_break(r_eff, &r.k);
        let delta = match rng.random_range(0..3) {
            0 => snap * rng.random_range(0.0..0.9),
            1 => 0.0,
            _ => rng.random_range(0.0..0.05 * r_eff),
        };
        r.ins[0] = Vec4::new(delta, r_eff, 0.0, 0.0);
    }
    let jkr = |r: &Record| {
        let (delta, r_eff) = (r.ins[0].x, r.ins[0].y);
        let a = cohesion::jkr_radius(delta, r_eff, &r.k);
        Vec4::new(
            cohesion::jkr_break(r_eff, &r.k),
            a,
            cohesion::jkr_force(a, r_eff, &r.k),
            0.0,
        )
    };
    check(
        &ctx,
        "jkr",
        &recs,
        |r| out(&[jkr(r)]),
        |i| {
            let r = &recs[i];
            let c = Contact {
                overlap: r.ins[0].x,
                r_eff: r.ins[0].y,
                ..contact_of(&r.ins)
            };
            let p = SimParams {
                cohesion_model: 1,
                ..r.p
            };
            cohesion_terms(&c, &p, &r.k).max(jkr(r).y)
        },
    );
    // The curve solved: δ(a) of the returned radius is the overlap.
    for r in &recs {
        let (delta, r_eff) = (f64::from(r.ins[0].x), f64::from(r.ins[0].y));
        let a = f64::from(jkr(r).y);
        let back = a * a / r_eff
            - (4.0 * std::f64::consts::PI * f64::from(r.k.surface_energy) * a
                / f64::from(r.k.e_star))
            .sqrt();
        assert!(
            (back - delta).abs() <= 1e-4 * (a * a / r_eff),
            "δ {delta} gives a = {a}, whose δ is {back}"
        );
    }

    // Cohesion on the normal force, and whether a contact holds.
    let mut recs = records(&mut rng, |r| {
        let c = contact_args(r);
        let existed = if r.random_range(0..2) == 0 { 1.0 } else { 0.0 };
        [
            Vec4::new(
                existed,
                0.0,
                r.random_range(-5.0..50.0),
                r.random_range(-5.0..50.0),
            ),
            c[0],
            c[1],
            c[2],
            c[3],
            Vec4::ZERO,
            Vec4::ZERO,
            Vec4::ZERO,
        ]
    });
    for r in &mut recs {
        r.ins[1].w = cohesive_overlap(&mut rng, r.ins[2].w, &r.k);
    }
    let cohesive = |r: &Record| {
        let c = contact_of(&r.ins[1..]);
        let (f, load) = cohesion::cohesive_force(r.ins[0].z, r.ins[0].w, &c, &r.p, &r.k);
        let held = cohesion::holds(&c, &r.p, &r.k, r.ins[0].x > 0.0);
        let jkr = cohesion::is_jkr(&r.p, &r.k);
        Vec4::new(f, load, f32::from(u8::from(held)), f32::from(u8::from(jkr)))
    };
    check(
        &ctx,
        "cohesive_force",
        &recs,
        |r| out(&[cohesive(r)]),
        |i| {
            let r = &recs[i];
            let c = contact_of(&r.ins[1..]);
            cohesion_terms(&c, &r.p, &r.k)
                .max(r.ins[0].z.abs())
                .max(r.ins[0].w.abs())
        },
    );
    // Contacts in tension both hold and snap among the records.
    let (mut held, mut snapped) = (0, 0);
    for r in &recs {
        if r.ins[1].w < 0.0 {
            let h = cohesive(r).z > 0.0;
            held += usize::from(h);
            snapped += usize::from(!h);
        }
    }
    assert!(
        held > RECORDS / 200 && snapped > RECORDS / 200,
        "{held} held, {snapped} snapped"
    );
}
