//! Opening the lab database: the schema, its migrations and the settings that make
//! concurrent and interrupted records safe (docs/lab.md, "Reliability").
//!
//! The schema version is SQLite's `PRAGMA user_version`; [`MIGRATIONS`]`[v - 1]` takes
//! a database from version v − 1 to v. A record opens the database for writing and
//! migrates an older one in one transaction; a read ([`Access::Read`]) opens it
//! read-only and never writes (every version's tables hold what the views read). A
//! database newer than [`SCHEMA_VERSION`] is refused before anything is written.

use super::LabError;
use rusqlite::{Connection, OpenFlags, TransactionBehavior};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The schema version this spinbal writes.
pub const SCHEMA_VERSION: i64 = 2;

/// `PRAGMA application_id`: "SPLB", so a SQLite file of another program is told apart.
const APPLICATION_ID: i64 = 0x5350_4C42;

/// Version 1: sessions (one row per version), their files and tares, the events of
/// each payload's lineage, and who wrote the schema.
const V1: &str = "
CREATE TABLE lab_meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE session (
    id INTEGER PRIMARY KEY,
    key TEXT NOT NULL,
    version INTEGER NOT NULL,
    name TEXT NOT NULL,
    payload TEXT NOT NULL,
    date TEXT NOT NULL,
    operator TEXT NOT NULL,
    checked_by TEXT,
    pendulum_id TEXT,
    timer_id TEXT,
    certificate TEXT,
    certificate_due TEXT,
    calibration_inertia_kg_m2 REAL,
    calibration_inertia_u_kg_m2 REAL,
    stiffness_calibrated INTEGER NOT NULL,
    stiffness_nm_per_rad REAL,
    stiffness_u_nm_per_rad REAL,
    empty_table_kg_m2 REAL,
    empty_table_u_kg_m2 REAL,
    mass_kg REAL,
    mass_u_kg REAL,
    com_m TEXT NOT NULL,
    inertia TEXT NOT NULL,
    spinbal_version TEXT NOT NULL,
    build_id TEXT NOT NULL,
    files_sha256 TEXT NOT NULL,
    recorded_at TEXT NOT NULL,
    UNIQUE (key, version)
);
CREATE TABLE session_file (
    session_id INTEGER NOT NULL REFERENCES session(id),
    role TEXT NOT NULL,
    path TEXT NOT NULL,
    sha256 TEXT NOT NULL,
    PRIMARY KEY (session_id, role)
);
CREATE TABLE tare (
    session_id INTEGER NOT NULL REFERENCES session(id),
    fixture TEXT NOT NULL,
    inertia_kg_m2 REAL,
    u_kg_m2 REAL,
    PRIMARY KEY (session_id, fixture)
);
CREATE TABLE event (
    id INTEGER PRIMARY KEY,
    payload TEXT NOT NULL,
    kind TEXT NOT NULL CHECK (kind IN ('measure', 'balance', 'report', 'verify')),
    at TEXT NOT NULL,
    session_id INTEGER REFERENCES session(id),
    session_name TEXT NOT NULL,
    operator TEXT NOT NULL,
    summary TEXT NOT NULL,
    detail TEXT NOT NULL,
    spinbal_version TEXT NOT NULL,
    build_id TEXT NOT NULL,
    recorded_at TEXT NOT NULL
);
";

/// Version 2: the records become append-only (an amendment is a new version, never an
/// edit) and the history queries get their indexes.
const V2: &str = "
CREATE INDEX session_by_key ON session (key, version);
CREATE INDEX event_by_payload ON event (payload, at);
CREATE TRIGGER session_no_update BEFORE UPDATE ON session
    BEGIN SELECT RAISE(ABORT, 'lab records are append-only: an amendment is a new version'); END;
CREATE TRIGGER session_no_delete BEFORE DELETE ON session
    BEGIN SELECT RAISE(ABORT, 'lab records are append-only'); END;
CREATE TRIGGER session_file_no_update BEFORE UPDATE ON session_file
    BEGIN SELECT RAISE(ABORT, 'lab records are append-only'); END;
CREATE TRIGGER session_file_no_delete BEFORE DELETE ON session_file
    BEGIN SELECT RAISE(ABORT, 'lab records are append-only'); END;
CREATE TRIGGER tare_no_update BEFORE UPDATE ON tare
    BEGIN SELECT RAISE(ABORT, 'lab records are append-only'); END;
CREATE TRIGGER tare_no_delete BEFORE DELETE ON tare
    BEGIN SELECT RAISE(ABORT, 'lab records are append-only'); END;
CREATE TRIGGER event_no_update BEFORE UPDATE ON event
    BEGIN SELECT RAISE(ABORT, 'lab records are append-only'); END;
CREATE TRIGGER event_no_delete BEFORE DELETE ON event
    BEGIN SELECT RAISE(ABORT, 'lab records are append-only'); END;
";

/// The schema steps: `MIGRATIONS[v - 1]` takes version v − 1 to v.
pub const MIGRATIONS: [&str; SCHEMA_VERSION as usize] = [V1, V2];

/// How long a record waits for another process's transaction before giving up.
// NOTE: a record's transaction takes milliseconds; 30 s covers a slow disk or a backup
// and is still a bounded wait for a technician.
const BUSY_TIMEOUT: Duration = Duration::from_secs(30);

/// What a command does with the database.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    /// Read only: the file must exist; nothing is written, not even a migration.
    Read,
    /// Record: created when missing, migrated when older.
    Record,
}

/// An open lab database.
pub struct Lab {
    pub(crate) conn: Connection,
    pub(crate) path: PathBuf,
    /// The file did not exist and was created by this open.
    pub created: bool,
    /// The schema version found when it was older than [`SCHEMA_VERSION`] and migrated.
    pub migrated_from: Option<i64>,
}

/// Maps a SQLite failure to the error a user can act on.
pub(crate) fn sqlite_err(path: &Path, what: &str, e: rusqlite::Error) -> LabError {
    use rusqlite::ErrorCode;
    match e.sqlite_error_code() {
        Some(ErrorCode::ReadOnly) => LabError::ReadOnly {
            path: path.to_path_buf(),
        },
        Some(ErrorCode::NotADatabase | ErrorCode::DatabaseCorrupt) => LabError::Corrupt {
            path: path.to_path_buf(),
            message: e.to_string(),
        },
        _ => LabError::Sqlite {
            path: path.to_path_buf(),
            what: what.to_string(),
            source: e,
        },
    }
}

impl Lab {
    /// Opens (and for [`Access::Record`] creates or migrates) the database at `path`.
    pub fn open(path: &Path, access: Access) -> Result<Lab, LabError> {
        let exists = match std::fs::metadata(path) {
            Ok(m) if m.is_dir() => {
                return Err(LabError::NotAFile {
                    path: path.to_path_buf(),
                });
            }
            // NOTE: the permission bits, not a write attempt: as root a write to a
            // read-only file would succeed, and a read-only file says "do not change".
            Ok(m) if m.permissions().readonly() && access == Access::Record => {
                return Err(LabError::ReadOnly {
                    path: path.to_path_buf(),
                });
            }
            Ok(_) => true,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => false,
            Err(source) => {
                return Err(LabError::File {
                    path: path.to_path_buf(),
                    what: "cannot read",
                    source,
                });
            }
        };
        if !exists && access == Access::Read {
            return Err(LabError::Missing {
                path: path.to_path_buf(),
            });
        }
        let flags = match access {
            Access::Read => OpenFlags::SQLITE_OPEN_READ_ONLY,
            Access::Record => OpenFlags::SQLITE_OPEN_READ_WRITE | OpenFlags::SQLITE_OPEN_CREATE,
        } | OpenFlags::SQLITE_OPEN_NO_MUTEX;
        let conn = Connection::open_with_flags(path, flags).map_err(|e| {
            if !exists && e.sqlite_error_code() == Some(rusqlite::ErrorCode::CannotOpen) {
                LabError::CannotCreate {
                    path: path.to_path_buf(),
                }
            } else {
                sqlite_err(path, "cannot open", e)
            }
        })?;
        conn.busy_timeout(BUSY_TIMEOUT)
            .map_err(|e| sqlite_err(path, "cannot set the busy timeout", e))?;
        let mut lab = Lab {
            conn,
            path: path.to_path_buf(),
            created: !exists,
            migrated_from: None,
        };
        // Reading the header first: a file that is not SQLite fails here, before any
        // setting below could write to it.
        let version = match lab.check_kind() {
            Err(e) if access == Access::Read && needs_its_index(&e) => {
                lab.conn = open_immutable(path)?;
                lab.check_kind()?
            }
            other => other?,
        };
        if version > SCHEMA_VERSION {
            return Err(LabError::Newer {
                path: path.to_path_buf(),
                found: version,
                known: SCHEMA_VERSION,
                version: env!("CARGO_PKG_VERSION"),
                written_by: lab.meta("written_by").unwrap_or_else(|| "an unknown spinbal".into()),
            });
        }
        if access == Access::Read && version == 0 {
            return Err(LabError::Corrupt {
                path: path.to_path_buf(),
                message: "an empty file, no lab schema: create the database with `spinbal lab init`".into(),
            });
        }
        let set = |sql: &str| {
            lab.conn
                .execute_batch(sql)
                .map_err(|e| sqlite_err(path, "cannot configure", e))
        };
        // NOTE: foreign keys keep tares, files and events tied to a session row; FULL
        // synchronous makes a committed record survive a power cut, not only a crash
        // (a record is a few rows: the extra fsync costs nothing a technician sees).
        set("PRAGMA foreign_keys = ON; PRAGMA synchronous = FULL;")?;
        if access == Access::Record {
            lab.check_integrity()?;
            if version < SCHEMA_VERSION {
                lab.migrate(version)?;
            }
        }
        Ok(lab)
    }

    /// The database file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The schema version of the open database.
    pub fn schema_version(&self) -> Result<i64, LabError> {
        self.conn
            .pragma_query_value(None, "user_version", |r| r.get(0))
            .map_err(|e| sqlite_err(&self.path, "cannot read the schema version", e))
    }

    /// Reads the schema version and checks the file is this program's: version 0 only
    /// for a database without tables, and then the application id of spinbal.
    fn check_kind(&self) -> Result<i64, LabError> {
        // NOTE: one read transaction, so the version and the schema are read from one
        // snapshot: a process creating the database meanwhile would otherwise show an
        // empty version beside its new tables ("a database of another program").
        self.conn
            .execute_batch("BEGIN")
            .map_err(|e| sqlite_err(&self.path, "cannot read the schema", e))?;
        let kind = self.check_kind_in_snapshot();
        let _ = self.conn.execute_batch("COMMIT");
        kind
    }

    fn check_kind_in_snapshot(&self) -> Result<i64, LabError> {
        let version = self.schema_version()?;
        let corrupt = |message: String| LabError::Corrupt {
            path: self.path.clone(),
            message,
        };
        let app: i64 = self
            .conn
            .pragma_query_value(None, "application_id", |r| r.get(0))
            .map_err(|e| sqlite_err(&self.path, "cannot read the application id", e))?;
        if version == 0 {
            let tables: i64 = self
                .conn
                .query_row("SELECT count(*) FROM sqlite_master", [], |r| r.get(0))
                .map_err(|e| sqlite_err(&self.path, "cannot read the schema", e))?;
            if tables > 0 {
                return Err(corrupt("a SQLite database of another program".into()));
            }
        } else if app != APPLICATION_ID {
            return Err(corrupt(format!("SQLite application id {app:#x}, not spinbal's")));
        }
        Ok(version)
    }

    /// `PRAGMA quick_check` before a record: damage in a page the record would not
    /// read is found before anything is written beside it.
    // NOTE: quick_check reads every page once (milliseconds for a lab's few MB) but
    // skips the index cross-checks of integrity_check.
    fn check_integrity(&self) -> Result<(), LabError> {
        let result: String = self
            .conn
            .query_row("PRAGMA quick_check", [], |r| r.get(0))
            .map_err(|e| sqlite_err(&self.path, "cannot check the database", e))?;
        if result != "ok" {
            return Err(LabError::Corrupt {
                path: self.path.clone(),
                message: format!("quick_check: {}", result.replace('\n', "; ")),
            });
        }
        Ok(())
    }

    /// A `lab_meta` value (None when the table or the key is absent).
    fn meta(&self, key: &str) -> Option<String> {
        self.conn
            .query_row("SELECT value FROM lab_meta WHERE key = ?1", [key], |r| r.get(0))
            .ok()
    }

    /// Brings the schema from `found` to [`SCHEMA_VERSION`] in one transaction; a
    /// process that migrated meanwhile leaves nothing to do.
    fn migrate(&mut self, found: i64) -> Result<(), LabError> {
        let owned = self.path.clone();
        let path = owned.as_path();
        let err = |what: &'static str| move |e| sqlite_err(path, what, e);
        if found == 0 {
            // NOTE: WAL: readers never block the writer and a record is one append to
            // the log, so two technicians recording at once both land (one waits for
            // the other's commit) and a process killed mid-record leaves the last
            // commit. It is a property of the file, set once, outside a transaction.
            // NOTE: the switch takes an exclusive lock and SQLite does not wait for it
            // through the busy handler: a second process creating the same database
            // retries until the first has switched (then it is a no-op) or the timeout.
            let deadline = std::time::Instant::now() + BUSY_TIMEOUT;
            let mode: String = loop {
                match self.conn.query_row("PRAGMA journal_mode = WAL", [], |r| r.get(0)) {
                    Err(e)
                        if matches!(
                            e.sqlite_error_code(),
                            Some(rusqlite::ErrorCode::DatabaseBusy | rusqlite::ErrorCode::DatabaseLocked)
                        ) && std::time::Instant::now() < deadline =>
                    {
                        std::thread::sleep(Duration::from_millis(20));
                    }
                    r => break r.map_err(err("cannot switch to WAL mode"))?,
                }
            };
            if !mode.eq_ignore_ascii_case("wal") {
                return Err(LabError::NoWal {
                    path: self.path.clone(),
                    mode,
                });
            }
        }
        let tx = self
            .conn
            .transaction_with_behavior(TransactionBehavior::Immediate)
            .map_err(err("cannot start the migration"))?;
        let now: i64 = tx
            .pragma_query_value(None, "user_version", |r| r.get(0))
            .map_err(err("cannot read the schema version"))?;
        if now >= SCHEMA_VERSION {
            return Ok(());
        }
        for (i, step) in MIGRATIONS.iter().enumerate().skip(now as usize) {
            tx.execute_batch(step).map_err(err("cannot migrate the schema"))?;
            tx.pragma_update(None, "user_version", i as i64 + 1)
                .map_err(err("cannot set the schema version"))?;
        }
        tx.pragma_update(None, "application_id", APPLICATION_ID)
            .map_err(err("cannot set the application id"))?;
        tx.execute(
            "INSERT OR REPLACE INTO lab_meta (key, value) VALUES ('written_by', ?1)",
            [format!("spinbal {}", env!("CARGO_PKG_VERSION"))],
        )
        .map_err(err("cannot record the writer"))?;
        tx.commit().map_err(err("cannot commit the migration"))?;
        if found > 0 {
            self.migrated_from = Some(found);
        }
        Ok(())
    }

    /// Runs `f` in one write transaction, committed only when `f` succeeds: a record
    /// lands whole or not at all.
    pub(crate) fn write<T>(
        &mut self,
        f: impl FnOnce(&rusqlite::Transaction, &Path) -> Result<T, LabError>,
    ) -> Result<T, LabError> {
        let path = self.path.clone();
        // NOTE: IMMEDIATE takes the write lock first: a deferred transaction that reads
        // and then writes could fail with "busy" at once instead of waiting its turn.
        let tx = self
            .conn
            .transaction_with_behavior(TransactionBehavior::Immediate)
            .map_err(|e| sqlite_err(&path, "cannot start the record", e))?;
        let out = f(&tx, &path)?;
        hold_for_tests();
        tx.commit()
            .map_err(|e| sqlite_err(&path, "cannot commit the record", e))?;
        Ok(out)
    }

    /// Writes a consistent copy of the database to `dest` (SQLite's online backup,
    /// one step under one read transaction, so a concurrent record is either wholly in
    /// the copy or not at all), checked, then moved into place.
    pub fn backup(&self, dest: &Path) -> Result<(), LabError> {
        let replaced = self.backup_target(dest)?;
        let dir = match dest.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        // NOTE: created as any new file is (0666 less the umask), not tempfile's 0600;
        // a backup that replaces an earlier one takes that one's mode below.
        let tmp = tempfile::Builder::new()
            .prefix(".spinbal-backup-")
            .permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666))
            .tempfile_in(dir)
            .map_err(|e| LabError::File {
                path: dest.to_path_buf(),
                what: "cannot create the copy beside it",
                source: without_path(e),
            })?;
        let derr = |what: &'static str| {
            let d = dest.to_path_buf();
            move |e| sqlite_err(&d, what, e)
        };
        {
            let mut to = Connection::open(tmp.path()).map_err(derr("cannot open the copy"))?;
            {
                let b = rusqlite::backup::Backup::new(&self.conn, &mut to).map_err(derr("cannot start the backup"))?;
                b.run_to_completion(i32::MAX, Duration::from_millis(20), None)
                    .map_err(|e| sqlite_err(&self.path, "cannot copy", e))?;
            }
            let check: String = to
                .query_row("PRAGMA integrity_check", [], |r| r.get(0))
                .map_err(derr("cannot check the copy"))?;
            if check != "ok" {
                return Err(LabError::Corrupt {
                    path: dest.to_path_buf(),
                    message: format!("the copy fails its integrity check: {check}"),
                });
            }
            // The copy is a WAL database whose log is now empty: folded into the file
            // so that the one file is the whole backup.
            to.execute_batch("PRAGMA wal_checkpoint(TRUNCATE);")
                .map_err(derr("cannot finish the copy"))?;
        }
        if let Some(permissions) = replaced {
            tmp.as_file()
                .set_permissions(permissions)
                .map_err(|source| LabError::File {
                    path: dest.to_path_buf(),
                    what: "cannot keep the earlier backup's permissions",
                    source,
                })?;
        }
        tmp.as_file().sync_all().map_err(|source| LabError::File {
            path: dest.to_path_buf(),
            what: "cannot flush the copy",
            source,
        })?;
        tmp.persist(dest).map_err(|e| LabError::File {
            path: dest.to_path_buf(),
            what: "cannot move the copy into place",
            source: without_path(e.error),
        })?;
        Ok(())
    }

    /// Checks that `dest` may take a backup: not the database itself nor one of its
    /// companion files, and either new or an earlier spinbal lab database (whose
    /// permissions the backup keeps, returned). Nothing is written.
    fn backup_target(&self, dest: &Path) -> Result<Option<std::fs::Permissions>, LabError> {
        let path = dest.to_path_buf();
        if let (Some(to), Ok(db)) = (resolved(dest), std::fs::canonicalize(&self.path)) {
            if to == db {
                return Err(LabError::BackupOntoItself { path });
            }
            for (suffix, what) in [
                ("-wal", "write-ahead log"),
                ("-shm", "shared-memory index"),
                ("-journal", "rollback journal"),
            ] {
                let mut companion = db.clone().into_os_string();
                companion.push(suffix);
                if to.as_os_str() == companion {
                    return Err(LabError::BackupOntoCompanion { path, what });
                }
            }
        }
        let meta = match std::fs::metadata(dest) {
            Ok(m) => m,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(source) => {
                return Err(LabError::File {
                    path,
                    what: "cannot read",
                    source,
                });
            }
        };
        if meta.is_dir() {
            return Err(LabError::NotAFile { path });
        }
        match Lab::open(dest, Access::Read) {
            Ok(_) => Ok(Some(meta.permissions())),
            Err(e) => Err(LabError::BackupOverForeign {
                path,
                message: match e {
                    LabError::Corrupt { message, .. } => message,
                    other => other.to_string(),
                },
            }),
        }
    }
}

/// Whether a read failed because SQLite could not create the write-ahead log's index
/// (`-shm`) beside the database: a directory the reader cannot write to.
fn needs_its_index(e: &LabError) -> bool {
    match e {
        LabError::ReadOnly { .. } => true,
        LabError::Sqlite { source, .. } => source.sqlite_error_code() == Some(rusqlite::ErrorCode::CannotOpen),
        _ => false,
    }
}

/// The database opened read-only as immutable (SQLite then needs no `-shm` beside it):
/// only when no write-ahead log holds records not yet merged into the file, which an
/// immutable reader would not see. In a directory the reader cannot write to, no
/// writer without the same rights can add any.
fn open_immutable(path: &Path) -> Result<Connection, LabError> {
    let mut log = path.as_os_str().to_owned();
    log.push("-wal");
    if std::fs::metadata(&log).is_ok_and(|m| m.len() > 0) {
        return Err(LabError::UnmergedLog {
            path: path.to_path_buf(),
        });
    }
    let uri = format!("file:{}?immutable=1", uri_path(path));
    let flags = OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_URI | OpenFlags::SQLITE_OPEN_NO_MUTEX;
    Connection::open_with_flags(uri, flags).map_err(|e| sqlite_err(path, "cannot open", e))
}

/// `path` percent-encoded for a `file:` URI (RFC 3986: every byte but the unreserved
/// ones and `/`).
fn uri_path(path: &Path) -> String {
    use std::os::unix::ffi::OsStrExt;
    path.as_os_str()
        .as_bytes()
        .iter()
        .map(|&b| match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'.' | b'_' | b'~' | b'/' => (b as char).to_string(),
            _ => format!("%{b:02X}"),
        })
        .collect()
}

/// `path` with its directory resolved (the file itself need not exist); `None` when
/// the directory does not exist.
fn resolved(path: &Path) -> Option<std::path::PathBuf> {
    if let Ok(p) = std::fs::canonicalize(path) {
        return Some(p);
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    Some(std::fs::canonicalize(dir).ok()?.join(path.file_name()?))
}

/// The OS error of `e` without the temporary file's path `tempfile` adds to it (the
/// message names the backup's own path instead).
fn without_path(e: std::io::Error) -> std::io::Error {
    let text = e.to_string();
    match text.split_once(" at path \"") {
        Some((message, _)) => std::io::Error::new(e.kind(), message.to_string()),
        None => e,
    }
}

/// `SPINBAL_LAB_HOLD_MS`: holds every record's transaction open this long before its
/// commit, so the reliability tests can kill a process mid-record or overlap two
/// records deterministically (docs/lab.md). Unset, it does nothing.
fn hold_for_tests() {
    if let Some(ms) = std::env::var("SPINBAL_LAB_HOLD_MS")
        .ok()
        .and_then(|v| v.parse::<u64>().ok())
    {
        eprintln!("lab: holding the record's transaction open for {ms} ms (SPINBAL_LAB_HOLD_MS)");
        std::thread::sleep(Duration::from_millis(ms));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_new_database_gets_the_whole_schema_in_wal_mode() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("lab.db");
        let lab = Lab::open(&p, Access::Record).unwrap();
        assert!(lab.created);
        assert_eq!(lab.schema_version().unwrap(), SCHEMA_VERSION);
        let mode: String = lab.conn.query_row("PRAGMA journal_mode", [], |r| r.get(0)).unwrap();
        assert_eq!(mode, "wal");
        drop(lab);
        let again = Lab::open(&p, Access::Record).unwrap();
        assert!(!again.created);
        assert_eq!(again.migrated_from, None);
    }

    #[test]
    fn a_version_1_database_is_migrated_and_keeps_its_rows() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("lab.db");
        {
            let c = Connection::open(&p).unwrap();
            c.execute_batch(V1).unwrap();
            c.execute_batch(&format!(
                "PRAGMA user_version = 1; PRAGMA application_id = {APPLICATION_ID};
                 INSERT INTO event (payload, kind, at, session_name, operator, summary, detail,
                                    spinbal_version, build_id, recorded_at)
                 VALUES ('SN-1', 'balance', '2026-01-02', 's', 'op', 'x', '{{}}', '0.0.1', 'old', 'now');"
            ))
            .unwrap();
        }
        // A read leaves an older file as it is.
        let r = Lab::open(&p, Access::Read).unwrap();
        assert_eq!(r.schema_version().unwrap(), 1);
        drop(r);
        let lab = Lab::open(&p, Access::Record).unwrap();
        assert_eq!(lab.migrated_from, Some(1));
        assert_eq!(lab.schema_version().unwrap(), SCHEMA_VERSION);
        let n: i64 = lab
            .conn
            .query_row("SELECT count(*) FROM event", [], |r| r.get(0))
            .unwrap();
        assert_eq!(n, 1);
        let e = lab.conn.execute("DELETE FROM event", []).unwrap_err();
        assert!(e.to_string().contains("append-only"), "{e}");
    }

    #[test]
    fn a_newer_database_is_refused_and_left_alone() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("lab.db");
        drop(Lab::open(&p, Access::Record).unwrap());
        {
            let c = Connection::open(&p).unwrap();
            c.execute_batch("PRAGMA user_version = 99; UPDATE lab_meta SET value = 'spinbal 9.0.0';")
                .unwrap_or_else(|_| c.execute_batch("PRAGMA user_version = 99;").unwrap());
        }
        let before = std::fs::read(&p).unwrap();
        for access in [Access::Read, Access::Record] {
            let Err(e) = Lab::open(&p, access) else {
                panic!("a newer schema must be refused")
            };
            let msg = e.to_string();
            assert!(matches!(e, LabError::Newer { found: 99, .. }), "{msg}");
            assert!(
                msg.contains("schema version 99") && msg.contains("newer spinbal"),
                "{msg}"
            );
        }
        assert_eq!(std::fs::read(&p).unwrap(), before);
    }

    #[test]
    fn a_file_that_is_not_a_database_is_refused_untouched() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("lab.db");
        let junk = b"this is not a SQLite database, it is a text file of the lab\n".repeat(200);
        std::fs::write(&p, &junk).unwrap();
        for access in [Access::Read, Access::Record] {
            let Err(e) = Lab::open(&p, access) else {
                panic!("junk must be refused")
            };
            assert!(matches!(e, LabError::Corrupt { .. }), "{e}");
        }
        assert_eq!(std::fs::read(&p).unwrap(), junk);
        let other = d.path().join("other.db");
        Connection::open(&other)
            .unwrap()
            .execute_batch("CREATE TABLE t (x);")
            .unwrap();
        let Err(e) = Lab::open(&other, Access::Record) else {
            panic!("another program's database must be refused")
        };
        assert!(e.to_string().contains("another program"), "{e}");
    }
}
