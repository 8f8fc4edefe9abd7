//! inhand's own iceoryx2 service type for runs of Rust processes: iceoryx2's `ipc` service in
//! every part but the wake-up event, which is a futex in shared memory instead of a Unix
//! datagram socket per listener.
//!
//! Why: with the socket, every wake-up costs a `sendto`, a `recvfrom` that drains the socket
//! until `EAGAIN`, and around each timed wait a `setsockopt` and `fcntl`s that re-arm its
//! timeout and blocking mode — about 35 system calls per control cycle of which 4 are
//! wake-ups. A futex notification wakes a sleeper with one `futex` call, and only when one
//! sleeps.
//!
//! The futex is inhand's own trigger under iceoryx2's event ([`crate::futex_event`]): a
//! counter in the event's shared memory, waited on with `FUTEX_WAIT` and a real timeout.
//!
//! iceoryx2's Python binding speaks only the `ipc` service: a run with a Python simulator uses
//! `ipc` throughout ([`Events`]). Both types share the static storage, the shared memory and
//! node monitoring, so `iox2 service list`, node listing and stale-node cleanup see either.

use core::fmt::Debug;
use iceoryx2::prelude::ZeroCopySend;
use iceoryx2_bb_elementary_traits::testing::abandonable::Abandonable;
use iceoryx2_cal::shm_allocator::bump_allocator::BumpAllocator;
use iceoryx2_cal::shm_allocator::pool_allocator::PoolAllocator;
use iceoryx2_cal::*;

/// iceoryx2's `ipc` service with its events on a futex in shared memory.
#[derive(Debug, Clone)]
pub struct FutexIpc {}

impl iceoryx2::service::Service for FutexIpc {
    type StaticStorage = static_storage::recommended::Ipc;
    type ConfigSerializer = serialize::recommended::Recommended;
    type PersistentDynamicStorage<T: Debug + Send + Sync + ZeroCopySend + 'static> =
        dynamic_storage::recommended::PersistentIpc<T>;
    type Bag = bag::recommended::Recommended;
    type DynamicStorage<T: Debug + Send + Sync + ZeroCopySend + 'static> = dynamic_storage::recommended::Ipc<T>;
    type ServiceNameHasher = hash::recommended::Recommended;
    type SharedMemory = shared_memory::recommended::Ipc<PoolAllocator>;
    type ResizableSharedMemory = resizable_shared_memory::recommended::Ipc<PoolAllocator>;
    type Connection = zero_copy_connection::recommended::Ipc;
    // The one difference from `ipc::Service`.
    type Event = crate::futex_event::FutexEvent;
    type Monitoring = monitoring::recommended::Ipc;
    type Reactor = reactor::recommended::Ipc;
    type ArcThreadSafetyPolicy<T: Send + Debug + Abandonable> = arc_sync_policy::single_threaded::SingleThreaded<T>;
    type BlackboardMgmt<KeyType: Send + Sync + Debug + ZeroCopySend + 'static> =
        dynamic_storage::recommended::Ipc<KeyType>;
    type BlackboardPayload = shared_memory::recommended::Ipc<BumpAllocator>;
    type UniqueId = iceoryx2::unique_id_generator::unique_system_id::UniqueSystemId;
}

impl iceoryx2::service::internal::ServiceInternal<FutexIpc> for FutexIpc {}

/// Which wake-up events a run's processes use: every process of a run must use the same.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Events {
    /// A futex in shared memory ([`FutexIpc`]): runs of Rust processes only.
    Futex,
    /// iceoryx2's standard `ipc` service (a Unix datagram socket per listener): what the
    /// Python binding speaks.
    Socket,
}

impl Events {
    pub fn name(self) -> &'static str {
        match self {
            Events::Futex => "futex",
            Events::Socket => "socket",
        }
    }
}

/// iceoryx2's standard `ipc` service: what [`Events::Socket`] runs use.
pub type SocketIpc = iceoryx2::prelude::ipc::Service;

/// Evaluates `$body` with `$S` the service type of `$events`: the one place a process turns the
/// run's choice into a type.
#[macro_export]
macro_rules! with_service {
    ($events:expr, $S:ident => $body:expr) => {
        match $events {
            $crate::service::Events::Futex => {
                type $S = $crate::service::FutexIpc;
                $body
            }
            $crate::service::Events::Socket => {
                type $S = $crate::service::SocketIpc;
                $body
            }
        }
    };
}
