//! Every command README.md and docs/*.md show is run here, so the documents cannot drift from
//! the binary. The ```sh blocks of each document are parsed line by line and run in order in
//! one temp working directory per document (where `data/`, `config/` and `examples/` link to
//! the checkout's, so commands read as from the repository root and files one block writes are
//! there for the next), each block under the pipeline lock and with its own iceoryx2 prefix.
//!
//! What a line may be:
//! * `shared-intent …`, `target/release/shared-intent …`, `shared-intent-inject …` and
//!   `cargo run --release [--features F] -- …` run against the binaries this test was built
//!   with (the last only when F is compiled in: the README's test command has
//!   `--all-features`); a trailing `&` runs one in the background as a shell job, `> FILE`
//!   sends its stdout to FILE. Each must exit successfully.
//! * `sleep S` and `kill %N …` (SIGTERM to the block's jobs, which must then exit cleanly)
//!   as in a shell. A background job still running at the end of its block fails the test.
//! * a Python example (`python3 X.py`, `venv/bin/python X.py`) runs with the Python of the
//!   test peers (`SHARED_INTENT_PYTHON`; under CI a missing one fails).
//! * anything else must be in [`NOT_RUN`] with the reason, or the test fails naming the line.
//!
//! An untagged ``` block after an sh block is example output: each of its lines (except `...`)
//! must match a line the sh block's foreground commands printed, with every number replaced by
//! `#` and runs of spaces collapsed (a line ending in `...` is matched as a prefix), so the
//! shape of what the documents show is the binary's.
//!
//! Time: the commands are written short (`--duration`, `--trials`), about a minute in all on
//! a quiet machine; every command has a generous timeout ([`COMMAND_TIMEOUT`]) because the
//! machine running the suite is shared.

use crate::common;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Lines shown in the documents that this test does not run, each with the reason.
const NOT_RUN: &[(&str, &str)] = &[
    (
        "cargo test --workspace --release --all-features",
        "the test command itself: it runs this test",
    ),
    (
        "cargo run --release --features view -- run --view",
        "serves for 120 s on the fixed port 8765 for a person to connect the Foxglove app; \
         docs/foxglove.md runs it shortened on a free port, and tests/integration/view_foxglove.rs runs it \
         with Foxglove's own client",
    ),
    (
        "shared-intent study --pipeline 1 --robot pybullet --scene table-4 --conditions none,default",
        "needs a Python with pybullet (SHARED_INTENT_PYTHON); \
         tests/integration/study_pipeline.rs::pipeline_trials_on_pybullets_panda_reach_the_studys_verdicts \
         runs it on two scenes, and fails under CI without that Python",
    ),
    (
        "python3 -m venv venv && venv/bin/pip install iceoryx2==0.10.0",
        "installs from PyPI; the test uses the Python of SHARED_INTENT_PYTHON, which .ci/run \
         installs with the same package",
    ),
];

/// Longest a single command may take: the longest shown runs for 10 s; the margin is for a
/// shared two-core machine where builds and other tests compete.
const COMMAND_TIMEOUT: Duration = Duration::from_secs(180);

/// One ```sh block: its first line number (1-based, of the fence) and its lines.
#[derive(Debug)]
struct Block {
    line: usize,
    lines: Vec<(usize, String)>,
    /// The untagged block that follows it, if any: (line of its fence, its lines).
    output: Option<(usize, Vec<String>)>,
}

/// The ```sh blocks of a Markdown text, each with the example output shown after it.
fn sh_blocks(text: &str) -> Vec<Block> {
    let mut blocks: Vec<Block> = Vec::new();
    let mut lines = text.lines().enumerate();
    while let Some((i, line)) = lines.next() {
        let fence = line.trim_end();
        if !fence.starts_with("```") {
            continue;
        }
        let tag = fence.trim_start_matches('`').trim();
        let mut body = Vec::new();
        for (j, l) in lines.by_ref() {
            if l.trim_end() == "```" {
                break;
            }
            body.push((j + 1, l.to_string()));
        }
        match tag {
            "sh" => blocks.push(Block {
                line: i + 1,
                lines: body,
                output: None,
            }),
            "" => {
                if let Some(b) = blocks.last_mut() {
                    if b.output.is_none() {
                        b.output = Some((i + 1, body.into_iter().map(|(_, l)| l).collect()));
                    }
                }
            }
            _ => {}
        }
    }
    blocks
}

/// Splits a command line into words: whitespace separates, '…' and "…" quote.
fn words(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut word = String::new();
    let mut in_word = false;
    let mut quote: Option<char> = None;
    for c in line.chars() {
        match quote {
            Some(q) if c == q => quote = None,
            Some(_) => word.push(c),
            None if c == '"' || c == '\'' => {
                quote = Some(c);
                in_word = true;
            }
            None if c.is_whitespace() => {
                if in_word {
                    out.push(std::mem::take(&mut word));
                    in_word = false;
                }
            }
            None => {
                word.push(c);
                in_word = true;
            }
        }
    }
    if in_word {
        out.push(word);
    }
    out
}

/// The line without its shell comment (a `#` at the start or after a space, outside quotes).
fn strip_comment(line: &str) -> &str {
    let mut quote: Option<char> = None;
    let mut prev = ' ';
    for (i, c) in line.char_indices() {
        match quote {
            Some(q) if c == q => quote = None,
            Some(_) => {}
            None if c == '"' || c == '\'' => quote = Some(c),
            None if c == '#' && prev.is_whitespace() => return line[..i].trim_end(),
            None => {}
        }
        prev = c;
    }
    line.trim_end()
}

/// The commands of a line: (text, runs in the background). `a & b &` gives two background
/// commands; a line with `&&` or `|` stays whole (it is a shell pipeline: listed or refused).
fn segments(line: &str) -> Vec<(String, bool)> {
    if line.contains("&&") || line.contains('|') {
        return vec![(line.trim().to_string(), false)];
    }
    let parts: Vec<&str> = line.split('&').collect();
    let last = parts.len() - 1;
    parts
        .iter()
        .enumerate()
        .filter(|(_, p)| !p.trim().is_empty())
        .map(|(i, p)| (p.trim().to_string(), i < last))
        .collect()
}

/// What one command of a document is.
#[derive(Debug)]
enum Step {
    /// A binary with its arguments, stdout to a file if redirected.
    Exec {
        program: PathBuf,
        args: Vec<String>,
        stdout_to: Option<String>,
    },
    /// A Python example script with its arguments.
    Python {
        args: Vec<String>,
    },
    Sleep(f64),
    Kill(Vec<usize>),
    /// Needs a cargo feature this build does not have.
    NeedsFeature(&'static str),
    NotRun(&'static str),
}

/// The feature a `shared-intent` command needs, judged by its subcommand and flags.
fn feature_of(args: &[String]) -> Option<&'static str> {
    let sub = args.first().map(String::as_str);
    if matches!(sub, Some("ros2") | Some("log")) || args.iter().any(|a| a == "--ros2") {
        return Some("ros2");
    }
    if sub == Some("view") || args.iter().any(|a| a == "--view") {
        return Some("view");
    }
    if sub == Some("bridge") || args.iter().any(|a| a == "--side") {
        return Some("zenoh");
    }
    None
}

fn feature_enabled(feature: &str) -> bool {
    /// The cargo features this test binary was built with.
    const BUILT: [(&str, bool); 3] = [
        ("ros2", cfg!(feature = "ros2")),
        ("zenoh", cfg!(feature = "zenoh")),
        ("view", cfg!(feature = "view")),
    ];
    BUILT.iter().any(|(f, on)| *f == feature && *on)
}

/// Classifies one command; `Err` names what is wrong with it.
fn step_of(text: &str) -> Result<Step, String> {
    if let Some((_, why)) = NOT_RUN.iter().find(|(cmd, _)| *cmd == text) {
        return Ok(Step::NotRun(why));
    }
    let mut w = words(text);
    let mut stdout_to = None;
    if let Some(at) = w.iter().position(|a| a == ">") {
        let file = w
            .get(at + 1)
            .cloned()
            .ok_or_else(|| format!("`{text}`: `>` without a file"))?;
        stdout_to = Some(file);
        w.truncate(at);
    }
    let Some(first) = w.first().cloned() else {
        return Err(format!("`{text}`: empty command"));
    };
    let rest: Vec<String> = w[1..].to_vec();
    let exec =
        |program: PathBuf, args: Vec<String>, stdout_to: Option<String>| match feature_of(&args) {
            Some(f) if !feature_enabled(f) => Step::NeedsFeature(f),
            _ => Step::Exec {
                program,
                args,
                stdout_to,
            },
        };
    match first.as_str() {
        "shared-intent" | "target/release/shared-intent" => {
            Ok(exec(PathBuf::from(common::EXE), rest, stdout_to))
        }
        "shared-intent-inject" | "target/release/shared-intent-inject" => {
            Ok(exec(common::inject_exe(), rest, stdout_to))
        }
        "cargo" => {
            // `cargo run --release [--features F] -- ARGS` is the binary built with F.
            let dashes = rest.iter().position(|a| a == "--");
            let (head, args) = match dashes {
                Some(d) => (&rest[..d], rest[d + 1..].to_vec()),
                None => return Err(format!("`{text}`: a cargo command that is not listed")),
            };
            let features: Vec<&str> = match head {
                [run, release] if run == "run" && release == "--release" => vec![],
                [run, release, flag, f]
                    if run == "run" && release == "--release" && flag == "--features" =>
                {
                    f.split(',').collect()
                }
                _ => return Err(format!("`{text}`: a cargo command that is not listed")),
            };
            for f in features {
                let known: &'static str = match f {
                    "ros2" => "ros2",
                    "zenoh" => "zenoh",
                    "view" => "view",
                    other => return Err(format!("`{text}`: unknown feature {other}")),
                };
                if !feature_enabled(known) {
                    return Ok(Step::NeedsFeature(known));
                }
            }
            Ok(exec(PathBuf::from(common::EXE), args, stdout_to))
        }
        "python3" | "venv/bin/python" if rest.first().is_some_and(|s| s.ends_with(".py")) => {
            Ok(Step::Python { args: rest })
        }
        "sleep" => rest
            .first()
            .and_then(|s| s.parse::<f64>().ok())
            .filter(|s| (0.0..=30.0).contains(s))
            .map(Step::Sleep)
            .ok_or_else(|| format!("`{text}`: sleep takes seconds (0-30)")),
        "kill" => rest
            .iter()
            .map(|j| {
                j.strip_prefix('%')
                    .and_then(|n| n.parse::<usize>().ok())
                    .ok_or_else(|| format!("`{text}`: kill takes shell jobs %N"))
            })
            .collect::<Result<Vec<_>, _>>()
            .map(Step::Kill),
        _ => Err(format!(
            "`{text}` is neither run by tests/integration/readme_commands.rs nor listed in its NOT_RUN \
             with a reason"
        )),
    }
}

/// Whether `shared-intent SUB` takes `--prefix` (asked of its `--help`, once per subcommand).
fn takes_prefix(program: &Path, sub: &str, cache: &mut HashMap<(PathBuf, String), bool>) -> bool {
    let key = (program.to_path_buf(), sub.to_string());
    if let Some(v) = cache.get(&key) {
        return *v;
    }
    let mut cmd = Command::new(program);
    if !sub.starts_with('-') {
        cmd.arg(sub);
    }
    let out = cmd
        .arg("--help")
        .output()
        .unwrap_or_else(|e| panic!("{} {sub} --help: {e}", program.display()));
    let v = String::from_utf8_lossy(&out.stdout).contains("--prefix");
    cache.insert(key, v);
    v
}

/// The arguments with every iceoryx2 prefix moved under `base`: `--prefix X` becomes
/// `--prefix BASE_X` (so the commands of one block still meet), and a command that takes a
/// prefix but shows none gets `--prefix BASE`, so no command runs under the default prefix
/// that a real pipeline on this machine may use.
fn with_prefix(args: &[String], base: &str, takes: bool) -> Vec<String> {
    let mut out = args.to_vec();
    if let Some(at) = out.iter().position(|a| a == "--prefix") {
        if let Some(v) = out.get_mut(at + 1) {
            *v = format!("{base}_{v}");
        }
    } else if takes {
        out.push("--prefix".into());
        out.push(base.into());
    }
    out
}

/// A background job of a block.
struct Job {
    text: String,
    child: Child,
    log: PathBuf,
}

/// Waits at most `timeout` for `child`; `None` if it is still running.
fn wait_for(child: &mut Child, timeout: Duration) -> Option<std::process::ExitStatus> {
    let until = Instant::now() + timeout;
    loop {
        match child.try_wait() {
            Ok(Some(s)) => return Some(s),
            Ok(None) if Instant::now() < until => std::thread::sleep(Duration::from_millis(20)),
            Ok(None) => return None,
            Err(e) => panic!("wait: {e}"),
        }
    }
}

fn log_of(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_default()
}

/// Replaces every number by `#` and collapses runs of whitespace: the shape of a line.
fn shape(line: &str) -> String {
    let mut out = String::new();
    let chars: Vec<char> = line.trim().chars().collect();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if c.is_ascii_digit() {
            while i < chars.len() && (chars[i].is_ascii_digit() || chars[i] == '.') {
                i += 1;
            }
            out.push('#');
            continue;
        }
        if c.is_whitespace() {
            while i < chars.len() && chars[i].is_whitespace() {
                i += 1;
            }
            out.push(' ');
            continue;
        }
        out.push(c);
        i += 1;
    }
    out
}

/// Where each document's commands run: a temp dir that sees the checkout's inputs.
fn workdir() -> tempfile::TempDir {
    let dir = common::tmp();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for name in ["data", "config", "examples"] {
        std::os::unix::fs::symlink(root.join(name), dir.path().join(name))
            .unwrap_or_else(|e| panic!("link {name}: {e}"));
    }
    dir
}

/// Runs the blocks of one document; returns the problems found (empty: all ran and passed).
fn run_document(name: &str, text: &str) -> Vec<String> {
    let dir = workdir();
    let cwd = dir.path();
    let mut problems = Vec::new();
    let mut help_cache = HashMap::new();
    for (b, block) in sh_blocks(text).iter().enumerate() {
        let at = format!("{name}:{}", block.line);
        // Classify the whole block first: a line that is neither run nor listed fails.
        let mut steps = Vec::new();
        for (line_no, line) in &block.lines {
            let line = strip_comment(line);
            if line.trim().is_empty() {
                continue;
            }
            for (seg, background) in segments(line) {
                match step_of(&seg) {
                    Ok(step) => steps.push((*line_no, seg, background, step)),
                    Err(e) => problems.push(format!("{name}:{line_no}: {e}")),
                }
            }
        }
        if let Some((_, _, _, Step::NeedsFeature(f))) = steps
            .iter()
            .find(|(_, _, _, s)| matches!(s, Step::NeedsFeature(_)))
        {
            eprintln!(
                "{at}: not run, this build lacks the feature `{f}` (run with --all-features)"
            );
            continue;
        }
        let python = if steps
            .iter()
            .any(|(_, _, _, s)| matches!(s, Step::Python { .. }))
        {
            match common::peers::python_with_iceoryx2() {
                Some(py) => Some(py),
                None => continue,
            }
        } else {
            None
        };
        // Every block waits for the pipeline lock, the in-process ones too: a `study` block
        // takes both cores for seconds, and beside another test's PyBullet trials that made
        // the arm trail its commands beyond that test's bound (seen once in three runs).
        let _lock = common::pipeline_lock();
        let base = common::unique_prefix(&format!("{}{b}", name.replace(['/', '.', '-'], "_")));
        let mut jobs: Vec<Job> = Vec::new();
        let mut printed = String::new();
        let mut failed = false;
        for (line_no, text, background, step) in steps {
            let here = format!("{name}:{line_no}: `{text}`");
            let (mut cmd, stdout_to) = match step {
                Step::NotRun(why) => {
                    eprintln!("{here}: not run: {why}");
                    continue;
                }
                Step::NeedsFeature(_) => continue,
                Step::Sleep(s) => {
                    std::thread::sleep(Duration::from_secs_f64(s));
                    continue;
                }
                Step::Kill(ids) => {
                    for id in ids {
                        let Some(job) = id.checked_sub(1).and_then(|i| jobs.get_mut(i)) else {
                            problems.push(format!("{here}: no job %{id}"));
                            failed = true;
                            continue;
                        };
                        // SAFETY: signalling a child of this test.
                        unsafe { libc::kill(job.child.id() as i32, libc::SIGTERM) };
                        match wait_for(&mut job.child, Duration::from_secs(30)) {
                            Some(s) if s.success() => {}
                            Some(s) => {
                                failed = true;
                                problems.push(format!(
                                    "{here}: `{}` exited {s} on SIGTERM:\n{}",
                                    job.text,
                                    log_of(&job.log)
                                ));
                            }
                            None => {
                                failed = true;
                                problems.push(format!(
                                    "{here}: `{}` did not stop on SIGTERM",
                                    job.text
                                ));
                            }
                        }
                    }
                    continue;
                }
                Step::Exec {
                    program,
                    args,
                    stdout_to,
                } => {
                    let sub = args.first().cloned().unwrap_or_default();
                    // `study` touches iceoryx2 (and accepts `--prefix`) only with `--pipeline`.
                    let in_process_study =
                        sub == "study" && !args.iter().any(|a| a == "--pipeline");
                    let takes = !in_process_study && takes_prefix(&program, &sub, &mut help_cache);
                    let mut cmd = Command::new(&program);
                    cmd.args(with_prefix(&args, &base, takes));
                    (cmd, stdout_to)
                }
                Step::Python { args } => {
                    let mut cmd = Command::new(python.as_deref().unwrap_or("python3"));
                    cmd.args(with_prefix(&args, &base, false));
                    (cmd, None)
                }
            };
            cmd.current_dir(cwd).stdin(Stdio::null());
            let log = cwd.join(format!(".readme-{line_no}-{}.log", jobs.len()));
            let log_file = std::fs::File::create(&log).expect("log file");
            let err_file = log_file.try_clone().expect("log file");
            match &stdout_to {
                Some(f) => cmd.stdout(std::fs::File::create(cwd.join(f)).expect("redirect")),
                None => cmd.stdout(log_file),
            };
            cmd.stderr(err_file);
            let mut child = match cmd.spawn() {
                Ok(c) => c,
                Err(e) => {
                    problems.push(format!("{here}: cannot start: {e}"));
                    failed = true;
                    break;
                }
            };
            if background {
                jobs.push(Job {
                    text: text.clone(),
                    child,
                    log,
                });
                continue;
            }
            let started = Instant::now();
            let status = wait_for(&mut child, COMMAND_TIMEOUT);
            let output = log_of(&log);
            match status {
                Some(s) if s.success() => {
                    eprintln!("{here}: ok in {:.1} s", started.elapsed().as_secs_f64());
                    printed += &output;
                }
                Some(s) => {
                    problems.push(format!("{here}: exited {s}:\n{output}"));
                    failed = true;
                }
                None => {
                    let _ = child.kill();
                    let _ = child.wait();
                    problems.push(format!("{here}: still running after {COMMAND_TIMEOUT:?}"));
                    failed = true;
                }
            }
            if failed {
                break;
            }
        }
        // Every background job must have ended by itself or been stopped by the block.
        for mut job in jobs {
            match wait_for(&mut job.child, COMMAND_TIMEOUT) {
                Some(s) if s.success() || failed => {}
                Some(s) => {
                    failed = true;
                    problems.push(format!(
                        "{at}: background `{}` exited {s}:\n{}",
                        job.text,
                        log_of(&job.log)
                    ));
                }
                None => {
                    let _ = job.child.kill();
                    let _ = job.child.wait();
                    failed = true;
                    problems.push(format!(
                        "{at}: background `{}` still running at the end of its block",
                        job.text
                    ));
                }
            }
        }
        if failed {
            continue;
        }
        if let Some((out_line, expected)) = &block.output {
            let got: Vec<String> = printed.lines().map(shape).collect();
            for want in expected {
                let w = want.trim();
                if w.is_empty() || w == "..." {
                    continue;
                }
                let found = match w.strip_suffix("...") {
                    Some(head) => {
                        let head = shape(head);
                        got.iter().any(|g| g.starts_with(head.trim_end()))
                    }
                    None => got.contains(&shape(w)),
                };
                if !found {
                    problems.push(format!(
                        "{name}:{out_line}: the example output line `{w}` matches nothing the \
                         block at line {} printed:\n{printed}",
                        block.line
                    ));
                }
            }
        }
    }
    problems
}

/// One test per document, each `name => "path"`, and [`DOCUMENTS`], the paths, from the
/// same list: so libtest runs the documents side by side, a failure names its document, and
/// [`every_document_with_commands_has_its_test`] checks the very list the tests come from.
macro_rules! document_tests {
    ($($test:ident => $path:literal),* $(,)?) => {
        /// README.md and every docs/*.md with a ```sh block, in the order of their tests.
        const DOCUMENTS: &[&str] = &[$($path),*];
        $(
            #[test]
            fn $test() {
                commands_of_run($path);
            }
        )*
    };
}

document_tests! {
    every_command_in_the_readme_runs => "README.md",
    every_command_in_docs_foxglove_runs => "docs/foxglove.md",
    every_command_in_docs_interfaces_runs => "docs/interfaces.md",
    every_command_in_docs_models_runs => "docs/models.md",
    every_command_in_docs_operators_runs => "docs/operators.md",
    every_command_in_docs_ros2_runs => "docs/ros2.md",
    every_command_in_docs_troubleshooting_runs => "docs/troubleshooting.md",
    every_command_in_docs_two_hosts_runs => "docs/two-hosts.md",
}

fn read_document(name: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

/// Runs every command of one document and fails with all the problems found.
fn commands_of_run(name: &str) {
    let problems = run_document(name, &read_document(name));
    assert!(
        problems.is_empty(),
        "{} problem(s):\n{}",
        problems.len(),
        problems.join("\n\n")
    );
}

/// A new document with commands, or a document that lost its last one, must change the
/// list of `document_tests!`, so no document's commands go unrun.
#[test]
fn every_document_with_commands_has_its_test() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut with_commands = vec!["README.md".to_string()];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root.join("docs"))
        .expect("docs/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    docs.sort();
    for p in docs {
        let name = format!(
            "docs/{}",
            p.file_name()
                .map(|n| n.to_string_lossy())
                .unwrap_or_default()
        );
        if !sh_blocks(&read_document(&name)).is_empty() {
            with_commands.push(name);
        }
    }
    assert_eq!(
        with_commands, DOCUMENTS,
        "the documents with ```sh blocks are not the ones DOCUMENTS lists"
    );
}

#[test]
fn the_readme_shows_the_two_quick_start_commands() {
    let text = read_document("README.md");
    let blocks = sh_blocks(&text);
    let first: Vec<&str> = blocks
        .iter()
        .take(2)
        .filter_map(|b| b.lines.first().map(|(_, l)| l.as_str()))
        .collect();
    assert_eq!(
        first,
        [
            "cargo run --release -- run",
            "cargo test --workspace --release --all-features"
        ],
        "the quick start's two commands come first"
    );
    // What it is, the two commands and what they show fit one screen.
    let quick_start = text.split("\n## Commands").next().unwrap_or_default();
    let lines = quick_start.lines().count();
    assert!(
        lines <= 40,
        "the README's opening and quick start take {lines} lines, more than a screen's 40"
    );
}

#[test]
fn a_line_neither_run_nor_listed_is_refused() {
    assert!(step_of("ros2 topic echo /shared_intent/command").is_err());
    assert!(step_of("cargo build --release").is_err());
    assert!(step_of("shared-intent run --duration 2").is_ok());
    assert!(matches!(
        step_of("cargo test --workspace --release --all-features"),
        Ok(Step::NotRun(_))
    ));
    assert_eq!(
        segments("a --x 1 & b & c &"),
        [
            ("a --x 1".to_string(), true),
            ("b".to_string(), true),
            ("c".to_string(), true)
        ]
    );
    assert_eq!(strip_comment("kill %1   # stop it"), "kill %1");
    assert_eq!(
        words(r#"plot latency run.json --title "a b""#),
        ["plot", "latency", "run.json", "--title", "a b"]
    );
}

#[test]
fn shapes_ignore_numbers_but_not_words() {
    assert_eq!(
        shape("accuracy 92.0 %  of poses"),
        shape("accuracy 71.6 % of poses")
    );
    assert_ne!(shape("accuracy 92.0 %"), shape("precision 92.0 %"));
    assert_eq!(shape("K=10 -1.432e-2"), "K=# -#e-#");
}
