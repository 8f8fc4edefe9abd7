//! Core placement. The lockstep loop is serial — simulator, noise injector, controller,
//! simulator — so by default (`--placement core`) a run's four processes share one core: each
//! hand-over is then a context switch on a running core, where waking a process on an idle
//! core of a virtual machine costs tens of microseconds, and the recorder, woken once a batch,
//! takes little from the loop. A run holds its core with a lock file for its whole length, so
//! that parallel runs (a sweep's jobs, two terminals) take different cores; when every core is
//! held, a run goes unpinned. `split` keeps the earlier placement (the control path on the last
//! core, the recorder on the first; in real time the simulator alone on the last); `free`
//! leaves it all to the scheduler.

use inhand_shared::{Component, Placement, Run};
use std::fs::File;
use std::os::fd::AsRawFd;
use std::os::unix::process::CommandExt;
use std::path::PathBuf;

/// The number of cores, the default number of parallel episodes.
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The cores this process may run on, in order.
pub fn allowed_cores() -> Vec<usize> {
    // SAFETY: a zeroed cpu_set_t is a valid empty set for sched_getaffinity to fill in.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return (0..cores()).collect();
        }
        (0..libc::CPU_SETSIZE as usize).filter(|&c| libc::CPU_ISSET(c, &set)).collect()
    }
}

/// The core of the control path with `split`: the last one.
pub fn control_core() -> usize {
    allowed_cores().last().copied().unwrap_or(0)
}

/// A core held for one run: the lock on its file is released when this drops (or the process
/// dies).
#[derive(Debug)]
pub struct CoreLease {
    pub core: usize,
    _file: File,
}

fn lease_dir() -> PathBuf {
    let root =
        inhand_shared::transport::ROOT_PATH_PATTERN.replace("{uid}", &inhand_shared::transport::uid().to_string());
    PathBuf::from(root).join("cores")
}

impl CoreLease {
    /// The first core, from the last down, that no other run holds; `None` when all are held.
    pub fn take() -> Option<Self> {
        let dir = lease_dir();
        std::fs::create_dir_all(&dir).ok()?;
        allowed_cores().into_iter().rev().find_map(|core| {
            let file =
                File::options().create(true).truncate(false).write(true).open(dir.join(format!("{core}.lock"))).ok()?;
            // SAFETY: flock on a file descriptor we own; LOCK_NB never blocks.
            let locked = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } == 0;
            locked.then_some(Self { core, _file: file })
        })
    }
}

/// The core each component of `run` goes on, given the lease its launcher took (if any).
pub fn core_of(run: &Run, lease: Option<&CoreLease>, component: Component) -> Option<usize> {
    match run.placement() {
        Placement::Free => None,
        Placement::Core => lease.map(|l| l.core),
        Placement::Split => Some(match component {
            Component::Recorder => allowed_cores().first().copied().unwrap_or(0),
            Component::Simulator => control_core(),
            _ if run.options.realtime => allowed_cores().first().copied().unwrap_or(0),
            _ => control_core(),
        }),
    }
}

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

/// Makes `command` start on `core`, if there is one.
pub fn place(command: &mut std::process::Command, core: Option<usize>) {
    if let Some(core) = core {
        // SAFETY: the closure runs in the child between fork and exec and only calls
        // sched_setaffinity, which is async-signal-safe.
        unsafe {
            command.pre_exec(move || pin(0, core));
        }
    }
}
