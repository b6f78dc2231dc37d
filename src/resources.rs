//! What this machine can give a run: the host memory available (the
//! smaller of the kernel's estimate and the cgroup's limit, as a container
//! or a Slurm job sees it), and byte counts written for people.

/// Bytes of memory a new allocation can have without swapping or meeting
/// the OOM killer: `MemAvailable` from `/proc/meminfo`, or less where a
/// cgroup (v2 `memory.max`, v1 `memory.limit_in_bytes`) caps this process
/// lower. `None` where neither can be read (not Linux).
pub fn available_memory() -> Option<u64> {
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok().and_then(|m| {
        m.lines()
            .find_map(|l| l.strip_prefix("MemAvailable:"))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
            .map(|kb| kb * 1024)
    });
    let read = |p: &str| -> Option<u64> { std::fs::read_to_string(p).ok()?.trim().parse().ok() };
    let cgroup = match (
        read("/sys/fs/cgroup/memory.max"),
        read("/sys/fs/cgroup/memory.current"),
    ) {
        (Some(max), Some(cur)) => Some(max.saturating_sub(cur)),
        _ => match (
            read("/sys/fs/cgroup/memory/memory.limit_in_bytes"),
            read("/sys/fs/cgroup/memory/memory.usage_in_bytes"),
        ) {
            // v1 reports "no limit" as a huge number.
            (Some(max), Some(cur)) if max < 1 << 60 => Some(max.saturating_sub(cur)),
            _ => None,
        },
    };
    match (meminfo, cgroup) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

/// Bytes free to this user on the file system holding `dir` (`statvfs`'s
/// available blocks). `None` where it cannot be asked.
#[cfg(unix)]
pub fn free_disk(dir: &std::path::Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(dir.as_os_str().as_bytes()).ok()?;
    // SAFETY: `statvfs` is plain old data, so all-zero bytes are a valid
    // value; the call only writes into it, through a pointer to this local
    // that outlives the call, and reads `c`, a NUL-terminated string that
    // lives until the end of this function.
    let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
    let rc = unsafe { libc::statvfs(c.as_ptr(), &mut st) };
    // fsblkcnt_t and c_ulong are 32 bits on some targets, 64 here.
    #[allow(clippy::useless_conversion)]
    let (blocks, size) = (u64::from(st.f_bavail), u64::from(st.f_frsize));
    (rc == 0).then(|| blocks.saturating_mul(size))
}

#[cfg(not(unix))]
pub fn free_disk(_dir: &std::path::Path) -> Option<u64> {
    None
}

/// A `kB` field of `/proc/self/status`, in bytes.
fn status_kb(field: &str) -> Option<u64> {
    std::fs::read_to_string("/proc/self/status")
        .ok()?
        .lines()
        .find_map(|l| l.strip_prefix(field))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        .map(|kb| kb * 1024)
}

/// This process's peak resident memory so far (`VmHWM`), in bytes.
pub fn peak_rss() -> Option<u64> {
    status_kb("VmHWM:")
}

/// This process's resident memory now (`VmRSS`), in bytes.
pub fn current_rss() -> Option<u64> {
    status_kb("VmRSS:")
}

/// The most bytes one growing structure (a neighbour list, a contact
/// table) may take: half the memory available, or 8 GiB where that cannot
/// be read.
pub fn allocation_budget() -> u64 {
    available_memory().map_or(8 << 30, |a| a / 2)
}

/// A byte count for people: "9.3 GB", "512 kB".
pub fn human_bytes(b: u64) -> String {
    let b = b as f64;
    if b >= 1e12 {
        format!("{:.1} TB", b / 1e12)
    } else if b >= 1e9 {
        format!("{:.1} GB", b / 1e9)
    } else if b >= 1e6 {
        format!("{:.1} MB", b / 1e6)
    } else if b >= 1e3 {
        format!("{:.0} kB", b / 1e3)
    } else {
        format!("{b:.0} B")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn memory_is_read_and_bytes_read_well() {
        // Linux, where the tests run: some memory is available.
        let a = available_memory().expect("/proc/meminfo");
        assert!(a > 1 << 20 && a < 1 << 50, "{a}");
        assert_eq!(human_bytes(9_300_000_000), "9.3 GB");
        assert_eq!(human_bytes(512_000), "512 kB");
        assert_eq!(human_bytes(12), "12 B");
    }
}
