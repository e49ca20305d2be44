//! The session's readings: the periods file (exclusions, audit rows, supersession),
//! the timestamps file, and each set's statistics.

use super::*;

/// The periods CSV, read and checked: the readings of every set.
pub(super) struct PeriodFile {
    pub(super) path: PathBuf,
    pub(super) readings: BTreeMap<String, Vec<Reading>>,
}

/// The columns of a periods CSV that the readings come from.
#[derive(Debug, Clone, Copy)]
pub(super) struct PeriodColumns {
    pub(super) set: usize,
    pub(super) period: usize,
    pub(super) repeat: Option<usize>,
}

/// `[periods]`: reads the CSV, applies the audit columns and the exclusions (from the
/// command line and the session), and checks that every exclusion names a reading.
pub(super) fn read_periods(
    spec: &PeriodsSpec,
    range_s: Option<[f64; 2]>,
    dir: &Path,
    opts: &LoadOptions,
    path: &Path,
) -> Result<PeriodFile, SessionError> {
    if spec.file.trim().is_empty() {
        return Err(key_err(
            path,
            "periods.file",
            "\"\"".into(),
            "is empty: name the periods CSV",
        ));
    }
    let periods_path = dir.join(&spec.file);
    let (header, rows) = read_csv(&periods_path)?;
    let cols = PeriodColumns {
        set: column(&header, "set", &periods_path)?,
        period: column(&header, "period_s", &periods_path)?,
        repeat: header.iter().position(|h| h == "repeat"),
    };
    let exclude = exclusions(spec, opts, path)?;
    let audit = supersession(&header, &rows, cols.set, cols.repeat, cols.period, &periods_path)?;
    let readings = period_readings(&rows, cols, &audit, &exclude, range_s, &periods_path)?;
    check_exclusions(&exclude, &readings, &rows, cols.set, &audit, &periods_path)?;
    Ok(PeriodFile {
        path: periods_path,
        readings,
    })
}

/// The readings to exclude: `--exclude` first, then `periods.exclude`.
pub(super) fn exclusions(
    spec: &PeriodsSpec,
    opts: &LoadOptions,
    path: &Path,
) -> Result<Vec<(String, u64)>, SessionError> {
    let mut exclude: Vec<(String, u64)> = opts.exclude.clone();
    for (i, e) in spec.exclude.iter().enumerate() {
        exclude.push(parse_exclude(e).ok_or_else(|| {
            key_err(
                path,
                &format!("periods.exclude[{i}]"),
                format!("\"{e}\""),
                "expected \"SET:LINE\", LINE from 1 as an editor shows it, e.g. \"Ixx:12\"",
            )
        })?);
    }
    Ok(exclude)
}

/// Every row of the periods CSV that is a reading, by set, each checked.
pub(super) fn period_readings(
    rows: &[(u64, Vec<String>)],
    cols: PeriodColumns,
    audit: &Audit,
    exclude: &[(String, u64)],
    range_s: Option<[f64; 2]>,
    path: &Path,
) -> Result<BTreeMap<String, Vec<Reading>>, SessionError> {
    let mut readings: BTreeMap<String, Vec<Reading>> = BTreeMap::new();
    let mut seen_repeat: BTreeMap<(String, String), u64> = BTreeMap::new();
    for (line, row) in rows {
        let set = row[cols.set].clone();
        if set.is_empty() {
            return Err(csv_err(path, *line, "`set` is empty".into()));
        }
        // A withdrawal (`undo`) row and a reading a later row supersedes are kept in
        // the file for the audit trail but are not readings (docs/technician-guide.md).
        if audit.withdrawals.contains(line) || audit.superseded_lines.contains(line) {
            if let Some(cr) = cols.repeat
                && let Some(prev) = seen_repeat.insert((set.clone(), row[cr].clone()), *line)
            {
                return Err(csv_err(
                    path,
                    *line,
                    format!("duplicate row: set \"{set}\" repeat {} already on line {prev}", row[cr]),
                ));
            }
            continue;
        }
        let p = period_value(&row[cols.period], range_s).map_err(|message| SessionError::Cell {
            path: path.to_path_buf(),
            line: *line,
            column: "period_s".into(),
            message,
        })?;
        if let Some(cr) = cols.repeat {
            check_repeat(&set, &row[cr], *line, &mut seen_repeat).map_err(|m| csv_err(path, *line, m))?;
        }
        let excluded = exclude.iter().any(|(s, l)| *s == set && l == line);
        readings.entry(set).or_default().push(Reading {
            period_s: p,
            line: *line,
            excluded,
        });
    }
    Ok(readings)
}

/// Longest period a reading may give (s).
// NOTE: a torsion pendulum for a payload of kilograms swings in seconds; 1000 s is far
// beyond any, and below it the square in the MOI cannot overflow the covariance.
pub const MAX_PERIOD_S: f64 = 1000.0;

/// One `period_s` cell: a positive number within the session's plausible range.
pub(super) fn period_value(cell: &str, range_s: Option<[f64; 2]>) -> Result<f64, String> {
    let p = parse_number(cell, "period_s")?;
    if p <= 0.0 {
        return Err(format!("period_s = {p} must be positive"));
    }
    match implausible_period(p, range_s) {
        Some(problem) if p > MAX_PERIOD_S => Err(format!("period_s = {} {problem}", crate::format::value_text(p))),
        Some(problem) => Err(format!("period_s = {p} {problem}")),
        None => Ok(p),
    }
}

/// What is wrong with a positive period `p` (s), typed or fitted from crossings: above
/// [`MAX_PERIOD_S`], or outside `table.period_range_s`; `None` when it is plausible.
pub fn implausible_period(p: f64, range_s: Option<[f64; 2]>) -> Option<String> {
    if p > MAX_PERIOD_S {
        return Some(format!(
            "is above {MAX_PERIOD_S} s, no torsion-pendulum period: the unit is seconds (a timer count or milliseconds?)"
        ));
    }
    match range_s {
        Some([lo, hi]) if !(lo..=hi).contains(&p) => Some(format!(
            "is outside the session's plausible range [{lo}, {hi}] s (table.period_range_s)"
        )),
        _ => None,
    }
}

/// One `repeat` cell: empty or a repeat number, not already given for the set.
pub(super) fn check_repeat(
    set: &str,
    repeat: &str,
    line: u64,
    seen: &mut BTreeMap<(String, String), u64>,
) -> Result<(), String> {
    if !repeat.is_empty() && !repeat.parse::<u64>().is_ok_and(|n| n >= 1) {
        return Err(format!("repeat = \"{repeat}\" is not a repeat number (1, 2, 3, …)"));
    }
    if let Some(prev) = seen.insert((set.to_string(), repeat.to_string()), line) {
        return Err(format!(
            "duplicate row: set \"{set}\" repeat {repeat} already on line {prev}"
        ));
    }
    Ok(())
}

/// Refuses an exclusion that names no reading of its set.
pub(super) fn check_exclusions(
    exclude: &[(String, u64)],
    readings: &BTreeMap<String, Vec<Reading>>,
    rows: &[(u64, Vec<String>)],
    c_set: usize,
    audit: &Audit,
    path: &Path,
) -> Result<(), SessionError> {
    for (s, l) in exclude {
        if readings.get(s).is_some_and(|r| r.iter().any(|x| x.line == *l)) {
            continue;
        }
        let holds = rows
            .iter()
            .find(|(line, _)| line == l)
            .map_or("no reading".to_string(), |(_, r)| {
                format!("a reading of set \"{}\"", r[c_set])
            });
        let why = if audit.superseded_lines.contains(l) || audit.withdrawals.contains(l) {
            "that line is superseded (undone or corrected) and not used anyway".to_string()
        } else {
            format!(
                "that line holds no reading of that set (line {l} holds {holds}; lines are the editor's, counting from 1 with the header)"
            )
        };
        return Err(csv_err(path, *l, format!("exclude {s}:{l}: {why}")));
    }
    Ok(())
}

/// The optional timestamps CSV: beam crossings by set, with each crossing's editor
/// line (for the fit's residual check).
#[derive(Default)]
pub(super) struct TimestampFile {
    pub(super) path: Option<PathBuf>,
    pub(super) crossings: BTreeMap<String, Vec<Crossing>>,
    pub(super) lines: BTreeMap<String, Vec<u64>>,
}

/// Header of a new timestamps file: the contract's `set,t_s,amplitude`, then the cycle
/// number and where each crossing came from.
pub const TIMESTAMPS_HEADER: [&str; 5] = ["set", "t_s", "amplitude", "cycle", "source"];

/// `periods.timestamps_file`: crossings in time order, no set given both ways. A file
/// that does not exist yet holds no crossings (`capture` and `import` create it).
pub(super) fn read_timestamps(
    spec: &PeriodsSpec,
    dir: &Path,
    readings: &BTreeMap<String, Vec<Reading>>,
    path: &Path,
) -> Result<TimestampFile, SessionError> {
    let mut ts = TimestampFile {
        path: spec.timestamps_file.as_ref().map(|p| dir.join(p)),
        ..TimestampFile::default()
    };
    let Some(tp) = ts.path.clone() else {
        return Ok(ts);
    };
    let (h, rows) = match read_csv(&tp) {
        Ok(table) => table,
        Err(SessionError::Io { source, .. }) if source.kind() == std::io::ErrorKind::NotFound => return Ok(ts),
        Err(SessionError::Io { source, .. }) => {
            return Err(key_err(
                path,
                "periods.timestamps_file",
                format!("\"{}\"", spec.timestamps_file.as_deref().unwrap_or("")),
                &format!("cannot read {}: {source}", tp.display()),
            ));
        }
        Err(e) => return Err(e),
    };
    let cs = column(&h, "set", &tp)?;
    let ct = column(&h, "t_s", &tp)?;
    let ca = h.iter().position(|x| x == "amplitude");
    let cc = h.iter().position(|x| x == "cycle");
    for (line, row) in &rows {
        let err = |message: String| csv_err(&tp, *line, message);
        let t_s = parse_number(&row[ct], "t_s").map_err(err)?;
        let amplitude = match ca {
            Some(c) if !row[c].is_empty() => Some(parse_number(&row[c], "amplitude").map_err(err)?),
            _ => None,
        };
        let cycle = match cc {
            Some(c) if !row[c].is_empty() => Some(
                row[c]
                    .parse::<u64>()
                    .map_err(|_| err(format!("cycle = \"{}\" is not a whole number", row[c])))?,
            ),
            _ => None,
        };
        let v = ts.crossings.entry(row[cs].clone()).or_default();
        if let Some(last) = v.last() {
            if t_s <= last.t_s {
                return Err(err(format!(
                    "t_s = {t_s} is not after the previous crossing ({})",
                    last.t_s
                )));
            }
            if last.cycle.is_some() != cycle.is_some() || cycle.zip(last.cycle).is_some_and(|(c, l)| c <= l) {
                return Err(err(format!(
                    "cycle = {}: every crossing of set \"{}\" needs a cycle number, each above the previous ({})",
                    cycle.map_or("(empty)".into(), |c| c.to_string()),
                    row[cs],
                    last.cycle.map_or("(empty)".into(), |c| c.to_string())
                )));
            }
        }
        v.push(Crossing { t_s, amplitude, cycle });
        ts.lines.entry(row[cs].clone()).or_default().push(*line);
    }
    if let Some(s) = ts.crossings.keys().find(|s| readings.contains_key(*s)) {
        return Err(csv_err(
            &tp,
            1,
            format!("set \"{s}\" is given both as periods and as timestamps"),
        ));
    }
    Ok(ts)
}

/// Every set the session names, with the key that names it: the calibration sets,
/// the fixtures' tares and the orientations.
pub(super) fn referenced_sets(
    stiffness: &Stiffness,
    fixtures: &[Fixture],
    orientations: &[Orientation],
) -> Vec<(String, String)> {
    let mut referenced: Vec<(String, String)> = Vec::new();
    if let Stiffness::Calibrated {
        empty_set, loaded_set, ..
    } = stiffness
    {
        referenced.push(("table.calibration.empty_set".into(), empty_set.clone()));
        referenced.push(("table.calibration.loaded_set".into(), loaded_set.clone()));
    }
    for (i, fx) in fixtures.iter().enumerate() {
        referenced.push((format!("fixture[{i}].tare_set"), fx.tare_set.clone()));
    }
    for (i, o) in orientations.iter().enumerate() {
        referenced.push((format!("orientation[{i}].name"), o.name.clone()));
    }
    referenced
}

/// The statistics of every referenced set: each must exist, with enough readings.
pub(super) fn set_statistics(
    referenced: &[(String, String)],
    periods: &PeriodFile,
    timestamps: &TimestampFile,
    table: (f64, Option<[f64; 2]>),
    path: &Path,
    warnings: &mut Vec<String>,
) -> Result<BTreeMap<String, SetStats>, SessionError> {
    let (timer_u_s, range_s) = table;
    let mut sets = BTreeMap::new();
    for (k, s) in referenced {
        if sets.contains_key(s) {
            continue;
        }
        let st = match timestamps.crossings.get(s) {
            Some(c) => timestamp_set_stats(s, c, timestamps, timer_u_s, range_s)?,
            None => {
                let r = periods.readings.get(s).ok_or_else(|| SessionError::MissingSet {
                    path: path.to_path_buf(),
                    key: k.clone(),
                    set: s.clone(),
                    periods: periods.path.clone(),
                })?;
                period_set_stats(s, r, &periods.path, timer_u_s, warnings)?
            }
        };
        sets.insert(s.clone(), st);
    }
    Ok(sets)
}

/// A set given as beam crossings: the checked least-squares period fit, within the
/// plausible range as a typed period must be.
pub(super) fn timestamp_set_stats(
    s: &str,
    c: &[Crossing],
    timestamps: &TimestampFile,
    timer_u_s: f64,
    range_s: Option<[f64; 2]>,
) -> Result<SetStats, SessionError> {
    let lines = timestamps.lines.get(s).map_or(&[][..], |v| v.as_slice());
    let path = timestamps.path.as_deref().unwrap_or(Path::new(""));
    check_timestamp_fit(s, c, lines, timer_u_s, path)?;
    let st = fit_timestamps(s, c, timer_u_s).ok_or_else(|| SessionError::TooFew {
        periods: path.to_path_buf(),
        set: s.to_string(),
        n: c.len(),
        timestamps: true,
    })?;
    if let Some(problem) = implausible_period(st.mean_s, range_s) {
        return Err(csv_err(
            path,
            lines.first().copied().unwrap_or(1),
            format!(
                "set \"{s}\": the period fitted from its {} crossings, T = {} s, {problem}",
                c.len(),
                crate::format::sig(st.mean_s, 6)
            ),
        ));
    }
    Ok(st)
}

/// A set given as period readings: at least 3 (10 asked), outliers reported and kept.
pub(super) fn period_set_stats(
    s: &str,
    r: &[Reading],
    periods_path: &Path,
    timer_u_s: f64,
    warnings: &mut Vec<String>,
) -> Result<SetStats, SessionError> {
    let st = set_stats(s, r, timer_u_s);
    if st.n < 3 {
        return Err(SessionError::TooFew {
            periods: periods_path.to_path_buf(),
            set: s.to_string(),
            n: st.n,
            timestamps: false,
        });
    }
    if st.n < 10 {
        warnings.push(format!(
            "{}: set \"{s}\" has {} readings; the procedure asks for 10",
            periods_path.display(),
            st.n
        ));
    }
    for l in &st.outlier_lines {
        let v = r.iter().find(|x| x.line == *l).map_or(f64::NAN, |x| x.period_s);
        warnings.push(format!(
            "{}:{l}: set \"{s}\" reading {v} s is an outlier (modified z-score > {}); kept — exclude it with --exclude {s}:{l}",
            periods_path.display(),
            crate::measure::pendulum::OUTLIER_Z
        ));
    }
    Ok(st)
}

/// A set the session never names is reported, not refused: a session measured with a
/// calibrated table keeps its calibration readings when it moves to a given stiffness
/// (docs/measurement.md).
pub(super) fn unused_set_warnings(
    sets: &BTreeMap<String, SetStats>,
    periods: &PeriodFile,
    timestamps: &TimestampFile,
) -> Vec<String> {
    // A set name one edit from a used one is most likely a typo of it.
    let near = |s: &str| {
        sets.keys()
            .map(|k| (strsim::damerau_levenshtein(s, k), k))
            .filter(|(d, _)| *d <= 2)
            .min()
            .map_or(String::new(), |(_, k)| format!(" — did you mean \"{k}\"?"))
    };
    let typed = periods
        .readings
        .iter()
        .filter(|(s, _)| !sets.contains_key(*s))
        .map(|(s, r)| {
            let line = r.first().map_or(String::new(), |r| format!(":{}", r.line));
            format!(
                "{}{line}: set \"{s}\" is not used by the session ({} reading(s) left out){}",
                periods.path.display(),
                r.len(),
                near(s)
            )
        });
    let captured = timestamps.crossings.keys().filter(|s| !sets.contains_key(*s)).map(|s| {
        let path = timestamps.path.as_deref().unwrap_or(&periods.path);
        format!("{}: set \"{s}\" is not used by the session{}", path.display(), near(s))
    });
    typed.chain(captured).collect()
}

/// Refuses a timestamp run in which [`crate::measure::pendulum::off_line_crossing`] finds a
/// crossing (the rule `capture` applies before writing): one more than
/// [`crate::measure::pendulum::TIMESTAMP_RESIDUAL_K`] timer u off the line: a missed or
/// extra beam crossing, which would otherwise shift the period by percents with no
/// warning. Names the set and the suspect crossing's line.
pub(super) fn check_timestamp_fit(
    set: &str,
    c: &[Crossing],
    lines: &[u64],
    timer_u_s: f64,
    path: &Path,
) -> Result<(), SessionError> {
    use crate::measure::pendulum::{TIMESTAMP_RESIDUAL_K, off_line_crossing};
    let Some((k, worst)) = off_line_crossing(c, timer_u_s) else {
        return Ok(());
    };
    Err(SessionError::Csv {
        path: path.to_path_buf(),
        line: lines.get(k).copied().unwrap_or(1),
        message: format!(
            "set \"{set}\": the crossing at t = {} s is {:.3e} s ({:.0} timer u) off the fitted period: \
             a missed or extra beam crossing? Remove or fix that row (residuals must stay within {TIMESTAMP_RESIDUAL_K} u)",
            c[k].t_s,
            worst,
            worst.abs() / timer_u_s
        ),
    })
}

/// Rows of a periods CSV that the audit columns take out of use.
#[derive(Debug, Default)]
pub(super) struct Audit {
    /// Lines of withdrawal rows (`supersedes` set, `period_s` empty: an `undo`).
    pub(super) withdrawals: BTreeSet<u64>,
    /// Lines of readings that a later row supersedes.
    pub(super) superseded_lines: BTreeSet<u64>,
}

/// Applies the optional `supersedes` column: a row whose `supersedes` cell holds the
/// `repeat` of an earlier row of the same set replaces that row (a correction), or
/// withdraws it when its own `period_s` is empty (an undo). Nothing is deleted.
pub(super) fn supersession(
    header: &[String],
    rows: &[(u64, Vec<String>)],
    c_set: usize,
    c_rep: Option<usize>,
    c_per: usize,
    path: &Path,
) -> Result<Audit, SessionError> {
    let mut audit = Audit::default();
    let Some(c_sup) = header.iter().position(|h| h == "supersedes") else {
        return Ok(audit);
    };
    let err = |line: u64, message: String| SessionError::Csv {
        path: path.to_path_buf(),
        line,
        message,
    };
    let Some(c_rep) = c_rep else {
        return Err(err(
            1,
            "a `supersedes` column needs a `repeat` column to refer to".into(),
        ));
    };
    let mut earlier: BTreeMap<(String, String), u64> = BTreeMap::new();
    let mut superseded_by: BTreeMap<u64, u64> = BTreeMap::new();
    for (line, row) in rows {
        let target = row[c_sup].trim();
        if !target.is_empty() {
            let set = &row[c_set];
            let Some(&target_line) = earlier.get(&(set.clone(), target.to_string())) else {
                return Err(err(
                    *line,
                    format!("supersedes = {target}: no earlier row of set \"{set}\" has repeat {target}"),
                ));
            };
            if let Some(prev) = superseded_by.insert(target_line, *line) {
                return Err(err(
                    *line,
                    format!(
                        "supersedes = {target}: set \"{set}\" repeat {target} is already superseded on line {prev}"
                    ),
                ));
            }
            if row[c_per].trim().is_empty() {
                audit.withdrawals.insert(*line);
            }
        }
        earlier.insert((row[c_set].clone(), row[c_rep].clone()), *line);
    }
    audit.superseded_lines = superseded_by.into_keys().collect();
    Ok(audit)
}
