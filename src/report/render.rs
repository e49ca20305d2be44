//! The report's document model — sections of paragraphs, tables, figures, warning
//! lists and the sign-off block — rendered to one self-contained HTML file (inline CSS
//! and SVG, no script, no network) and to Markdown (plots as linked SVG files).

use crate::format::esc;
use std::fmt::Write as _;

pub use crate::format::Table;

impl Table {
    fn html(&self, class: &str) -> String {
        let mut s = format!("<table{}><thead><tr>", attr_class(class));
        for h in &self.header {
            let _ = write!(s, "<th>{}</th>", esc(h));
        }
        s.push_str("</tr></thead><tbody>");
        for r in &self.rows {
            s.push_str("<tr>");
            for c in r {
                let class = match c.as_str() {
                    "PASS" => " class=\"pass\"",
                    "FAIL" => " class=\"fail\"",
                    _ => "",
                };
                let _ = write!(s, "<td{class}>{}</td>", list_cell(c));
            }
            s.push_str("</tr>");
        }
        s.push_str("</tbody></table>\n");
        s
    }

    fn md(&self) -> String {
        let cell = |c: &String| {
            if c.is_empty() {
                " ".to_string()
            } else {
                md_text(c).replace('|', "\\|")
            }
        };
        let mut s = format!(
            "| {} |\n|{}|\n",
            self.header.iter().map(cell).collect::<Vec<_>>().join(" | "),
            vec!["---"; self.header.len()].join("|")
        );
        for r in &self.rows {
            let _ = writeln!(s, "| {} |", r.iter().map(cell).collect::<Vec<_>>().join(" | "));
        }
        s
    }
}

/// A cell's HTML: a comma-separated list ("U01 B-M6-06, U05 W-M6-06") keeps each item
/// on one line, so a line never breaks inside a part id at its hyphen.
fn list_cell(c: &str) -> String {
    if !c.contains(", ") {
        return esc(c);
    }
    c.split(", ")
        .map(|item| format!("<span class=\"nw\">{}</span>", esc(item)))
        .collect::<Vec<_>>()
        .join(", ")
}

fn attr_class(class: &str) -> String {
    if class.is_empty() {
        String::new()
    } else {
        format!(" class=\"{class}\"")
    }
}

/// How much a warning matters to the reader.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Severity {
    /// The result may be wrong until this is resolved.
    High,
    /// The result stands, with the limitation stated.
    Medium,
    /// Information.
    Low,
}

impl Severity {
    pub fn label(self) -> &'static str {
        match self {
            Severity::High => "high",
            Severity::Medium => "medium",
            Severity::Low => "low",
        }
    }
}

/// One item of a warning list: severity, the section it concerns (id, title), text.
pub struct ListItem {
    pub severity: Severity,
    pub section_id: &'static str,
    pub section_title: &'static str,
    pub text: String,
}

/// A highlighted statement: good news or a limitation the reader must see.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Tone {
    Ok,
    Caution,
}

/// One block of a section.
pub enum Block {
    Para(String),
    /// A boxed statement, e.g. the branch-and-bound status.
    Callout {
        tone: Tone,
        text: String,
    },
    Table(Table),
    /// An inline SVG, also written as `file`.
    Figure {
        file: String,
        caption: String,
        svg: String,
    },
    Warnings(Vec<ListItem>),
    /// Roles with blank name, date and signature lines.
    SignOff(Vec<&'static str>),
}

/// One report section.
pub struct Section {
    pub id: &'static str,
    pub title: &'static str,
    pub blocks: Vec<Block>,
}

/// The whole report.
pub struct Document {
    pub title: String,
    /// Payload, session and report dates, build: the header line of the first page.
    pub meta: String,
    pub passes: bool,
    /// The banner's sentence: the verdict and, when it fails, the first failing row
    /// (and for a failed verification, what `verify` diagnosed first).
    pub headline: String,
    pub sections: Vec<Section>,
}

impl Document {
    /// Every figure's (file name, SVG), in document order.
    pub fn figures(&self) -> Vec<(&str, &str)> {
        self.sections
            .iter()
            .flat_map(|s| &s.blocks)
            .filter_map(|b| match b {
                Block::Figure { file, svg, .. } => Some((file.as_str(), svg.as_str())),
                _ => None,
            })
            .collect()
    }
}

/// The stylesheet, screen and print (`@media print`, `@page`).
pub(crate) const CSS: &str = include_str!("report.css");

/// The report as one self-contained HTML document.
pub fn html(doc: &Document) -> String {
    let title = esc(&doc.title);
    let mut h = format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>{title}</title>\n<style>\n{CSS}</style>\n</head>\n<body>\n\
         <header><h1>{title}</h1><p class=\"meta\">{}</p><p class=\"verdict {}\">{}</p></header>\n<nav>",
        esc(&doc.meta),
        if doc.passes { "pass" } else { "fail" },
        esc(&doc.headline),
    );
    for s in &doc.sections {
        let _ = write!(h, "<a href=\"#{}\">{}</a>", s.id, esc(s.title));
    }
    h.push_str("</nav>\n<main>\n");
    for s in &doc.sections {
        let _ = writeln!(h, "<section id=\"{}\"><h2>{}</h2>", s.id, esc(s.title));
        for b in &s.blocks {
            block_html(&mut h, b);
        }
        h.push_str("</section>\n");
    }
    h.push_str("</main>\n</body>\n</html>\n");
    h
}

fn block_html(h: &mut String, b: &Block) {
    match b {
        Block::Para(t) => {
            let _ = writeln!(h, "<p>{}</p>", esc(t));
        }
        Block::Callout { tone, text } => {
            let class = if *tone == Tone::Ok {
                "callout ok"
            } else {
                "callout caution"
            };
            let _ = writeln!(h, "<p class=\"{class}\">{}</p>", esc(text));
        }
        Block::Table(t) => h.push_str(&t.html("")),
        Block::Figure { file, caption, svg } => {
            let _ = writeln!(
                h,
                "<figure data-file=\"{file}\">{svg}<figcaption>{}</figcaption></figure>",
                esc(caption)
            );
        }
        Block::Warnings(items) if items.is_empty() => {
            h.push_str("<p>No warnings.</p>\n");
        }
        Block::Warnings(items) => {
            h.push_str("<ul class=\"warnings\">\n");
            for w in items {
                let _ = writeln!(
                    h,
                    "<li class=\"{sev}\"><span class=\"sev\">{sev}</span> <a class=\"where\" href=\"#{id}\">{title}</a> {}</li>",
                    esc(&w.text),
                    sev = w.severity.label(),
                    id = w.section_id,
                    title = esc(w.section_title),
                );
            }
            h.push_str("</ul>\n");
        }
        Block::SignOff(roles) => {
            h.push_str(
                "<table class=\"signoff\"><thead><tr><th>role</th><th>name</th><th>date</th><th>signature</th></tr></thead><tbody>",
            );
            for r in roles {
                let _ = write!(h, "<tr><th>{}</th><td></td><td></td><td></td></tr>", esc(r));
            }
            h.push_str("</tbody></table>\n");
        }
    }
}

/// Text as Markdown shows it: a `<` that would open an HTML tag (before a letter, `/`,
/// `!` or `?`) is escaped, so a name typed into a session (`SN <img …>`) stays text in
/// a Markdown viewer; `|E_n| < 3` is left as it reads.
fn md_text(t: &str) -> String {
    let mut out = String::with_capacity(t.len());
    let mut chars = t.chars().peekable();
    while let Some(c) = chars.next() {
        if c == '<'
            && chars
                .peek()
                .is_some_and(|n| n.is_ascii_alphabetic() || "/!?".contains(*n))
        {
            out.push('\\');
        }
        out.push(c);
    }
    out
}

/// The report as Markdown; figures link the SVG files written beside it.
pub fn markdown(doc: &Document) -> String {
    let mut md = format!(
        "# {}\n\n{}\n\n**{}**\n\n",
        md_text(&doc.title),
        md_text(&doc.meta),
        md_text(&doc.headline)
    );
    for s in &doc.sections {
        let _ = writeln!(md, "## {}\n", s.title);
        for b in &s.blocks {
            block_md(&mut md, b);
        }
    }
    md
}

fn block_md(md: &mut String, b: &Block) {
    match b {
        Block::Para(t) => {
            let _ = writeln!(md, "{}\n", md_text(t));
        }
        Block::Callout { text, .. } => {
            let _ = writeln!(md, "> **{}**\n", md_text(text));
        }
        Block::Table(t) => {
            let _ = writeln!(md, "{}", t.md());
        }
        Block::Figure { file, caption, .. } => {
            let caption = md_text(caption);
            let _ = writeln!(md, "![{caption}]({file})\n\n*{caption}*\n");
        }
        Block::Warnings(items) if items.is_empty() => md.push_str("No warnings.\n\n"),
        Block::Warnings(items) => {
            for w in items {
                let _ = writeln!(
                    md,
                    "- **{}** ({}): {}",
                    w.severity.label(),
                    w.section_title,
                    md_text(&w.text)
                );
            }
            md.push('\n');
        }
        Block::SignOff(roles) => {
            md.push_str("| role | name | date | signature |\n|---|---|---|---|\n");
            // NOTE: underscores give lines to write on when the Markdown is printed.
            for r in roles {
                let _ = writeln!(
                    md,
                    "| {r} | {} | {} | {} |",
                    "_".repeat(24),
                    "_".repeat(12),
                    "_".repeat(24)
                );
            }
            md.push('\n');
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn doc() -> Document {
        let mut t = Table::new(&["a|b", "verdict"]);
        t.row(vec!["x<y".into(), "PASS".into()]);
        t.row(vec!["SN <img src=x onerror=alert(1)> |P| < 2u".into(), "PASS".into()]);
        t.row(vec!["U01 B-M6-06, U05".into(), "FAIL".into()]);
        Document {
            title: "T & co".into(),
            meta: "meta".into(),
            passes: false,
            headline: "FAIL — coning".into(),
            sections: vec![Section {
                id: "s",
                title: "Section",
                blocks: vec![
                    Block::Para("p".into()),
                    Block::Table(t),
                    Block::Warnings(vec![ListItem {
                        severity: Severity::High,
                        section_id: "s",
                        section_title: "Section",
                        text: "careful".into(),
                    }]),
                    Block::SignOff(vec!["prepared by"]),
                ],
            }],
        }
    }

    #[test]
    fn html_escapes_and_marks_verdict_cells() {
        let h = html(&doc());
        assert!(h.contains("<title>T &amp; co</title>") && h.contains("<td>x&lt;y</td>"));
        assert!(h.contains("<td><span class=\"nw\">U01 B-M6-06</span>, <span class=\"nw\">U05</span></td>"));
        assert!(h.contains("<td class=\"pass\">PASS</td>") && h.contains("verdict fail"));
        assert!(h.contains("<li class=\"high\"><span class=\"sev\">high</span> <a class=\"where\" href=\"#s\">"));
        assert!(h.contains("<table class=\"signoff\">") && h.contains("@media print"));
    }

    #[test]
    fn markdown_escapes_pipes_and_lists_warnings() {
        let m = markdown(&doc());
        assert!(m.contains("| a\\|b | verdict |") && m.contains("- **high** (Section): careful"));
        assert!(m.contains("| prepared by | ____"));
        // A typed name cannot become HTML in a Markdown viewer; a comparison stays as it reads.
        assert!(
            m.contains("| SN \\<img src=x onerror=alert(1)> \\|P\\| < 2u | PASS |"),
            "{m}"
        );
    }
}
