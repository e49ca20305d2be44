use super::*;

/// A gate-event row cut before its `received_at` is torn; a whole one is kept.
#[test]
fn a_torn_event_row_is_told_from_a_whole_one() {
    let h = EVENT_LOG_HEADER.join(",");
    let whole = "Izz,run,7,blocked,1.177653,7\t0\t1.177653,,2026-12-25T03:06:00Z";
    let done = |rec: &csv::StringRecord| rec.get(7).is_some_and(is_complete_timestamp);
    assert!(whole_row(&h, whole, done));
    assert!(!whole_row(&h, &whole[..whole.len() - 3], done));
    assert!(!whole_row(&h, "Izz,run,7,blo", done));
    assert_eq!(seconds_text(3.639985000000001), "3.639985");
    assert_eq!(seconds_text(2.0), "2");
}
