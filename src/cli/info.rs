//! `jostle info`: adapters, the chosen one, and its relevant limits; or,
//! given a file, what it holds.

use jostle::Error;
use jostle::gpu::{
    BYTES_PER_SPHERE_BUFFER, GpuContext, NO_ADAPTER_HELP, describe_adapter, list_adapters,
};

pub fn info() -> Result<(), Error> {
    let adapters = list_adapters();
    println!("adapters found: {}", adapters.len());
    for a in &adapters {
        let i = a.get_info();
        println!(
            "  - {}  driver: {} {}",
            describe_adapter(&i),
            i.driver,
            i.driver_info
        );
    }
    if adapters.is_empty() {
        println!("no adapter: {NO_ADAPTER_HELP}");
        println!("the CPU engine (--engine cpu-seq) works without one");
        return Ok(());
    }
    let ctx = GpuContext::new()?;
    let l = ctx.limits();
    println!("chosen: {}", ctx.describe());
    if ctx.is_software() {
        println!("  (a software adapter: it runs on the CPU, so its timings are CPU figures)");
    }
    println!(
        "  timestamp queries:                 {}",
        if ctx.timestamps {
            "yes"
        } else {
            "no (wall-clock timing)"
        }
    );
    println!(
        "  max storage buffer binding:        {} bytes",
        l.max_storage_buffer_binding_size
    );
    println!(
        "  max buffer size:                   {} bytes",
        l.max_buffer_size
    );
    println!(
        "  max storage buffers per stage:     {}",
        l.max_storage_buffers_per_shader_stage
    );
    let max = jostle::gpu::max_spheres(&l);
    let split = jostle::gpu::Split::for_spheres(&l, max as u32);
    println!(
        "  => max spheres N:                  {max}{}",
        if split.parts > 1 {
            format!(
                " (past {} spheres the state arrays are bound in parts of {})",
                l.max_storage_buffer_binding_size / BYTES_PER_SPHERE_BUFFER,
                split.per_part()
            )
        } else {
            String::new()
        }
    );
    println!(
        "  max invocations per workgroup:     {}",
        l.max_compute_invocations_per_workgroup
    );
    println!(
        "  max workgroup size x:              {}",
        l.max_compute_workgroup_size_x
    );
    println!(
        "  max workgroup storage:             {} bytes",
        l.max_compute_workgroup_storage_size
    );
    println!(
        "  max workgroups per dimension:      {}",
        l.max_compute_workgroups_per_dimension
    );
    println!(
        "  storage offset alignment:          {} bytes",
        l.min_storage_buffer_offset_alignment
    );
    Ok(())
}

/// `jostle info FILE`: format, frames, particles, columns, box.
/// `jostle info --case CHECKPOINT`: the case file the checkpoint recorded.
pub fn case_of(path: &std::path::Path) -> Result<(), Error> {
    let c = jostle::io::Checkpoint::read(path)?;
    match c.case {
        Some(case) => {
            print!("{case}");
            Ok(())
        }
        None => Err(Error::invalid(format!(
            "{} records no case file (it was written by Python, a benchmark or an older \
             jostle): `jostle info {}` lists its parameters",
            path.display(),
            path.display()
        ))),
    }
}

pub fn file_info(path: &std::path::Path, format: Option<jostle::io::Format>) -> Result<(), Error> {
    use jostle::io::{Checkpoint, Trajectory, Values};
    if format.is_none() && Checkpoint::is_checkpoint(path) {
        // Checked whole (the checksum, streamed); only the header is read.
        let lines = jostle::io::CheckpointReader::open(path)?.describe()?;
        println!("{}", path.display());
        for (k, v) in lines {
            println!("  {k:<20} {v}");
        }
        return Ok(());
    }
    let t = Trajectory::open(path, format)?;
    let frames = t.wait_indexed(false);
    let first = t.read(0)?;
    println!("{}", path.display());
    println!("  format      {}", t.format().name());
    println!("  frames      {frames}");
    if let Some(p) = t.problem() {
        println!("  warning     {p}");
    }
    println!("  particles   {} in frame 0", first.len());
    if let Some(s) = first.timestep {
        println!("  timestep    {s} in frame 0");
    }
    if let Some(s) = first.time {
        println!("  time        {s} in frame 0");
    }
    match &first.bbox {
        Some(b) => {
            let (lo, hi) = b.bounds();
            println!(
                "  box         {:?} to {:?}{}, periodic {:?}",
                lo,
                hi,
                if b.is_orthogonal() { "" } else { " (tilted)" },
                b.pbc
            );
        }
        None => println!("  box         none in the file (the data's bounds are drawn)"),
    }
    println!(
        "  radius      {}",
        if first.radii.is_some() {
            "from the file"
        } else {
            "none in the file (render and view pick one; --radius-from sets it)"
        }
    );
    println!("  columns (--color-by any numeric one):");
    for name in first.numeric_columns() {
        let v = first.column_values(&name).unwrap_or_default();
        if v.is_empty() {
            // LAMMPS `fix pour` trajectories start with no atoms.
            println!("    {name:<16} no particles in frame 0");
            continue;
        }
        let (lo, hi) = v
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                (a.min(*x), b.max(*x))
            });
        println!("    {name:<16} {lo:.6e} … {hi:.6e}");
    }
    for a in &first.attributes {
        if let Values::Text(v) = &a.values {
            let mut kinds: Vec<&String> = v.iter().collect();
            kinds.sort();
            kinds.dedup();
            println!(
                "    {:<16} text: {}",
                a.name,
                kinds
                    .iter()
                    .take(8)
                    .map(|s| s.as_str())
                    .collect::<Vec<_>>()
                    .join(" ")
            );
        }
    }
    Ok(())
}
