//! A live mirror of a run's log: every channel the log registers and every message it writes,
//! handed to a [`LiveSink`] as the run writes them (a viewer's server: `hitch-live`).
//!
//! The harness stays free of any network or async code: a sink is a trait object the caller
//! attaches ([`McapLog::attach_live`](super::McapLog::attach_live), the builder's
//! [`live`](crate::harness::SimulationBuilder::live)); a run without one calls nothing. The sink
//! sees the same bytes the file gets, in the same order, and may block in
//! [`LiveSink::message`] (to pace the run to the wall clock, or hold it while a viewer pauses):
//! the run waits, and the file is the same as without it.

/// A channel of the log, as a viewer needs it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LiveChannel {
    /// The log's channel id.
    pub id: u16,
    /// Topic (`/scene`, `/state`, …).
    pub topic: String,
    /// Message encoding (`json`, `protobuf`).
    pub message_encoding: String,
    /// Schema name (`foxglove.SceneUpdate`, `hitch.RigidBodyState`, …).
    pub schema_name: String,
    /// Schema encoding (`protobuf`, `jsonschema`).
    pub schema_encoding: String,
    /// The schema itself.
    pub schema: Vec<u8>,
}

/// Where a live run's log goes beside its file.
pub trait LiveSink: Send {
    /// The log registered `channel` (all channels come before their first message).
    fn channel(&mut self, channel: &LiveChannel);
    /// The log wrote `data` on `channel` at `log_time_ns` (the file's log time: ns since the
    /// Unix epoch, [`LOG_EPOCH_NS`](super::LOG_EPOCH_NS) at the run's start). May block.
    fn message(&mut self, channel: u16, log_time_ns: u64, data: &[u8]);
    /// The log was finished (the run ended).
    fn finish(&mut self) {}
}
