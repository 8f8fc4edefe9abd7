//! An extra subscriber on every stream of a run, as a user's tool (`iox2 service subscribe`,
//! a recorder of their own) would be: `eavesdropper RUN_ID read|idle`. It opens each stream
//! as soon as the run creates it and then either reads it every millisecond, as iceoryx2's
//! CLI does, or never reads it at all. When the run's last state has come (read), or its
//! standard input closes (idle), it prints one JSON line: the frames it took per stream.

use iceoryx2::prelude::*;
use inhand_frames::{FrameHeader, GroundTruth, JointCommand, Phase, RejectionReport, SimState};
use inhand_runtime::transport::{inhand_config, service_name, topic};
use std::collections::BTreeMap;
use std::io::Read;
use std::time::{Duration, Instant};

type Subscriber<T> = iceoryx2::port::subscriber::Subscriber<ipc::Service, T, ()>;

/// Opens a stream of the run, waiting up to `patience` for the run to create it.
fn subscribe<T: std::fmt::Debug + ZeroCopySend + Copy + 'static>(
    node: &Node<ipc::Service>,
    run_id: &str,
    topic: &str,
    patience: Duration,
) -> Subscriber<T> {
    let name = ServiceName::new(&service_name(run_id, topic)).expect("service name");
    let deadline = Instant::now() + patience;
    loop {
        if let Ok(service) = node.service_builder(&name).publish_subscribe::<T>().open() {
            return service.subscriber_builder().create().expect("a subscriber port is free");
        }
        assert!(Instant::now() < deadline, "{topic}: the run never created it");
        std::thread::sleep(Duration::from_micros(200));
    }
}

fn drain<T: std::fmt::Debug + ZeroCopySend + Copy + 'static>(s: &Subscriber<T>, mut each: impl FnMut(&T)) -> u64 {
    let mut n = 0;
    while let Ok(Some(sample)) = s.receive() {
        each(&*sample);
        n += 1;
    }
    n
}

fn main() {
    let mut args = std::env::args().skip(1);
    let (run_id, mode) = (args.next().expect("usage: eavesdropper RUN_ID read|idle"), args.next().unwrap_or_default());
    let read = match mode.as_str() {
        "read" => true,
        "idle" => false,
        other => panic!("mode {other:?}: read or idle"),
    };
    set_log_level(LogLevel::Error);
    let node = NodeBuilder::new()
        .name(&NodeName::new(&format!("eavesdropper/{run_id}")).expect("node name"))
        .config(&inhand_config().expect("inhand's iceoryx2 config"))
        .create::<ipc::Service>()
        .expect("node");
    let patience = Duration::from_secs(30);
    let states = subscribe::<SimState>(&node, &run_id, topic::SIM_STATE, patience);
    let truths = subscribe::<GroundTruth>(&node, &run_id, topic::GROUND_TRUTH, patience);
    let sensed = subscribe::<SimState>(&node, &run_id, topic::SENSED_STATE, patience);
    let commands = subscribe::<JointCommand>(&node, &run_id, topic::COMMAND, patience);
    let acks = subscribe::<FrameHeader>(&node, &run_id, topic::RECORDER_ACK, patience);
    let sim_rejections = subscribe::<RejectionReport>(&node, &run_id, topic::SIMULATOR_REJECTIONS, patience);
    let ctl_rejections = subscribe::<RejectionReport>(&node, &run_id, topic::CONTROLLER_REJECTIONS, patience);
    println!("subscribed");
    let mut counts: BTreeMap<&str, u64> = BTreeMap::new();
    if read {
        let mut done = false;
        let quiet_limit = Duration::from_secs(10);
        let mut last_frame = Instant::now();
        while !done && last_frame.elapsed() < quiet_limit {
            std::thread::sleep(Duration::from_millis(1));
            let mut n = 0;
            let mut add = |topic, k: u64| {
                *counts.entry(topic).or_default() += k;
                n += k;
            };
            add(topic::SIM_STATE, drain(&states, |s| done |= s.header.phase() == Some(Phase::Done)));
            add(topic::GROUND_TRUTH, drain(&truths, |_| {}));
            add(topic::SENSED_STATE, drain(&sensed, |_| {}));
            add(topic::COMMAND, drain(&commands, |_| {}));
            add(topic::RECORDER_ACK, drain(&acks, |_| {}));
            add(topic::SIMULATOR_REJECTIONS, drain(&sim_rejections, |_| {}));
            add(topic::CONTROLLER_REJECTIONS, drain(&ctl_rejections, |_| {}));
            if n > 0 {
                last_frame = Instant::now();
            }
        }
    } else {
        let _ = std::io::stdin().read_to_end(&mut Vec::new());
    }
    println!("{}", serde_json::to_string(&counts).expect("counts serialise"));
}
