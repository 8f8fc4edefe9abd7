//! Core placement (`--pin`). The lockstep loop is serial — simulator, noise injector,
//! controller, simulator — so its three processes share one core: each hand-over is then a
//! context switch on a running core, where waking a process on an idle core of a virtual
//! machine costs tens of microseconds. The recorder, which runs beside the loop, gets another.
//! In real time the budget is a whole period, and the simulator gets a core of its own.

use inhand_shared::{Component, RunOptions};
use std::os::unix::process::CommandExt;

/// The number of cores, the default number of parallel episodes.
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The core of the control path: the last one.
pub fn control_core() -> usize {
    cores().saturating_sub(1)
}

/// The core a component runs on when pinned. In real time the simulator keeps its core to
/// itself, so that nothing stands between it and its tick; the others share the first.
pub fn core_of(component: Component, realtime: bool) -> usize {
    match component {
        Component::Recorder => 0,
        Component::Simulator => control_core(),
        _ if realtime => 0,
        _ => control_core(),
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

/// Makes `command` start pinned to `component`'s core when the run asks for it.
pub fn place(command: &mut std::process::Command, options: &RunOptions, component: Component) {
    if options.pin {
        let core = core_of(component, options.realtime);
        // SAFETY: the closure runs in the child between fork and exec and only calls
        // sched_setaffinity, which is async-signal-safe.
        unsafe {
            command.pre_exec(move || pin(0, core));
        }
    }
}
