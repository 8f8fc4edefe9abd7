//! Core placement. The launcher names each component's core in its environment; the
//! component moves there once its ports are up, so that start-up runs on every core.
//!
//! The lockstep loop is serial — simulator, noise injector, controller, simulator — so by
//! default (`--placement core`) a run's control path shares one core: each hand-over is then
//! a context switch on a running core, where waking a process on an idle core of a virtual
//! machine costs tens of microseconds. The recorder, woken once a batch, goes to another core
//! if one is idle, else it shares the loop's. A run holds its core with a lock file for its
//! whole length, so that parallel runs (a sweep's jobs, two terminals) take different cores;
//! when every core is held, a run goes unpinned. `split` keeps the earlier placement (the
//! control path on the last core, the recorder on the first; in real time the simulator alone
//! on the last); `free` leaves it all to the scheduler.

use inhand_runtime::{Component, Placement};
use std::fs::File;
use std::os::fd::AsRawFd;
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

/// The recorder's core with `split`: the first one.
fn first_core() -> usize {
    allowed_cores().first().copied().unwrap_or(0)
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
        inhand_runtime::transport::ROOT_PATH_PATTERN.replace("{uid}", &inhand_runtime::transport::uid().to_string());
    PathBuf::from(root).join("cores")
}

impl CoreLease {
    /// The first core, from the last down, that no other run holds; `None` when all are held.
    pub fn take() -> Option<Self> {
        Self::take_other_than(None)
    }

    fn take_other_than(taken: Option<usize>) -> Option<Self> {
        let dir = lease_dir();
        std::fs::create_dir_all(&dir).ok()?;
        allowed_cores().into_iter().rev().filter(|c| Some(*c) != taken).find_map(|core| {
            let file =
                File::options().create(true).truncate(false).write(true).open(dir.join(format!("{core}.lock"))).ok()?;
            // SAFETY: flock on a file descriptor we own; LOCK_NB never blocks.
            let locked = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } == 0;
            locked.then_some(Self { core, _file: file })
        })
    }

    /// A core other than this lease's that no run holds now, for the recorder. It is not kept:
    /// a run that comes later may take it, and the recorder, woken once a batch, shares it.
    pub fn idle_other(&self) -> Option<usize> {
        Self::take_other_than(Some(self.core)).map(|other| other.core)
    }
}

/// Where a `core` run's processes go: the leased core, and the recorder's.
#[derive(Debug)]
pub struct Cores {
    pub lease: CoreLease,
    pub recorder: usize,
}

impl Cores {
    /// With `core` placement, a core for the control path and, if one is idle, another for the
    /// recorder; `None` for the other placements, or when every core is held.
    pub fn take(placement: Placement) -> Option<Self> {
        if placement != Placement::Core {
            return None;
        }
        let lease = CoreLease::take()?;
        let recorder = lease.idle_other().unwrap_or(lease.core);
        Some(Self { lease, recorder })
    }
}

/// The core `component` goes on under `placement`, given the cores taken for it (if any).
pub fn core_of(placement: Placement, realtime: bool, cores: Option<&Cores>, component: Component) -> Option<usize> {
    match placement {
        Placement::Free => None,
        Placement::Core => cores.map(|c| if component == Component::Recorder { c.recorder } else { c.lease.core }),
        Placement::Split => Some(match component {
            Component::Recorder => first_core(),
            Component::Simulator => control_core(),
            _ if realtime => first_core(),
            _ => control_core(),
        }),
    }
}

pub use inhand_runtime::placement::pin;

/// Makes `command`'s component move its loop to `core`, if there is one, once its ports are up
/// (`inhand_runtime::placement::settle`).
pub fn place(command: &mut std::process::Command, core: Option<usize>) {
    if let Some(core) = core {
        command.env(inhand_runtime::placement::CORE_ENV, core.to_string());
    }
}
