//! A peer built from an older frame layout (`inhand.SimState.v1`, 392 bytes), for the test that
//! a run refuses it: it creates RUN's state stream with that type, prints "ready", and keeps it
//! open until its standard input closes. `old_peer RUN_ID`

use iceoryx2::prelude::*;
use inhand_runtime::transport::{inhand_config, service_name, topic};
use std::io::Read;

/// The state frame of frame version 1: a 40-byte header, no receive stamp.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("inhand.SimState.v1")]
#[repr(C)]
struct SimStateV1 {
    words: [u64; 49],
}

fn main() {
    let run_id = std::env::args().nth(1).expect("usage: old_peer RUN_ID");
    set_log_level(LogLevel::Error);
    let node = NodeBuilder::new().config(&inhand_config().unwrap()).create::<ipc::Service>().unwrap();
    let name = ServiceName::new(&service_name(&run_id, topic::SIM_STATE)).unwrap();
    let service = node.service_builder(&name).publish_subscribe::<SimStateV1>().create().unwrap();
    let _subscriber = service.subscriber_builder().create().unwrap();
    println!("ready");
    let _ = std::io::stdin().read_to_end(&mut Vec::new());
}
