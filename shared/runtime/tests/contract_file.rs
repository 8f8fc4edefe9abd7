//! The Python side reads the protocol's names and numbers from the contract file kept in its
//! package: it must be what the Rust definitions give today.

#[test]
fn the_python_packages_contract_file_is_current() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../bridge-pybullet/bridge_pybullet/contract.json");
    let kept: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).expect("contract.json")).expect("contract.json is JSON");
    let current = serde_json::to_value(inhand_runtime::contract::contract()).expect("serialises");
    assert!(
        kept == current,
        "{path} is stale: regenerate it with\n  cargo run --release --bin inhand -- contract --json | python3 -m json.tool --indent 1 > bridge-pybullet/bridge_pybullet/contract.json"
    );
}
