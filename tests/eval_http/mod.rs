//! A tiny HTTP/1.1 client over std::net for the eval tests (the local server and
//! chromedriver's WebDriver API), so the tests need no HTTP crate.
#![allow(dead_code)]

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::Duration;

/// Sends one request to 127.0.0.1:`port` and returns (status, body).
pub fn request(port: u16, method: &str, path: &str, body: Option<&str>) -> (u16, String) {
    let (status, bytes) = request_bytes(port, method, path, body);
    (status, String::from_utf8_lossy(&bytes).into_owned())
}

/// As [`request`], returning the body as bytes.
pub fn request_bytes(port: u16, method: &str, path: &str, body: Option<&str>) -> (u16, Vec<u8>) {
    let host = format!("127.0.0.1:{port}");
    request_with(port, method, path, &[("Host", &host)], body)
}

/// As [`request`] with the given headers (`Host` among them, or none is sent) and the session
/// token `token` as `X-Mouthpiece-Token`.
pub fn request_token(
    port: u16,
    method: &str,
    path: &str,
    token: &str,
    body: Option<&str>,
) -> (u16, String) {
    let host = format!("127.0.0.1:{port}");
    let (status, bytes) = request_with(
        port,
        method,
        path,
        &[("Host", &host), ("X-Mouthpiece-Token", token)],
        body,
    );
    (status, String::from_utf8_lossy(&bytes).into_owned())
}

/// Sends one request with exactly `headers` (plus Connection, Content-Type, Content-Length).
pub fn request_with(
    port: u16,
    method: &str,
    path: &str,
    headers: &[(&str, &str)],
    body: Option<&str>,
) -> (u16, Vec<u8>) {
    let mut s = TcpStream::connect(("127.0.0.1", port)).expect("connect to the local server");
    s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    let body = body.unwrap_or("");
    let extra: String = headers
        .iter()
        .map(|(k, v)| format!("{k}: {v}\r\n"))
        .collect();
    let req = format!(
        "{method} {path} HTTP/1.1\r\n{extra}Connection: close\r\n\
         Content-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    );
    s.write_all(req.as_bytes()).unwrap();
    // Read the header, then exactly the body: servers may keep the connection open.
    let mut raw = Vec::new();
    let mut buf = [0u8; 64 * 1024];
    let split = loop {
        if let Some(p) = raw.windows(4).position(|w| w == b"\r\n\r\n") {
            break p;
        }
        let n = s.read(&mut buf).expect("read HTTP response");
        assert!(n > 0, "connection closed before the HTTP header ended");
        raw.extend_from_slice(&buf[..n]);
    };
    let head = String::from_utf8_lossy(&raw[..split]).to_ascii_lowercase();
    let status: u16 = head
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .expect("HTTP status code");
    let length = head.lines().find_map(|l| {
        l.strip_prefix("content-length:")
            .and_then(|v| v.trim().parse::<usize>().ok())
    });
    let chunked = head.contains("transfer-encoding: chunked");
    let mut body = raw[split + 4..].to_vec();
    loop {
        let complete = match length {
            Some(n) => body.len() >= n,
            None if chunked => body.windows(5).any(|w| w == b"0\r\n\r\n"),
            None => false,
        };
        if complete {
            break;
        }
        let n = s.read(&mut buf).expect("read HTTP body");
        if n == 0 {
            break;
        }
        body.extend_from_slice(&buf[..n]);
    }
    if let Some(n) = length {
        body.truncate(n);
    } else if chunked {
        body = dechunk(&body);
    }
    (status, body)
}

fn dechunk(mut b: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    loop {
        let Some(eol) = b.windows(2).position(|w| w == b"\r\n") else {
            return out;
        };
        let size_text = String::from_utf8_lossy(&b[..eol]).to_string();
        let size =
            usize::from_str_radix(size_text.split(';').next().unwrap().trim(), 16).unwrap_or(0);
        if size == 0 {
            return out;
        }
        out.extend_from_slice(&b[eol + 2..eol + 2 + size]);
        b = &b[eol + 2 + size + 2..];
    }
}
