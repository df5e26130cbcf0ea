//! BENCHMARKS.md is exactly what the report makes of the stored results in bench/results/:
//! nobody edits a figure by hand, every table stands under the command that printed it, and
//! the document stays short enough to read.
//!
//! A unit test of the library rather than an integration test of the crate: an integration
//! test makes `cargo test` build and link every benchmark binary first, each with the whole
//! application, which no test here runs.

use std::path::{Path, PathBuf};

use super::document::render;
use super::runner::RunPlan;
use super::stored;

#[test]
fn benchmarks_md_is_the_report_of_the_stored_results() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the bench crate sits in the repository");
    let plan = RunPlan::published(PathBuf::new());
    let areas = stored(root, &plan).unwrap_or_else(|e| panic!("{e:#}"));
    for a in &areas {
        for s in &a.steps {
            assert!(
                !s.provenance.quick,
                "{}: a --quick result is stored as published ({})",
                a.area.id, s.provenance.command
            );
        }
    }
    let want = render(&areas);
    let have = std::fs::read_to_string(root.join("BENCHMARKS.md")).expect("reading BENCHMARKS.md");
    assert!(
        have == want,
        "BENCHMARKS.md is not what `target/release/report --assemble` writes from bench/results/ \
         (edited by hand, or results changed without regenerating it)"
    );
    // The closed-loop study's tables (three profiles × five scenes × seven conditions, and
    // the goal-rich scenes) are what the issues ask to see beside their commands; past this
    // the document should split by area.
    let lines = want.lines().count();
    assert!(
        lines < 1000,
        "BENCHMARKS.md has {lines} lines (at most 999)"
    );
}
