//! What a plugin writes (stdout, stderr and the `log` import), bounded. Output is kept for the
//! current call up to a cap and forwarded to the engine's log between calls, every line tagged
//! as the plugin's; past the per-call cap, or once an instance has forwarded its total, the rest
//! is dropped and counted, with one note saying so. Dropping never fails the plugin's write: an
//! honest plugin that prints a line per call keeps running however many calls it serves.

use std::io;
use std::pin::Pin;
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll};

use wasmtime_wasi::cli::{IsTerminal, StdoutStream};
use wasmtime_wasi::p2::{OutputStream, Pollable, StreamError};

/// Bytes one instance may send to the engine's log over its life (all streams together).
pub const RUN_CAP_BYTES: usize = 1 << 20;

#[derive(Debug, Default)]
struct Buffer {
    bytes: Vec<u8>,
    cap: usize,
    dropped: usize,
}

/// One captured stream of a plugin instance (stdout or stderr).
#[derive(Debug, Clone)]
pub struct CapturedOutput {
    inner: Arc<Mutex<Buffer>>,
}

impl CapturedOutput {
    /// A stream that keeps at most `per_call` bytes between two [`CapturedOutput::take`]s.
    pub fn new(per_call: usize) -> Self {
        Self { inner: Arc::new(Mutex::new(Buffer { cap: per_call, ..Buffer::default() })) }
    }

    /// Keeps what fits; counts the rest. Returns how many bytes the writer may consider written
    /// (all of them).
    fn push(&self, data: &[u8]) -> usize {
        if let Ok(mut b) = self.inner.lock() {
            let room = b.cap.saturating_sub(b.bytes.len());
            let kept = room.min(data.len());
            b.bytes.extend_from_slice(&data[..kept]);
            b.dropped += data.len() - kept;
        }
        data.len()
    }

    /// What was written since the last call, and how many bytes were dropped meanwhile.
    pub fn take(&self) -> (Vec<u8>, usize) {
        match self.inner.lock() {
            Ok(mut b) => (std::mem::take(&mut b.bytes), std::mem::take(&mut b.dropped)),
            Err(_) => (Vec::new(), 0),
        }
    }
}

/// What the engine still lets one instance forward, and what it dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OutputBudget {
    /// Bytes forwarded so far.
    pub forwarded: usize,
    /// Bytes dropped so far (over a cap).
    pub dropped: usize,
    /// Whether the note about the total cap was written.
    pub noted: bool,
}

impl OutputBudget {
    /// A fresh budget.
    pub const fn new() -> Self {
        Self { forwarded: 0, dropped: 0, noted: false }
    }

    /// How much of `len` bytes may still be forwarded; the rest counts as dropped.
    pub fn admit(&mut self, len: usize) -> usize {
        let ok = len.min(RUN_CAP_BYTES.saturating_sub(self.forwarded));
        self.forwarded += ok;
        self.dropped += len - ok;
        ok
    }
}

impl Default for OutputBudget {
    fn default() -> Self {
        Self::new()
    }
}

#[wasmtime_wasi::async_trait]
impl Pollable for CapturedOutput {
    async fn ready(&mut self) {}
}

impl OutputStream for CapturedOutput {
    fn write(&mut self, bytes: bytes::Bytes) -> Result<(), StreamError> {
        self.push(&bytes);
        Ok(())
    }
    fn flush(&mut self) -> Result<(), StreamError> {
        Ok(())
    }
    fn check_write(&mut self) -> Result<usize, StreamError> {
        // Always room: what does not fit is dropped, not refused.
        Ok(64 << 10)
    }
}

impl tokio::io::AsyncWrite for CapturedOutput {
    fn poll_write(self: Pin<&mut Self>, _cx: &mut Context<'_>, buf: &[u8]) -> Poll<io::Result<usize>> {
        Poll::Ready(Ok(self.push(buf)))
    }
    fn poll_flush(self: Pin<&mut Self>, _cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Poll::Ready(Ok(()))
    }
    fn poll_shutdown(self: Pin<&mut Self>, _cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Poll::Ready(Ok(()))
    }
}

impl IsTerminal for CapturedOutput {
    fn is_terminal(&self) -> bool {
        false
    }
}

impl StdoutStream for CapturedOutput {
    fn p2_stream(&self) -> Box<dyn OutputStream> {
        Box::new(self.clone())
    }
    fn async_stream(&self) -> Box<dyn tokio::io::AsyncWrite + Send + Sync> {
        Box::new(self.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn over_the_cap_output_is_dropped_and_counted_never_refused() {
        let mut out = CapturedOutput::new(10);
        assert_eq!(out.push(b"hello, "), 7);
        assert!(out.write(bytes::Bytes::from_static(b"world!\n")).is_ok());
        assert!(out.check_write().is_ok_and(|n| n > 0));
        let (kept, dropped) = out.take();
        assert_eq!((kept.as_slice(), dropped), (&b"hello, wor"[..], 4));
        // The next call starts with a fresh per-call allowance.
        out.push(b"again");
        assert_eq!(out.take(), (b"again".to_vec(), 0));
        let mut budget = OutputBudget::new();
        assert_eq!(budget.admit(RUN_CAP_BYTES - 3), RUN_CAP_BYTES - 3);
        assert_eq!(budget.admit(10), 3);
        assert_eq!((budget.forwarded, budget.dropped), (RUN_CAP_BYTES, 7));
    }
}
