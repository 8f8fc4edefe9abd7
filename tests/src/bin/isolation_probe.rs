//! Run as another user by the isolation test: tries to reach a run's shared memory — every
//! inhand file in /dev/shm, and the run's state stream through iceoryx2 — and prints one line
//! per thing it reached. Exit code 0: everything was refused; 3: something was not.
//! `isolation_probe RUN_ID OWNER_UID`: it looks in the run owner's iceoryx2 domain, as an
//! attacker who knows whose run it is would.

use iceoryx2::prelude::*;
use inhand_frames::SimState;
use inhand_runtime::transport::{inhand_config_of, service_name, topic};

fn main() -> std::process::ExitCode {
    let run_id = std::env::args().nth(1).expect("usage: isolation_probe RUN_ID OWNER_UID");
    let owner: u32 =
        std::env::args().nth(2).and_then(|u| u.parse().ok()).expect("usage: isolation_probe RUN_ID OWNER_UID");
    let mut reached = Vec::new();
    for entry in std::fs::read_dir("/dev/shm").expect("/dev/shm").flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        // The domain's node counter is world-writable by iceoryx2's design and holds no run data.
        if name.starts_with("inhand_") && !name.ends_with(".global_mgmt") && std::fs::File::open(entry.path()).is_ok() {
            reached.push(format!("read /dev/shm/{name}"));
        }
    }
    set_log_level(LogLevel::Fatal);
    let subscribed = (|| -> Option<()> {
        let node = NodeBuilder::new().config(&inhand_config_of(owner).ok()?).create::<ipc::Service>().ok()?;
        let name = ServiceName::new(&service_name(&run_id, topic::SIM_STATE)).ok()?;
        let service = node.service_builder(&name).publish_subscribe::<SimState>().open().ok()?;
        service.subscriber_builder().create().ok()?;
        Some(())
    })();
    if subscribed.is_some() {
        reached.push(format!("subscribed to {}", service_name(&run_id, topic::SIM_STATE)));
    }
    for line in &reached {
        println!("{line}");
    }
    std::process::ExitCode::from(if reached.is_empty() { 0 } else { 3 })
}
