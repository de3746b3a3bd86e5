//! The web app (`l2d2 teach`) as a person's browser and a script see it: its HTTP API
//! (server.rs) and its page driven in headless Chromium (browser.rs). A test binary of its
//! own, so its servers, browser and training run after the e2e tests and do not load the
//! machine under their time and memory bounds.

mod browser;
mod server;

pub use l2d2_tests::{root, temp_dir};

/// Runs the binary under test.
pub fn l2d2(args: &[&str]) -> l2d2_tests::Run {
    l2d2_tests::run_bin(env!("CARGO_BIN_EXE_l2d2-under-test"), args)
}

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// A running `l2d2 teach`, stopped when dropped.
pub struct Server {
    child: Child,
    /// `127.0.0.1:PORT`.
    pub addr: String,
}

impl Server {
    /// Starts `l2d2 teach ARGS --port 0` and waits for the address it prints.
    pub fn start(args: &[&str]) -> Server {
        let mut child = Command::new(env!("CARGO_BIN_EXE_l2d2-under-test"))
            .arg("teach")
            .args(args)
            .args(["--port", "0"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start l2d2 teach");
        let stdout = child.stdout.take().expect("stdout");
        let stderr = child.stderr.take().expect("stderr");
        let errors = l2d2_tests::drain(stderr);
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if let Some(rest) = line.strip_prefix("open http://") {
                    let _ = tx.send(rest.split('/').next().unwrap_or_default().to_string());
                }
            }
        });
        match rx.recv_timeout(Duration::from_secs(180)) {
            Ok(addr) => Server { child, addr },
            Err(_) => {
                let _ = child.kill();
                let _ = child.wait();
                panic!("l2d2 teach did not start: {}", errors.join().unwrap_or_default());
            }
        }
    }

    /// The page's address.
    pub fn url(&self) -> String {
        format!("http://{}/", self.addr)
    }

    /// One request; the status and the body.
    pub fn request(&self, method: &str, path: &str, body: &[u8]) -> (u16, Vec<u8>) {
        http(&self.addr, method, path, body)
    }

    /// A request whose answer is JSON.
    pub fn json(&self, method: &str, path: &str, body: &serde_json::Value) -> (u16, serde_json::Value) {
        let bytes = if body.is_null() { Vec::new() } else { body.to_string().into_bytes() };
        let (status, out) = self.request(method, path, &bytes);
        let value = serde_json::from_slice(&out)
            .unwrap_or_else(|e| panic!("{method} {path}: {status} not JSON ({e}): {}", String::from_utf8_lossy(&out)));
        (status, value)
    }

    /// Stops the server as Ctrl+C would.
    pub fn stop(mut self) {
        self.kill();
    }

    fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.kill();
    }
}

/// A plain HTTP/1.1 request on its own connection (no client library: the test sees the
/// bytes a browser would).
pub fn http(addr: &str, method: &str, path: &str, body: &[u8]) -> (u16, Vec<u8>) {
    http_with(addr, method, path, &[("Host", addr), ("Content-Type", "application/json")], body)
}

/// A plain HTTP/1.1 request with exactly these headers (and `Content-Length`).
pub fn http_with(addr: &str, method: &str, path: &str, headers: &[(&str, &str)], body: &[u8]) -> (u16, Vec<u8>) {
    let mut s = TcpStream::connect(addr).expect("connect");
    s.set_read_timeout(Some(Duration::from_secs(300))).unwrap();
    let mut head = format!("{method} {path} HTTP/1.1\r\nConnection: close\r\n");
    for (k, v) in headers {
        head += &format!("{k}: {v}\r\n");
    }
    head += &format!("Content-Length: {}\r\n\r\n", body.len());
    let mut request = head.into_bytes();
    request.extend_from_slice(body);
    // A server that refuses a body may close before reading it all; its answer still comes.
    let _ = s.write_all(&request);
    let mut out = Vec::new();
    let _ = s.read_to_end(&mut out);
    let split = out
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .unwrap_or_else(|| panic!("{method} {path}: no HTTP answer: {:?}", String::from_utf8_lossy(&out)));
    let head = String::from_utf8_lossy(&out[..split]).to_string();
    let status = head.split_whitespace().nth(1).and_then(|c| c.parse().ok()).expect("status code");
    let mut body = out[split + 4..].to_vec();
    if head.to_ascii_lowercase().contains("transfer-encoding: chunked") {
        body = dechunk(&body);
    }
    (status, body)
}

fn dechunk(mut b: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    while let Some(eol) = b.windows(2).position(|w| w == b"\r\n") {
        let size = usize::from_str_radix(String::from_utf8_lossy(&b[..eol]).trim(), 16).unwrap_or(0);
        if size == 0 {
            break;
        }
        out.extend_from_slice(&b[eol + 2..eol + 2 + size]);
        b = &b[eol + 2 + size + 2..];
    }
    out
}

/// A drawing of image `id` (1080 x 810) in the drawing format.
pub fn drawing_json(id: &str, stroke: &[[f64; 2]], close_at: Option<usize>) -> serde_json::Value {
    let gripper = close_at.map_or(vec![], |i| vec![serde_json::json!({ "index": i, "action": "close" })]);
    serde_json::json!({
        "format": "l2d2-drawing",
        "version": 1,
        "image": { "id": id, "width": 1080, "height": 810 },
        "stroke": stroke,
        "rotations": [],
        "gripper": gripper,
        "time_s": 4.5,
    })
}
