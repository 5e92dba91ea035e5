//! The local web server of the equivalence test (tiny_http, bound to 127.0.0.1 only): the
//! page, the plan, its sprite sheets, each viewer's trial order, and `POST /api/match`, which
//! appends the match to the results file before answering.
//!
//! Hostile pages and clients: every request must name this server in `Host` (127.0.0.1 or
//! localhost on its own port: no DNS rebinding), a request with an `Origin` must come from
//! this server's page, and a match must carry the session's token (made at start, embedded in
//! the served page, sent as `X-Mouthpiece-Token`), so no other page can post one. Each
//! request is answered on its own thread (at most [`MAX_IN_FLIGHT`] at once), so a client that
//! stalls mid-body holds up only itself. [`RequestHandler`] is the server without its socket,
//! for tests and fuzzing.

use super::plan::{read_plan, Plan};
use super::results::{append_result, recover_results, valid_name, ResultRow};
use crate::eval::EvalError;
use serde::Deserialize;
use std::collections::HashSet;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, SystemTime, UNIX_EPOCH};
use tiny_http::{Header, Request, Response, Server};

/// The page: HTML, CSS and script in one file, embedded in the binary (the session token
/// replaces [`TOKEN_PLACEHOLDER`] when it is served).
pub(crate) const PAGE_HTML: &str = include_str!("page.html");

/// The text of the page the session token replaces.
const TOKEN_PLACEHOLDER: &str = "__MOUTHPIECE_SESSION_TOKEN__";

/// The request header a match carries the session token in.
pub const TOKEN_HEADER: &str = "X-Mouthpiece-Token";

/// Largest request body accepted (a match is a few hundred bytes).
const MAX_BODY_BYTES: u64 = 16 * 1024;

/// Most requests answered at once; more wait for a free slot are refused with 503.
pub const MAX_IN_FLIGHT: usize = 64;

/// A bound, not yet running, equivalence-test server.
pub struct PerceptualServer {
    server: Arc<Server>,
    handler: Arc<RequestHandler>,
}

/// The server's answers without its socket: the plan, the results file, what is done, the
/// session token. [`RequestHandler::handle`] answers one [`ApiRequest`].
pub struct RequestHandler {
    plan: Plan,
    plan_json: Vec<u8>,
    page: String,
    dir: PathBuf,
    results: PathBuf,
    port: u16,
    token: String,
    done: Mutex<HashSet<(String, usize)>>,
    warnings: Vec<String>,
}

/// One request as the handler reads it.
#[derive(Clone, Copy, Debug)]
pub struct ApiRequest<'a> {
    /// `GET`, `POST`, …
    pub method: &'a str,
    /// The path and query (`/api/trials?viewer=ann`).
    pub url: &'a str,
    /// The `Host` header.
    pub host: Option<&'a str>,
    /// The `Origin` header.
    pub origin: Option<&'a str>,
    /// The [`TOKEN_HEADER`] header.
    pub token: Option<&'a str>,
    /// The body (at most 16 KiB is read).
    pub body: &'a [u8],
}

/// The handler's answer.
#[derive(Clone, Debug, PartialEq)]
pub struct ApiReply {
    /// The HTTP status.
    pub status: u16,
    /// The `Content-Type`.
    pub content_type: &'static str,
    /// The body.
    pub body: Vec<u8>,
}

#[derive(Deserialize)]
struct MatchBody {
    viewer: String,
    trial: usize,
    model: String,
    level: f64,
    response_s: f64,
}

/// 128 random bits as hex, from the OS-seeded keys of std's hash maps.
fn session_token() -> String {
    use std::hash::{BuildHasher, Hasher};
    let part = |salt: u64| {
        let mut h = std::collections::hash_map::RandomState::new().build_hasher();
        h.write_u64(salt);
        h.write_u128(
            SystemTime::now()
                .duration_since(UNIX_EPOCH)
                .map_or(0, |d| d.as_nanos()),
        );
        h.write_u32(std::process::id());
        h.finish()
    };
    format!("{:016x}{:016x}", part(1), part(2))
}

/// Equal without an early exit (the time taken says nothing of where they differ).
fn same_secret(a: &str, b: &str) -> bool {
    a.len() == b.len()
        && a.bytes()
            .zip(b.bytes())
            .fold(0u8, |acc, (x, y)| acc | (x ^ y))
            == 0
}

fn header(name: &str, value: &str) -> Header {
    Header::from_bytes(name.as_bytes(), value.as_bytes()).expect("ASCII header")
}

fn percent_decode(s: &str) -> String {
    let hex = |c: u8| (c as char).to_digit(16).map(|d| d as u8);
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'+' => out.push(b' '),
            b'%' if i + 2 < b.len() => match (hex(b[i + 1]), hex(b[i + 2])) {
                (Some(h), Some(l)) => {
                    out.push(h * 16 + l);
                    i += 2;
                }
                _ => out.push(b'%'),
            },
            c => out.push(c),
        }
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

fn query_param(query: &str, key: &str) -> Option<String> {
    query.split('&').find_map(|kv| {
        let (k, v) = kv.split_once('=')?;
        (k == key).then(|| percent_decode(v))
    })
}

impl RequestHandler {
    /// Reads the plan for a server on 127.0.0.1:`port`. Matches already in `results` count as
    /// done, so a restarted viewer resumes; a torn last line there is dropped (see
    /// [`Self::warnings`]).
    pub fn new(plan_path: &Path, port: u16, results: &Path) -> Result<RequestHandler, EvalError> {
        let plan = read_plan(plan_path)?;
        let plan_json = serde_json::to_vec(&plan).expect("plan serialises");
        let (done, warnings) = if results.exists() {
            let (rows, warning) = recover_results(results)?;
            (
                rows.into_iter().map(|r| (r.viewer, r.trial)).collect(),
                warning.into_iter().collect(),
            )
        } else {
            (HashSet::new(), Vec::new())
        };
        let token = session_token();
        Ok(RequestHandler {
            page: PAGE_HTML.replace(TOKEN_PLACEHOLDER, &token),
            plan,
            plan_json,
            dir: plan_path.parent().unwrap_or(Path::new(".")).to_path_buf(),
            results: results.to_path_buf(),
            port,
            token,
            done: Mutex::new(done),
            warnings,
        })
    }

    /// The session token a match must carry (it is in the served page).
    pub fn token(&self) -> &str {
        &self.token
    }

    /// What starting noticed and recovered from (a torn last line of the results file).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Whether `host` names this server: 127.0.0.1 or localhost on its port.
    fn host_allowed(&self, host: &str) -> bool {
        let host = host.trim().to_ascii_lowercase();
        let port = self.port.to_string();
        ["127.0.0.1", "localhost"].iter().any(|name| {
            host.strip_prefix(name).is_some_and(|rest| {
                rest.strip_prefix(':') == Some(port.as_str())
                    || (rest.is_empty() && self.port == 80)
            })
        })
    }

    /// Answers one request.
    pub fn handle(&self, req: &ApiRequest) -> ApiReply {
        if !req.host.is_some_and(|h| self.host_allowed(h)) {
            return error(
                403,
                "the Host header does not name this server (127.0.0.1 or localhost on its port)",
            );
        }
        if let Some(origin) = req.origin {
            let allowed = origin
                .strip_prefix("http://")
                .is_some_and(|h| self.host_allowed(h));
            if !allowed {
                return error(403, "requests from other pages are refused");
            }
        }
        let (path, query) = req.url.split_once('?').unwrap_or((req.url, ""));
        match (req.method, path) {
            ("GET", "/") | ("GET", "/index.html") => {
                ok(self.page.as_bytes().to_vec(), "text/html; charset=utf-8")
            }
            ("GET", "/plan.json") => ok(self.plan_json.clone(), "application/json"),
            ("GET", "/api/trials") => self.trials(query),
            ("POST", "/api/match") => {
                if !req
                    .token
                    .is_some_and(|t| same_secret(t.trim(), &self.token))
                {
                    return error(
                        403,
                        "missing or wrong session token (reload the page the server gave)",
                    );
                }
                match std::str::from_utf8(req.body) {
                    Ok(body) => self.record(body),
                    Err(_) => error(400, "the body is not UTF-8"),
                }
            }
            ("GET", p) if p.starts_with("/sheets/") => self.sheet(&p["/sheets/".len()..]),
            _ => error(404, "no such page"),
        }
    }

    fn trials(&self, query: &str) -> ApiReply {
        let Some(viewer) = query_param(query, "viewer").filter(|v| valid_name(v)) else {
            return error(
                400,
                "expected ?viewer=ID (no commas, quotes or control characters)",
            );
        };
        let trials = self.plan.trials_for(&viewer);
        let done_set = self.done.lock().unwrap_or_else(|e| e.into_inner());
        let done: Vec<usize> = trials
            .iter()
            .filter(|t| done_set.contains(&(viewer.clone(), t.trial)))
            .map(|t| t.trial)
            .collect();
        drop(done_set);
        let body = serde_json::json!({ "viewer": viewer, "trials": trials, "done": done });
        ok(body.to_string().into_bytes(), "application/json")
    }

    fn record(&self, body: &str) -> ApiReply {
        let m: MatchBody = match serde_json::from_str(body) {
            Ok(m) => m,
            Err(e) => return error(400, &format!("expected a match object: {e}")),
        };
        if !valid_name(&m.viewer) {
            return error(400, "bad viewer id");
        }
        let trials = self.plan.trials_for(&m.viewer);
        match trials.get(m.trial) {
            Some(t) if t.model == m.model => {}
            _ => return error(400, "trial and model do not match this viewer's plan"),
        }
        if !self.plan.levels.iter().any(|l| l.level == m.level) {
            return error(400, "level is not one of the plan's levels");
        }
        // Checked and appended under one lock: two posts of a trial never both land.
        let mut done = self.done.lock().unwrap_or_else(|e| e.into_inner());
        if done.contains(&(m.viewer.clone(), m.trial)) {
            return error(409, "this trial is already matched");
        }
        let row = ResultRow {
            viewer: m.viewer.clone(),
            trial: m.trial,
            model: m.model,
            level: m.level,
            unix_time_s: SystemTime::now()
                .duration_since(UNIX_EPOCH)
                .map_or(0.0, |d| d.as_secs_f64()),
            response_s: if m.response_s.is_finite() {
                m.response_s.max(0.0)
            } else {
                0.0
            },
        };
        match append_result(&self.results, &row) {
            Ok(()) => {
                done.insert((m.viewer, m.trial));
                ok(b"{\"ok\":true}".to_vec(), "application/json")
            }
            Err(e) => error(500, &e.to_string()),
        }
    }

    fn sheet(&self, name: &str) -> ApiReply {
        let listed = self
            .plan
            .levels
            .iter()
            .map(|l| &l.sheet.file)
            .chain(self.plan.tests.iter().map(|t| &t.sheet.file))
            .any(|f| f == name);
        if !listed {
            return error(404, "not a sheet of this plan");
        }
        match std::fs::read(self.dir.join(name)) {
            Ok(bytes) => ok(bytes, "image/png"),
            Err(e) => error(500, &format!("{name}: {}", e.kind())),
        }
    }
}

impl PerceptualServer {
    /// Reads the plan and binds `127.0.0.1:port` (0 picks a free port; see [`Self::port`]).
    /// Matches already in `results` count as done, so a restarted viewer resumes.
    pub fn bind(
        plan_path: &Path,
        port: u16,
        results: &Path,
    ) -> Result<PerceptualServer, EvalError> {
        // The plan and results are checked before the port is taken.
        read_plan(plan_path)?;
        let server = Server::http(("127.0.0.1", port))
            .map_err(|e| EvalError::Server(format!("cannot listen on 127.0.0.1:{port}: {e}")))?;
        let bound = server
            .server_addr()
            .to_ip()
            .map(|a| a.port())
            .unwrap_or(port);
        let handler = RequestHandler::new(plan_path, bound, results)?;
        Ok(PerceptualServer {
            server: Arc::new(server),
            handler: Arc::new(handler),
        })
    }

    /// The port actually bound.
    pub fn port(&self) -> u16 {
        self.handler.port
    }

    /// The session token a match must carry (it is in the served page).
    pub fn token(&self) -> &str {
        self.handler.token()
    }

    /// What starting noticed and recovered from (a torn last line of the results file).
    pub fn warnings(&self) -> &[String] {
        self.handler.warnings()
    }

    /// Serves requests until `stop` becomes true (or forever without one), each on its own
    /// thread.
    pub fn run(self, stop: Option<Arc<AtomicBool>>) -> Result<(), EvalError> {
        let in_flight = Arc::new(AtomicUsize::new(0));
        loop {
            if stop.as_ref().is_some_and(|s| s.load(Ordering::SeqCst)) {
                return Ok(());
            }
            let req = self
                .server
                .recv_timeout(Duration::from_millis(100))
                .map_err(|e| EvalError::Server(e.to_string()))?;
            let Some(req) = req else { continue };
            if in_flight.fetch_add(1, Ordering::SeqCst) >= MAX_IN_FLIGHT {
                in_flight.fetch_sub(1, Ordering::SeqCst);
                let _ = req.respond(to_response(error(
                    503,
                    "too many requests at once; try again",
                )));
                continue;
            }
            let handler = self.handler.clone();
            let count = in_flight.clone();
            let spawned = std::thread::Builder::new()
                .name("equivalence-request".into())
                .spawn(move || {
                    answer(&handler, req);
                    count.fetch_sub(1, Ordering::SeqCst);
                });
            if spawned.is_err() {
                in_flight.fetch_sub(1, Ordering::SeqCst);
            }
        }
    }
}

/// Reads one request (its body bounded) and answers it.
fn answer(handler: &RequestHandler, mut req: Request) {
    let find = |name: &str| {
        req.headers()
            .iter()
            .find(|h| h.field.as_str().as_str().eq_ignore_ascii_case(name))
            .map(|h| h.value.as_str().to_string())
    };
    let (host, origin, token) = (find("Host"), find("Origin"), find(TOKEN_HEADER));
    let method = req.method().as_str().to_string();
    let url = req.url().to_string();
    let mut body = Vec::new();
    if method == "POST" {
        if let Err(e) = req.as_reader().take(MAX_BODY_BYTES).read_to_end(&mut body) {
            let _ = req.respond(to_response(error(
                400,
                &format!("unreadable body: {}", e.kind()),
            )));
            return;
        }
    }
    let reply = handler.handle(&ApiRequest {
        method: &method,
        url: &url,
        host: host.as_deref(),
        origin: origin.as_deref(),
        token: token.as_deref(),
        body: &body,
    });
    // A viewer closing the page mid-answer is not an error of the test.
    let _ = req.respond(to_response(reply));
}

fn to_response(r: ApiReply) -> Response<std::io::Cursor<Vec<u8>>> {
    let mut resp = Response::from_data(r.body)
        .with_status_code(r.status)
        .with_header(header("Content-Type", r.content_type))
        .with_header(header("Connection", "close"));
    if r.status == 200 {
        resp = resp.with_header(header("Cache-Control", "no-store"));
    }
    resp
}

fn ok(body: Vec<u8>, content_type: &'static str) -> ApiReply {
    ApiReply {
        status: 200,
        content_type,
        body,
    }
}

fn error(code: u16, message: &str) -> ApiReply {
    let body = serde_json::json!({ "ok": false, "error": message }).to_string();
    ApiReply {
        status: code,
        content_type: "application/json",
        body: body.into_bytes(),
    }
}

/// Serves the equivalence test of `plan_path` on 127.0.0.1:`port`, appending matches to
/// `results`, until `stop` becomes true (forever without one).
pub fn serve(
    plan_path: &Path,
    port: u16,
    results: &Path,
    stop: Option<Arc<AtomicBool>>,
) -> Result<(), EvalError> {
    PerceptualServer::bind(plan_path, port, results)?.run(stop)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn query_values_are_percent_decoded() {
        assert_eq!(
            query_param("a=1&viewer=ann%20b", "viewer").as_deref(),
            Some("ann b")
        );
        assert_eq!(query_param("viewer=x%2", "viewer").as_deref(), Some("x%2"));
        assert_eq!(query_param("a=1", "viewer"), None);
    }
}
