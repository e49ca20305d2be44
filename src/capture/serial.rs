//! The serial side of `capture`: the port (a USB serial timer, or a pseudo-terminal),
//! its bytes cut into lines, and Ctrl-C (or a hang-up, or `kill`) as a request to stop.

use std::io::Read;
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};
use std::time::Duration;

/// How long one read waits before the caller looks at Ctrl-C again.
// NOTE: 100 ms keeps Ctrl-C and the live line responsive; a gate change every few
// hundred ms is never delayed by more than this.
const READ_TIMEOUT: Duration = Duration::from_millis(100);

/// Opens `device` at `baud` (8N1, no flow control).
pub fn open(device: &str, baud: u32) -> Result<serialport::TTYPort, serialport::Error> {
    serialport::new(device, baud).timeout(READ_TIMEOUT).open_native()
}

/// Bytes without a line end after which [`Chunk::NoLineEnd`] is reported once.
// NOTE: a timer line is some 20 bytes; 4 KiB without a CR or LF is no timer stream
// (a wrong baud rate, or another device).
pub const NO_LINE_END_BYTES: usize = 4096;

/// What one read gave.
#[derive(Debug, Clone, PartialEq)]
pub enum Chunk {
    /// Complete lines (without their `\n`; a `\r` before it is kept for the log; a line
    /// ended by a lone `\r` comes without it).
    Lines(Vec<Vec<u8>>),
    /// Nothing arrived within the timeout.
    Idle,
    /// [`NO_LINE_END_BYTES`] or more bytes have arrived with no line end (said once).
    NoLineEnd { bytes: usize },
    /// The device is gone (the reason), with an unfinished last line if any.
    Gone { reason: String, partial: Option<Vec<u8>> },
}

/// Cuts a byte stream into lines: LF, CRLF or a lone CR ends a line.
pub struct LineReader<R> {
    port: R,
    pending: Vec<u8>,
    warned_no_line_end: bool,
}

impl<R: Read> LineReader<R> {
    pub fn new(port: R) -> Self {
        Self {
            port,
            pending: Vec::new(),
            warned_no_line_end: false,
        }
    }

    /// Reads what is there: whole lines, nothing, or the end of the device.
    pub fn next_chunk(&mut self) -> Chunk {
        let mut buf = [0u8; 4096];
        let at_pause = match self.port.read(&mut buf) {
            Ok(0) => return self.gone("end of file (the device closed)".into()),
            Ok(n) => {
                self.pending.extend_from_slice(&buf[..n]);
                false
            }
            Err(e) if matches!(e.kind(), std::io::ErrorKind::TimedOut | std::io::ErrorKind::Interrupted) => true,
            Err(e) => return self.gone(format!("read error: {e}")),
        };
        let lines = self.cut_lines(at_pause);
        if !lines.is_empty() {
            Chunk::Lines(lines)
        } else if self.pending.len() >= NO_LINE_END_BYTES && !self.warned_no_line_end {
            self.warned_no_line_end = true;
            Chunk::NoLineEnd {
                bytes: self.pending.len(),
            }
        } else {
            Chunk::Idle
        }
    }

    /// The whole lines in `pending`. A `\r` as its last byte may be the first half of a
    /// CRLF: it ends a line only at a pause (`at_pause`, a read that timed out).
    // NOTE: a timer sends its CRLF back to back; a pause of a whole read timeout after a
    // CR means the CR alone is the line end.
    fn cut_lines(&mut self, at_pause: bool) -> Vec<Vec<u8>> {
        let mut lines = Vec::new();
        let mut start = 0;
        let mut i = 0;
        while i < self.pending.len() {
            match self.pending[i] {
                b'\n' => {
                    lines.push(self.pending[start..i].to_vec());
                    start = i + 1;
                }
                b'\r' if i + 1 < self.pending.len() && self.pending[i + 1] != b'\n' => {
                    lines.push(self.pending[start..i].to_vec());
                    start = i + 1;
                }
                b'\r' if i + 1 == self.pending.len() && at_pause => {
                    lines.push(self.pending[start..i].to_vec());
                    start = i + 1;
                }
                _ => {}
            }
            i += 1;
        }
        self.pending.drain(..start);
        if start > 0 {
            self.warned_no_line_end = false;
        }
        lines
    }

    /// The unfinished line received so far (its bytes without a line end), taken out:
    /// what a stop by hand leaves for the log.
    pub fn take_partial(&mut self) -> Option<Vec<u8>> {
        let mut p = std::mem::take(&mut self.pending);
        if p.last() == Some(&b'\r') {
            p.pop();
        }
        (!p.is_empty()).then_some(p)
    }

    fn gone(&mut self, reason: String) -> Chunk {
        let partial = self.take_partial();
        Chunk::Gone { reason, partial }
    }
}

static INTERRUPTED: AtomicBool = AtomicBool::new(false);
static SIGNAL: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_stop_signal(signal: libc::c_int) {
    SIGNAL.store(signal, Ordering::SeqCst);
    INTERRUPTED.store(true, Ordering::SeqCst);
}

/// The signals that stop a capture and keep everything: Ctrl-C, the terminal closed
/// (or the SSH session lost), and `kill`.
const STOP_SIGNALS: [(libc::c_int, &str); 3] = [
    (libc::SIGINT, "SIGINT (Ctrl-C)"),
    (libc::SIGHUP, "SIGHUP (the terminal closed)"),
    (libc::SIGTERM, "SIGTERM"),
];

/// Makes Ctrl-C (SIGINT), a hang-up (SIGHUP) and `kill` (SIGTERM) a request to stop,
/// seen by [`interrupted`], instead of the end of the process: a capture stopped by
/// hand, or by a closed terminal, keeps everything received.
pub fn catch_interrupt() {
    for (signal, _) in STOP_SIGNALS {
        // SAFETY: the handler only stores to atomics, which is async-signal-safe.
        unsafe {
            libc::signal(
                signal,
                on_stop_signal as extern "C" fn(libc::c_int) as libc::sighandler_t,
            );
        }
    }
}

/// True once one of the stop signals arrived after [`catch_interrupt`].
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

/// The stop signal that arrived, in words (`None` before any).
pub fn interrupt_signal() -> Option<&'static str> {
    let s = SIGNAL.load(Ordering::SeqCst);
    STOP_SIGNALS.iter().find(|(n, _)| *n == s).map(|(_, name)| *name)
}

/// Shows bytes as text: valid UTF-8 as it is except control characters other than a
/// tab, every other byte as `\xNN`, so a line of garbage is logged and reported exactly
/// as received, and the log stays a text file (a NUL makes `grep` call it binary).
pub fn escape_bytes(bytes: &[u8]) -> String {
    let mut out = String::new();
    for chunk in bytes.utf8_chunks() {
        for c in chunk.valid().chars() {
            if c.is_control() && c != '\t' && (c as u32) < 0x80 {
                out.push_str(&format!("\\x{:02X}", c as u32));
            } else {
                out.push(c);
            }
        }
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
        // A NUL or an escape is shown, not written raw; a tab and non-ASCII text stay.
        assert_eq!(escape_bytes(b"\x00a\tb\x1b\xc2\xb5s"), "\\x00a\tb\\x1Bµs");
    }

    #[test]
    fn a_lone_cr_ends_a_line_and_a_crlf_split_between_reads_does_not() {
        // One byte per read: the CR of a CRLF arrives alone.
        struct Bytes(Vec<u8>, usize);
        impl Read for Bytes {
            fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
                let Some(&b) = self.0.get(self.1) else { return Ok(0) };
                self.1 += 1;
                buf[0] = b;
                Ok(1)
            }
        }
        let mut r = LineReader::new(Bytes(b"1\t0\t0.1\r\n2\t1\t0.2\r3\t0\t0.9\r".to_vec(), 0));
        let mut lines = Vec::new();
        let partial = loop {
            match r.next_chunk() {
                Chunk::Lines(l) => lines.extend(l),
                Chunk::Idle => {}
                Chunk::Gone { partial, .. } => break partial,
                other => panic!("{other:?}"),
            }
        };
        assert_eq!(lines, vec![b"1\t0\t0.1\r".to_vec(), b"2\t1\t0.2".to_vec()]);
        assert_eq!(partial, Some(b"3\t0\t0.9".to_vec()));
    }

    #[test]
    fn bytes_without_a_line_end_are_reported_once() {
        let bytes = vec![b'x'; 2 * NO_LINE_END_BYTES];
        let mut r = LineReader::new(&bytes[..]);
        assert_eq!(
            r.next_chunk(),
            Chunk::NoLineEnd {
                bytes: NO_LINE_END_BYTES
            }
        );
        assert_eq!(r.next_chunk(), Chunk::Idle);
        assert!(matches!(r.next_chunk(), Chunk::Gone { partial: Some(p), .. } if p.len() == 2 * NO_LINE_END_BYTES));
    }
}
