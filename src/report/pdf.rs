//! `report.pdf` from `report.html` through headless Chromium (`docs/engineer-guide.md`
//! §3): the print stylesheet lays out the pages, Chromium prints them.

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use thiserror::Error;

/// Programs tried, in order, on `PATH` (or `SPINBAL_CHROMIUM` when set).
pub const CHROMIUM_NAMES: [&str; 4] = ["chromium", "chromium-browser", "google-chrome", "google-chrome-stable"];

// NOTE: a report prints in a few seconds; two minutes means Chromium hangs.
const TIMEOUT: Duration = Duration::from_secs(120);

/// Paper size of the PDF.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Paper {
    #[default]
    A4,
    Letter,
}

impl Paper {
    fn css(self) -> &'static str {
        match self {
            Paper::A4 => "A4",
            Paper::Letter => "letter",
        }
    }
}

/// Why no PDF was written.
#[derive(Debug, Error)]
pub enum PdfError {
    #[error(
        "--pdf needs headless Chromium, and none of {} is on PATH: install it (e.g. `apt-get install chromium`), \
         set SPINBAL_CHROMIUM to its path, or print report.html to PDF from a browser",
        CHROMIUM_NAMES.join(", ")
    )]
    NoChromium,
    #[error("{path}: cannot prepare the page to print")]
    Prepare {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot run {program}")]
    Spawn {
        program: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{program} did not finish printing within {} s", TIMEOUT.as_secs())]
    Timeout { program: PathBuf },
    #[error("{program} wrote no PDF to {pdf} ({status}){}", if stderr.is_empty() { String::new() } else { format!(": {stderr}") })]
    NoOutput {
        program: PathBuf,
        pdf: PathBuf,
        status: String,
        stderr: String,
    },
}

/// The Chromium to use: `SPINBAL_CHROMIUM` if set, else the first of
/// [`CHROMIUM_NAMES`] found on `PATH`.
pub fn find_chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("SPINBAL_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    CHROMIUM_NAMES.iter().find_map(|name| {
        std::env::split_paths(&path)
            .map(|dir| dir.join(name))
            .find(|p| p.is_file())
    })
}

/// Prints `html` (a self-contained report.html) to `pdf` on `paper`.
///
/// The page is printed from a copy in a private temporary directory, with the paper
/// size added to its `@page` rule; Chromium's profile and the PDF it prints live there
/// too, so nothing of the user's browser is read or changed and a failed run leaves no
/// file behind. No header or footer line is added. Returns the PDF's bytes; `pdf` is
/// the path the caller will write them to, named in errors.
pub fn print_pdf(html: &Path, pdf: &Path, paper: Paper) -> Result<Vec<u8>, PdfError> {
    let program = find_chromium().ok_or(PdfError::NoChromium)?;
    let prepare = |path: &Path| {
        let path = path.to_path_buf();
        move |source| PdfError::Prepare { path, source }
    };
    let tmp = tempfile::tempdir().map_err(prepare(Path::new("temporary directory")))?;
    let text = std::fs::read_to_string(html).map_err(prepare(html))?;
    let page = format!("<style>@page {{ size: {}; }}</style>\n</head>", paper.css());
    let copy = tmp.path().join("report.html");
    std::fs::write(&copy, text.replacen("</head>", &page, 1)).map_err(prepare(&copy))?;
    // Absolute paths: Chromium resolves the URL and the output itself.
    let out = tmp.path().join("report.pdf");
    let mut child = Command::new(&program)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-pdf-header-footer",
        ])
        .arg(format!("--user-data-dir={}", tmp.path().join("profile").display()))
        .arg(format!("--print-to-pdf={}", out.display()))
        .arg(format!("file://{}", copy.display()))
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        // Its own process group, so that a timeout ends Chromium's helper processes too.
        .process_group(0)
        .spawn()
        .map_err(|source| PdfError::Spawn {
            program: program.clone(),
            source,
        })?;
    // Drained on its own thread so a chatty Chromium never blocks on a full pipe.
    let reader = child.stderr.take().map(|mut e| {
        std::thread::spawn(move || {
            let mut s = String::new();
            let _ = std::io::Read::read_to_string(&mut e, &mut s);
            s
        })
    });
    let t0 = Instant::now();
    let status = loop {
        match child.try_wait() {
            Ok(Some(s)) => break s,
            Ok(None) if t0.elapsed() > TIMEOUT => {
                if let Ok(pid) = i32::try_from(child.id()) {
                    // SAFETY: kill(2) with a negative pid signals the process group the
                    // child leads (`process_group(0)` above); it touches no memory.
                    unsafe {
                        libc::kill(-pid, libc::SIGKILL);
                    }
                }
                let _ = child.kill();
                let _ = child.wait();
                return Err(PdfError::Timeout { program });
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(100)),
            Err(source) => return Err(PdfError::Spawn { program, source }),
        }
    };
    let stderr = reader.and_then(|r| r.join().ok()).unwrap_or_default();
    match std::fs::read(&out) {
        Ok(bytes) if status.success() && bytes.starts_with(b"%PDF") => Ok(bytes),
        _ => Err(PdfError::NoOutput {
            program,
            pdf: pdf.to_path_buf(),
            status: status.to_string(),
            // NOTE: the last line is the one that says what went wrong; Chromium's
            // stderr is otherwise noise about D-Bus and GPU.
            stderr: stderr.lines().last().unwrap_or("").trim().to_string(),
        }),
    }
}
