//! BENCHMARKS.md from the stored results: a short head (how the file is made),
//! a contents list, then per area its paragraph and, per step, the command, when and how it
//! ran, and exactly what it printed. Nothing else goes in: no history, no hand-typed figure.

use std::fmt::Write as _;

use super::areas::Area;
use super::results::StepResult;

/// The generating command, as the head of the document names it.
pub const COMMAND: &str =
    "cargo build --release --workspace --all-features && target/release/report";

/// One area with its steps' results, in the areas' order.
pub struct AreaResults<'a> {
    pub area: &'a Area,
    pub steps: Vec<StepResult>,
}

/// The whole document.
pub fn render(areas: &[AreaResults<'_>]) -> String {
    let mut out = String::new();
    let quick = areas
        .iter()
        .flat_map(|a| &a.steps)
        .any(|s| s.provenance.quick);
    out.push_str("# Benchmarks\n\n");
    if quick {
        out.push_str(
            "**A quick run**: every table has its published shape, but the runs are short and \
             the figures are not the published ones.\n\n",
        );
    }
    let _ = writeln!(
        out,
        "Every table below is what the command named before it printed, on the machine and at the time \
         shown beside it. This file is generated from the results in `bench/results/` \
         (`{COMMAND}`; `--only AREA[,AREA]` reruns some sections and keeps the others; \
         `--quick` checks every table's shape in a few minutes into `target/report-quick/`). \
         Steal is the share of CPU time the hypervisor took from this virtual machine during \
         the command (`/proc/stat`) and load the 1-minute load average before → after it; the \
         host of these runs steals up to 20 % at times, and tail latencies follow it. What was tried and rejected is in \
         [docs/design-notes.md](docs/design-notes.md).\n"
    );

    // The contents on one line: a list of fourteen would be a screen of its own.
    let contents: Vec<String> = areas
        .iter()
        .map(|a| format!("[{}](#{})", a.area.title, anchor(a.area.title)))
        .collect();
    let _ = writeln!(out, "Contents: {}.", contents.join(" · "));
    for a in areas {
        let _ = write!(out, "\n## {}\n\n{}\n", a.area.title, a.area.about);
        for (step, s) in a.area.steps.iter().zip(&a.steps) {
            let p = &s.provenance;
            let mut when = format!("{}, {:.0} s", p.started_utc, p.wall_s);
            if let Some(steal) = p.steal_pct {
                let _ = write!(when, ", steal {steal:.1} %");
            }
            if let Some([l0, l1]) = p.load {
                let _ = write!(when, ", load {l0:.1} → {l1:.1}");
            }
            let _ = write!(when, "; {}", p.machine);
            let what = step.what;
            let _ = write!(
                out,
                "\n`{}` — {what}{}*{when}*\n\n",
                p.command,
                if what.is_empty() { "" } else { " " }
            );
            out.push_str(&single_blank_lines(&demote_headings(s.body.trim(), 4)));
        }
    }
    out
}

/// At most one empty line in a row (outside code blocks): the benchmarks' spacing is theirs,
/// the document's length is ours.
pub fn single_blank_lines(body: &str) -> String {
    let mut out = String::with_capacity(body.len());
    let (mut in_code, mut blank) = (false, false);
    for l in body.lines() {
        if l.starts_with("```") {
            in_code = !in_code;
        }
        let empty = !in_code && l.trim().is_empty();
        if !(empty && blank) {
            out.push_str(l);
            out.push('\n');
        }
        blank = empty;
    }
    out
}

/// GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens.
pub fn anchor(title: &str) -> String {
    title
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c.to_ascii_lowercase()),
            _ => None,
        })
        .collect()
}

/// Shifts a benchmark's markdown headings so its top level is `level`: its sections sit
/// under the step's, whatever level the benchmark used. Code blocks are left alone.
pub fn demote_headings(body: &str, level: usize) -> String {
    let is_heading = |l: &str| {
        let hashes = l.chars().take_while(|&c| c == '#').count();
        (hashes > 0 && l[hashes..].starts_with(' ')).then_some(hashes)
    };
    let mut in_code = false;
    let mut top = usize::MAX;
    for l in body.lines() {
        if l.starts_with("```") {
            in_code = !in_code;
        } else if !in_code {
            if let Some(h) = is_heading(l) {
                top = top.min(h);
            }
        }
    }
    if top == usize::MAX || top >= level {
        return body.to_string();
    }
    let shift = "#".repeat(level - top);
    let mut in_code = false;
    let mut out = String::with_capacity(body.len() + 64);
    for l in body.lines() {
        if l.starts_with("```") {
            in_code = !in_code;
        } else if !in_code && is_heading(l).is_some() {
            out.push_str(&shift);
        }
        out.push_str(l);
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_blank_line_at_most() {
        assert_eq!(
            single_blank_lines("a\n\n\nb\n```\n\n\n```\n"),
            "a\n\nb\n```\n\n\n```\n"
        );
    }

    #[test]
    fn anchors_like_github() {
        assert_eq!(
            anchor("Bridges: ROS 2 and two hosts over Zenoh"),
            "bridges-ros-2-and-two-hosts-over-zenoh"
        );
    }

    #[test]
    fn demotes_outside_code_only() {
        let body = "### A\n```\n# not a heading\n```\n#### B\n#hashtag\n";
        assert_eq!(
            demote_headings(body, 4),
            "#### A\n```\n# not a heading\n```\n##### B\n#hashtag\n"
        );
        assert_eq!(demote_headings("##### deep\n", 4), "##### deep\n");
    }
}
