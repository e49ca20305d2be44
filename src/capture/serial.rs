//! The serial side of `capture`: the port (a USB serial timer, or a pseudo-terminal),
//! its bytes cut into lines, and Ctrl-C as a request to stop.

use std::io::Read;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// How long one read waits before the caller looks at Ctrl-C again.
// NOTE: 100 ms keeps Ctrl-C and the live line responsive; a gate change every few
// hundred ms is never delayed by more than this.
const READ_TIMEOUT: Duration = Duration::from_millis(100);

/// Opens `device` at `baud` (8N1, no flow control).
pub fn open(device: &str, baud: u32) -> Result<serialport::TTYPort, serialport::Error> {
    serialport::new(device, baud).timeout(READ_TIMEOUT).open_native()
}

/// What one read gave.
#[derive(Debug, Clone, PartialEq)]
pub enum Chunk {
    /// Complete lines (without their `\n`; a `\r` before it is kept for the log).
    Lines(Vec<Vec<u8>>),
    /// Nothing arrived within the timeout.
    Idle,
    /// The device is gone (the reason), with an unfinished last line if any.
    Gone { reason: String, partial: Option<Vec<u8>> },
}

/// Cuts a byte stream into lines.
pub struct LineReader<R> {
    port: R,
    pending: Vec<u8>,
}

impl<R: Read> LineReader<R> {
    pub fn new(port: R) -> Self {
        Self {
            port,
            pending: Vec::new(),
        }
    }

    /// Reads what is there: whole lines, nothing, or the end of the device.
    pub fn next_chunk(&mut self) -> Chunk {
        let mut buf = [0u8; 4096];
        match self.port.read(&mut buf) {
            Ok(0) => self.gone("end of file (the device closed)".into()),
            Ok(n) => {
                self.pending.extend_from_slice(&buf[..n]);
                let mut lines = Vec::new();
                while let Some(i) = self.pending.iter().position(|&b| b == b'\n') {
                    let mut line: Vec<u8> = self.pending.drain(..=i).collect();
                    line.pop();
                    lines.push(line);
                }
                if lines.is_empty() {
                    Chunk::Idle
                } else {
                    Chunk::Lines(lines)
                }
            }
            Err(e) if matches!(e.kind(), std::io::ErrorKind::TimedOut | std::io::ErrorKind::Interrupted) => Chunk::Idle,
            Err(e) => self.gone(format!("read error: {e}")),
        }
    }

    fn gone(&mut self, reason: String) -> Chunk {
        let partial = (!self.pending.is_empty()).then(|| std::mem::take(&mut self.pending));
        Chunk::Gone { reason, partial }
    }
}

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

extern "C" fn on_sigint(_: libc::c_int) {
    INTERRUPTED.store(true, Ordering::SeqCst);
}

/// Makes Ctrl-C (SIGINT) a request to stop, seen by [`interrupted`], instead of the end
/// of the process: a capture stopped by hand keeps everything received.
pub fn catch_interrupt() {
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        libc::signal(
            libc::SIGINT,
            on_sigint as extern "C" fn(libc::c_int) as libc::sighandler_t,
        );
    }
}

/// True once Ctrl-C was pressed after [`catch_interrupt`].
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

/// Shows bytes as text: valid UTF-8 as it is, every other byte as `\xNN`, so a line of
/// garbage is logged and reported exactly as received.
pub fn escape_bytes(bytes: &[u8]) -> String {
    let mut out = String::new();
    for chunk in bytes.utf8_chunks() {
        out.push_str(chunk.valid());
        for b in chunk.invalid() {
            out.push_str(&format!("\\x{b:02X}"));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_are_cut_and_the_rest_is_kept_when_the_device_goes() {
        let mut r = LineReader::new(&b"1\t0\t0.1\r\n2\t1\t0.12\r\n3\t0"[..]);
        assert_eq!(
            r.next_chunk(),
            Chunk::Lines(vec![b"1\t0\t0.1\r".to_vec(), b"2\t1\t0.12\r".to_vec()])
        );
        assert_eq!(
            r.next_chunk(),
            Chunk::Gone {
                reason: "end of file (the device closed)".into(),
                partial: Some(b"3\t0".to_vec())
            }
        );
        assert_eq!(escape_bytes(b"ok\xff\xfe"), "ok\\xFF\\xFE");
    }
}
