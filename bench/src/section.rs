//! Generated sections of BENCHMARKS.md: a benchmark that regenerates its figures replaces
//! only the text between its own markers, so hand-written context around it survives and
//! every figure has a single home.

use std::path::Path;

use anyhow::{bail, Context};

/// Replaces the section `name` (between `<!-- BEGIN name -->` and `<!-- END name -->`) of
/// the file at `path` with `body`. A file without the markers gets them appended; any other
/// file name is written whole, so `--out some.md` still works for a standalone copy.
pub fn write_section(path: &Path, name: &str, body: &str) -> anyhow::Result<()> {
    let begin = format!("<!-- BEGIN {name} -->");
    let end = format!("<!-- END {name} -->");
    let is_benchmarks = path.file_name().is_some_and(|f| f == "BENCHMARKS.md");
    if !is_benchmarks {
        return std::fs::write(path, body).with_context(|| format!("writing {}", path.display()));
    }
    let old = match std::fs::read_to_string(path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => String::new(),
        Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
    };
    let new = match (old.find(&begin), old.find(&end)) {
        (Some(b), Some(e)) if b < e => {
            format!("{}{begin}\n{body}\n{}", &old[..b], &old[e..])
        }
        (None, None) => format!("{old}\n{begin}\n{body}\n{end}\n"),
        _ => bail!(
            "{}: the markers of section {name} are broken",
            path.display()
        ),
    };
    std::fs::write(path, new).with_context(|| format!("writing {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_only_its_section() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("BENCHMARKS.md");
        std::fs::write(
            &p,
            "# B\nintro\n<!-- BEGIN x -->\nold\n<!-- END x -->\ntail\n",
        )
        .expect("write");
        write_section(&p, "x", "new").expect("section");
        let text = std::fs::read_to_string(&p).expect("read");
        assert_eq!(
            text,
            "# B\nintro\n<!-- BEGIN x -->\nnew\n<!-- END x -->\ntail\n"
        );
        write_section(&p, "y", "other").expect("append");
        assert!(std::fs::read_to_string(&p)
            .expect("read")
            .ends_with("<!-- BEGIN y -->\nother\n<!-- END y -->\n"));
    }
}
