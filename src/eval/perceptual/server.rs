//! The local web server of the equivalence test (tiny_http, bound to 127.0.0.1 only): the
//! page, the plan, its sprite sheets, each viewer's trial order, and `POST /api/match`, which
//! appends the match to the results file before answering.

use super::plan::{read_plan, Plan};
use super::results::{append_result, read_results, valid_name, ResultRow};
use crate::eval::EvalError;
use serde::Deserialize;
use std::collections::HashSet;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, SystemTime, UNIX_EPOCH};
use tiny_http::{Header, Method, Request, Response, Server};

/// The page: HTML, CSS and script in one file, embedded in the binary.
pub(crate) const PAGE_HTML: &str = include_str!("page.html");

/// Largest request body accepted (a match is a few hundred bytes).
const MAX_BODY_BYTES: u64 = 16 * 1024;

/// A bound, not yet running, equivalence-test server.
pub struct PerceptualServer {
    server: Server,
    plan: Plan,
    plan_json: Vec<u8>,
    dir: PathBuf,
    results: PathBuf,
    done: HashSet<(String, usize)>,
}

#[derive(Deserialize)]
struct MatchBody {
    viewer: String,
    trial: usize,
    model: String,
    level: f64,
    response_s: f64,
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

impl PerceptualServer {
    /// Reads the plan and binds `127.0.0.1:port` (0 picks a free port; see [`Self::port`]).
    /// Matches already in `results` count as done, so a restarted viewer resumes.
    pub fn bind(
        plan_path: &Path,
        port: u16,
        results: &Path,
    ) -> Result<PerceptualServer, EvalError> {
        let plan = read_plan(plan_path)?;
        let plan_json = serde_json::to_vec(&plan).expect("plan serialises");
        let done = if results.exists() {
            read_results(results)?
                .into_iter()
                .map(|r| (r.viewer, r.trial))
                .collect()
        } else {
            HashSet::new()
        };
        let server = Server::http(("127.0.0.1", port))
            .map_err(|e| EvalError::Server(format!("cannot listen on 127.0.0.1:{port}: {e}")))?;
        Ok(PerceptualServer {
            server,
            plan,
            plan_json,
            dir: plan_path.parent().unwrap_or(Path::new(".")).to_path_buf(),
            results: results.to_path_buf(),
            done,
        })
    }

    /// The port actually bound.
    pub fn port(&self) -> u16 {
        self.server
            .server_addr()
            .to_ip()
            .map(|a| a.port())
            .unwrap_or(0)
    }

    /// Serves requests until `stop` becomes true (or forever without one).
    pub fn run(mut self, stop: Option<Arc<AtomicBool>>) -> Result<(), EvalError> {
        loop {
            if stop.as_ref().is_some_and(|s| s.load(Ordering::SeqCst)) {
                return Ok(());
            }
            let req = self
                .server
                .recv_timeout(Duration::from_millis(100))
                .map_err(|e| EvalError::Server(e.to_string()))?;
            if let Some(req) = req {
                self.handle(req);
            }
        }
    }

    fn handle(&mut self, mut req: Request) {
        let url = req.url().to_string();
        let (path, query) = url.split_once('?').unwrap_or((&url, ""));
        let method = req.method().clone();
        let reply = match (&method, path) {
            (Method::Get, "/") | (Method::Get, "/index.html") => {
                ok(PAGE_HTML.as_bytes().to_vec(), "text/html; charset=utf-8")
            }
            (Method::Get, "/plan.json") => ok(self.plan_json.clone(), "application/json"),
            (Method::Get, "/api/trials") => self.trials(query),
            (Method::Post, "/api/match") => {
                let mut body = String::new();
                match req
                    .as_reader()
                    .take(MAX_BODY_BYTES)
                    .read_to_string(&mut body)
                {
                    Ok(_) => self.record(&body),
                    Err(e) => error(400, &format!("unreadable body: {e}")),
                }
            }
            (Method::Get, p) if p.starts_with("/sheets/") => self.sheet(&p["/sheets/".len()..]),
            _ => error(404, "no such page"),
        };
        // A viewer closing the page mid-answer is not an error of the test.
        let _ = req.respond(reply);
    }

    fn trials(&self, query: &str) -> Response<std::io::Cursor<Vec<u8>>> {
        let Some(viewer) = query_param(query, "viewer").filter(|v| valid_name(v)) else {
            return error(
                400,
                "expected ?viewer=ID (no commas, quotes or control characters)",
            );
        };
        let trials = self.plan.trials_for(&viewer);
        let done: Vec<usize> = trials
            .iter()
            .filter(|t| self.done.contains(&(viewer.clone(), t.trial)))
            .map(|t| t.trial)
            .collect();
        let body = serde_json::json!({ "viewer": viewer, "trials": trials, "done": done });
        ok(body.to_string().into_bytes(), "application/json")
    }

    fn record(&mut self, body: &str) -> Response<std::io::Cursor<Vec<u8>>> {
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
        if self.done.contains(&(m.viewer.clone(), m.trial)) {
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
                self.done.insert((m.viewer, m.trial));
                ok(b"{\"ok\":true}".to_vec(), "application/json")
            }
            Err(e) => error(500, &e.to_string()),
        }
    }

    fn sheet(&self, name: &str) -> Response<std::io::Cursor<Vec<u8>>> {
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
            Err(e) => error(500, &format!("{name}: {e}")),
        }
    }
}

fn ok(body: Vec<u8>, content_type: &str) -> Response<std::io::Cursor<Vec<u8>>> {
    Response::from_data(body)
        .with_header(header("Content-Type", content_type))
        .with_header(header("Cache-Control", "no-store"))
        .with_header(header("Connection", "close"))
}

fn error(code: u16, message: &str) -> Response<std::io::Cursor<Vec<u8>>> {
    let body = serde_json::json!({ "ok": false, "error": message }).to_string();
    Response::from_data(body.into_bytes())
        .with_status_code(code)
        .with_header(header("Content-Type", "application/json"))
        .with_header(header("Connection", "close"))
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
