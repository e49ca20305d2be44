//! Output sets: a directory of files written whole or not at all, owned by spinbal
//! through its manifest ([`SET_MANIFEST`]), which records each file's SHA-256 so that a
//! file a user changed since is never replaced.

use super::{OutputError, resolved};
use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// The file in an output directory that lists the files spinbal wrote there, one per
/// line as `sha256sum` writes them: the file's SHA-256 in hex, two spaces, its path
/// relative to the directory (`inputs/session.toml`), so that `sha256sum -c .spinbal-set`
/// checks a set by hand. A line of a path alone (a manifest of an earlier version) owns
/// the path by name, a directory's path all of it.
pub const SET_MANIFEST: &str = ".spinbal-set";

/// One manifest line: a path of the set and, when recorded, the SHA-256 it was written
/// with.
#[derive(Clone, Debug, PartialEq)]
struct Owned {
    path: String,
    sha256: Option<String>,
}

impl Owned {
    fn parse(line: &str) -> Option<Owned> {
        let line = line.trim_end_matches('\r');
        if line.is_empty() {
            return None;
        }
        Some(match line.split_once("  ") {
            Some((h, p)) if h.len() == 64 && h.bytes().all(|b| b.is_ascii_hexdigit()) => Owned {
                path: p.to_string(),
                sha256: Some(h.to_ascii_lowercase()),
            },
            _ => Owned {
                path: line.to_string(),
                sha256: None,
            },
        })
    }

    fn line(&self) -> String {
        match &self.sha256 {
            Some(h) => format!("{h}  {}", self.path),
            None => self.path.clone(),
        }
    }
}

/// The SHA-256 of `bytes` in lower-case hex.
fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::{Digest, Sha256};
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// The manifest of the set at `abs` (empty when it has none).
fn read_manifest(abs: &Path) -> Vec<Owned> {
    fs::read_to_string(abs.join(SET_MANIFEST))
        .map(|t| t.lines().filter_map(Owned::parse).collect())
        .unwrap_or_default()
}

/// The manifest's text for `entries`, sorted by path.
fn manifest_text(mut entries: Vec<Owned>) -> Vec<u8> {
    entries.sort_by(|a, b| a.path.cmp(&b.path));
    entries.dedup_by(|a, b| a.path == b.path);
    entries.iter().map(|e| e.line() + "\n").collect::<String>().into_bytes()
}

/// The files of the set at `abs` whose content is no longer what spinbal wrote (an
/// `installation.csv` a technician filled in, a `report.md` a reviewer annotated). A
/// missing file is not changed: deleting is the user's choice, and nothing is lost.
fn changed_since_written(abs: &Path, owned: &[Owned]) -> Vec<String> {
    owned
        .iter()
        .filter_map(|o| {
            let h = o.sha256.as_ref()?;
            let bytes = fs::read(abs.join(&o.path)).ok()?;
            (sha256_hex(&bytes) != *h).then(|| o.path.clone())
        })
        .collect()
}

/// The files under `root/rel` as paths relative to `root` (`rel` itself for a file, a
/// symbolic link — never followed, so a link to `/` is one entry, not a walk of the
/// disk — or an empty directory, which is a user's as much as a file is).
fn files_under(root: &Path, rel: &str) -> Vec<String> {
    let p = root.join(rel);
    let is_dir = fs::symlink_metadata(&p).is_ok_and(|m| m.is_dir());
    match fs::read_dir(&p) {
        Ok(entries) if is_dir => {
            let inner: Vec<String> = entries
                .flatten()
                .flat_map(|e| files_under(root, &format!("{rel}/{}", e.file_name().to_string_lossy())))
                .collect();
            if inner.is_empty() { vec![rel.to_string()] } else { inner }
        }
        _ => vec![rel.to_string()],
    }
}

/// Whether `dir` can take a file set ([`write_set_atomic`]'s rules: new, empty, or a set
/// spinbal wrote; not a file, a root or the current directory), checked before the work
/// that fills it so that a wrong `--out` fails at once. Reads only.
pub fn check_output_dir(dir: &Path) -> Result<(), OutputError> {
    set_target(dir).map(|_| ())
}

/// The directory an output set goes to, absolute, refusing what must never be swapped
/// out: the current directory (and so any ancestor of it) and a directory holding
/// entries spinbal did not write (a home directory, a folder of inputs).
fn set_target(dir: &Path) -> Result<(PathBuf, Vec<Owned>), OutputError> {
    let abs = if dir.is_absolute() {
        dir.to_path_buf()
    } else {
        std::env::current_dir()
            .map_err(|source| OutputError::Write {
                path: dir.to_path_buf(),
                source,
            })?
            .join(dir)
    };
    let abs = resolved(&abs).unwrap_or(abs);
    if abs.file_name().is_none() {
        return Err(OutputError::NotAnOutputDir {
            dir: dir.to_path_buf(),
            reason: "is a root directory".into(),
        });
    }
    if let Ok(cwd) = std::env::current_dir().and_then(fs::canonicalize)
        && cwd.starts_with(&abs)
    {
        return Err(OutputError::NotAnOutputDir {
            dir: dir.to_path_buf(),
            reason: "is the current directory (or holds it): write the report into a subdirectory, e.g. --out report"
                .into(),
        });
    }
    // A dangling symbolic link, or a path under a file, cannot become a directory.
    if !abs.exists() && fs::symlink_metadata(&abs).is_ok() {
        return Err(OutputError::NotAnOutputDir {
            dir: dir.to_path_buf(),
            reason: "is a symbolic link to nothing".into(),
        });
    }
    if let Some(file) = abs.ancestors().skip(1).find(|a| a.exists()).filter(|a| !a.is_dir()) {
        return Err(OutputError::NotAnOutputDir {
            dir: dir.to_path_buf(),
            reason: format!("lies under the file {}", file.display()),
        });
    }
    let mut owned = Vec::new();
    if abs.exists() {
        if !abs.is_dir() {
            return Err(OutputError::NotAnOutputDir {
                dir: dir.to_path_buf(),
                reason: "is a file".into(),
            });
        }
        owned = read_manifest(&abs);
        let names: Vec<&str> = owned.iter().map(|o| o.path.as_str()).collect();
        // Every file, in subdirectories too, must be one the manifest lists (or lie in a
        // directory it lists whole): a file a user added to `inputs/` is not spinbal's to
        // replace.
        let foreign: Vec<String> = fs::read_dir(&abs)
            .map_err(|source| OutputError::Write {
                path: dir.to_path_buf(),
                source,
            })?
            .flatten()
            .map(|e| e.file_name().to_string_lossy().to_string())
            .filter(|n| n != SET_MANIFEST && !names.contains(&n.as_str()))
            .flat_map(|n| files_under(&abs, &n))
            .filter(|f| !names.contains(&f.as_str()))
            .collect();
        if !foreign.is_empty() {
            return Err(OutputError::NotAnOutputDir {
                dir: dir.to_path_buf(),
                reason: format!(
                    "holds files spinbal did not write ({}): choose a new or empty output directory",
                    foreign.join(", ")
                ),
            });
        }
        let changed = changed_since_written(&abs, &owned);
        if !changed.is_empty() {
            return Err(OutputError::ChangedSinceWritten {
                dir: dir.to_path_buf(),
                files: changed.join(", "),
            });
        }
    }
    Ok((abs, owned))
}

/// Writes a set of files into `dir` so that it appears whole or not at all: the set
/// is built in a fresh temporary directory beside `dir`, synced, then swapped in by
/// one atomic `renameat2(RENAME_EXCHANGE)` (two renames where that is unsupported),
/// and the old set removed. A kill at any point leaves either the old set or the new
/// one at `dir` (and at worst a hidden `.NAME.new-*`/`.NAME.old-*` directory beside
/// it, removed or restored by the next run); an error removes the temporary
/// directory. File names may contain `/` (a subdirectory of the set). `dir` must be
/// new, empty, or a set spinbal wrote (listed in [`SET_MANIFEST`]). The new set replaces
/// the earlier one whole, except its top-level entries named in `keep`, which are carried
/// over unless the new set writes them (the demo's `inputs/` under the report made from
/// them): a report of a trim over a design report does not leave the design's front
/// figure beside it.
pub fn write_set_atomic(dir: &Path, files: &[(String, Vec<u8>)], keep: &[&str]) -> Result<(), OutputError> {
    let err = |path: &Path| {
        let path = path.to_path_buf();
        move |source| OutputError::Write { path, source }
    };
    // Repair a set interrupted mid-swap first, so its files count as spinbal's.
    if let Some(abs) = std::env::current_dir().ok().map(|c| c.join(dir))
        && let (Some(parent), Some(name)) = (abs.parent(), abs.file_name().and_then(|n| n.to_str()))
    {
        clean_stale(parent, name);
    }
    let (abs, owned) = set_target(dir)?;
    let parent = abs.parent().unwrap_or(Path::new("/")).to_path_buf();
    fs::create_dir_all(&parent).map_err(err(&parent))?;
    let name = abs.file_name().and_then(|n| n.to_str()).unwrap_or("out").to_string();
    let tmp = parent.join(format!(".{name}.new-{}", std::process::id()));
    let old = parent.join(format!(".{name}.old-{}", std::process::id()));
    let top = |f: &str| f.split('/').next().unwrap_or(f).to_string();
    let mut manifest: Vec<Owned> = files
        .iter()
        .map(|(f, bytes)| Owned {
            path: f.clone(),
            sha256: Some(sha256_hex(bytes)),
        })
        .collect();
    let result = (|| {
        fs::create_dir(&tmp).map_err(err(&tmp))?;
        // The earlier set's entries to keep that it owns and the new set does not write.
        for &n in keep {
            let ours = owned.iter().any(|f| top(&f.path) == n);
            if ours && !files.iter().any(|(f, _)| top(f) == n) && abs.join(n).exists() {
                copy_all(&abs.join(n), &tmp.join(n)).map_err(err(&abs.join(n)))?;
                for f in files_under(&tmp, n).into_iter().filter(|f| !tmp.join(f).is_dir()) {
                    let bytes = fs::read(tmp.join(&f)).map_err(err(&dir.join(&f)))?;
                    manifest.push(Owned {
                        path: f,
                        sha256: Some(sha256_hex(&bytes)),
                    });
                }
            }
        }
        let listing = manifest_text(manifest);
        for (f, bytes) in files
            .iter()
            .chain(std::iter::once(&(SET_MANIFEST.to_string(), listing)))
        {
            let p = tmp.join(f);
            if let Some(d) = p.parent() {
                fs::create_dir_all(d).map_err(err(d))?;
            }
            let mut out = fs::File::create(&p).map_err(err(&dir.join(f)))?;
            no_space_fault(f).map_err(err(&dir.join(f)))?;
            out.write_all(bytes).map_err(err(&dir.join(f)))?;
            out.sync_all().map_err(err(&dir.join(f)))?;
        }
        if let Ok(d) = fs::File::open(&tmp) {
            let _ = d.sync_all();
        }
        fault_point("set built");
        if abs.exists() && exchange(&tmp, &abs) {
            // `tmp` now holds the old set; it is removed below.
            fault_point("set swapped");
            return Ok(());
        }
        if abs.exists() {
            fs::rename(&abs, &old).map_err(err(dir))?;
        }
        fault_point("old set moved aside");
        if let Err(e) = fs::rename(&tmp, &abs) {
            // Put the old set back before reporting.
            let _ = fs::rename(&old, &abs);
            return Err(err(dir)(e));
        }
        Ok(())
    })();
    let _ = fs::remove_dir_all(&tmp);
    let _ = fs::remove_dir_all(&old);
    if let Ok(d) = fs::File::open(&parent) {
        let _ = d.sync_all();
    }
    result
}

/// Adds one file to the set spinbal wrote at `dir` (the report's PDF, printed from the
/// set's HTML; the demo's lab series; `name` may contain `/`): the manifest is
/// rewritten first with the file's hash, then the file written, each atomically, so that a kill between them leaves a manifest naming a
/// missing file (harmless) rather than a file no manifest owns. Refused like
/// [`write_set_atomic`] when `dir` is not such a set or a file in it was changed.
pub fn add_to_set(dir: &Path, name: &str, bytes: &[u8]) -> Result<(), OutputError> {
    let (abs, mut owned) = set_target(dir)?;
    let err = |path: PathBuf| move |source| OutputError::Write { path, source };
    // A name with `/` lies in a subdirectory of the set, made here (after the check,
    // which counts an empty directory no manifest owns as foreign).
    if let Some(sub) = abs.join(name).parent() {
        fs::create_dir_all(sub).map_err(err(dir.join(name)))?;
    }
    owned.retain(|o| o.path != name);
    owned.push(Owned {
        path: name.to_string(),
        sha256: Some(sha256_hex(bytes)),
    });
    super::write_atomic(&abs.join(SET_MANIFEST), &manifest_text(owned)).map_err(err(dir.join(SET_MANIFEST)))?;
    super::write_atomic(&abs.join(name), bytes).map_err(err(dir.join(name)))
}

/// Fault injection for the kill-at-every-step tests: with `SPINBAL_FAULT_AT=<point>`
/// in the environment the process dies (SIGKILL-like abort, no cleanup) there.
fn fault_point(point: &str) {
    if std::env::var("SPINBAL_FAULT_AT").is_ok_and(|p| p == point) {
        std::process::abort();
    }
}

/// Fault injection for the full-disk test: with `SPINBAL_FAULT_AT=no-space:<file>` the
/// write of that file of a set fails as a full disk does (ENOSPC), with no mount or
/// privilege needed to provoke it.
fn no_space_fault(file: &str) -> io::Result<()> {
    match std::env::var("SPINBAL_FAULT_AT") {
        Ok(p) if p.strip_prefix("no-space:") == Some(file) => Err(io::Error::from_raw_os_error(libc::ENOSPC)),
        _ => Ok(()),
    }
}

/// Copies a file, or a directory recursively (the entries of an output directory that
/// are not part of the new set are kept).
fn copy_all(from: &Path, to: &Path) -> io::Result<()> {
    if fs::symlink_metadata(from)?.is_dir() {
        fs::create_dir(to)?;
        for e in fs::read_dir(from)?.flatten() {
            copy_all(&e.path(), &to.join(e.file_name()))?;
        }
        Ok(())
    } else {
        fs::copy(from, to).map(|_| ())
    }
}

/// Swaps two directories in one atomic step (Linux `renameat2(RENAME_EXCHANGE)`), so
/// no instant exists at which `b` is missing; false where unsupported (the caller
/// then falls back to two renames, and [`clean_stale`] repairs an interrupted one).
#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> bool {
    use std::os::unix::ffi::OsStrExt;
    let (Ok(ca), Ok(cb)) = (
        std::ffi::CString::new(a.as_os_str().as_bytes()),
        std::ffi::CString::new(b.as_os_str().as_bytes()),
    ) else {
        return false;
    };
    // SAFETY: both arguments are valid NUL-terminated paths that outlive the call;
    // renameat2 only reads them.
    let rc = unsafe {
        libc::renameat2(
            libc::AT_FDCWD,
            ca.as_ptr(),
            libc::AT_FDCWD,
            cb.as_ptr(),
            libc::RENAME_EXCHANGE,
        )
    };
    rc == 0
}

#[cfg(not(target_os = "linux"))]
fn exchange(_a: &Path, _b: &Path) -> bool {
    false
}

/// Removes `.NAME.new-*` / `.NAME.old-*` left by a killed earlier run. An `.old-*`
/// whose target is missing is the previous set interrupted mid-swap: restore it.
fn clean_stale(parent: &Path, name: &str) {
    let Ok(entries) = fs::read_dir(parent) else { return };
    for e in entries.flatten() {
        let n = e.file_name().to_string_lossy().to_string();
        if n.starts_with(&format!(".{name}.old-")) {
            let target = parent.join(name);
            if !target.exists() {
                let _ = fs::rename(e.path(), &target);
            } else {
                let _ = fs::remove_dir_all(e.path());
            }
        } else if n.starts_with(&format!(".{name}.new-")) {
            let _ = fs::remove_dir_all(e.path());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_manifest_line_is_sha256sum_s_or_a_bare_path() {
        let h = sha256_hex(b"abc");
        assert_eq!(h, "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
        let hashed = Owned::parse(&format!("{h}  inputs/a b.toml")).unwrap();
        assert_eq!(hashed.path, "inputs/a b.toml");
        assert_eq!(hashed.sha256.as_deref(), Some(h.as_str()));
        assert_eq!(Owned::parse(&hashed.line()), Some(hashed));
        let bare = Owned::parse("inputs\r").unwrap();
        assert_eq!((bare.path.as_str(), bare.sha256), ("inputs", None));
        assert_eq!(Owned::parse(""), None);
    }

    #[test]
    fn a_changed_file_is_named_and_a_missing_or_bare_one_is_not() {
        let d = tempfile::tempdir().unwrap();
        let files = [
            ("a.csv".to_string(), b"1\n".to_vec()),
            ("b.md".to_string(), b"2\n".to_vec()),
        ];
        let set = d.path().join("set");
        write_set_atomic(&set, &files, &[]).unwrap();
        std::fs::write(set.join("a.csv"), "1,JH\n").unwrap();
        std::fs::remove_file(set.join("b.md")).unwrap();
        let e = write_set_atomic(&set, &files, &[]).unwrap_err();
        assert!(
            matches!(&e, OutputError::ChangedSinceWritten { files, .. } if files == "a.csv"),
            "{e}"
        );
        // An empty directory the user made is theirs; a link is never followed.
        std::fs::create_dir(set.join("mine")).unwrap();
        let e = write_set_atomic(&set, &files, &[]).unwrap_err();
        assert!(e.to_string().contains("mine"), "{e}");
        std::fs::remove_dir(set.join("mine")).unwrap();
        std::os::unix::fs::symlink("/", set.join("root")).unwrap();
        let e = write_set_atomic(&set, &files, &[]).unwrap_err();
        assert!(e.to_string().contains("(root)"), "{e}");
        std::fs::remove_file(set.join("root")).unwrap();
        // A manifest of paths alone owns by name.
        std::fs::write(set.join(SET_MANIFEST), "a.csv\nb.md\n").unwrap();
        write_set_atomic(&set, &files, &[]).unwrap();
        assert_eq!(std::fs::read(set.join("a.csv")).unwrap(), b"1\n");
    }
}
