//! The ROS shell's one error type: every variant names the topic, node, file or variable it is
//! about, so a log line says where to look.

use crate::bag::BagError;
use preshape_core::hand::HandError;
use preshape_core::ParamError;

/// Why the node or a command-line tool (play, echo, record, param) could not go on.
#[derive(Debug, thiserror::Error)]
pub enum RosError {
    /// A `--params-file` that cannot be read or holds no parameters for this node.
    #[error("{file}: {reason}")]
    ParamsFile {
        /// The file as given.
        file: String,
        /// What is wrong with it.
        reason: String,
    },
    /// Parameters that do not make a configuration (an unknown name, a wrong type).
    #[error("parameters: {0}")]
    Params(String),
    /// A hand that cannot be built.
    #[error("{0}")]
    Hand(#[from] HandError),
    /// A parameter out of its range.
    #[error("{0}")]
    Param(#[from] ParamError),
    /// `cloud_topics` and `depth_topics` both empty.
    #[error("parameters cloud_topics and depth_topics: at least one view")]
    NoCloudTopics,
    /// `ROS_DOMAIN_ID` that is not a domain id.
    #[error("ROS_DOMAIN_ID={0} is not a domain id (0..=232)")]
    DomainId(String),
    /// SROS2 asked for (`ROS_SECURITY_ENABLE=true`) with `ROS_SECURITY_STRATEGY=Enforce`, and
    /// the keystore or the enclave's files are not there.
    #[error("SROS2 (ROS_SECURITY_STRATEGY=Enforce): {0}")]
    Security(String),
    /// The DDS layer refused something: the participant, a node, the spinner.
    #[error("{what}: {reason}")]
    Dds {
        /// What was being made, with its name.
        what: String,
        /// The DDS layer's own words.
        reason: String,
    },
    /// A topic that could not be made, subscribed to or published on.
    #[error("topic {topic}: {reason}")]
    Topic {
        /// The fully resolved topic name.
        topic: String,
        /// The DDS layer's own words.
        reason: String,
    },
    /// The async runtime or the signal handlers could not start.
    #[error("{what}: {source}")]
    Io {
        /// What was being started.
        what: &'static str,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// A bag that could not be read or written.
    #[error("{0}")]
    Bag(#[from] BagError),
    /// A message whose bytes are not its type's CDR encoding.
    #[error("{0}")]
    Cdr(#[from] crate::wire::msgs::CdrError),
    /// A message type preshape has no definition for (none under `msg/`).
    #[error("{tool}: type {ty} {context}is not one preshape knows")]
    UnknownType {
        /// The tool that was asked for it.
        tool: &'static str,
        /// The ROS 2 type name.
        ty: String,
        /// Where it was asked for (e.g. "of /topic "), or empty.
        context: String,
    },
    /// A tool's option with a value it cannot use (a Duration from a non-finite or huge number
    /// of seconds would panic).
    #[error("{tool} {option} {value}: {why}")]
    BadValue {
        /// The tool.
        tool: &'static str,
        /// The option, as written on the command line.
        option: &'static str,
        /// The value given.
        value: f64,
        /// The range it must lie in.
        why: String,
    },
    /// Nothing arrived in time.
    #[error("{0}")]
    Timeout(String),
    /// `--ros-args` or a parameter file that do not say what they must.
    #[error("{0}")]
    Args(String),
    /// A pair's cloud that is not readable as points.
    #[error("view {view} ({frame}): {source}")]
    Cloud {
        /// Its view.
        view: usize,
        /// Its frame.
        frame: String,
        /// What is wrong with it.
        source: crate::wire::pointcloud::CloudError,
    },
    /// A pair's view that could not be segmented, or the planner could not run on it.
    #[error("{0}")]
    Core(#[from] preshape_core::Error),
    /// A bag ended early; what came before it was used.
    #[error("reading stopped after {messages} messages: {why}")]
    Stopped {
        /// Messages read before the break.
        messages: usize,
        /// Why reading stopped.
        why: String,
    },
}

impl RosError {
    /// A DDS error, with what was being made.
    pub(crate) fn dds(what: impl Into<String>, e: impl std::fmt::Debug) -> Self {
        RosError::Dds {
            what: what.into(),
            reason: format!("{e:?}"),
        }
    }

    /// A topic error, with the topic's name.
    pub(crate) fn topic(topic: &str, e: impl std::fmt::Debug) -> Self {
        RosError::Topic {
            topic: topic.to_string(),
            reason: format!("{e:?}"),
        }
    }
}
