//! `jostle info`: adapters, the chosen one, and its relevant limits.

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
        "  => max spheres N:                  {}",
        ctx.max_storage_bytes() / BYTES_PER_SPHERE_BUFFER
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
