//! What the lab database records: a measured session (one row per version, with its
//! files, tares and tensor) and the events of a payload's lineage.
//!
//! A session is known by its session file (the canonical path) and its date. Recording
//! the same files again changes nothing; a session whose files changed becomes a new version
//! beside the old one (the schema forbids editing or deleting a row). Every new
//! version adds a `measure` event; `balance`, `report` and `verify` add theirs.

use super::LabError;
use super::db::Lab;
use crate::date::Date;
use crate::inertia::ELEMENT_NAMES;
use crate::mass_properties::Uncertain;
use crate::measure::Measurement;
use crate::measure::session::{Session, Stiffness};
use rusqlite::{OptionalExtension, Transaction, params};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// One input file of a session and its SHA-256.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FileHash {
    /// `session`, `periods` or `timestamps`.
    pub role: &'static str,
    pub path: PathBuf,
    pub sha256: String,
}

/// The tensor as stored: elements in `order`, standard uncertainties, covariance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InertiaRecord {
    pub order: Vec<String>,
    pub value: [f64; 6],
    pub u: [f64; 6],
    pub covariance: [[f64; 6]; 6],
}

/// The CoM as stored, in G (m, m²).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ComRecord {
    pub value: [f64; 3],
    pub covariance: [[f64; 3]; 3],
}

/// Everything a measured session records.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionRecord {
    /// Identity: the canonical path of the session file and the session date.
    pub key: String,
    /// Shown in charts and histories: `<folder>/<file>`.
    pub name: String,
    pub payload: String,
    pub date: Date,
    pub operator: String,
    pub checked_by: Option<String>,
    pub pendulum_id: Option<String>,
    pub timer_id: Option<String>,
    pub certificate: Option<String>,
    pub certificate_due: Option<Date>,
    /// The calibration body's certified MOI and u (kg·m²), when calibrated.
    pub calibration_body_kg_m2: Option<Uncertain>,
    /// Calibrated in the session (else given from an earlier calibration).
    pub stiffness_calibrated: bool,
    pub stiffness_nm_per_rad: Uncertain,
    pub empty_table_kg_m2: Option<Uncertain>,
    /// Fixture name and tare MOI (kg·m²).
    pub tares_kg_m2: Vec<(String, Uncertain)>,
    pub mass_kg: Uncertain,
    pub com: ComRecord,
    pub inertia: InertiaRecord,
    pub spinbal_version: String,
    pub build_id: String,
    pub files: Vec<FileHash>,
}

/// The SHA-256 of a file, hex.
fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// The name a session is shown by: its folder and file.
pub fn session_name(path: &Path) -> String {
    let file = path
        .file_name()
        .map_or_else(|| path.display().to_string(), |f| f.to_string_lossy().into_owned());
    match path.parent().and_then(Path::file_name) {
        Some(dir) => format!("{}/{file}", dir.to_string_lossy()),
        None => file,
    }
}

/// The identity of a session: the canonical path of its file (the path as given when
/// it has none) and its date. A session file rewritten for another day is another
/// session; rewritten for the same day, a new version of the same one.
pub fn session_key(s: &Session) -> String {
    let path = std::fs::canonicalize(&s.path).unwrap_or_else(|_| s.path.clone());
    format!("{} @ {}", path.display(), s.info.date)
}

impl SessionRecord {
    /// The record of a measured session: every input file hashed as it is now.
    pub fn new(s: &Session, m: &Measurement) -> Result<SessionRecord, LabError> {
        let date: Date = s
            .info
            .date
            .parse()
            .map_err(|e: crate::date::DateError| LabError::SessionDate {
                session: s.path.clone(),
                date: s.info.date.clone(),
                problem: e.problem(),
            })?;
        let roles = ["session", "periods", "timestamps"];
        let mut files = Vec::new();
        for (role, path) in roles.into_iter().zip(s.input_files()) {
            let bytes = std::fs::read(&path).map_err(|source| LabError::File {
                path: path.clone(),
                what: "cannot read to hash it",
                source,
            })?;
            files.push(FileHash {
                role,
                sha256: sha256_hex(&bytes),
                path,
            });
        }
        let calibration_body_kg_m2 = match &s.stiffness {
            Stiffness::Calibrated {
                inertia_kg_m2,
                inertia_u_kg_m2,
                ..
            } => Some(Uncertain {
                value: *inertia_kg_m2,
                u: *inertia_u_kg_m2,
            }),
            Stiffness::Given { .. } => None,
        };
        Ok(SessionRecord {
            key: session_key(s),
            name: session_name(&s.path),
            payload: s.info.payload.clone(),
            date,
            operator: s.info.operator.clone(),
            checked_by: s.info.checked_by.clone(),
            pendulum_id: s.instruments.pendulum_id.clone(),
            timer_id: s.instruments.timer_id.clone(),
            certificate: s.instruments.certificate.clone(),
            certificate_due: s.instruments.certificate_due,
            stiffness_calibrated: calibration_body_kg_m2.is_some(),
            calibration_body_kg_m2,
            stiffness_nm_per_rad: m.stiffness_nm_per_rad,
            empty_table_kg_m2: m.empty_table_kg_m2,
            tares_kg_m2: m.setups.clone(),
            mass_kg: m.mass_kg,
            com: ComRecord {
                value: std::array::from_fn(|i| m.com_m[i].value),
                covariance: m.com_covariance_m2,
            },
            inertia: InertiaRecord {
                order: ELEMENT_NAMES.iter().map(|n| n.to_string()).collect(),
                value: m.tensor,
                u: m.tensor_u,
                covariance: m.covariance,
            },
            spinbal_version: env!("CARGO_PKG_VERSION").to_string(),
            build_id: crate::report::BUILD_ID.to_string(),
            files,
        })
    }

    /// One digest of every file's role and hash: equal digests, equal inputs.
    pub fn files_digest(&self) -> String {
        let mut h = Sha256::new();
        for f in &self.files {
            h.update(f.role.as_bytes());
            h.update([0]);
            h.update(f.sha256.as_bytes());
            h.update([0]);
        }
        h.finalize().iter().map(|b| format!("{b:02x}")).collect()
    }

    /// The `measure` event of this record's version `version`.
    fn measure_event(&self, version: i64, amends: bool) -> EventRecord {
        let stiffness = format!(
            "k = {:.6} ± {:.1e} N·m/rad ({})",
            self.stiffness_nm_per_rad.value,
            self.stiffness_nm_per_rad.u,
            if self.stiffness_calibrated {
                "calibrated"
            } else {
                "given"
            }
        );
        let checked = self
            .checked_by
            .as_deref()
            .map_or(String::new(), |c| format!(", checked by {c}"));
        let version_text = if amends {
            format!("version {version}, amends version {}", version - 1)
        } else {
            format!("version {version}")
        };
        EventRecord {
            payload: self.payload.clone(),
            kind: EventKind::Measure,
            when: self.date.to_string(),
            session_key: Some(self.key.clone()),
            session_name: self.name.clone(),
            operator: self.operator.clone(),
            summary: format!(
                "measured ({version_text}{checked}): Ixx, Iyy, Izz = {:.5e}, {:.5e}, {:.5e} kg·m²; {stiffness}",
                self.inertia.value[0], self.inertia.value[1], self.inertia.value[2]
            ),
            detail: serde_json::json!({
                "version": version,
                "files": self.files,
                "mass_kg": {"value": finite(self.mass_kg.value), "u": finite(self.mass_kg.u)},
            }),
        }
    }
}

/// A stored JSON column.
fn to_json<T: Serialize>(v: &T, path: &Path) -> Result<String, LabError> {
    serde_json::to_string(v).map_err(|e| LabError::Stored {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// A finite number, else JSON null (SQLite and JSON both lack NaN).
fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// The kind of a lineage event.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum EventKind {
    Measure,
    Balance,
    Report,
    Verify,
}

impl EventKind {
    pub fn as_str(self) -> &'static str {
        match self {
            EventKind::Measure => "measure",
            EventKind::Balance => "balance",
            EventKind::Report => "report",
            EventKind::Verify => "verify",
        }
    }
}

/// One event of a payload's lineage.
#[derive(Debug, Clone, PartialEq)]
pub struct EventRecord {
    pub payload: String,
    pub kind: EventKind,
    /// When it happened: the session date for `measure`, the UTC time of the run
    /// (RFC 3339) for the others.
    pub when: String,
    /// The session it concerns, linked to that session's latest recorded version.
    pub session_key: Option<String>,
    pub session_name: String,
    pub operator: String,
    /// One line for the history table.
    pub summary: String,
    /// The numbers behind the summary.
    pub detail: serde_json::Value,
}

/// What recording a session did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Recorded {
    pub session_id: i64,
    pub version: i64,
    /// A new version was written (false: the same files were already recorded).
    pub new: bool,
}

/// Inserts a session version with its files and tares, unless the latest version of
/// the same session has the same files.
fn insert_session(tx: &Transaction, path: &Path, r: &SessionRecord) -> Result<Recorded, LabError> {
    let err = |what: &'static str| move |e| super::db::sqlite_err(path, what, e);
    let digest = r.files_digest();
    let latest: Option<(i64, i64, String)> = tx
        .query_row(
            "SELECT id, version, files_sha256 FROM session WHERE key = ?1 ORDER BY version DESC LIMIT 1",
            [&r.key],
            |row| Ok((row.get(0)?, row.get(1)?, row.get(2)?)),
        )
        .optional()
        .map_err(err("cannot read the session's versions"))?;
    if let Some((id, version, d)) = &latest
        && *d == digest
    {
        return Ok(Recorded {
            session_id: *id,
            version: *version,
            new: false,
        });
    }
    let version = latest.as_ref().map_or(1, |(_, v, _)| v + 1);
    let (cal, cal_u) = r
        .calibration_body_kg_m2
        .map_or((None, None), |c| (finite(c.value), finite(c.u)));
    let (et, et_u) = r
        .empty_table_kg_m2
        .map_or((None, None), |c| (finite(c.value), finite(c.u)));
    tx.execute(
        "INSERT INTO session (key, version, name, payload, date, operator, checked_by, pendulum_id,
             timer_id, certificate, certificate_due, calibration_inertia_kg_m2,
             calibration_inertia_u_kg_m2, stiffness_calibrated, stiffness_nm_per_rad,
             stiffness_u_nm_per_rad, empty_table_kg_m2, empty_table_u_kg_m2, mass_kg, mass_u_kg,
             com_m, inertia, spinbal_version, build_id, files_sha256, recorded_at)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18,
                 ?19, ?20, ?21, ?22, ?23, ?24, ?25, ?26)",
        params![
            r.key,
            version,
            r.name,
            r.payload,
            r.date.to_string(),
            r.operator,
            r.checked_by,
            r.pendulum_id,
            r.timer_id,
            r.certificate,
            r.certificate_due.map(|d| d.to_string()),
            cal,
            cal_u,
            r.stiffness_calibrated,
            finite(r.stiffness_nm_per_rad.value),
            finite(r.stiffness_nm_per_rad.u),
            et,
            et_u,
            finite(r.mass_kg.value),
            finite(r.mass_kg.u),
            to_json(&r.com, path)?,
            to_json(&r.inertia, path)?,
            r.spinbal_version,
            r.build_id,
            digest,
            crate::date::now_utc_rfc3339(),
        ],
    )
    .map_err(err("cannot record the session"))?;
    let id = tx.last_insert_rowid();
    for f in &r.files {
        tx.execute(
            "INSERT INTO session_file (session_id, role, path, sha256) VALUES (?1, ?2, ?3, ?4)",
            params![id, f.role, f.path.display().to_string(), f.sha256],
        )
        .map_err(err("cannot record the session's files"))?;
    }
    for (fixture, t) in &r.tares_kg_m2 {
        tx.execute(
            "INSERT INTO tare (session_id, fixture, inertia_kg_m2, u_kg_m2) VALUES (?1, ?2, ?3, ?4)",
            params![id, fixture, finite(t.value), finite(t.u)],
        )
        .map_err(err("cannot record the tares"))?;
    }
    insert_event(tx, path, &r.measure_event(version, latest.is_some()))?;
    Ok(Recorded {
        session_id: id,
        version,
        new: true,
    })
}

/// Inserts an event, linked to the latest version of its session when recorded.
fn insert_event(tx: &Transaction, path: &Path, e: &EventRecord) -> Result<i64, LabError> {
    let err = |what: &'static str| move |x| super::db::sqlite_err(path, what, x);
    let session_id: Option<i64> = match &e.session_key {
        Some(k) => tx
            .query_row(
                "SELECT id FROM session WHERE key = ?1 ORDER BY version DESC LIMIT 1",
                [k],
                |r| r.get(0),
            )
            .optional()
            .map_err(err("cannot find the event's session"))?,
        None => None,
    };
    tx.execute(
        "INSERT INTO event (payload, kind, at, session_id, session_name, operator, summary, detail,
                            spinbal_version, build_id, recorded_at)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11)",
        params![
            e.payload,
            e.kind.as_str(),
            e.when,
            session_id,
            e.session_name,
            e.operator,
            e.summary,
            e.detail.to_string(),
            env!("CARGO_PKG_VERSION"),
            crate::report::BUILD_ID,
            crate::date::now_utc_rfc3339(),
        ],
    )
    .map_err(err("cannot record the event"))?;
    Ok(tx.last_insert_rowid())
}

impl Lab {
    /// Records sessions (each idempotently) and then events, in one transaction.
    pub fn record(&mut self, sessions: &[&SessionRecord], events: &[EventRecord]) -> Result<Vec<Recorded>, LabError> {
        self.write(|tx, path| {
            let mut out = Vec::new();
            for s in sessions {
                out.push(insert_session(tx, path, s)?);
            }
            for e in events {
                insert_event(tx, path, e)?;
            }
            Ok(out)
        })
    }
}

/// The `balance` event: the recommended (rank 1) candidate.
pub fn balance_event(
    s: &Session,
    hw: &crate::balance::hardware::Hardware,
    o: &crate::check::workflow::Outcome,
) -> EventRecord {
    let (summary, chosen) = match o.recommended() {
        Some(c) => {
            let weights: Vec<serde_json::Value> = c
                .config
                .weights
                .iter()
                .map(|&(h, p)| {
                    serde_json::json!({"hole": hw.holes[h].id, "part": hw.parts[p].id,
                                       "mass_kg": hw.parts[p].mass_kg})
                })
                .collect();
            let list: Vec<String> = c
                .config
                .weights
                .iter()
                .map(|&(h, p)| format!("{} {}", hw.holes[h].id, hw.parts[p].id))
                .collect();
            (
                format!(
                    "candidate 1 of {}: {} weight(s) ({}), {:+.1} g added; {}",
                    o.candidates.len(),
                    list.len(),
                    if list.is_empty() {
                        "none".into()
                    } else {
                        list.join(", ")
                    },
                    c.config.delta_mass_kg * 1e3,
                    if c.passes() { "passes" } else { "FAILS a requirement" }
                ),
                serde_json::json!({"rank": c.rank, "weights": weights,
                                   "added_mass_kg": finite(c.config.delta_mass_kg),
                                   "passes": c.passes()}),
            )
        }
        None => ("no candidate".to_string(), serde_json::Value::Null),
    };
    EventRecord {
        payload: s.info.payload.clone(),
        kind: EventKind::Balance,
        when: crate::date::now_utc_rfc3339(),
        session_key: Some(session_key(s)),
        session_name: session_name(&s.path),
        operator: s.info.operator.clone(),
        summary,
        detail: serde_json::json!({
            "payload_file": hw.path.display().to_string(),
            "chosen": chosen,
            "trim": o.trimming,
            "runs": o.runs,
            "seed": o.seed,
            "unbalanced_passes": o.unbalanced.verdict.passes,
        }),
    }
}

/// The `report` event: the verdict, the sign-off fields and the report's checksums.
pub fn report_event(
    s: &Session,
    o: &crate::check::workflow::Outcome,
    out: &Path,
    verified: Option<bool>,
) -> Result<EventRecord, LabError> {
    let mut sums = serde_json::Map::new();
    for name in ["report.html", "report.json"] {
        let p = out.join(name);
        let bytes = std::fs::read(&p).map_err(|source| LabError::File {
            path: p.clone(),
            what: "cannot read to hash it",
            source,
        })?;
        sums.insert(name.to_string(), sha256_hex(&bytes).into());
    }
    let passes = o.passes();
    let checked = s.info.checked_by.clone();
    Ok(EventRecord {
        payload: s.info.payload.clone(),
        kind: EventKind::Report,
        when: crate::date::now_utc_rfc3339(),
        session_key: Some(session_key(s)),
        session_name: session_name(&s.path),
        operator: s.info.operator.clone(),
        summary: format!(
            "report {}: {}{}; prepared by {}, checked by {}",
            out.display(),
            if passes { "PASS" } else { "FAIL" },
            match verified {
                Some(true) => ", installation verified",
                Some(false) => ", installation NOT verified",
                None => "",
            },
            if s.info.operator.is_empty() {
                "(blank)"
            } else {
                &s.info.operator
            },
            checked.as_deref().unwrap_or("(blank)"),
        ),
        detail: serde_json::json!({
            "out": out.display().to_string(),
            "passes": passes,
            "installation_verified": verified,
            "sign_off": {"prepared_by": s.info.operator, "checked_by": checked, "approved_by": null},
            "sha256": sums,
        }),
    })
}

/// The `verify` event: the verdict and the best single-mistake diagnosis.
pub fn verify_event(before: &Session, after: &Session, v: &crate::verify::VerificationView) -> EventRecord {
    let diagnosis: Vec<serde_json::Value> = v
        .diagnosis
        .iter()
        .map(|d| {
            serde_json::json!({"mistake": d.mistake, "hole": d.hole, "part": d.part,
                               "max_abs_en_after": finite(d.max_abs_en_after),
                               "description": d.description})
        })
        .collect();
    let summary = if v.consistent {
        "installation consistent with the re-measurement".to_string()
    } else {
        match v.diagnosis.first() {
            Some(d) => format!("INCONSISTENT: most likely {}", d.description),
            None => "INCONSISTENT: no single mistake explains it".to_string(),
        }
    };
    EventRecord {
        // The payload whose installation is verified: as the before session names it.
        payload: before.info.payload.clone(),
        kind: EventKind::Verify,
        when: crate::date::now_utc_rfc3339(),
        session_key: Some(session_key(after)),
        session_name: session_name(&after.path),
        operator: after.info.operator.clone(),
        summary,
        detail: serde_json::json!({
            "consistent": v.consistent,
            "before_session": session_name(&before.path),
            "diagnosis": diagnosis,
        }),
    }
}
