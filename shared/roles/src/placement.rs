//! Where a component runs: the launcher names a core in `INHAND_CORE` when it starts a
//! component, and the component moves its loop's thread there once its ports are up
//! ([`settle`]). Start-up (scene, ports, iceoryx2 records) thus runs on every core in
//! parallel, and only the serial loop shares one.

/// The environment variable that names the core a component's loop runs on.
pub const CORE_ENV: &str = "INHAND_CORE";

/// Restricts the calling thread (pid 0) or a process to one core.
pub fn pin(pid: libc::pid_t, core: usize) -> std::io::Result<()> {
    // SAFETY: a zeroed cpu_set_t is the empty set; CPU_SET stays inside it for core < 1024.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(core, &mut set);
        if libc::sched_setaffinity(pid, std::mem::size_of::<libc::cpu_set_t>(), &set) == 0 {
            Ok(())
        } else {
            Err(std::io::Error::last_os_error())
        }
    }
}

/// Moves the calling thread to the core the launcher named, if it named one. A core that is
/// not there (a component started by hand with a stale variable) leaves it where it is.
pub fn settle() {
    if let Some(core) = std::env::var(CORE_ENV).ok().and_then(|v| v.parse::<usize>().ok())
        && let Err(e) = pin(0, core)
    {
        tracing::warn!("{CORE_ENV}={core}: {e}; running unpinned");
    }
}
