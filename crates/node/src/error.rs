//! Errors of the node.

/// What went wrong setting up or running the node; every variant names the setting, topic or
/// entity at fault.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// A ROS name (topic, node, namespace, type) is malformed.
    #[error("invalid {what} `{name}`: {message}")]
    Name {
        /// Which kind of name.
        what: String,
        /// The name as given.
        name: String,
        /// Why it is refused.
        message: String,
    },
    /// `ROS_DOMAIN_ID` (or the domain option) is not a domain id.
    #[error("ROS_DOMAIN_ID `{value}`: {message}")]
    Domain {
        /// The value as given.
        value: String,
        /// Why it is refused.
        message: String,
    },
    /// Creating a DDS entity failed.
    #[error("DDS: creating {entity}: {message}")]
    Dds {
        /// The entity (participant, reader of a topic, writer of a topic).
        entity: String,
        /// The DDS error.
        message: String,
    },
    /// Waiting for input failed.
    #[error("DDS: polling the reader of `{topic}`: {source}")]
    Poll {
        /// The DDS topic.
        topic: String,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// The detection worker thread could not be started or panicked.
    #[error("detection worker: {0}")]
    Worker(String),
}
