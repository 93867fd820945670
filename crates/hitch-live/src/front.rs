//! The listening socket a viewer connects to, in front of the SDK's server: it names the
//! subprotocol each side expects.
//!
//! The Foxglove SDK's server (0.30) accepts only `foxglove.sdk.v1` (and `.v1.1`); Lichtblick 1.28
//! (the project's viewer) and other clients of Foxglove's older `ws-protocol` library offer only
//! `foxglove.websocket.v1`. The two are the same protocol under two names (Foxglove's stated
//! position; Lichtblick added the new name beside the old in its PR #819). So each connection's
//! HTTP upgrade request is read here, an offer of only the old name gets the new one, the
//! server's answer gets the old name back, and from then on the bytes pass through untouched.

use std::io::{self, Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread;

const OLD: &str = "foxglove.websocket.v1";
const NEW: &str = "foxglove.sdk.v1";
/// The longest upgrade request read (bytes): a browser's is well under 4 KiB.
const MAX_HEADER: usize = 16 * 1024;

/// The front: a listener and its accept thread.
#[derive(Debug)]
pub(crate) struct Front {
    addr: SocketAddr,
    stop: Arc<AtomicBool>,
}

impl Front {
    /// Listen on `listener`, passing every connection on to `backend`.
    pub(crate) fn start(listener: TcpListener, backend: SocketAddr) -> io::Result<Self> {
        let addr = listener.local_addr()?;
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        thread::Builder::new().name("hitch-live-front".into()).spawn(move || {
            for conn in listener.incoming() {
                if flag.load(Ordering::Relaxed) {
                    break;
                }
                let Ok(client) = conn else { continue };
                let _ = thread::Builder::new().name("hitch-live-conn".into()).spawn(move || {
                    let _ = relay(client, backend);
                });
            }
        })?;
        Ok(Self { addr, stop })
    }

    /// Where viewers connect.
    pub(crate) fn addr(&self) -> SocketAddr {
        self.addr
    }
}

impl Drop for Front {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        // Wake the accept loop so it sees the flag.
        let _ = TcpStream::connect(self.addr);
    }
}

/// Read an HTTP header block (through the blank line); what came after it, too.
fn read_head(s: &mut TcpStream) -> io::Result<(String, Vec<u8>)> {
    let mut buf = Vec::with_capacity(1024);
    let mut chunk = [0u8; 1024];
    loop {
        if let Some(end) = buf.windows(4).position(|w| w == b"\r\n\r\n") {
            let rest = buf.split_off(end + 4);
            let head = String::from_utf8(buf).map_err(|_| io::Error::other("header not UTF-8"))?;
            return Ok((head, rest));
        }
        if buf.len() > MAX_HEADER {
            return Err(io::Error::other("header too long"));
        }
        let n = s.read(&mut chunk)?;
        if n == 0 {
            return Err(io::ErrorKind::UnexpectedEof.into());
        }
        buf.extend_from_slice(&chunk[..n]);
    }
}

/// The header block with the `Sec-WebSocket-Protocol` line's `from` named `to` (when that line
/// names `from` and not `to` already); whether it changed.
fn rename(head: &str, from: &str, to: &str) -> (String, bool) {
    let mut changed = false;
    let lines: Vec<String> = head
        .split("\r\n")
        .map(|line| {
            let is_proto = line.to_ascii_lowercase().starts_with("sec-websocket-protocol:");
            if is_proto && !changed && line.contains(from) && !line.contains(to) {
                changed = true;
                line.replace(from, to)
            } else {
                line.to_string()
            }
        })
        .collect();
    (lines.join("\r\n"), changed)
}

/// One connection: the renamed handshake, then both directions copied until either side closes.
fn relay(mut client: TcpStream, backend: SocketAddr) -> io::Result<()> {
    let (head, rest) = read_head(&mut client)?;
    let (head, renamed) = rename(&head, OLD, NEW);
    let mut server = TcpStream::connect(backend)?;
    server.write_all(head.as_bytes())?;
    server.write_all(&rest)?;
    let (answer, rest) = read_head(&mut server)?;
    let answer = if renamed { rename(&answer, NEW, OLD).0 } else { answer };
    client.write_all(answer.as_bytes())?;
    client.write_all(&rest)?;
    let (mut c2, mut s2) = (client.try_clone()?, server.try_clone()?);
    let up = thread::Builder::new().name("hitch-live-up".into()).spawn(move || {
        let _ = io::copy(&mut c2, &mut s2);
        let _ = s2.shutdown(Shutdown::Both);
    })?;
    let _ = io::copy(&mut server, &mut client);
    let _ = client.shutdown(Shutdown::Both);
    let _ = up.join();
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::rename;

    #[test]
    fn only_the_protocol_line_is_renamed_and_only_when_the_new_name_is_missing() {
        let req = "GET / HTTP/1.1\r\nHost: x\r\nSec-WebSocket-Protocol: foxglove.websocket.v1\r\nX: foxglove.websocket.v1\r\n\r\n";
        let (out, changed) = rename(req, super::OLD, super::NEW);
        assert!(changed);
        assert!(out.contains("Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n"));
        assert!(out.contains("X: foxglove.websocket.v1\r\n"));
        let both = "GET / HTTP/1.1\r\nsec-websocket-protocol: foxglove.websocket.v1, foxglove.sdk.v1\r\n\r\n";
        assert_eq!(rename(both, super::OLD, super::NEW), (both.to_string(), false));
    }
}
