//! The wake-up event of [`crate::service::FutexIpc`]: iceoryx2's event (its counting bit set
//! of event ids and its notification state) over a trigger of inhand's own, a counter in the
//! event's shared memory that a listener sleeps on with `futex(2)`.
//!
//! Why not iceoryx2's semaphore trigger: its timed wait polls (spin, yield, sleep), and a
//! blocking wait on it can sleep forever. iceoryx2's notifier skips the trigger while the
//! event's state says "notified"; when a notification lands between the listener's emptying
//! of the trigger and its next wait, the state can say "notified" while the trigger holds
//! nothing, and every later notification is skipped. (Seen here in 1 of 10 runs of the
//! crossval test: a simulator asleep in the semaphore's `sem_wait` while its ticker rang every
//! 100 ms, one cycle after the recorder's acknowledgement and a command arrived together.)
//! This trigger closes both holes: its timed wait is a real
//! `FUTEX_WAIT` with a timeout, and a notification is taken only by a wait, never thrown away
//! when the listener empties the trigger, so that a wait after it returns at once.

use core::fmt::Debug;
use core::mem::MaybeUninit;
use core::ptr::NonNull;
use core::sync::atomic::{AtomicU32, Ordering};
use core::time::Duration;
use iceoryx2_bb_elementary_traits::testing::abandonable::Abandonable;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;
use iceoryx2_bb_lock_free::mpmc::counting_bit_set::RelocatableCountingBitSet;
use iceoryx2_cal::event::common::EventImpl;
use iceoryx2_cal::event::trigger::{Configuration, HandlerInterface, State, WaiterInterface};
use iceoryx2_cal::event::{FileName, ListenerCreateError, ListenerWaitError, NotifierNotifyError, NotifierOpenError};
use iceoryx2_cal::named_concept::{NamedConceptPathHintRemoveError, NamedConceptRemoveError};

/// The trigger's state in the event's shared memory.
#[derive(Debug)]
#[repr(C)]
pub struct FutexMgmt {
    /// Notifications given and not yet taken by a wait (the futex word).
    posted: AtomicU32,
    /// 1 while the listener sleeps or is about to: only then does a notifier wake it.
    sleeping: AtomicU32,
}

// SAFETY: two atomics, no pointers: the same in every process that maps them.
unsafe impl ZeroCopySend for FutexMgmt {}

type Storage = iceoryx2_cal::dynamic_storage::posix_shared_memory::Storage<State<RelocatableCountingBitSet, FutexMgmt>>;

/// iceoryx2's event over the futex trigger: `FutexIpc`'s `Event`.
pub type FutexEvent = EventImpl<RelocatableCountingBitSet, FutexMgmt, Storage, FutexNotifier, FutexWaiter>;

fn futex(word: &AtomicU32, op: libc::c_int, value: u32, timeout: Option<&libc::timespec>) -> libc::c_long {
    let timeout = timeout.map_or(core::ptr::null(), |t| t as *const libc::timespec);
    // SAFETY: the word is a live, aligned u32 in memory this process maps; the kernel reads it
    // (FUTEX_WAIT) or only uses its address (FUTEX_WAKE). Not FUTEX_PRIVATE: it is shared.
    unsafe { libc::syscall(libc::SYS_futex, word.as_ptr(), op, value, timeout, core::ptr::null::<u32>(), 0) }
}

/// The trigger's state as one process maps it: both sides hold one.
#[derive(Debug)]
struct MgmtRef(NonNull<FutexMgmt>);

// SAFETY: a pointer to atomics in shared memory that the event's handle keeps mapped for as
// long as the notifier or listener that holds it lives.
unsafe impl Send for MgmtRef {}
// SAFETY: as above; every access is atomic.
unsafe impl Sync for MgmtRef {}

impl MgmtRef {
    fn get(&self) -> &FutexMgmt {
        // SAFETY: see the type's Send.
        unsafe { self.0.as_ref() }
    }
}

/// A notifier's side: counts the notification and wakes a sleeping listener.
#[derive(Debug)]
pub struct FutexNotifier(MgmtRef);

impl Abandonable for FutexNotifier {
    unsafe fn abandon_in_place(_this: NonNull<Self>) {}
}

impl HandlerInterface<RelocatableCountingBitSet, FutexMgmt, Storage> for FutexNotifier {
    fn open(_name: &FileName, _config: &Configuration, mgmt: &FutexMgmt) -> Result<Self, NotifierOpenError> {
        Ok(Self(MgmtRef(NonNull::from(mgmt))))
    }

    fn notify(&self) -> Result<(), NotifierNotifyError> {
        let mgmt = self.0.get();
        mgmt.posted.fetch_add(1, Ordering::SeqCst);
        // Paired with the listener's store to `sleeping` and load of `posted`: one of the two
        // sees the other's write, so a listener never sleeps through this notification.
        if mgmt.sleeping.load(Ordering::SeqCst) != 0 {
            futex(&mgmt.posted, libc::FUTEX_WAKE, 1, None);
        }
        Ok(())
    }
}

/// The listener's side.
#[derive(Debug)]
pub struct FutexWaiter(MgmtRef);

impl Abandonable for FutexWaiter {
    unsafe fn abandon_in_place(_this: NonNull<Self>) {}
}

impl FutexWaiter {
    fn mgmt(&self) -> &FutexMgmt {
        self.0.get()
    }

    /// Takes the notifications given so far, or sleeps until one comes or `timeout` passes
    /// (`None`: no limit). Every return is fine for the caller: it looks at its inputs again.
    fn wait(&self, timeout: Option<Duration>) {
        let mgmt = self.mgmt();
        if mgmt.posted.swap(0, Ordering::SeqCst) != 0 {
            return;
        }
        mgmt.sleeping.store(1, Ordering::SeqCst);
        if mgmt.posted.load(Ordering::SeqCst) == 0 {
            let timespec = timeout.map(|t| libc::timespec {
                tv_sec: t.as_secs().min(i32::MAX as u64) as libc::time_t,
                tv_nsec: t.subsec_nanos() as libc::c_long,
            });
            // Returns when woken, at the timeout, on a signal, or at once if a notification
            // came since the load (the word is no longer 0).
            futex(&mgmt.posted, libc::FUTEX_WAIT, 0, timespec.as_ref());
        }
        mgmt.sleeping.store(0, Ordering::SeqCst);
        mgmt.posted.swap(0, Ordering::SeqCst);
    }
}

impl WaiterInterface<RelocatableCountingBitSet, FutexMgmt, Storage> for FutexWaiter {
    const IS_FILE_DESCRIPTOR_BASED: bool = false;

    unsafe fn remove(_name: &FileName, _config: &Configuration) -> Result<bool, NamedConceptRemoveError> {
        // Nothing outside the event's shared memory, which iceoryx2 removes.
        Ok(true)
    }

    fn remove_path_hint(_value: &iceoryx2_cal::event::Path) -> Result<(), NamedConceptPathHintRemoveError> {
        Ok(())
    }

    fn create(
        _name: &FileName,
        _config: &Configuration,
        mgmt: &mut MaybeUninit<FutexMgmt>,
    ) -> Result<Self, ListenerCreateError> {
        let mgmt = mgmt.write(FutexMgmt { posted: AtomicU32::new(0), sleeping: AtomicU32::new(0) });
        Ok(Self(MgmtRef(NonNull::from(mgmt))))
    }

    fn try_wait(&self) -> Result<(), ListenerWaitError> {
        self.mgmt().posted.swap(0, Ordering::SeqCst);
        Ok(())
    }

    fn timed_wait(&self, timeout: Duration) -> Result<(), ListenerWaitError> {
        self.wait(Some(timeout));
        Ok(())
    }

    fn blocking_wait(&self) -> Result<(), ListenerWaitError> {
        self.wait(None);
        Ok(())
    }

    fn empty_buffer(&self) -> Result<(), ListenerWaitError> {
        // Deliberately nothing: a notification given since the last wait is left for the
        // next, which then returns at once (see the module's notes).
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;
    use std::time::Instant;

    fn pair() -> (FutexNotifier, FutexWaiter, Arc<MaybeUninit<FutexMgmt>>) {
        let mut mgmt = Arc::new(MaybeUninit::<FutexMgmt>::uninit());
        // SAFETY: short, valid names (the trigger does not use them).
        let (name, path) =
            unsafe { (FileName::new_unchecked_const(b"test"), iceoryx2_cal::event::Path::new_unchecked_const(b"/")) };
        let config = Configuration { suffix: name, prefix: name, path_hint: path };
        let waiter = FutexWaiter::create(&name, &config, Arc::get_mut(&mut mgmt).unwrap()).unwrap();
        // SAFETY: written by create just now.
        let notifier = FutexNotifier::open(&name, &config, unsafe { mgmt.assume_init_ref() }).unwrap();
        (notifier, waiter, mgmt)
    }

    #[test]
    fn a_timed_wait_sleeps_until_its_timeout_and_a_notification_ends_it_at_once() {
        let (notifier, waiter, _mgmt) = pair();
        let started = Instant::now();
        waiter.timed_wait(Duration::from_millis(50)).unwrap();
        assert!(started.elapsed() >= Duration::from_millis(45), "{:?}", started.elapsed());
        notifier.notify().unwrap();
        let started = Instant::now();
        waiter.timed_wait(Duration::from_secs(5)).unwrap();
        assert!(started.elapsed() < Duration::from_secs(1), "a given notification ends the wait at once");
    }

    #[test]
    fn a_notification_is_kept_through_emptying_the_buffer_for_the_next_wait() {
        let (notifier, waiter, _mgmt) = pair();
        notifier.notify().unwrap();
        waiter.empty_buffer().unwrap();
        let started = Instant::now();
        waiter.blocking_wait().unwrap();
        assert!(started.elapsed() < Duration::from_secs(1));
    }

    #[test]
    fn a_sleeping_listener_is_woken_by_another_thread() {
        let (notifier, waiter, mgmt) = pair();
        let keep = mgmt.clone();
        let ring = std::thread::spawn(move || {
            let _keep = keep;
            std::thread::sleep(Duration::from_millis(30));
            notifier.notify().unwrap();
        });
        let started = Instant::now();
        waiter.blocking_wait().unwrap();
        assert!(started.elapsed() < Duration::from_secs(5));
        ring.join().unwrap();
    }
}
