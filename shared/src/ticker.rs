//! The ticker: iceoryx2's semaphore events wait with a timeout by polling, so a component
//! blocks without one, and a thread of its own rings its listener every [`TICK`] so that the
//! wait still ends when no peer speaks: the component's timeouts and dead-peer checks run on
//! those ticks. A tick carries event id [`TICK_EVENT`]; frames' notifications carry 0.

use crate::transport::{RunNode, TransportError, iox};
use core::time::Duration;
use iceoryx2::prelude::*;

/// How often a component's ticker rings its wake-up listener: the resolution of its timeouts.
pub const TICK: Duration = Duration::from_millis(100);
/// The event id of a tick; frames' notifications carry the default id 0.
pub const TICK_EVENT: usize = 1;
/// The largest event id of a wake-up event: a listener's wait walks one counter per id
/// (iceoryx2's default, 255, costs each wake-up about a microsecond).
pub const EVENT_ID_MAX_VALUE: usize = TICK_EVENT;

/// A thread that rings an event service's listener every [`TICK`] through a node of its own
/// (iceoryx2's ports stay on the thread that made them), so that a blocking wait on it ends at
/// least that often. Stopped and joined on drop.
pub struct Ticker {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Ticker {
    /// Rings the event `inhand/<run id>/<topic>` from a node named `<label>-ticker/<run id>`.
    pub fn start<S: Service>(run_id: &str, label: &str, topic: &str) -> Result<Self, TransportError> {
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let (run, halt, topic, label) =
            (run_id.to_string(), stop.clone(), topic.to_string(), format!("{label}-ticker"));
        let thread = std::thread::Builder::new()
            .name(label.clone())
            .spawn(move || {
                let notifier = (|| {
                    let node = RunNode::<S>::named(&run, &label)?;
                    let notifier = node
                        .event_topic(&topic)?
                        .notifier_builder()
                        .default_event_id(EventId::new(TICK_EVENT))
                        .create()
                        .map_err(iox(format!("notifier of {label}")))?;
                    Ok::<_, TransportError>((node, notifier))
                })();
                let (_node, notifier) = match notifier {
                    Ok(ports) => {
                        let _ = ready_tx.send(Ok(()));
                        ports
                    }
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                        return;
                    }
                };
                while !halt.load(std::sync::atomic::Ordering::Relaxed) {
                    std::thread::park_timeout(TICK);
                    if halt.load(std::sync::atomic::Ordering::Relaxed) {
                        break;
                    }
                    // A listener gone (the component is ending) is no error of the ticker's.
                    let _ = notifier.notify();
                }
            })
            .map_err(|e| TransportError::Iceoryx { what: "ticker thread".into(), reason: e.to_string() })?;
        let started = ready_rx
            .recv()
            .map_err(|_| TransportError::Iceoryx { what: "ticker thread".into(), reason: "it ended".into() })?;
        let ticker = Self { stop, thread: Some(thread) };
        started.map(|()| ticker)
    }
}

impl Drop for Ticker {
    fn drop(&mut self) {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            thread.thread().unpark();
            let _ = thread.join();
        }
    }
}
