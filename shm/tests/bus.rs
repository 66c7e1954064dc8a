//! The bus between real nodes of this process: ports open on a thread of [`PORT_STACK`]
//! while another node holds the services, one telemetry publisher per bus, and a closed bus
//! leaves nothing in /dev/shm.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use knack_shm::{Bus, ShmError, PORT_STACK};

fn bus_name(test: &str) -> String {
    format!("s{}-{test}", std::process::id())
}

/// Files of `folder` whose name holds bus `name`'s resource prefix.
fn files_of(bus: &str, folder: &str) -> Vec<std::path::PathBuf> {
    let prefix = format!("knack_{bus}_");
    std::fs::read_dir(folder)
        .map(|d| {
            d.filter_map(Result::ok)
                .map(|e| e.path())
                .filter(|p| p.to_string_lossy().contains(&prefix))
                .collect()
        })
        .unwrap_or_default()
}

fn shm_files(bus: &str) -> Vec<std::path::PathBuf> {
    files_of(bus, "/dev/shm")
}

#[test]
fn a_controller_thread_opens_its_ports_beside_a_host_that_came_first() {
    // Invariant: with a host's node already holding the services (iceoryx2 then reads that
    // node's details, deeply), a thread of PORT_STACK opens the bus and the controller's
    // publishers; a second telemetry publisher is refused as busy, naming the bus.
    let name = bus_name("first");
    let host = Bus::open(&name).unwrap();
    let _telemetry = host.telemetry_subscriber().unwrap();
    let _robot = host.robot_subscriber().unwrap();
    let opened = std::thread::Builder::new()
        .stack_size(PORT_STACK)
        .spawn({
            let name = name.clone();
            move || {
                let controller = Bus::open(&name).unwrap();
                let first = controller.telemetry_publisher().unwrap();
                let second = controller.telemetry_publisher().map(|_| ());
                drop(first);
                second
            }
        })
        .unwrap()
        .join()
        .expect("no stack overflow");
    match opened {
        Err(ShmError::Busy { bus, topic }) => {
            assert_eq!((bus.as_str(), topic), (name.as_str(), "telemetry"))
        }
        other => panic!("a second telemetry publisher: {other:?}"),
    }
}

#[test]
fn the_last_node_of_a_bus_leaves_nothing_behind() {
    // Invariant: once every node of a bus is dropped (ports first), no file of it stays in
    // /dev/shm; while one node is left, its files stay.
    let name = bus_name("last");
    let a = Bus::open(&name).unwrap();
    let b = Bus::open(&name).unwrap();
    let sub = a.telemetry_subscriber().unwrap();
    let publisher = b.telemetry_publisher().unwrap();
    drop(publisher);
    drop(b);
    assert!(!shm_files(&name).is_empty(), "a node is still open");
    drop(sub);
    drop(a);
    assert_eq!(shm_files(&name), Vec::<std::path::PathBuf>::new());
}

#[test]
fn only_the_owner_can_open_a_bus() {
    // Invariant: every shared-memory file of an open bus, and every file iceoryx2 keeps for it
    // in /tmp/iceoryx2, gives nobody but its owner any access; the one exception is
    // iceoryx2's node counter (docs/wire.md, "Who can use a bus").
    use std::os::unix::fs::PermissionsExt;
    let name = bus_name("owner");
    let bus = Bus::open(&name).unwrap();
    let _publisher = bus.telemetry_publisher().unwrap();
    let _subscriber = bus.rules_subscriber().unwrap();
    let files: Vec<std::path::PathBuf> =
        ["/dev/shm", "/tmp/iceoryx2/nodes", "/tmp/iceoryx2/services"]
            .into_iter()
            .flat_map(|folder| files_of(&name, folder))
            .collect();
    assert!(files.len() >= 4, "the bus's files: {files:?}");
    for file in files
        .iter()
        .filter(|f| !f.to_string_lossy().ends_with(".global_mgmt"))
    {
        let mode = std::fs::metadata(file).unwrap().permissions().mode();
        assert_eq!(mode & 0o077, 0, "{} is {:o}", file.display(), mode & 0o777);
    }
}
