//! iceoryx2 plumbing shared by every component: one node per process, publish-subscribe ports
//! for the frames, and one wake-up event per component, all under the run's service-name root
//! `inhand/<run id>/`, so that parallel runs never see each other's frames.
//!
//! Every consumer owns one event service (`inhand/<run>/wake/<component>`); producers notify it
//! after each send, so a waiting process blocks on a single listener instead of polling.
//! Generic over the service type: inhand's `FutexIpc` or iceoryx2's `ipc::Service` between
//! processes (`crate::service`), `local::Service` in one process. All runs of one user share
//! one iceoryx2 domain, `inhand_<uid>_` in /dev/shm and `/dev/shm/inhand-iceoryx2-<uid>/` for
//! node and service records (in memory: iceoryx2 fsyncs every record it writes, which on a
//! disk costs a run's start-up tens of milliseconds). A prefix per run would leave iceoryx2's
//! persistent per-domain node counter behind in /dev/shm after every run, and one domain for
//! all users would lock out all but the first (its directory is 0750).

pub use crate::ports::TransportError;
use crate::ports::{Publish, Receive, Waiter};
use core::fmt::Debug;
use core::time::Duration;
use iceoryx2::node::NodeView;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
pub use inhand_frames::component::{Component, Engine, process_names};

/// The frame streams' names (kept with the graph that says who produces and consumes each).
pub use inhand_protocol::naming::*;

/// When a service exists with another frame type than `T` (a peer of another version or
/// layout), the error naming both; `None` when that is not why it could not be opened.
fn layout_mismatch<S: Service, T: Debug + ZeroCopySend + 'static>(
    name: &ServiceName,
    full: &str,
) -> Option<TransportError> {
    use iceoryx2::service::messaging_pattern::MessagingPattern;
    use iceoryx2::service::static_config::message_type_details::{TypeDetail, TypeVariant};
    let details = S::details(name, &inhand_config().ok()?, MessagingPattern::PublishSubscribe).ok()??;
    let theirs = &details.static_details.publish_subscribe().message_type_details().payload;
    let ours = TypeDetail::new::<T>(TypeVariant::FixedSize);
    let describe = |t: &TypeDetail| format!("{} ({} bytes, align {})", t.type_name(), t.size(), t.alignment());
    (ours.type_name() != theirs.type_name() || ours.size() != theirs.size()).then(|| TransportError::LayoutMismatch {
        service: full.to_string(),
        ours: describe(&ours),
        theirs: describe(theirs),
    })
}

pub(crate) fn iox<E: Debug>(what: impl Into<String>) -> impl FnOnce(E) -> TransportError {
    let what = what.into();
    move |e| TransportError::Iceoryx { what, reason: format!("{e:?}") }
}

/// The iceoryx2 configuration of every inhand process of this user.
pub fn inhand_config() -> Result<iceoryx2::config::Config, TransportError> {
    inhand_config_of(uid())
}

/// The iceoryx2 configuration of the inhand processes of user `uid` (another user's, for the
/// isolation probe).
pub fn inhand_config_of(uid: u32) -> Result<iceoryx2::config::Config, TransportError> {
    // iceoryx2 warns on stdout that no config file exists; errors still show.
    iceoryx2::prelude::set_log_level(iceoryx2::prelude::LogLevel::Error);
    let mut config = iceoryx2::config::Config::global_config().clone();
    let per_user = |pattern: &str| pattern.replace("{uid}", &uid.to_string());
    config.global.prefix = FileName::new(per_user(PREFIX_PATTERN).as_bytes()).map_err(iox("config prefix"))?;
    let root = iceoryx2::prelude::Path::new(per_user(ROOT_PATH_PATTERN).as_bytes()).map_err(iox("config root path"))?;
    config.global.set_root_path(&root);
    // A dead peer's node is the evidence that tells a killed component from a silent one, so
    // nothing removes it behind the run's back: each run cleans up its own dead nodes (and
    // those of abandoned runs) with `remove_stale_nodes`, never another live run's.
    config.global.node.cleanup_dead_nodes_on_creation = false;
    config.global.node.cleanup_dead_nodes_on_destruction = false;
    config.global.service.cleanup_dead_nodes_on_open = false;
    Ok(config)
}

/// CLOCK_MONOTONIC in nanoseconds: shared by all processes of the machine, for latency stamps.
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes into the valid timespec we pass.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// One component's node in a run.
pub struct RunNode<S: Service> {
    node: Node<S>,
    pub run_id: String,
    pub run_tag: u64,
    /// Busy-poll in [`Wake`] instead of blocking.
    spin: bool,
    /// The run's simulator, for naming its process.
    sim: Engine,
}

/// A publisher and the wake-up notifiers of the frame's consumers.
pub struct Outbox<S: Service, T: Debug + ZeroCopySend + 'static> {
    publisher: Publisher<S, T, ()>,
    wake: Vec<(Component, Notifier<S>)>,
}

/// A subscriber; its owner waits on its own wake-up listener.
pub struct Inbox<S: Service, T: Debug + ZeroCopySend + 'static> {
    subscriber: Subscriber<S, T, ()>,
}

/// The largest event id of a wake-up event: every notification carries id 0, and a wait walks
/// one counter per id (iceoryx2's default, 255, costs each wake-up about a microsecond).
pub const EVENT_ID_MAX_VALUE: usize = 0;

/// The component's own wake-up listener.
pub struct Wake<S: Service> {
    listener: Listener<S>,
    spin: bool,
    run_id: String,
    sim: Engine,
}

/// Wakes one component without a frame.
pub struct Doorbell<S: Service> {
    notifier: Notifier<S>,
}

impl<S: Service> Doorbell<S> {
    pub fn ring(&self) -> Result<(), TransportError> {
        self.notifier.notify().map(|_| ()).map_err(iox("notify"))
    }
}

impl<S: Service> crate::ports::Ring for Doorbell<S> {
    fn ring(&self) -> Result<(), TransportError> {
        Doorbell::ring(self)
    }
}

/// What [`Wake::wait`] saw.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Woken {
    Notified,
    TimedOut,
}

impl<S: Service> RunNode<S> {
    /// Creates the component's node under the run's config prefix.
    pub fn new(run_id: &str, component: Component) -> Result<Self, TransportError> {
        Self::named(run_id, component.name())
    }

    /// A node of the run named `<what>/<run id>`.
    pub(crate) fn named(run_id: &str, what: &str) -> Result<Self, TransportError> {
        validate_run_id(run_id)?;
        let config = inhand_config()?;
        let name = NodeName::new(&node_name_of(what, run_id)).map_err(iox("node name"))?;
        let node = NodeBuilder::new()
            .name(&name)
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<S>()
            .map_err(iox(format!("node {what} of run {run_id}")))?;
        let run_tag = inhand_protocol::run_tag(run_id);
        Ok(Self { node, run_id: run_id.to_string(), run_tag, spin: false, sim: Engine::Rapier })
    }

    /// The component's node in run `run_id` on engine `sim`, waiting by spinning when `spin`.
    pub fn in_run(run_id: &str, component: Component, sim: Engine, spin: bool) -> Result<Self, TransportError> {
        Ok(Self { spin, sim, ..Self::new(run_id, component)? })
    }

    fn pubsub<T: Debug + ZeroCopySend + 'static>(
        &self,
        topic: &str,
    ) -> Result<iceoryx2::service::port_factory::publish_subscribe::PortFactory<S, T, ()>, TransportError> {
        let full = service_name(&self.run_id, topic);
        let name = ServiceName::new(&full).map_err(iox(format!("service name {full}")))?;
        self.node
            .service_builder(&name)
            .publish_subscribe::<T>()
            .max_publishers(MAX_PUBLISHERS)
            .max_subscribers(MAX_SUBSCRIBERS)
            .subscriber_max_buffer_size(SUBSCRIBER_BUFFER)
            .history_size(HISTORY_SIZE)
            .open_or_create()
            .map_err(|e| match layout_mismatch::<S, T>(&name, &full) {
                Some(mismatch) => mismatch,
                None => iox(format!("service {full}"))(e),
            })
    }

    fn event(
        &self,
        component: Component,
    ) -> Result<iceoryx2::service::port_factory::event::PortFactory<S>, TransportError> {
        self.event_topic(&wake_topic(component))
    }

    pub(crate) fn event_topic(
        &self,
        topic: &str,
    ) -> Result<iceoryx2::service::port_factory::event::PortFactory<S>, TransportError> {
        let topic = service_name(&self.run_id, topic);
        let name = ServiceName::new(&topic).map_err(iox(format!("service name {topic}")))?;
        self.node
            .service_builder(&name)
            .event()
            .event_id_max_value(EVENT_ID_MAX_VALUE)
            .open_or_create()
            .map_err(iox(format!("event {topic}")))
    }

    /// A publisher of `topic` that wakes `consumers` after each send.
    pub fn outbox<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        topic: &str,
        consumers: &[Component],
    ) -> Result<Outbox<S, T>, TransportError> {
        let service = self.pubsub::<T>(topic)?;
        let publisher = service.publisher_builder().create().map_err(iox(format!("publisher of {topic}")))?;
        let mut wake = Vec::new();
        for &c in consumers {
            let event = self.event(c)?;
            wake.push((c, event.notifier_builder().create().map_err(iox(format!("notifier of {}", c.name())))?));
        }
        Ok(Outbox { publisher, wake })
    }

    pub fn inbox<T: Debug + ZeroCopySend + Copy + 'static>(&self, topic: &str) -> Result<Inbox<S, T>, TransportError> {
        let service = self.pubsub::<T>(topic)?;
        let subscriber = service
            .subscriber_builder()
            .buffer_size(SUBSCRIBER_BUFFER)
            .create()
            .map_err(iox(format!("subscriber of {topic}")))?;
        Ok(Inbox { subscriber })
    }

    /// A notifier that wakes `component` without a frame: the "my ports exist" hello.
    pub fn doorbell(&self, component: Component) -> Result<Doorbell<S>, TransportError> {
        let event = self.event(component)?;
        Ok(Doorbell {
            notifier: event.notifier_builder().create().map_err(iox(format!("notifier of {}", component.name())))?,
        })
    }

    /// (publishers, subscribers) connected to `topic` now; opens the service, creates no port.
    pub fn connected<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        topic: &str,
    ) -> Result<(usize, usize), TransportError> {
        let service = self.pubsub::<T>(topic)?;
        let config = service.dynamic_config();
        Ok((config.number_of_publishers(), config.number_of_subscribers()))
    }

    /// This component's wake-up listener.
    pub fn wake(&self, component: Component) -> Result<Wake<S>, TransportError> {
        let event = self.event(component)?;
        let listener = event.listener_builder().create().map_err(iox(format!("listener of {}", component.name())))?;
        Ok(Wake { listener, spin: self.spin, run_id: self.run_id.clone(), sim: self.sim })
    }
}

impl<S: Service, T: Debug + ZeroCopySend + Copy + 'static> Outbox<S, T> {
    /// Sends a frame zero-copy (loan, write, send) and wakes the consumers. iceoryx2's send
    /// connects subscribers that arrived since the last one.
    pub fn send(&self, frame: T) -> Result<(), TransportError> {
        self.send_waking(frame, &Component::ALL)
    }

    /// Sends a frame and wakes only those of the consumers in `wake`: a consumer that reads
    /// it later with another frame need not be woken (every wake-up costs the 2-core machine
    /// a context switch on the control path).
    pub fn send_waking(&self, frame: T, wake: &[Component]) -> Result<(), TransportError> {
        let sample = self.publisher.loan_uninit().map_err(iox("loan"))?;
        sample.write_payload(frame).send().map_err(iox("send"))?;
        for (c, n) in &self.wake {
            if wake.contains(c) {
                n.notify().map(|_| ()).map_err(iox("notify"))?;
            }
        }
        Ok(())
    }
}

impl<S: Service, T: Debug + ZeroCopySend + Copy + 'static> Inbox<S, T> {
    /// The next frame, if one is waiting.
    pub fn take(&self) -> Result<Option<T>, TransportError> {
        Ok(self.subscriber.receive().map_err(iox("receive"))?.map(|sample| *sample))
    }
}

impl<S: Service> Wake<S> {
    /// Blocks until a producer notifies this component or `timeout` passes (both event types
    /// sleep in the kernel: a futex or a socket). Spinning, it only drains what notifications
    /// there are and returns at once.
    pub fn wait(&self, timeout: Duration) -> Result<Woken, TransportError> {
        let mut notified = false;
        let mut seen = |_: EventId| notified = true;
        if self.spin {
            std::hint::spin_loop();
            self.listener.try_wait(|a| seen(a.id)).map_err(iox("wait"))?;
        } else {
            self.listener.timed_wait(|a| seen(a.id), timeout).map_err(iox("wait"))?;
        }
        Ok(if notified { Woken::Notified } else { Woken::TimedOut })
    }

    /// Forgets the notifications that have come (a consumer that reads on its own schedule).
    pub fn drain(&self) -> Result<(), TransportError> {
        self.listener.try_wait(|_| {}).map(|_| ()).map_err(iox("wait"))
    }

    /// [`TransportError::PeerDied`] when a component of this run died.
    pub fn fail_if_a_peer_died(&self) -> Result<(), TransportError> {
        let dead = dead_components::<S>(&self.run_id)?;
        if dead.is_empty() { Ok(()) } else { Err(TransportError::PeerDied { dead, sim: self.sim }) }
    }
}

impl<S: Service> Waiter for Wake<S> {
    fn now(&self) -> std::time::Instant {
        std::time::Instant::now()
    }

    fn wait(&self, timeout: Duration) -> Result<(), TransportError> {
        Wake::wait(self, timeout).map(|_| ())
    }

    fn check_peers(&self) -> Result<(), TransportError> {
        self.fail_if_a_peer_died()
    }

    fn stamp_ns(&self) -> u64 {
        monotonic_ns()
    }

    fn drain(&self) -> Result<(), TransportError> {
        Wake::drain(self)
    }

    fn sleep_until(&self, deadline: std::time::Instant, spin: bool) {
        if spin {
            while std::time::Instant::now() < deadline {
                std::hint::spin_loop();
            }
        } else {
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            if !left.is_zero() {
                std::thread::sleep(left);
            }
        }
    }
}

impl<S: Service, T: Debug + ZeroCopySend + Copy + 'static> Receive<T> for Inbox<S, T> {
    fn take(&self) -> Result<Option<T>, TransportError> {
        Inbox::take(self)
    }
}

impl<S: Service, T: Debug + ZeroCopySend + Copy + 'static> Publish<T> for Outbox<S, T> {
    fn publish(&self, frame: T, wake: &[Component]) -> Result<(), TransportError> {
        self.send_waking(frame, wake)
    }
}

/// The components of a run whose processes died without closing their node (killed, or
/// crashed). A process that is alive but silent (stopped, or stuck) is not among them.
pub fn dead_components<S: Service>(run_id: &str) -> Result<Vec<Component>, TransportError> {
    let config = inhand_config()?;
    let mut dead = Vec::new();
    Node::<S>::list(&config, |state| {
        if let NodeState::Dead(view) = &state
            && let Some(details) = view.details()
        {
            let name = details.name().as_str();
            dead.extend(Component::ALL.into_iter().filter(|c| name == node_name(*c, run_id)));
        }
        CallbackProgression::Continue
    })
    .map_err(iox("node list"))?;
    Ok(dead)
}

/// The run id in a node's name (`<component>/<run id>`).
fn run_of(node_name: &str) -> Option<&str> {
    node_name.split_once('/').map(|(_, run)| run)
}

/// Removes what dead inhand nodes left in shared memory (a killed process cannot clean up):
/// those of run `run_id`, or with `None` those of runs that have no live node any more.
/// Returns how many it removed.
pub fn remove_stale_nodes<S: Service>(run_id: Option<&str>) -> Result<usize, TransportError> {
    let config = inhand_config()?;
    let mut alive_runs = Vec::new();
    let mut dead = Vec::new();
    Node::<S>::list(&config, |state| {
        match state {
            NodeState::Alive(view) => {
                if let Some(run) = view.details().as_ref().and_then(|d| run_of(d.name().as_str()).map(String::from)) {
                    alive_runs.push(run);
                }
            }
            NodeState::Dead(view) => dead.push(view),
            _ => {}
        }
        CallbackProgression::Continue
    })
    .map_err(iox("node list"))?;
    let mut removed = 0;
    for view in dead {
        let run = view.details().as_ref().and_then(|d| run_of(d.name().as_str()).map(String::from));
        let ours = match (run_id, &run) {
            (Some(wanted), Some(run)) => wanted == run,
            (None, Some(run)) => !alive_runs.contains(run),
            (_, None) => run_id.is_none(),
        };
        if ours && view.try_remove_stale_resources().is_ok() {
            removed += 1;
        }
    }
    Ok(removed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use inhand_frames::component::process_names;
    use inhand_frames::{Component, Engine};

    #[test]
    fn a_dead_bridge_is_named_as_the_bridge_not_as_rapiers_simulator() {
        let died = TransportError::PeerDied { dead: vec![Component::Simulator], sim: Engine::Pybullet };
        assert_eq!(died.to_string(), "bridge-pybullet died (its iceoryx2 node is dead)");
        let both = process_names(&[Component::Simulator, Component::Recorder], Engine::Rapier);
        assert_eq!(both, "inhand-sim-rapier, inhand-recorder");
    }
}
