//! The pFoxglove executable as a user starts it (this test also makes `cargo test --workspace`
//! build the executable the end-to-end tests run).

use std::process::Command;

#[test]
fn example_block_and_interface_print_and_exit() {
    let exe = env!("CARGO_BIN_EXE_pFoxglove");
    let e = Command::new(exe).arg("-e").output().unwrap();
    assert!(e.status.success());
    let text = String::from_utf8_lossy(&e.stdout);
    assert!(
        text.contains("ProcessConfig = pFoxglove") && text.contains("allow_publish"),
        "{text}"
    );
    let i = Command::new(exe).arg("--interface").output().unwrap();
    assert!(String::from_utf8_lossy(&i.stdout).contains("foxglove.sdk.v1"));
}
