//! Number and text formatting for every human-readable output and error message: the report, and
//! the terminal tables through `src/cli/output.rs` (`docs/engineer-guide.md` §3).

use crate::stats::{Interval, Summary};

/// What a cell shows for a value that does not exist.
pub const MISSING: &str = "—";
/// What a cell shows for NaN or ±∞.
pub const NOT_FINITE: &str = "not finite";

/// A number a file gave, as an error message quotes it: as written for magnitudes from
/// 10⁻⁷ to 10¹⁶ (`-0.000002`, `0.06`), in exponent form beyond (`1e-300`, not three
/// hundred digits).
pub fn value_text(v: f64) -> String {
    // NOTE: 10⁻⁷ keeps the tolerances of a payload file (2e-6 kg·m²) as a reader writes
    // them; 10¹⁶ is where Rust's `{:?}` of an f64 switches to exponent form.
    if v == 0.0 || !v.is_finite() || (1e-7..1e16).contains(&v.abs()) {
        v.to_string()
    } else {
        format!("{v:?}")
    }
}

/// A number after a unit change (kg → g), as [`value_text`] writes it without the
/// round-off of the multiplication: 0.00305 kg is "3.05", not "3.0500000000000003".
// NOTE: 12 significant digits: a file's value has at most ~15, and the conversion's
// round-off sits in the 16th and 17th.
pub fn converted_text(v: f64) -> String {
    value_text(converted(v))
}

/// A number after a unit change with the multiplication's round-off removed (12
/// significant digits): 0.00305 kg × 1000 is 3.05, not 3.0500000000000003.
pub fn converted(v: f64) -> f64 {
    format!("{v:.11e}").parse::<f64>().unwrap_or(v)
}

/// "10⁻⁷": a power of ten with a superscript exponent.
fn ten_to(e: i32) -> String {
    const SUP: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s = String::from("10");
    if e < 0 {
        s.push('⁻');
    }
    for c in e.unsigned_abs().to_string().chars() {
        s.push(c.to_digit(10).map_or(c, |d| SUP[d as usize]));
    }
    s
}

/// Decimal exponent of |x| after rounding to `digits` significant digits (9.996 with 3
/// digits is 10.0: exponent 1, not 0). `x` must be finite and non-zero.
fn exponent_after_rounding(x: f64, digits: i32) -> i32 {
    let e = x.abs().log10().floor() as i32;
    let scaled = (x.abs() / 10f64.powi(e - digits + 1)).round();
    if scaled >= 10f64.powi(digits) { e + 1 } else { e }
}

/// A number with `digits` significant figures: plain from 0.001 to 99 999, else
/// "1.23 × 10⁻⁷"; "not finite" for NaN and ±∞.
pub fn sig(x: f64, digits: usize) -> String {
    if !x.is_finite() {
        return NOT_FINITE.into();
    }
    if x == 0.0 {
        return "0".into();
    }
    let n = digits.max(1) as i32;
    let e = exponent_after_rounding(x, n);
    // NOTE: plain notation from 10⁻³ to 10⁵ (up to 3 leading zeros, 5 integer digits);
    // outside that range a reader miscounts zeros, so a power of ten is written.
    if (-3..5).contains(&e) {
        let decimals = (n - 1 - e).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{:.p$} × {}", x / 10f64.powi(e), ten_to(e), p = (n - 1) as usize)
    }
}

/// `value ± u` rounded to the uncertainty: u to two significant digits and the value
/// to the same decimal place (GUM §7.2.6), e.g. "0.30998 ± 0.00019",
/// "(0.2 ± 3.6) × 10⁻⁶", "(10.6433 ± 0.0075) × 10⁻³".
///
/// Edge cases: a non-finite value gives "not finite"; a non-finite or negative u gives
/// the value to 4 figures and "± not finite"; u = 0 gives the value to 6 figures
/// (trailing zeros dropped) "± 0".
pub fn pm(value: f64, u: f64) -> String {
    if !value.is_finite() {
        return NOT_FINITE.into();
    }
    if !u.is_finite() || u < 0.0 {
        return format!("{} ± {NOT_FINITE}", sig(value, 4));
    }
    if u == 0.0 {
        return format!("{} ± 0", trim_zeros(&sig(value, 6)));
    }
    let q = last_digit(u);
    let step = 10f64.powi(q);
    let u_r = (u / step).round() * step;
    let mut v_r = (value / step).round() * step;
    if v_r == 0.0 {
        v_r = 0.0; // no "-0.00"
    }
    let e = v_r.abs().max(u_r).log10().floor() as i32;
    match in_notation(&[v_r, u_r], q, e) {
        (t, None) => format!("{} ± {}", t[0], t[1]),
        (t, Some(power)) => format!("({} ± {}) × {power}", t[0], t[1]),
    }
}

/// The last kept digit 10^q of a value with standard uncertainty `u`.
// NOTE: u is shown to two significant digits; a u that rounds up to 100·10^q (0.0996 →
// 0.10) moves q up one place.
fn last_digit(u: f64) -> i32 {
    let q = u.log10().floor() as i32 - 1;
    if (u / 10f64.powi(q)).round() >= 100.0 { q + 1 } else { q }
}

/// `xs`, already rounded at 10^q, written in one notation for a magnitude of 10^e: plain
/// (no power), or scaled to an engineering power of ten (and that power).
// NOTE: plain while it needs at most 6 decimals, the last digit is at most 10³ and the
// number has at most 7 integer digits; else a power that is a multiple of 3, so that
// neighbouring rows of a table tend to share it.
fn in_notation(xs: &[f64], q: i32, e: i32) -> (Vec<String>, Option<String>) {
    if (-6..=3).contains(&q) && e < 7 {
        let d = (-q).max(0) as usize;
        return (xs.iter().map(|x| format!("{x:.d$}")).collect(), None);
    }
    let eng = 3 * e.div_euclid(3);
    let d = (eng - q).max(0) as usize;
    let s = 10f64.powi(eng);
    let texts = xs.iter().map(|x| format!("{:.d$}", x / s)).collect();
    (texts, (eng != 0).then(|| ten_to(eng)))
}

/// "1.50000" → "1.5", "2.000" → "2"; numbers without a decimal point unchanged.
fn trim_zeros(s: &str) -> String {
    match s.split_once(' ') {
        // "1.2300 × 10⁻⁷": trim the mantissa only.
        Some((m, rest)) => format!("{} {rest}", trim_zeros(m)),
        None if s.contains('.') => s.trim_end_matches('0').trim_end_matches('.').to_string(),
        None => s.to_string(),
    }
}

/// The statistics cells of a summary, as every table shows them: mean, std,
/// p95 [95 % CI], p99.7 [95 % CI], p95 log-normal, p99.7 log-normal.
pub fn summary_cells(s: &Summary) -> Vec<String> {
    vec![
        sig(s.mean, 3),
        sig(s.std, 3),
        format!("{} {}", sig(s.p95, 3), interval(&s.p95_ci95)),
        format!("{} {}", sig(s.p997, 3), interval(&s.p997_ci95)),
        sig(s.p95_lognormal, 3),
        sig(s.p997_lognormal, 3),
    ]
}

/// A coverage interval `[lo, hi]` rounded as [`pm`] rounds a value of standard
/// uncertainty `u` (the same last digit and power of ten): `[10.629, 10.658] × 10⁻³`.
pub fn interval_at_u(lo: f64, hi: f64, u: f64) -> String {
    if !(lo.is_finite() && hi.is_finite() && u.is_finite() && u > 0.0) {
        return format!("[{}, {}]", sig(lo, 4), sig(hi, 4));
    }
    let q = last_digit(u);
    let step = 10f64.powi(q);
    let (a, b) = ((lo / step).round() * step, (hi / step).round() * step);
    let e = a.abs().max(b.abs()).max(step).log10().floor() as i32;
    match in_notation(&[a, b], q, e) {
        (t, None) => format!("[{}, {}]", t[0], t[1]),
        (t, Some(power)) => format!("[{}, {}] × {power}", t[0], t[1]),
    }
}

/// A table as header + rows of text cells: built once by the stage that owns the
/// numbers, rendered by the terminal (comfy-table), the HTML and the Markdown report.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl Table {
    pub fn new(h: &[&str]) -> Self {
        Self {
            header: h.iter().map(|s| s.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    pub fn row(&mut self, r: Vec<String>) {
        self.rows.push(r);
    }
}

/// A 95 % confidence interval as "[lo, hi]", saying "N too small" for a missing bound.
pub fn interval(i: &Interval) -> String {
    match (i.lo, i.hi) {
        (Some(a), Some(b)) => format!("[{}, {}]", sig(a, 3), sig(b, 3)),
        (Some(a), None) => format!("[{}, {MISSING}] (N too small)", sig(a, 3)),
        _ => "N too small".into(),
    }
}

/// "PASS" / "FAIL" (the renderer colours these cells).
pub fn pass_fail(b: bool) -> String {
    if b { "PASS".into() } else { "FAIL".into() }
}

/// HTML text escaping (element content and attribute values).
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A p-value to two significant digits, or to three decimals above 0.99, where two
/// digits would round it to a certain 1.0.
pub fn p_value(p: f64) -> String {
    if p > 0.99 && p < 1.0 {
        format!("{:.3}", p.min(0.999))
    } else {
        sig(p, 2)
    }
}

/// The sentence with its first letter in upper case.
pub fn capitalised(t: &str) -> String {
    let mut c = t.chars();
    c.next().map_or(String::new(), |f| f.to_uppercase().chain(c).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_interval_is_rounded_as_its_value_would_be() {
        assert_eq!(interval_at_u(0.0106290, 0.0106580, 7.3e-6), "[10.6290, 10.6580] × 10⁻³");
        assert_eq!(pm(0.0106433, 7.3e-6), "(10.6433 ± 0.0073) × 10⁻³");
        assert_eq!(interval_at_u(1.62, 1.63, 0.001), "[1.6200, 1.6300]");
        assert_eq!(interval_at_u(9.612e-6, 2.411e-5, 3.7e-6), "[9.6, 24.1] × 10⁻⁶");
    }

    #[test]
    fn a_p_value_near_one_is_not_rounded_to_certainty() {
        assert_eq!(p_value(0.996), "0.996");
        assert_eq!(p_value(0.9999), "0.999");
        assert_eq!(p_value(1.0), "1.0");
        assert_eq!(p_value(0.43), "0.43");
        assert_eq!(p_value(2.1e-5), "2.1 × 10⁻⁵");
    }

    #[test]
    fn a_converted_value_drops_the_round_off() {
        assert_eq!(converted_text(0.00305 * 1e3), "3.05");
        assert_eq!(converted_text(0.00815 * 1e3), "8.15");
        assert_eq!(converted_text(2e-6 * 1e3), "0.002");
    }

    #[test]
    fn numbers_far_from_one_are_quoted_in_exponent_form() {
        assert_eq!(value_text(1e-300), "1e-300");
        assert_eq!(value_text(-2e-6), "-0.000002");
        assert_eq!(value_text(0.06), "0.06");
        assert_eq!(value_text(3e20), "3e20");
        assert_eq!(value_text(0.0), "0");
        assert_eq!(value_text(f64::NAN), "NaN");
    }

    #[test]
    fn significant_figures() {
        assert_eq!(sig(12.345, 3), "12.3");
        assert_eq!(sig(-0.012345, 2), "-0.012");
        assert_eq!(sig(1.2345e-7, 3), "1.23 × 10⁻⁷");
        assert_eq!(sig(6.02214e23, 3), "6.02 × 10²³");
        // Rounding carries into the exponent: 9.996 → 10.0, 9.9996e-7 → 1.00 × 10⁻⁶.
        assert_eq!(sig(9.996, 3), "10.0");
        assert_eq!(sig(9.9996e-7, 3), "1.00 × 10⁻⁶");
        assert_eq!(sig(0.0, 3), "0");
        assert_eq!(sig(f64::NAN, 3), "not finite");
        assert_eq!(sig(f64::NEG_INFINITY, 3), "not finite");
    }

    #[test]
    fn value_rounded_to_its_uncertainty() {
        // u to two significant digits, the value to the same decimal.
        assert_eq!(pm(0.30998, 0.00019), "0.30998 ± 0.00019");
        assert_eq!(pm(1.25580, 0.000567), "1.25580 ± 0.00057");
        assert_eq!(pm(3.14259, 0.2), "3.14 ± 0.20");
        // u rounding up to the next decade moves the decimal: 0.0996 → 0.10.
        assert_eq!(pm(1.23456, 0.0996), "1.23 ± 0.10");
        // Negative values, and a value that rounds to zero shows no sign.
        assert_eq!(pm(-1.5, 0.25), "-1.50 ± 0.25");
        assert_eq!(pm(-0.00001, 0.012), "0.000 ± 0.012");
        // u > |value|: the value keeps u's decimals, not its own significant figures.
        assert_eq!(pm(0.3, 2.0), "0.3 ± 2.0");
        assert_eq!(pm(2.03766e-7, 3.6e-6), "(0.2 ± 3.6) × 10⁻⁶");
        // Tiny and huge magnitudes: one engineering power of ten for both.
        assert_eq!(pm(1.06433e-2, 7.46e-6), "(10.6433 ± 0.0075) × 10⁻³");
        assert_eq!(pm(1.66556e-5, 3.57e-6), "(16.7 ± 3.6) × 10⁻⁶");
        assert_eq!(pm(6.02214076e23, 1.2e20), "(602.21 ± 0.12) × 10²¹");
        // Six decimals stay plain; more without a power of ten to factor out, too.
        assert_eq!(pm(0.96421, 0.000095), "0.964210 ± 0.000095");
        assert_eq!(pm(1.0, 1e-7), "1.00000000 ± 0.00000010");
        // Large u: the value is rounded to u's last digit, here tens.
        assert_eq!(pm(12_344.0, 360.0), "12340 ± 360");
        // u = 0: exact, shown as such.
        assert_eq!(pm(1.5, 0.0), "1.5 ± 0");
        assert_eq!(pm(2.0, 0.0), "2 ± 0");
        // Non-finite.
        assert_eq!(pm(f64::NAN, 0.1), "not finite");
        assert_eq!(pm(f64::INFINITY, 0.1), "not finite");
        assert_eq!(pm(1.25, f64::NAN), "1.250 ± not finite");
        assert_eq!(pm(1.25, -0.1), "1.250 ± not finite");
    }

    #[test]
    fn value_and_u_decimals_agree_on_a_grid() {
        // Property: the value and u strings always have the same number of decimals.
        for &v in &[-123.456, -0.5, 0.0, 1e-9, 0.7, 42.0, 9.9e4] {
            for &u in &[1e-6, 3.3e-5, 0.0049, 0.05, 0.96, 7.0, 250.0] {
                let s = pm(v, u);
                let core = s.trim_start_matches('(').split(')').next().unwrap_or("");
                let (a, b) = core.split_once(" ± ").unwrap_or_else(|| panic!("{s}"));
                let dec = |x: &str| x.split_once('.').map_or(0, |(_, d)| d.len());
                assert_eq!(dec(a), dec(b), "{v} ± {u}: {s}");
            }
        }
    }

    #[test]
    fn escaping_and_intervals() {
        assert_eq!(esc("<a&b>\""), "&lt;a&amp;b&gt;&quot;");
        let i = Interval {
            lo: Some(1.0),
            hi: None,
        };
        assert_eq!(interval(&i), "[1.00, —] (N too small)");
    }
}
