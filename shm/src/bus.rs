//! The iceoryx2 services of one controller (`knack/NAME/...`) and the node that opens them.
//!
//! Each bus name gets its own iceoryx2 resource prefix, so two controllers (or two test runs)
//! under different names share nothing, not even the node list that dead-node cleanup walks.

use crate::wire::{Heartbeat, PathChunk, RobotMessage, RuleSetMessage, Telemetry, CHUNK};
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;
use std::fmt::Debug;

/// Most waypoints a published path may have (chunks of [`CHUNK`]).
pub const PATH_CAPACITY: usize = 16_384;
/// Chunks a full path takes: also the path service's history, so that a controller that
/// (re)starts receives the latest whole path.
pub const PATH_CHUNKS: usize = PATH_CAPACITY / CHUNK;
/// Stack a thread needs to open a bus and its ports, bytes: when another node already holds
/// a service, iceoryx2 reads that node's details through a deep serde descent (more than
/// 256 KiB and under 512 KiB of stack in 0.10), so this is twice the most it was measured to take.
pub const PORT_STACK: usize = 1 << 20;
/// Telemetry samples a subscriber can fall behind before the oldest are overwritten.
pub const TELEMETRY_BUFFER: usize = 4096;

#[derive(Debug, thiserror::Error)]
pub enum ShmError {
    #[error("bus name {0:?}: use 1 to 40 characters of [A-Za-z0-9_-]")]
    Name(String),
    #[error(
        "bus {bus} is busy: another process already publishes its {topic} (one controller per bus)"
    )]
    Busy { bus: String, topic: &'static str },
    #[error("iceoryx2: {what}: {detail}")]
    Iceoryx { what: String, detail: String },
}

fn iceoryx(what: impl Into<String>) -> impl FnOnce(&dyn Debug) -> ShmError {
    let what = what.into();
    move |e| ShmError::Iceoryx {
        what,
        detail: format!("{e:?}"),
    }
}

/// A node on one bus.
pub struct Bus {
    /// `None` only while the bus is dropped.
    node: Option<Node<ipc::Service>>,
    /// Boxed: an iceoryx2 `Config` is large, and a bus is opened on small thread stacks.
    config: Box<Config>,
    name: String,
    cleaned: usize,
}

impl Drop for Bus {
    /// Closes the node; the last node of a bus also removes the bus's node counter, the one
    /// file iceoryx2 keeps in its shared-memory folder after every node has gone.
    fn drop(&mut self) {
        drop(self.node.take());
        let mut nodes = 0usize;
        let listed = Node::<ipc::Service>::list(&self.config, |_| {
            nodes += 1;
            CallbackProgression::Continue
        });
        if listed.is_ok() && nodes == 0 {
            remove_node_counter(&self.name);
        }
    }
}

/// Where POSIX shared memory lives on Linux, iceoryx2's folder for it.
const SHARED_MEMORY: &str = "/dev/shm";

/// Removes the node counter (`<prefix><hash>_node.<version>.global_mgmt`) of bus `name`,
/// matched exactly so that bus `a` leaves bus `a_b`'s alone.
fn remove_node_counter(name: &str) {
    let prefix = format!("knack_{name}_");
    let Ok(entries) = std::fs::read_dir(SHARED_MEMORY) else {
        return;
    };
    for entry in entries.filter_map(Result::ok) {
        let file = entry.file_name();
        let Some(rest) = file.to_str().and_then(|f| f.strip_prefix(&prefix)) else {
            continue;
        };
        let (hash, tail) = (rest.get(..40), rest.get(40..));
        let counter = hash.is_some_and(|h| h.bytes().all(|b| b.is_ascii_hexdigit()))
            && tail.is_some_and(|t| t.starts_with("_node.") && t.ends_with(".global_mgmt"));
        if counter {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

pub type Pub<T> = Publisher<ipc::Service, T, ()>;
pub type Sub<T> = Subscriber<ipc::Service, T, ()>;

/// What a topic keeps for late subscribers, how far a subscriber may fall behind, and how
/// many publishers it takes at once.
struct Topic {
    name: &'static str,
    history: usize,
    buffer: usize,
    publishers: usize,
}

/// Publishers a host-side topic takes: the host, and a replacement starting before the old
/// one's node is cleaned up.
const HOST_PUBLISHERS: usize = 4;

const RULES: Topic = Topic {
    name: "rules",
    history: 1,
    buffer: 8,
    publishers: HOST_PUBLISHERS,
};
const PATH: Topic = Topic {
    name: "path",
    history: PATH_CHUNKS,
    buffer: 2 * PATH_CHUNKS,
    publishers: HOST_PUBLISHERS,
};
const TELEMETRY: Topic = Topic {
    name: "telemetry",
    history: 1,
    buffer: TELEMETRY_BUFFER,
    publishers: 1,
};
const HEARTBEAT: Topic = Topic {
    name: "heartbeat",
    history: 1,
    buffer: 8,
    publishers: HOST_PUBLISHERS,
};

const ROBOT: Topic = Topic {
    name: "robot",
    history: 1,
    buffer: 2,
    publishers: 1,
};

impl Bus {
    /// Opens the bus `name`, first removing what dead processes left on it.
    pub fn open(name: &str) -> Result<Self, ShmError> {
        let valid = !name.is_empty()
            && name.len() <= 40
            && name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if !valid {
            return Err(ShmError::Name(name.into()));
        }
        let mut config = Box::<Config>::default();
        config.global.prefix = FileName::new(format!("knack_{name}_").as_bytes())
            .map_err(|e| iceoryx("resource prefix")(&e))?;
        let cleaned = clean_dead_nodes(&config)?;
        let node = NodeBuilder::new()
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| iceoryx("create node")(&e))?;
        Ok(Self {
            node: Some(node),
            config,
            name: name.into(),
            cleaned,
        })
    }

    /// Dead nodes whose resources were removed when this bus was opened.
    pub fn cleaned(&self) -> usize {
        self.cleaned
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    fn service<T: Debug + ZeroCopySend + 'static>(
        &self,
        topic: &Topic,
    ) -> Result<PortFactory<ipc::Service, T, ()>, ShmError> {
        let what = format!("service knack/{}/{}", self.name, topic.name);
        let name: ServiceName = format!("knack/{}/{}", self.name, topic.name)
            .as_str()
            .try_into()
            .map_err(|e| iceoryx(what.clone())(&e))?;
        self.node
            .as_ref()
            .ok_or_else(|| iceoryx(what.clone())(&"the bus is closed"))?
            .service_builder(&name)
            .publish_subscribe::<T>()
            .history_size(topic.history)
            .subscriber_max_buffer_size(topic.buffer)
            .max_publishers(topic.publishers)
            .max_subscribers(8)
            .max_nodes(16)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| iceoryx(what)(&e))
    }

    fn publisher<T: Debug + ZeroCopySend + 'static>(
        &self,
        topic: &Topic,
    ) -> Result<Pub<T>, ShmError> {
        self.service::<T>(topic)?
            .publisher_builder()
            .create()
            .map_err(|e| match e {
                PublisherCreateError::ExceedsMaxSupportedPublishers => ShmError::Busy {
                    bus: self.name.clone(),
                    topic: topic.name,
                },
                e => iceoryx(format!("publisher {}", topic.name))(&e),
            })
    }

    fn subscriber<T: Debug + ZeroCopySend + 'static>(
        &self,
        topic: &Topic,
    ) -> Result<Sub<T>, ShmError> {
        self.service::<T>(topic)?
            .subscriber_builder()
            .buffer_size(topic.buffer)
            .create()
            .map_err(|e| iceoryx(format!("subscriber {}", topic.name))(&e))
    }

    pub fn rules_publisher(&self) -> Result<Pub<RuleSetMessage>, ShmError> {
        self.publisher(&RULES)
    }
    pub fn rules_subscriber(&self) -> Result<Sub<RuleSetMessage>, ShmError> {
        self.subscriber(&RULES)
    }
    pub fn path_publisher(&self) -> Result<Pub<PathChunk>, ShmError> {
        self.publisher(&PATH)
    }
    pub fn path_subscriber(&self) -> Result<Sub<PathChunk>, ShmError> {
        self.subscriber(&PATH)
    }
    pub fn telemetry_publisher(&self) -> Result<Pub<Telemetry>, ShmError> {
        self.publisher(&TELEMETRY)
    }
    pub fn telemetry_subscriber(&self) -> Result<Sub<Telemetry>, ShmError> {
        self.subscriber(&TELEMETRY)
    }
    pub fn heartbeat_publisher(&self) -> Result<Pub<Heartbeat>, ShmError> {
        self.publisher(&HEARTBEAT)
    }
    pub fn heartbeat_subscriber(&self) -> Result<Sub<Heartbeat>, ShmError> {
        self.subscriber(&HEARTBEAT)
    }
    pub fn robot_publisher(&self) -> Result<Pub<RobotMessage>, ShmError> {
        self.publisher(&ROBOT)
    }
    pub fn robot_subscriber(&self) -> Result<Sub<RobotMessage>, ShmError> {
        self.subscriber(&ROBOT)
    }
}

fn clean_dead_nodes(config: &Config) -> Result<usize, ShmError> {
    let mut cleaned = 0;
    Node::<ipc::Service>::list(config, |state| {
        if let NodeState::Dead(view) = state {
            if view.try_remove_stale_resources().is_ok() {
                cleaned += 1;
            }
        }
        CallbackProgression::Continue
    })
    .map_err(|e| iceoryx("list nodes")(&e))?;
    Ok(cleaned)
}

/// Sends `value` (copied into a loaned sample).
pub fn send<T: Debug + ZeroCopySend + Copy>(publisher: &Pub<T>, value: T) -> Result<(), ShmError> {
    let sample = publisher.loan_uninit().map_err(|e| iceoryx("loan")(&e))?;
    sample
        .write_payload(value)
        .send()
        .map_err(|e| iceoryx("send")(&e))?;
    Ok(())
}

/// Connects `publisher` to subscribers that appeared since its last send, which is when it
/// hands them its history (a restarted controller gets the latest rules and path this way).
pub fn refresh<T: Debug + ZeroCopySend>(publisher: &Pub<T>) -> Result<(), ShmError> {
    use iceoryx2::port::update_connections::UpdateConnections;
    publisher
        .update_connections()
        .map_err(|e| iceoryx("update connections")(&e))
}

/// Every sample waiting on `subscriber`, oldest first, handed to `f` by copy.
pub fn drain<T: Debug + ZeroCopySend + Copy>(
    subscriber: &Sub<T>,
    mut f: impl FnMut(T),
) -> Result<(), ShmError> {
    while let Some(sample) = subscriber.receive().map_err(|e| iceoryx("receive")(&e))? {
        f(*sample);
    }
    Ok(())
}
