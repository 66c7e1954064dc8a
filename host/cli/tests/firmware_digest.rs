//! The firmware, run under QEMU on a Cortex-M4F, and `knack scenario --digest` on this host
//! print the same digest of every output sample's bits.

use std::path::Path;
use std::process::Command;

fn stdout_of(cmd: &mut Command) -> String {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("could not run {cmd:?}: {e}"));
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{cmd:?} failed: {}\n{text}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    text
}

fn digest_line(text: &str) -> &str {
    text.lines()
        .find(|l| l.starts_with("digest: 0x"))
        .unwrap_or_else(|| panic!("no digest line in:\n{text}"))
}

#[test]
fn firmware_under_qemu_matches_the_host_bit_for_bit() {
    let qemu = Command::new("qemu-system-arm").arg("--version").output();
    assert!(
        qemu.is_ok_and(|o| o.status.success()),
        "qemu-system-arm is missing: ./test.sh installs it (Debian package qemu-system-arm)"
    );
    let firmware = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../firmware");
    // The firmware's own .cargo/config.toml sets the target and makes QEMU the runner.
    let target = stdout_of(
        Command::new(env!("CARGO"))
            .args(["run", "--release", "--quiet"])
            .current_dir(&firmware)
            .env_remove("CARGO_TARGET_DIR")
            .env_remove("RUSTFLAGS"),
    );
    let host = stdout_of(Command::new(env!("CARGO_BIN_EXE_knack")).args(["scenario", "--digest"]));
    let (d_target, d_host) = (digest_line(&target), digest_line(&host));
    assert_eq!(d_target.len(), "digest: 0x".len() + 16);
    assert_eq!(d_target, d_host, "firmware:\n{target}\nhost:\n{host}");
    // The samples agree too, value and bits.
    let samples = |t: &str| {
        t.lines()
            .filter(|l| l.starts_with("sample "))
            .map(str::to_owned)
            .collect::<Vec<_>>()
    };
    assert_eq!(samples(&target), samples(&host));
    assert!(target.contains("stack: step() peak"), "{target}");
}
