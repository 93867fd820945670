//! `hitch run --live`: the server (`hitch-live`), behind the crate's `live` feature; without
//! it `--live` is refused by name.

#[cfg(feature = "live")]
pub(super) type Server = hitch_live::LiveServer;
/// No server without the feature ([`start`] refuses).
#[cfg(not(feature = "live"))]
pub(super) struct Server;

#[cfg(feature = "live")]
pub(super) fn start(
    l: &super::LiveArgs,
    sc: &hitch_scenario::Scenario,
    interrupt: &std::sync::Arc<std::sync::atomic::AtomicBool>,
) -> Result<Server, String> {
    use hitch_live::{LiveOptions, LiveServer, Speed};
    let addr = l.addr.parse().map_err(|_| {
        format!(
            "--live {:?}: an address and port such as 127.0.0.1:8765 (0.0.0.0:8765 to serve other machines)",
            l.addr
        )
    })?;
    let opts = LiveOptions {
        addr,
        speed: Speed::parse(&l.speed)?,
        wait_for_viewer: l.wait,
        name: sc.file.name.clone(),
        duration: sc.config.duration,
        interrupt: Some(interrupt.clone()),
    };
    let server = LiveServer::start(&opts).map_err(|e| e.to_string())?;
    eprintln!(
        "live: ws://{} (Foxglove or Lichtblick: open a connection, Foxglove WebSocket){}",
        server.addr(),
        if l.wait { "; waiting for a viewer" } else { "" }
    );
    Ok(server)
}

#[cfg(not(feature = "live"))]
pub(super) fn start(
    l: &super::LiveArgs,
    _: &hitch_scenario::Scenario,
    _: &std::sync::Arc<std::sync::atomic::AtomicBool>,
) -> Result<Server, String> {
    let _ = (&l.speed, l.wait);
    Err(format!(
        "--live {}: this hitch was built without its `live` feature (cargo install hitch-cli --features live)",
        l.addr
    ))
}

#[cfg(feature = "live")]
pub(super) fn sink(s: &Server) -> Box<dyn hitch_sim::log::live::LiveSink> {
    s.sink()
}

#[cfg(not(feature = "live"))]
pub(super) fn sink(_: &Server) -> Box<dyn hitch_sim::log::live::LiveSink> {
    unreachable!("no server is started without the `live` feature")
}

#[cfg(feature = "live")]
pub(super) fn operator(s: &Server) -> Box<dyn hitch_sim::operator::OperatorSource> {
    s.operator()
}

#[cfg(not(feature = "live"))]
pub(super) fn operator(_: &Server) -> Box<dyn hitch_sim::operator::OperatorSource> {
    unreachable!("no server is started without the `live` feature")
}

#[cfg(feature = "live")]
pub(super) fn parameters(s: &Server) -> Box<dyn hitch_sim::operator::ParameterLink> {
    s.parameters()
}

#[cfg(not(feature = "live"))]
pub(super) fn parameters(_: &Server) -> Box<dyn hitch_sim::operator::ParameterLink> {
    unreachable!("no server is started without the `live` feature")
}
