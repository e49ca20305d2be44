//! Reading the lab database back: the control-chart series of each quantity, the
//! `lab status` and `lab history` documents, and the warnings `measure --lab` adds.

use super::LabError;
use super::chart::{self, Judged, Limits, MIN_HISTORY, RUN_LENGTH, Rule};
use super::db::{Lab, sqlite_err};
use super::record::SessionRecord;
use crate::date::Date;
use rusqlite::params;
use serde::Serialize;
use std::collections::BTreeMap;

/// One recorded value of a quantity: the latest version of one session.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    pub session: String,
    /// The session's identity (its canonical path).
    pub key: String,
    pub date: String,
    pub value: f64,
    pub u: f64,
}

/// A charted quantity: its points in date order (then order of first record).
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// `stiffness`, `empty_table` or `tare:<fixture>`.
    pub name: String,
    pub unit: &'static str,
    pub points: Vec<Point>,
}

impl Series {
    /// Every point judged against the points before it.
    pub fn judged(&self) -> Vec<Judged> {
        chart::judge(&self.points.iter().map(|p| p.value).collect::<Vec<_>>())
    }
}

/// Which sessions a chart reads.
#[derive(Debug, Clone, Default)]
pub struct Filter {
    /// Only sessions of this pendulum (`[table] pendulum_id`).
    pub pendulum_id: Option<String>,
}

/// The latest version of a session, as the charts read it.
struct LatestSession {
    id: i64,
    key: String,
    name: String,
    date: String,
    calibrated: bool,
    stiffness_nm_per_rad: Option<f64>,
    stiffness_u_nm_per_rad: Option<f64>,
    empty_table_kg_m2: Option<f64>,
    empty_table_u_kg_m2: Option<f64>,
}

/// The latest version of every session, in date order, then in order of first record.
const LATEST: &str = "
    SELECT s.id, s.key, s.name, s.date, s.stiffness_calibrated, s.stiffness_nm_per_rad,
           s.stiffness_u_nm_per_rad, s.empty_table_kg_m2, s.empty_table_u_kg_m2
    FROM session s
    WHERE s.version = (SELECT MAX(t.version) FROM session t WHERE t.key = s.key)
      AND (?1 IS NULL OR s.pendulum_id = ?1)
    ORDER BY s.date, (SELECT MIN(t.id) FROM session t WHERE t.key = s.key)";

impl Lab {
    /// The distinct `[table] pendulum_id`s of the recorded sessions, sorted (sessions
    /// that name none are not counted).
    pub fn pendulum_ids(&self) -> Result<Vec<String>, LabError> {
        let err = |e| sqlite_err(&self.path, "cannot read the pendulums", e);
        let mut stmt = self
            .conn
            .prepare("SELECT DISTINCT pendulum_id FROM session WHERE pendulum_id IS NOT NULL ORDER BY pendulum_id")
            .map_err(err)?;
        stmt.query_map([], |r| r.get(0))
            .and_then(Iterator::collect)
            .map_err(err)
    }

    /// The series of the stiffness (sessions that calibrate), the empty table and every
    /// fixture's tare, in that order (tares by fixture name).
    pub fn series(&self, filter: &Filter) -> Result<Vec<Series>, LabError> {
        let err = |what: &'static str| move |e| sqlite_err(&self.path, what, e);
        if filter.pendulum_id.is_none() {
            let ids = self.pendulum_ids()?;
            if ids.len() > 1 {
                return Err(LabError::MixedPendulums {
                    path: self.path.clone(),
                    ids,
                });
            }
        }
        let mut stmt = self.conn.prepare(LATEST).map_err(err("cannot read the sessions"))?;
        let rows: Vec<LatestSession> = stmt
            .query_map(params![filter.pendulum_id], |r| {
                Ok(LatestSession {
                    id: r.get(0)?,
                    key: r.get(1)?,
                    name: r.get(2)?,
                    date: r.get(3)?,
                    calibrated: r.get(4)?,
                    stiffness_nm_per_rad: r.get(5)?,
                    stiffness_u_nm_per_rad: r.get(6)?,
                    empty_table_kg_m2: r.get(7)?,
                    empty_table_u_kg_m2: r.get(8)?,
                })
            })
            .and_then(Iterator::collect)
            .map_err(err("cannot read the sessions"))?;
        let point = |row: &LatestSession, value: f64, u: Option<f64>| Point {
            session: row.name.clone(),
            key: row.key.clone(),
            date: row.date.clone(),
            value,
            u: u.unwrap_or(f64::NAN),
        };
        let mut stiffness = Vec::new();
        let mut empty = Vec::new();
        let mut tares: BTreeMap<String, Vec<Point>> = BTreeMap::new();
        let mut tare_stmt = self
            .conn
            .prepare("SELECT fixture, inertia_kg_m2, u_kg_m2 FROM tare WHERE session_id = ?1 ORDER BY fixture")
            .map_err(err("cannot read the tares"))?;
        for row in &rows {
            if let (true, Some(k)) = (row.calibrated, row.stiffness_nm_per_rad) {
                stiffness.push(point(row, k, row.stiffness_u_nm_per_rad));
            }
            if let Some(e) = row.empty_table_kg_m2 {
                empty.push(point(row, e, row.empty_table_u_kg_m2));
            }
            let t: Vec<(String, Option<f64>, Option<f64>)> = tare_stmt
                .query_map([row.id], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)))
                .and_then(Iterator::collect)
                .map_err(err("cannot read the tares"))?;
            for (fixture, v, u) in t {
                if let Some(v) = v {
                    tares.entry(fixture).or_default().push(point(row, v, u));
                }
            }
        }
        let mut out = vec![
            Series {
                name: "stiffness".into(),
                unit: "N·m/rad",
                points: stiffness,
            },
            Series {
                name: "empty_table".into(),
                unit: "kg·m²",
                points: empty,
            },
        ];
        out.extend(tares.into_iter().map(|(f, points)| Series {
            name: format!("tare:{f}"),
            unit: "kg·m²",
            points,
        }));
        Ok(out)
    }

    /// Every calibration certificate recorded: its latest due date and use.
    pub fn calibrations(&self, today: Date) -> Result<Vec<CalibrationView>, LabError> {
        let err = |what: &'static str| move |e| sqlite_err(&self.path, what, e);
        let mut stmt = self
            .conn
            .prepare(
                "SELECT certificate, certificate_due, date, calibration_inertia_kg_m2,
                        calibration_inertia_u_kg_m2
                 FROM session WHERE certificate IS NOT NULL ORDER BY date, id",
            )
            .map_err(err("cannot read the certificates"))?;
        type Row = (String, Option<String>, String, Option<f64>, Option<f64>);
        let rows: Vec<Row> = stmt
            .query_map([], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?)))
            .and_then(Iterator::collect)
            .map_err(err("cannot read the certificates"))?;
        let mut by_cert: BTreeMap<String, CalibrationView> = BTreeMap::new();
        for (cert, due, date, i, u) in rows {
            let c = by_cert.entry(cert.clone()).or_insert_with(|| CalibrationView {
                certificate: cert,
                due: None,
                overdue: false,
                last_used: String::new(),
                sessions: 0,
                inertia_kg_m2: None,
                inertia_u_kg_m2: None,
            });
            // The latest session's statement of the certificate is the one that holds.
            if due.is_some() {
                c.due = due;
            }
            c.last_used = date;
            c.sessions += 1;
            c.inertia_kg_m2 = i.or(c.inertia_kg_m2);
            c.inertia_u_kg_m2 = u.or(c.inertia_u_kg_m2);
        }
        let mut out: Vec<CalibrationView> = by_cert.into_values().collect();
        for c in &mut out {
            c.overdue = c
                .due
                .as_deref()
                .and_then(|d| d.parse::<Date>().ok())
                .is_some_and(|d| d < today);
        }
        Ok(out)
    }

    /// The events of a payload, in time order: of every payload whose name is
    /// `payload` or holds it as a whole word (a serial number: `SN-EX1` finds
    /// "ASSP secondary payload SN-EX1" and its "…, after balance weights", not SN-EX10).
    pub fn history(&self, payload: &str) -> Result<HistoryView, LabError> {
        let err = |what: &'static str| move |e| sqlite_err(&self.path, what, e);
        let names: Vec<String> = self
            .conn
            .prepare("SELECT DISTINCT payload FROM event ORDER BY payload")
            .and_then(|mut s| s.query_map([], |r| r.get(0))?.collect())
            .map_err(err("cannot read the payloads"))?;
        let mut stmt = self
            .conn
            .prepare(
                "SELECT kind, at, session_name, operator, summary, recorded_at, spinbal_version, payload, id
                 FROM event WHERE payload = ?1",
            )
            .map_err(err("cannot read the history"))?;
        let mut events: Vec<(EventView, i64)> = Vec::new();
        for name in names.iter().filter(|n| names_payload(n, payload)) {
            let rows: Vec<(EventView, i64)> = stmt
                .query_map([name], |r| {
                    Ok((
                        EventView {
                            kind: r.get(0)?,
                            when: r.get(1)?,
                            session: r.get(2)?,
                            operator: r.get(3)?,
                            summary: r.get(4)?,
                            recorded_at: r.get(5)?,
                            spinbal_version: r.get(6)?,
                            payload: r.get(7)?,
                        },
                        r.get(8)?,
                    ))
                })
                .and_then(Iterator::collect)
                .map_err(err("cannot read the history"))?;
            events.extend(rows);
        }
        // NOTE: by the time of the event, then by the order of recording (a balance
        // recorded the same day as its measurement comes after it).
        events.sort_by(|(a, ia), (b, ib)| a.when.cmp(&b.when).then(ia.cmp(ib)));
        Ok(HistoryView {
            payload: payload.to_string(),
            events: events.into_iter().map(|(e, _)| e).collect(),
            recorded: names,
        })
    }

    /// How many sessions (latest versions) and session versions are recorded.
    pub fn counts(&self) -> Result<(i64, i64), LabError> {
        self.conn
            .query_row("SELECT count(DISTINCT key), count(*) FROM session", [], |r| {
                Ok((r.get(0)?, r.get(1)?))
            })
            .map_err(|e| sqlite_err(&self.path, "cannot count the sessions", e))
    }
}

/// A certificate of a calibration body, as `lab status` lists it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CalibrationView {
    pub certificate: String,
    /// `YYYY-MM-DD`, null when no session gave one.
    pub due: Option<String>,
    /// Due before today (UTC).
    pub overdue: bool,
    /// The date of the last session that used it.
    pub last_used: String,
    pub sessions: usize,
    pub inertia_kg_m2: Option<f64>,
    pub inertia_u_kg_m2: Option<f64>,
}

/// Whether the payload `name` is `query` or holds it as a whole word (case-insensitive).
pub fn names_payload(name: &str, query: &str) -> bool {
    let (n, q) = (name.to_lowercase(), query.trim().to_lowercase());
    if q.is_empty() {
        return false;
    }
    let word = |c: Option<char>| c.is_some_and(char::is_alphanumeric);
    n.match_indices(&q)
        .any(|(i, _)| !word(n[..i].chars().next_back()) && !word(n[i + q.len()..].chars().next()))
}

/// One event of `lab history`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EventView {
    /// `measure`, `balance`, `report` or `verify`.
    pub kind: String,
    pub when: String,
    pub session: String,
    pub operator: String,
    pub summary: String,
    pub recorded_at: String,
    pub spinbal_version: String,
    /// The `[session] payload` it was recorded under.
    pub payload: String,
}

/// `lab history PAYLOAD --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HistoryView {
    pub payload: String,
    pub events: Vec<EventView>,
    /// Every payload name the lab has events of, for a name that matches none.
    #[serde(skip)]
    pub recorded: Vec<String>,
}

/// A run rule that fired at a point, as `lab status` lists it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SignalView {
    /// `beyond_limits` or `run`.
    pub rule: &'static str,
    pub session: String,
    pub date: String,
    pub value: f64,
    pub u: Option<f64>,
    pub centre: f64,
    pub lower: f64,
    pub upper: f64,
}

/// One quantity of `lab status`: the limits its last point is judged against.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct QuantityView {
    pub name: String,
    pub unit: &'static str,
    /// Points recorded.
    pub n: usize,
    /// Centre and limits from the points before the last (null below the history a
    /// chart needs, [`MIN_HISTORY`] points).
    pub centre: Option<f64>,
    pub lower: Option<f64>,
    pub upper: Option<f64>,
    pub last: Option<f64>,
    pub last_u: Option<f64>,
    pub last_session: Option<String>,
    pub last_date: Option<String>,
    /// The last point raised no signal (null: not enough history to say).
    pub in_control: Option<bool>,
    /// Every signal of the series, oldest first.
    pub signals: Vec<SignalView>,
}

/// `lab status --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StatusView {
    pub lab: String,
    pub schema_version: i64,
    pub sessions: i64,
    pub session_versions: i64,
    pub min_history: usize,
    pub run_length: usize,
    pub quantities: Vec<QuantityView>,
    pub calibrations: Vec<CalibrationView>,
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// The signals of a judged series.
pub fn signals(s: &Series, judged: &[Judged]) -> Vec<SignalView> {
    let mut out = Vec::new();
    for (p, j) in s.points.iter().zip(judged) {
        let Some(l) = j.limits else { continue };
        for r in &j.signals {
            out.push(SignalView {
                rule: r.as_str(),
                session: p.session.clone(),
                date: p.date.clone(),
                value: p.value,
                u: finite(p.u),
                centre: l.centre,
                lower: l.lower,
                upper: l.upper,
            });
        }
    }
    out
}

/// One quantity's status line.
pub fn quantity_view(s: &Series) -> QuantityView {
    let judged = s.judged();
    let last = s.points.last();
    let last_j = judged.last();
    let limits = last_j.and_then(|j| j.limits);
    QuantityView {
        name: s.name.clone(),
        unit: s.unit,
        n: s.points.len(),
        centre: limits.map(|l| l.centre),
        lower: limits.map(|l| l.lower),
        upper: limits.map(|l| l.upper),
        last: last.map(|p| p.value),
        last_u: last.and_then(|p| finite(p.u)),
        last_session: last.map(|p| p.session.clone()),
        last_date: last.map(|p| p.date.clone()),
        in_control: last_j.and_then(|j| j.limits.map(|_| j.signals.is_empty())),
        signals: signals(s, &judged),
    }
}

impl Lab {
    /// `lab status`.
    pub fn status(&self, filter: &Filter, today: Date) -> Result<StatusView, LabError> {
        let (sessions, session_versions) = self.counts()?;
        Ok(StatusView {
            lab: self.path.display().to_string(),
            schema_version: self.schema_version()?,
            sessions,
            session_versions,
            min_history: MIN_HISTORY,
            run_length: RUN_LENGTH,
            quantities: self.series(filter)?.iter().map(quantity_view).collect(),
            calibrations: self.calibrations(today)?,
        })
    }

    /// The warnings for a session just recorded: each quantity out of control against
    /// the sessions before it (of the same pendulum when it names one), and an overdue
    /// certificate.
    pub fn session_warnings(&self, r: &SessionRecord) -> Result<Vec<String>, LabError> {
        let mut w = Vec::new();
        if let Some(t) = certificate_warning(r) {
            w.push(t);
        }
        let filter = Filter {
            pendulum_id: r.pendulum_id.clone(),
        };
        let series = match self.series(&filter) {
            Err(LabError::MixedPendulums { ids, .. }) => {
                w.push(format!(
                    "no control check: the session names no `[table] pendulum_id`, and the lab holds sessions of {} pendulums ({}), whose stiffness and tares cannot share a chart",
                    ids.len(),
                    ids.join(", ")
                ));
                return Ok(w);
            }
            other => other?,
        };
        for s in series {
            let Some(i) = s.points.iter().position(|p| p.key == r.key) else {
                continue;
            };
            let judged = chart::judge(&s.points[..=i].iter().map(|p| p.value).collect::<Vec<_>>());
            let j = &judged[i];
            if let Some(l) = j.limits
                && !j.signals.is_empty()
            {
                w.push(control_warning(&s, i, &l, &j.signals));
            }
        }
        Ok(w)
    }
}

/// A number of a quantity with 6 significant digits.
fn num(v: f64) -> String {
    format!("{v:.6e}")
}

/// "lab: <quantity> is out of control: …" for point `i` of `s`.
fn control_warning(s: &Series, i: usize, l: &Limits, rules: &[Rule]) -> String {
    let p = &s.points[i];
    let history = &s.points[..i];
    let (first, last) = (&history[0], &history[history.len() - 1]);
    let what: Vec<String> = rules
        .iter()
        .map(|r| match r {
            Rule::BeyondLimits => format!(
                "beyond the control limits {} to {} {} (centre {})",
                num(l.lower),
                num(l.upper),
                s.unit,
                num(l.centre)
            ),
            Rule::Run => format!(
                "the {RUN_LENGTH}th value in a row on one side of the centre {} {}",
                num(l.centre),
                s.unit
            ),
        })
        .collect();
    let advice = if s.name == "stiffness" || s.name == "empty_table" {
        "the pendulum may have changed (wire crept or replaced, clamp moved, calibration body or its seat): \
         stop and re-calibrate before trusting this session (docs/technician-guide.md, \"The lab database\")"
    } else {
        "the fixture may have changed (a bolt, a spacer, its seat on the table): check it and tare again \
         (docs/technician-guide.md, \"The lab database\")"
    };
    format!(
        "lab: {} is out of control: this session's {} ± {:.1e} {} ({}, {}) is {}; individuals chart from the \
         {} earlier session(s) {} ({}) to {} ({}): {advice}",
        s.name,
        num(p.value),
        p.u,
        s.unit,
        p.session,
        p.date,
        what.join(", and "),
        history.len(),
        first.session,
        first.date,
        last.session,
        last.date,
    )
}

/// The certificate of the calibration body, due before the session's date.
pub fn certificate_warning(r: &SessionRecord) -> Option<String> {
    let due = r.certificate_due?;
    (due < r.date).then(|| {
        format!(
            "lab: the calibration body's certificate {} is overdue: due {due}, the session is of {}: the \
             stiffness rests on an expired certificate (have the body re-certified, docs/technician-guide.md)",
            r.certificate.as_deref().unwrap_or("(no id)"),
            r.date
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_serial_number_names_the_payloads_that_hold_it_as_a_word() {
        let p = "ASSP secondary payload SN-EX1";
        assert!(names_payload(p, p));
        assert!(names_payload(p, "sn-ex1"));
        assert!(names_payload(
            "ASSP secondary payload SN-EX1, after balance weights",
            "SN-EX1"
        ));
        assert!(!names_payload("ASSP secondary payload SN-EX10", "SN-EX1"));
        assert!(!names_payload(p, "EX"));
        assert!(!names_payload(p, " "));
    }
}
