//! Two notifiers ringing one listener at once, as the recorder's acknowledgement and the
//! controller's command do: the listener, blocking without a timeout, must see every round.

use core::time::Duration;
use iceoryx2::prelude::*;
use inhand_transport::transport::{EVENT_ID_MAX_VALUE, inhand_config};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

const ROUNDS: u64 = 20_000;

fn node<S: Service>() -> Node<S> {
    NodeBuilder::new()
        .config(&inhand_config().unwrap())
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<S>()
        .unwrap()
}

fn event<S: Service>(node: &Node<S>, name: &str) -> iceoryx2::service::port_factory::event::PortFactory<S> {
    node.service_builder(&ServiceName::new(name).unwrap())
        .event()
        .event_id_max_value(EVENT_ID_MAX_VALUE)
        .open_or_create()
        .unwrap()
}

/// Rounds: both notifiers ring, the listener wakes until it has seen both, then a new round.
/// Returns the rounds completed before a wake-up was lost (no progress for 2 s) or all.
fn race<S: Service>(label: &str) -> u64 {
    let name = format!("inhand/test-{label}-{}/wake", std::process::id());
    let listener_node = node::<S>();
    let listener = event(&listener_node, &name).listener_builder().create().unwrap();
    let rung = Arc::new(AtomicU64::new(0));
    let seen = Arc::new(AtomicU64::new(0));
    let stop = Arc::new(AtomicBool::new(false));
    let notifiers: Vec<_> = (0..2)
        .map(|_| {
            let (name, rung, seen, stop) = (name.clone(), rung.clone(), seen.clone(), stop.clone());
            std::thread::spawn(move || {
                let node = node::<S>();
                let notifier = event(&node, &name).notifier_builder().create().unwrap();
                for round in 1..=ROUNDS {
                    rung.fetch_add(1, Ordering::SeqCst);
                    notifier.notify().unwrap();
                    while seen.load(Ordering::SeqCst) < 2 * round {
                        if stop.load(Ordering::SeqCst) {
                            return;
                        }
                        std::thread::yield_now();
                    }
                }
            })
        })
        .collect();
    let watchdog = {
        let (seen, stop, label) = (seen.clone(), stop.clone(), label.to_string());
        std::thread::spawn(move || {
            let (mut last, mut since) = (0, Instant::now());
            while !stop.load(Ordering::SeqCst) {
                std::thread::sleep(Duration::from_millis(50));
                let now = seen.load(Ordering::SeqCst);
                if now != last {
                    (last, since) = (now, Instant::now());
                } else if since.elapsed() > Duration::from_secs(2) {
                    // The listener sleeps through the notifications: it cannot be woken.
                    eprintln!("{label}: a wake-up was lost after {} of {ROUNDS} rounds", now / 2);
                    std::process::exit(1);
                }
            }
        })
    };
    while seen.load(Ordering::SeqCst) < 2 * ROUNDS && !stop.load(Ordering::SeqCst) {
        listener.blocking_wait(|_| {}).unwrap();
        seen.store(rung.load(Ordering::SeqCst), Ordering::SeqCst);
    }
    stop.store(true, Ordering::SeqCst);
    let done = seen.load(Ordering::SeqCst) / 2;
    for n in notifiers {
        n.join().unwrap();
    }
    watchdog.join().unwrap();
    done
}

#[test]
fn two_notifiers_at_once_never_leave_a_blocked_futex_listener_asleep() {
    assert_eq!(race::<inhand_transport::service::FutexIpc>("futex"), ROUNDS);
}
