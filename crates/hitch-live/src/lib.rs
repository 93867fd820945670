//! A running hitch simulation served live to Foxglove-family viewers (Foxglove, Lichtblick) over
//! the Foxglove WebSocket protocol: `hitch run SCENARIO --live`.
//!
//! The run's log is mirrored as it is written ([`hitch_sim::log::live`]): every channel of the
//! MCAP file becomes a channel of the server, with the same schema, and every message is sent
//! with the same bytes and log time, so a viewer shows what the file will hold (the 3-D scene,
//! transforms, state, reference, command, the family's channels). The file is written as without
//! a viewer, byte for byte.
//!
//! - **Pace.** Each message waits until the wall clock reaches its log time divided by the
//!   speed ([`Speed`]; `Speed::Max` does not wait), measured from the first message or the last
//!   change of pace. The server announces the simulation's time (the protocol's `time`
//!   capability), so the viewer's clock is the run's.
//! - **Playback control.** The viewer's play/pause and speed (the protocol's playback control)
//!   hold and release the run and change its pace; a seek is refused (a live run has no
//!   future to seek to, and its past is in the file).
//! - **Start.** With [`LiveOptions::wait_for_viewer`] the run holds at its first message until a
//!   viewer subscribes to a channel (and [`START_GRACE`] more, for the rest of its
//!   subscriptions), so it sees the run from `t = 0`.
//! - **Operator.** A viewer's Teleop panel (or any client publishing `geometry_msgs/Twist` or
//!   `hitch.OperatorCommand` in JSON, module [`operator`]) steers the setpoint of a run flown by
//!   a generic stack, within the scenario's `[operator]` bounds, delay and dead-man timeout
//!   (`hitch_sim::operator`); each command is an event of the log, so `hitch run --replay LOG`
//!   flies the session again to the same bytes. A refused command (not JSON, not finite, too
//!   long) gets a warning status and changes nothing.
//! - **Parameters.** The controller's gains are protocol parameters (`controller.kp[0]`, …; those
//!   a controller exposes through `Controller::parameters`: SE(3)'s so far):
//!   a viewer reads and sets them while it flies; each change is applied at the next control
//!   update through the scenario file's checks, refused with the field, the value and the
//!   range otherwise (a warning status), logged as a `parameter_set` event and replayed by
//!   `--replay`.
//! - **Clients.** Any number connect and leave during the run; a client that disconnects
//!   changes nothing in the run or the file. The listening socket takes both names of the
//!   protocol, `foxglove.sdk.v1` (the SDK's) and `foxglove.websocket.v1` (older clients,
//!   Lichtblick 1.28; module `front`).
//!
//! Nothing here runs unless asked: a run without a live server calls no sink and starts no
//! thread (the harness checks an `Option`), and a crate depending on `hitch-sim` alone builds no
//! async runtime.
//!
//! ```no_run
//! use hitch_live::{LiveOptions, LiveServer, Speed};
//!
//! let server = LiveServer::start(&LiveOptions {
//!     addr: "127.0.0.1:8765".parse().unwrap(),
//!     speed: Speed::Factor(1.0),
//!     wait_for_viewer: false,
//!     name: "hover".into(),
//!     duration: 10.0,
//!     interrupt: None,
//! })
//! .unwrap();
//! println!("open ws://{} in Foxglove or Lichtblick", server.addr());
//! let sink = server.sink(); // hand it to the run: RunOptions { live: Some(sink), .. }
//! # drop(sink);
//! ```

mod front;
pub mod operator;
mod parameters;

use foxglove::websocket::{
    Capability, ChannelView, Client, ClientChannel, PlaybackCommand, PlaybackControlRequest, PlaybackState,
    PlaybackStatus, ServerListener,
};
use foxglove::{
    ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer, WebSocketServerHandle,
};
use hitch_sim::log::LOG_EPOCH_NS;
use hitch_sim::log::live::{LiveChannel, LiveSink};
use hitch_sim::operator::{OperatorSource, ParameterLink};
use std::collections::HashMap;
use std::net::{SocketAddr, TcpListener};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// How long a run held for a viewer ([`LiveOptions::wait_for_viewer`]) waits after the
/// viewer's first subscription before it starts: a viewer subscribes to its topics one message
/// (or one channel) at a time, and all of them should see `t = 0`.
pub const START_GRACE: Duration = Duration::from_millis(200);

/// How fast a live run goes against the wall clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Speed {
    /// Simulated seconds per wall-clock second (1: real time; 0.5: half speed).
    Factor(f64),
    /// As fast as the simulation runs.
    Max,
}

impl Speed {
    /// Parse `"max"` or a positive factor (`"0.5"`), for the command line.
    pub fn parse(s: &str) -> Result<Self, String> {
        if s == "max" {
            return Ok(Self::Max);
        }
        match s.parse::<f64>() {
            Ok(f) if f.is_finite() && f > 0.0 && f <= 1000.0 => Ok(Self::Factor(f)),
            _ => Err(format!("--speed {s:?}: a factor in (0, 1000] (1 = real time) or \"max\"")),
        }
    }

    fn factor(self) -> f64 {
        match self {
            Self::Factor(f) => f,
            Self::Max => f64::INFINITY,
        }
    }
}

/// How to serve a live run.
#[derive(Debug, Clone)]
pub struct LiveOptions {
    /// Where viewers connect (`127.0.0.1:8765`; port 0: any free port, see [`LiveServer::addr`]).
    pub addr: SocketAddr,
    /// The pace.
    pub speed: Speed,
    /// Hold the run at its start until a viewer subscribes.
    pub wait_for_viewer: bool,
    /// The server's name as viewers show it (the scenario's).
    pub name: String,
    /// The run's length (s): the time range the server announces.
    pub duration: f64,
    /// The run's interrupt flag (Ctrl-C): once set, nothing waits (not a pause, not the pace),
    /// so the run sees it at its next step.
    pub interrupt: Option<Arc<AtomicBool>>,
}

/// Why a server did not start.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// The address could not be listened on (in use, not local, not permitted).
    #[error("--live {addr}: cannot listen there ({source}); pick another port, e.g. --live 127.0.0.1:0")]
    Bind {
        /// The address asked for.
        addr: SocketAddr,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The SDK's server did not start.
    #[error("the live server did not start: {0}")]
    Server(String),
}

/// The pace and playback state shared by the sink and the server's callbacks.
#[derive(Debug)]
struct Pace {
    playing: bool,
    speed: f64,
    /// Wall clock and log time (ns) the pace is measured from; `None` until the first message
    /// and after every change.
    anchor: Option<(Instant, u64)>,
    /// The latest log time sent (ns).
    now_ns: u64,
    ended: bool,
    /// Waiting for a viewer: when to start (set by its first subscription).
    start_at: Option<Instant>,
}

#[derive(Debug)]
struct Shared {
    pace: Mutex<Pace>,
    changed: Condvar,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Pace> {
        self.pace.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn state(&self, p: &Pace, request_id: Option<String>) -> PlaybackState {
        PlaybackState {
            status: if p.ended {
                PlaybackStatus::Ended
            } else if p.playing {
                PlaybackStatus::Playing
            } else {
                PlaybackStatus::Paused
            },
            current_time: p.now_ns,
            playback_speed: if p.speed.is_finite() { p.speed as f32 } else { 0.0 },
            did_seek: false,
            request_id,
        }
    }
}

/// The server's handle, shared by the server, its callbacks and the run's sink.
type HandleCell = Arc<Mutex<Option<WebSocketServerHandle>>>;

/// The server's callbacks: playback control, the first subscription, operator commands.
struct Listener {
    shared: Arc<Shared>,
    wait_for_viewer: bool,
    mailbox: Arc<Mutex<operator::Mailbox>>,
    handle: HandleCell,
}

impl ServerListener for Listener {
    fn on_message_data(&self, _client: Client, _channel: &ClientChannel, payload: &[u8]) {
        if let Some(status) = operator::receive(&self.mailbox, payload)
            && let Ok(h) = self.handle.lock()
            && let Some(h) = h.as_ref()
        {
            h.publish_status(status);
        }
    }

    fn on_subscribe(&self, _client: Client, _channel: ChannelView) {
        if self.wait_for_viewer {
            let mut p = self.shared.lock();
            if !p.playing && p.start_at.is_none() && p.now_ns == 0 {
                p.start_at = Some(Instant::now() + START_GRACE);
                self.shared.changed.notify_all();
            }
        }
    }

    fn on_playback_control_request(&self, request: PlaybackControlRequest) -> Option<PlaybackState> {
        let mut p = self.shared.lock();
        p.playing = request.playback_command == PlaybackCommand::Play;
        let s = f64::from(request.playback_speed);
        if s.is_finite() && s > 0.0 {
            p.speed = s;
        }
        p.anchor = None;
        self.shared.changed.notify_all();
        Some(self.shared.state(&p, Some(request.request_id)))
    }
}

/// A live server; see the crate docs. Dropping it stops it.
pub struct LiveServer {
    ctx: Arc<Context>,
    handle: HandleCell,
    shared: Arc<Shared>,
    mailbox: Arc<Mutex<operator::Mailbox>>,
    board: Arc<Mutex<parameters::Board>>,
    interrupt: Option<Arc<AtomicBool>>,
    front: front::Front,
}

impl std::fmt::Debug for LiveServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveServer").field("addr", &self.front.addr()).finish_non_exhaustive()
    }
}

impl LiveServer {
    /// Listen on `opts.addr` and start the server (the SDK's on a loopback port behind it).
    pub fn start(opts: &LiveOptions) -> Result<Self, LiveError> {
        let listener =
            TcpListener::bind(opts.addr).map_err(|source| LiveError::Bind { addr: opts.addr, source })?;
        let shared = Arc::new(Shared {
            pace: Mutex::new(Pace {
                playing: !opts.wait_for_viewer,
                speed: opts.speed.factor(),
                anchor: None,
                now_ns: 0,
                ended: false,
                start_at: None,
            }),
            changed: Condvar::new(),
        });
        let ctx = Context::new();
        let end = LOG_EPOCH_NS + (opts.duration.max(0.0) * 1e9) as u64;
        let mailbox = Arc::new(Mutex::new(operator::Mailbox::default()));
        let cell: HandleCell = Arc::new(Mutex::new(None));
        let board = Arc::new(Mutex::new(parameters::Board::default()));
        let handle = WebSocketServer::new()
            .name(opts.name.clone())
            .bind("127.0.0.1", 0)
            .context(&ctx)
            .capabilities([Capability::Time, Capability::PlaybackControl, Capability::ClientPublish])
            .supported_encodings(["json"])
            .parameter_handler(Arc::new(parameters::Handler { board: board.clone(), handle: cell.clone() }))
            .playback_time_range(LOG_EPOCH_NS, end)
            .listener(Arc::new(Listener {
                shared: shared.clone(),
                wait_for_viewer: opts.wait_for_viewer,
                mailbox: mailbox.clone(),
                handle: cell.clone(),
            }))
            .start_blocking()
            .map_err(|e| LiveError::Server(e.to_string()))?;
        let backend = SocketAddr::from(([127, 0, 0, 1], handle.port()));
        let front = front::Front::start(listener, backend).map_err(|e| LiveError::Server(e.to_string()))?;
        if let Ok(mut c) = cell.lock() {
            *c = Some(handle);
        }
        Ok(Self { ctx, handle: cell, shared, mailbox, board, interrupt: opts.interrupt.clone(), front })
    }

    /// Where viewers connect (the port the system gave for port 0).
    pub fn addr(&self) -> SocketAddr {
        self.front.addr()
    }

    /// Viewers connected now.
    pub fn clients(&self) -> usize {
        self.handle.lock().ok().and_then(|h| h.as_ref().map(|h| h.client_count())).unwrap_or(0)
    }

    /// The viewers' commands for one run (`RunOptions::operator`; module [`operator`]).
    pub fn operator(&self) -> Box<dyn OperatorSource> {
        let seen = self.mailbox.lock().map(|m| m.seq).unwrap_or(0);
        Box::new(operator::LiveOperator { mailbox: self.mailbox.clone(), seen })
    }

    /// The controller's parameters for one run (`RunOptions::parameters`; module
    /// `parameters`): viewers get, subscribe to and set its gains.
    pub fn parameters(&self) -> Box<dyn ParameterLink> {
        Box::new(parameters::Link { board: self.board.clone(), handle: self.handle.clone() })
    }

    /// Commands refused so far (malformed, not finite, too long).
    pub fn refused(&self) -> u64 {
        self.mailbox.lock().map(|m| m.refused).unwrap_or(0)
    }

    /// A sink for one run's log (`RunOptions::live`, `McapLog::attach_live`).
    pub fn sink(&self) -> Box<dyn LiveSink> {
        Box::new(Sink {
            ctx: self.ctx.clone(),
            shared: self.shared.clone(),
            handle: self.handle.clone(),
            interrupt: self.interrupt.clone(),
            channels: HashMap::new(),
            last_time: None,
        })
    }
}

/// How long a server with viewers lingers after its run before it stops: their last messages
/// (the final metrics and events) are on their way.
pub const LINGER: Duration = Duration::from_millis(300);

impl Drop for LiveServer {
    fn drop(&mut self) {
        if self.clients() > 0 {
            std::thread::sleep(LINGER);
        }
        let h = self.handle.lock().ok().and_then(|mut h| h.take());
        if let Some(h) = h {
            h.stop().wait_blocking();
        }
    }
}

/// One run's mirror: the server's channels by the log's ids, and the pace.
struct Sink {
    ctx: Arc<Context>,
    shared: Arc<Shared>,
    handle: HandleCell,
    interrupt: Option<Arc<AtomicBool>>,
    channels: HashMap<u16, Arc<RawChannel>>,
    last_time: Option<u64>,
}

impl Sink {
    fn with_handle(&self, f: impl FnOnce(&WebSocketServerHandle)) {
        if let Ok(h) = self.handle.lock()
            && let Some(h) = h.as_ref()
        {
            f(h);
        }
    }

    /// Wait until `ns` is due: playing, and the wall clock at the anchor plus the log time
    /// since it over the speed.
    fn pace(&self, ns: u64) {
        let mut p = self.shared.lock();
        loop {
            // Interrupted (Ctrl-C): no more waiting; the run stops at its next step.
            if self.interrupt.as_ref().is_some_and(|f| f.load(Ordering::Relaxed)) {
                break;
            }
            if !p.playing {
                match p.start_at {
                    Some(at) if Instant::now() >= at => {
                        p.playing = true;
                        p.start_at = None;
                        p.anchor = None;
                    }
                    Some(at) => {
                        let wait = at - Instant::now();
                        p = self
                            .shared
                            .changed
                            .wait_timeout(p, wait)
                            .map(|(g, _)| g)
                            .unwrap_or_else(|e| e.into_inner().0);
                    }
                    // Paused or waiting for a viewer: look at the interrupt flag now and then.
                    None => {
                        p = self
                            .shared
                            .changed
                            .wait_timeout(p, Duration::from_millis(100))
                            .map(|(g, _)| g)
                            .unwrap_or_else(|e| e.into_inner().0)
                    }
                }
                continue;
            }
            if !p.speed.is_finite() {
                break;
            }
            let (wall, log) = *p.anchor.get_or_insert((Instant::now(), ns));
            let due = wall + Duration::from_secs_f64(ns.saturating_sub(log) as f64 * 1e-9 / p.speed);
            let now = Instant::now();
            if now >= due {
                break;
            }
            let due = due.min(now + Duration::from_millis(100));
            p = self
                .shared
                .changed
                .wait_timeout(p, due - now)
                .map(|(g, _)| g)
                .unwrap_or_else(|e| e.into_inner().0);
        }
        p.now_ns = p.now_ns.max(ns);
    }
}

impl LiveSink for Sink {
    fn channel(&mut self, c: &LiveChannel) {
        let raw = ChannelBuilder::new(c.topic.clone())
            .message_encoding(c.message_encoding.clone())
            .schema(Schema::new(c.schema_name.clone(), c.schema_encoding.clone(), c.schema.clone()))
            .context(&self.ctx)
            .build_raw();
        if let Ok(raw) = raw {
            self.channels.insert(c.id, raw);
        }
    }

    fn message(&mut self, channel: u16, log_time_ns: u64, data: &[u8]) {
        self.pace(log_time_ns);
        if let Some(raw) = self.channels.get(&channel) {
            raw.log_with_meta(data, PartialMetadata { log_time: Some(log_time_ns) });
        }
        if self.last_time != Some(log_time_ns) {
            self.last_time = Some(log_time_ns);
            self.with_handle(|h| h.broadcast_time(log_time_ns));
        }
    }

    fn finish(&mut self) {
        // Ended, for the next playback request's answer. Not broadcast: a client of the
        // protocol before playback control (Lichtblick 1.28) takes the unknown binary opcode
        // for an error.
        self.shared.lock().ended = true;
    }
}
