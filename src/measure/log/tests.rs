use super::*;

fn log_with(text: &str) -> (tempfile::TempDir, PathBuf) {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("periods.csv");
    std::fs::write(&p, text).unwrap();
    (d, p)
}

#[test]
fn last_reading_without_newline_is_kept() {
    let (_d, p) = log_with("set,repeat,period_s\nIxx,1,1.6238\nIxx,2,1.6235");
    let (mut log, rep) = PeriodLog::open(&p, "t").unwrap();
    assert_eq!(rep.notes.len(), 1, "{rep:?}");
    assert_eq!(log.active("Ixx").len(), 2);
    log.append(NewRow {
        set: "Ixx",
        period_text: "1.6240",
        ..Default::default()
    })
    .unwrap();
    drop(log);
    assert_eq!(
        std::fs::read_to_string(&p).unwrap(),
        "set,repeat,period_s\nIxx,1,1.6238\nIxx,2,1.6235\nIxx,3,1.6240\n"
    );
}

/// A file holding only a BOM and blank lines gets a fresh header (without the BOM),
/// read back whole: the BOM's length is not skipped twice.
#[test]
fn a_bom_only_file_gets_a_whole_header() {
    let (_d, p) = log_with("\u{feff}\n  \n");
    let (mut log, _) = PeriodLog::open(&p, "t").unwrap();
    log.append(NewRow {
        set: "Ixx",
        period_text: "1.6240",
        ..Default::default()
    })
    .unwrap();
    assert_eq!(log.active("Ixx").len(), 1);
    drop(log);
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(text.starts_with("set,"), "{text:?}");
    let (log, _) = PeriodLog::open(&p, "t").unwrap();
    assert_eq!(log.active("Ixx").len(), 1);
}

#[test]
fn torn_fragment_is_set_aside_not_deleted() {
    let (d, p) = log_with("set,repeat,period_s,entered_at\nIxx,1,1.6238,2026-12-13T10:00:00Z\nIxx,2,1.62,2026-12");
    let (log, rep) = PeriodLog::open(&p, "t").unwrap();
    assert!(rep.notes[0].contains("moved to"), "{rep:?}");
    assert_eq!(log.active("Ixx").len(), 1);
    let side = std::fs::read_to_string(d.path().join("periods.csv.torn")).unwrap();
    assert_eq!(side, "Ixx,2,1.62,2026-12\n");
}

#[test]
fn rows_follow_the_file_columns_and_repeats_continue_from_the_max() {
    let (_d, p) = log_with("period_s,note,set,repeat\r\n1.6238,,Ixx,7\r\n1.6235,x,Ixx,2\r\n");
    let (mut log, _) = PeriodLog::open(&p, "t").unwrap();
    assert_eq!(log.next_repeat("Ixx"), 8);
    log.append(NewRow {
        set: "Ixx",
        period_text: "1.6230",
        note: "a, b",
        ..Default::default()
    })
    .unwrap();
    drop(log);
    assert!(
        std::fs::read_to_string(&p)
            .unwrap()
            .ends_with("\r\n1.6230,\"a, b\",Ixx,8\r\n")
    );
}

#[test]
fn a_second_log_is_refused_naming_the_holder() {
    let (_d, p) = log_with("");
    let (_log, _) = PeriodLog::open(&p, "A. Tech").unwrap();
    let e = PeriodLog::open(&p, "B").unwrap_err().to_string();
    assert!(e.contains("another `spinbal enter`") && e.contains("A. Tech"), "{e}");
}

#[test]
fn a_bad_row_on_file_is_reported_not_touched() {
    let text = "set,repeat,period_s\nIxx,1,1.6238\nIxx,2,1,6235\n";
    let (_d, p) = log_with("set,repeat,period_s\nIxx,1,1.6238\nIxx,2,abc\n");
    let (log, rep) = PeriodLog::open(&p, "t").unwrap();
    assert!(rep.notes[0].contains("periods.csv:3: period_s = \"abc\""), "{rep:?}");
    drop(log);
    assert_eq!(
        std::fs::read_to_string(&p).unwrap(),
        "set,repeat,period_s\nIxx,1,1.6238\nIxx,2,abc\n"
    );
    let (_d, p) = log_with(text);
    let e = PeriodLog::open(&p, "t").unwrap_err().to_string();
    assert!(e.contains("periods.csv:3: row has 4 fields, the header has 3"), "{e}");
}

#[test]
fn timestamps() {
    let t = std::time::UNIX_EPOCH + std::time::Duration::from_secs(1_781_385_005);
    let s = rfc3339_utc(t);
    assert!(is_complete_timestamp(&s), "{s}");
    assert!(!is_complete_timestamp(&s[..15]));
}
