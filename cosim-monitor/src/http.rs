//! The page's server: std's TCP listener, each request's head parsed by httparse (the
//! parser hyper uses: no allocation, bounded header count), one request a connection.
//!
//! Why not a server crate: the page needs five GET routes, one POST and one stream of
//! Server-Sent Events, beside a real-time loop that must not share a runtime with it.
//! axum and hyper bring tokio and its worker threads into the real-time process;
//! tiny_http 0.12 reads a header line without a length limit and gives every connection
//! a thread of an unbounded pool, which a half-open connection holds. Here every bound
//! is ours: a request's head at most [`MAX_REQUEST_BYTES`] and [`MAX_HEADERS`] headers,
//! no body, [`READ_TIMEOUT`] to send it, at most [`MAX_CONNECTIONS`] connections and
//! [`MAX_STREAMS`] streams at once.
//!
//! Every request needs the run's token (`?token=` or the `X-Monitor-Token` header),
//! compared in constant time; without it, 403. A stop (`POST /stop`) is honoured from
//! any origin (stopping is always safe); every other request from another origin (its
//! `Origin` header, or `Sec-Fetch-Site: cross-site`) is refused, and no response
//! carries a CORS header, so nothing else crosses origins.

use crate::assets;
use crate::hub::Clients;
use cosim::Error;
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::RecvTimeoutError;
use std::time::Duration;
use subtle::ConstantTimeEq;

pub const MAX_REQUEST_BYTES: usize = 8192;
pub const MAX_HEADERS: usize = 32;
pub const MAX_CONNECTIONS: usize = 32;
pub const MAX_STREAMS: usize = 8;
/// A request's whole head must arrive within this long (a browser's takes microseconds).
pub const READ_TIMEOUT: Duration = Duration::from_secs(2);
/// A stream whose page has not read for this long is closed (it lost its messages
/// meanwhile; the page's EventSource comes back with a fresh snapshot).
pub const WRITE_TIMEOUT: Duration = Duration::from_secs(10);
/// A stream says it is alive this often when there is nothing to send.
const KEEP_ALIVE: Duration = Duration::from_secs(1);
/// At capacity a new connection's head must be there within this long to be served as
/// a stop (a browser sends its head with the connection); anything else gets its 503.
const AT_CAPACITY_READ: Duration = Duration::from_millis(5);

pub struct Server {
    address: SocketAddr,
    closing: Arc<AtomicBool>,
    acceptor: Option<std::thread::JoinHandle<()>>,
}

struct Context {
    token: Arc<str>,
    clients: Arc<Clients>,
    on_stop: Arc<dyn Fn() + Send + Sync>,
    closing: Arc<AtomicBool>,
    connections: AtomicUsize,
}

/// Holds one of [`MAX_CONNECTIONS`] until dropped.
struct Slot(Arc<Context>);

impl Drop for Slot {
    fn drop(&mut self) {
        self.0.connections.fetch_sub(1, Ordering::AcqRel);
    }
}

impl Server {
    pub fn start(
        address: SocketAddr,
        token: Arc<str>,
        clients: Arc<Clients>,
        on_stop: Arc<dyn Fn() + Send + Sync>,
    ) -> Result<Server, Error> {
        let listener = TcpListener::bind(address)
            .map_err(|e| Error::Input(format!("--monitor {address}: cannot listen there: {e}")))?;
        let address = listener
            .local_addr()
            .map_err(|e| Error::Input(format!("--monitor {address}: {e}")))?;
        let closing = Arc::new(AtomicBool::new(false));
        let context = Arc::new(Context {
            token,
            clients,
            on_stop,
            closing: closing.clone(),
            connections: AtomicUsize::new(0),
        });
        let acceptor = std::thread::Builder::new()
            .name("monitor server".into())
            .spawn(move || accept(listener, context))
            .map_err(|e| Error::Simulation(format!("--monitor: no thread for the server: {e}")))?;
        Ok(Server {
            address,
            closing,
            acceptor: Some(acceptor),
        })
    }

    pub fn address(&self) -> SocketAddr {
        self.address
    }

    /// Stop accepting, end every stream (each sees the flag within [`KEEP_ALIVE`]).
    pub fn close(&mut self) {
        self.closing.store(true, Ordering::Release);
        // wake the blocking accept
        let mut wake = self.address;
        if wake.ip().is_unspecified() {
            wake.set_ip(std::net::Ipv4Addr::LOCALHOST.into());
        }
        let _ = TcpStream::connect_timeout(&wake, Duration::from_millis(200));
        if let Some(a) = self.acceptor.take() {
            let _ = a.join();
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        if self.acceptor.is_some() {
            self.close();
        }
    }
}

fn accept(listener: TcpListener, context: Arc<Context>) {
    for stream in listener.incoming() {
        if context.closing.load(Ordering::Acquire) {
            break;
        }
        let Ok(stream) = stream else { continue };
        let _ = stream.set_nodelay(true);
        let taken = context.connections.fetch_add(1, Ordering::AcqRel);
        let slot = Slot(context.clone());
        if taken >= MAX_CONNECTIONS {
            // only a stop is served, here and at once
            let _ = stream.set_write_timeout(Some(Duration::from_millis(50)));
            serve(stream, &context, true);
            drop(slot);
            continue;
        }
        let worker = context.clone();
        let spawned = std::thread::Builder::new()
            .name("monitor connection".into())
            .spawn(move || {
                let _slot = slot;
                let _ = stream.set_write_timeout(Some(WRITE_TIMEOUT));
                // a panic ends this connection's thread, never the run
                let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    serve(stream, &worker, false)
                }));
            });
        if spawned.is_err() {
            log::warn!("--monitor: no thread for a connection; it was closed");
        }
    }
}

/// A request's head, as far as the routes need it.
#[derive(Debug, Default, PartialEq)]
pub struct Head {
    pub method: String,
    pub path: String,
    pub query: String,
    pub host: Option<String>,
    pub origin: Option<String>,
    pub fetch_site: Option<String>,
    pub token: Option<String>,
    pub body: bool,
}

/// What a request's bytes are.
#[derive(Debug, PartialEq)]
pub enum Parsed {
    Complete(Head),
    Partial,
    Bad(&'static str),
}

/// Parse a request's head from its first bytes.
pub fn parse(bytes: &[u8]) -> Parsed {
    let mut headers = [httparse::EMPTY_HEADER; MAX_HEADERS];
    let mut request = httparse::Request::new(&mut headers);
    match request.parse(bytes) {
        Ok(httparse::Status::Partial) => Parsed::Partial,
        Err(httparse::Error::TooManyHeaders) => Parsed::Bad("too many headers"),
        Err(_) => Parsed::Bad("not an HTTP request"),
        Ok(httparse::Status::Complete(_)) => {
            let target = request.path.unwrap_or("/");
            let (path, query) = target.split_once('?').unwrap_or((target, ""));
            let mut head = Head {
                method: request.method.unwrap_or("").to_string(),
                path: path.to_string(),
                query: query.to_string(),
                ..Head::default()
            };
            for h in request.headers.iter() {
                let value = || String::from_utf8_lossy(h.value).trim().to_string();
                match h.name.to_ascii_lowercase().as_str() {
                    "host" => head.host = Some(value()),
                    "origin" => head.origin = Some(value()),
                    "sec-fetch-site" => head.fetch_site = Some(value()),
                    "x-monitor-token" => head.token = Some(value()),
                    "content-length" => head.body |= value() != "0",
                    "transfer-encoding" => head.body = true,
                    _ => {}
                }
            }
            if head.token.is_none() {
                head.token = query
                    .split('&')
                    .find_map(|pair| pair.strip_prefix("token="))
                    .map(str::to_string);
            }
            Parsed::Complete(head)
        }
    }
}

/// The token compared in constant time (its length is no secret: always 32 digits).
pub fn token_matches(given: Option<&str>, token: &str) -> bool {
    given
        .is_some_and(|g| g.len() == token.len() && bool::from(g.as_bytes().ct_eq(token.as_bytes())))
}

/// Whether a request comes from another origin than the page's.
pub fn cross_origin(head: &Head) -> bool {
    if head.fetch_site.as_deref() == Some("cross-site") {
        return true;
    }
    match (&head.origin, &head.host) {
        (Some(origin), Some(host)) => origin != &format!("http://{host}"),
        (Some(_), None) => true,
        (None, _) => false,
    }
}

fn read_head(stream: &mut TcpStream, within: Duration) -> Result<Head, (u16, &'static str)> {
    let mut buffer = [0u8; MAX_REQUEST_BYTES];
    let mut filled = 0;
    // the whole head within `within`, however slowly its bytes come
    let deadline = std::time::Instant::now() + within;
    loop {
        if filled == buffer.len() {
            return Err((431, "request head too large"));
        }
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        if left.is_zero() || stream.set_read_timeout(Some(left)).is_err() {
            return Err((408, "request not sent in time"));
        }
        match stream.read(&mut buffer[filled..]) {
            Ok(0) => return Err((0, "closed")),
            Ok(n) => filled += n,
            Err(_) => return Err((408, "request not sent in time")),
        }
        match parse(&buffer[..filled]) {
            Parsed::Complete(head) => return Ok(head),
            Parsed::Partial => continue,
            Parsed::Bad(why) => return Err((400, why)),
        }
    }
}

const SECURITY_HEADERS: &str = "Cache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\nReferrer-Policy: no-referrer\r\nX-Frame-Options: DENY\r\nContent-Security-Policy: default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; img-src 'self' data:; connect-src 'self'; frame-ancestors 'none'\r\n";

fn reason(status: u16) -> &'static str {
    match status {
        200 => "OK",
        400 => "Bad Request",
        403 => "Forbidden",
        404 => "Not Found",
        405 => "Method Not Allowed",
        408 => "Request Timeout",
        413 => "Payload Too Large",
        431 => "Request Header Fields Too Large",
        503 => "Service Unavailable",
        _ => "Error",
    }
}

fn respond(stream: &mut TcpStream, status: u16, content_type: &str, body: &[u8]) {
    let head = format!(
        "HTTP/1.1 {status} {}\r\nContent-Type: {content_type}\r\nContent-Length: {}\r\n{SECURITY_HEADERS}Connection: close\r\n\r\n",
        reason(status),
        body.len()
    );
    let _ = stream.write_all(head.as_bytes());
    let _ = stream.write_all(body);
    let _ = stream.flush();
}

fn serve(mut stream: TcpStream, context: &Context, only_stop: bool) {
    let within = if only_stop {
        AT_CAPACITY_READ
    } else {
        READ_TIMEOUT
    };
    let head = match read_head(&mut stream, within) {
        Ok(head) => head,
        Err((0, _)) => return,
        Err((status, why)) => {
            respond(
                &mut stream,
                status,
                "text/plain; charset=utf-8",
                why.as_bytes(),
            );
            return;
        }
    };
    if !token_matches(head.token.as_deref(), &context.token) {
        respond(
            &mut stream,
            403,
            "text/plain; charset=utf-8",
            b"forbidden: this run's token is missing or wrong (open the address fes-ilc printed)",
        );
        return;
    }
    if head.body {
        respond(
            &mut stream,
            413,
            "text/plain; charset=utf-8",
            b"no request here takes a body",
        );
        return;
    }
    if head.path == "/stop" {
        if head.method != "POST" {
            respond(
                &mut stream,
                405,
                "text/plain; charset=utf-8",
                b"stop is a POST",
            );
            return;
        }
        (context.on_stop)();
        respond(&mut stream, 200, "application/json", b"{\"stopping\":true}");
        return;
    }
    if only_stop {
        respond(
            &mut stream,
            503,
            "text/plain; charset=utf-8",
            b"too many connections",
        );
        return;
    }
    if cross_origin(&head) {
        respond(
            &mut stream,
            403,
            "text/plain; charset=utf-8",
            b"forbidden: another origin",
        );
        return;
    }
    if head.method != "GET" {
        respond(
            &mut stream,
            405,
            "text/plain; charset=utf-8",
            b"only GET here",
        );
        return;
    }
    let token = &context.token;
    match head.path.as_str() {
        "/" | "/index.html" => {
            let page = assets::INDEX_HTML.replace("{{TOKEN}}", token);
            respond(
                &mut stream,
                200,
                "text/html; charset=utf-8",
                page.as_bytes(),
            )
        }
        "/monitor.js" => respond(
            &mut stream,
            200,
            "text/javascript; charset=utf-8",
            assets::MONITOR_JS.as_bytes(),
        ),
        "/monitor.css" => respond(
            &mut stream,
            200,
            "text/css; charset=utf-8",
            assets::MONITOR_CSS.as_bytes(),
        ),
        "/uPlot.iife.min.js" => respond(
            &mut stream,
            200,
            "text/javascript; charset=utf-8",
            assets::UPLOT_JS.as_bytes(),
        ),
        "/uPlot.min.css" => respond(
            &mut stream,
            200,
            "text/css; charset=utf-8",
            assets::UPLOT_CSS.as_bytes(),
        ),
        "/licenses" => {
            let text = format!(
                "uPlot 1.6.32 (https://github.com/leeoniya/uPlot), from the npm registry:\n\n{}",
                assets::UPLOT_LICENSE
            );
            respond(
                &mut stream,
                200,
                "text/plain; charset=utf-8",
                text.as_bytes(),
            )
        }
        "/events" => events(stream, context),
        _ => respond(&mut stream, 404, "text/plain; charset=utf-8", b"not found"),
    }
}

/// A page's stream of Server-Sent Events: the snapshot, then every message of the hub.
fn events(mut stream: TcpStream, context: &Context) {
    if context.clients.count() >= MAX_STREAMS {
        respond(
            &mut stream,
            503,
            "text/plain; charset=utf-8",
            b"too many pages open on this run",
        );
        return;
    }
    let head = format!(
        "HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\n{SECURITY_HEADERS}Connection: close\r\n\r\nretry: 1000\n\n"
    );
    if stream.write_all(head.as_bytes()).is_err() {
        return;
    }
    let queue = context.clients.add();
    let mut out = Vec::with_capacity(4096);
    while !context.closing.load(Ordering::Acquire) {
        out.clear();
        match queue.recv_timeout(KEEP_ALIVE) {
            Ok(message) => {
                out.extend_from_slice(b"data: ");
                out.extend_from_slice(message.as_bytes());
                out.extend_from_slice(b"\n\n");
                // what else is waiting goes in the same write
                while let Ok(more) = queue.try_recv() {
                    out.extend_from_slice(b"data: ");
                    out.extend_from_slice(more.as_bytes());
                    out.extend_from_slice(b"\n\n");
                }
            }
            Err(RecvTimeoutError::Timeout) => out.extend_from_slice(b": alive\n\n"),
            Err(RecvTimeoutError::Disconnected) => break,
        }
        if stream.write_all(&out).is_err() {
            break;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_head_is_parsed_with_its_token_origin_and_body() {
        let Parsed::Complete(h) = parse(
            b"GET /events?x=1&token=abc HTTP/1.1\r\nHost: 127.0.0.1:9\r\nOrigin: http://127.0.0.1:9\r\n\r\n",
        ) else {
            panic!()
        };
        assert_eq!((h.method.as_str(), h.path.as_str()), ("GET", "/events"));
        assert_eq!(h.token.as_deref(), Some("abc"));
        assert!(!cross_origin(&h));
        assert!(!h.body);
        let Parsed::Complete(h) = parse(
            b"POST /stop HTTP/1.1\r\nHost: 127.0.0.1:9\r\nOrigin: http://evil.example\r\nX-Monitor-Token: t\r\nContent-Length: 5\r\n\r\n",
        ) else {
            panic!()
        };
        assert!(cross_origin(&h));
        assert!(h.body);
        assert_eq!(h.token.as_deref(), Some("t"));
        assert_eq!(parse(b"GET / HTTP/1.1\r\nHost: a"), Parsed::Partial);
        assert!(matches!(parse(b"\x00\x01garbage\r\n\r\n"), Parsed::Bad(_)));
        let many: String = (0..40).map(|i| format!("X-{i}: 1\r\n")).collect();
        assert_eq!(
            parse(format!("GET / HTTP/1.1\r\n{many}\r\n").as_bytes()),
            Parsed::Bad("too many headers")
        );
    }

    #[test]
    fn the_token_must_match_whole() {
        let token = "0123456789abcdef0123456789abcdef";
        assert!(token_matches(Some(token), token));
        assert!(!token_matches(None, token));
        assert!(!token_matches(Some(""), token));
        assert!(!token_matches(Some(&token[..31]), token));
        assert!(!token_matches(
            Some("0123456789abcdef0123456789abcdee"),
            token
        ));
    }
}
