//! The documentation cannot rot: the README, the user guide (`docs/src/`),
//! ARCHITECTURE.md and results/README.md are held to the code.
//!
//! - the committed CLI reference (`docs/src/reference/`, `docs/man/`, the
//!   tail of `docs/src/SUMMARY.md`) is what `jostle reference` writes now;
//! - every relative link and image resolves, anchors included, and every
//!   chapter is in `SUMMARY.md`;
//! - every `jostle` command in a ```sh block runs, in a short version (the
//!   sizes and step counts shrunk, see [`shorten`]), each block as one
//!   script in a fresh folder; the few that cannot run here (a window, a
//!   launcher) are parsed by the real CLI instead (`--help` appended: clap
//!   rejects an unknown option or a bad value before it prints help).

mod common;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use pulldown_cmark::{CodeBlockKind, Event, Parser, Tag, TagEnd};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Every Markdown file the docs test covers.
fn markdown_files() -> Vec<PathBuf> {
    let r = root();
    let mut files = vec![
        r.join("README.md"),
        r.join("ARCHITECTURE.md"),
        r.join("results/README.md"),
    ];
    let mut stack = vec![r.join("docs/src")];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "md") {
                files.push(p);
            }
        }
    }
    files.sort();
    files
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn rel(p: &Path) -> String {
    p.strip_prefix(root()).unwrap_or(p).display().to_string()
}

// --- the CLI reference -------------------------------------------------------

#[test]
fn the_cli_reference_is_what_the_cli_says() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(tmp.path().join("src")).unwrap();
    std::fs::copy(
        root().join("docs/src/SUMMARY.md"),
        tmp.path().join("src/SUMMARY.md"),
    )
    .unwrap();
    let o = common::jostle(
        tmp.path(),
        &["reference", "--docs", tmp.path().to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let fix = "regenerate it: cargo run -- reference --docs docs";
    assert_eq!(
        read(&tmp.path().join("src/SUMMARY.md")),
        read(&root().join("docs/src/SUMMARY.md")),
        "docs/src/SUMMARY.md's reference list is stale: {fix}"
    );
    for sub in ["src/reference", "man"] {
        let names = |d: &Path| -> BTreeSet<String> {
            std::fs::read_dir(d)
                .unwrap_or_else(|e| panic!("{}: {e} ({fix})", d.display()))
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        };
        let fresh = names(&tmp.path().join(sub));
        let committed = names(&root().join("docs").join(sub));
        assert!(fresh.len() > 10, "only {} pages in {sub}", fresh.len());
        assert_eq!(
            fresh, committed,
            "docs/{sub} holds other files than the CLI has: {fix}"
        );
        for name in fresh {
            assert!(
                read(&tmp.path().join(sub).join(&name))
                    == read(&root().join("docs").join(sub).join(&name)),
                "docs/{sub}/{name} is stale: {fix}"
            );
        }
    }
}

#[test]
fn the_reference_names_every_option_of_run() {
    // Not only equal to the generator's output: the generator must see the
    // options (a generator that wrote nothing would pass the test above).
    let page = read(&root().join("docs/src/reference/jostle-run.md"));
    for option in [
        "--engine",
        "--response",
        "--checkpoint-every",
        "--restart",
        "--save-every",
    ] {
        assert!(
            page.contains(&format!("--{}", &option[2..])),
            "jostle-run.md lacks {option}"
        );
    }
    assert!(
        page.contains("Default: `200`"),
        "run's step default is not shown"
    );
    let man = read(&root().join("docs/man/jostle-run.1"));
    assert!(
        man.contains("checkpoint\\-every"),
        "the man page lacks --checkpoint-every"
    );
}

// --- links -------------------------------------------------------------------

/// The anchor a heading gets, as GitHub and mdBook make it: lower case,
/// letters, digits, `-` and `_` kept, blanks to `-`, the rest dropped.
fn slug(heading: &str) -> String {
    heading
        .chars()
        .filter_map(|c| {
            if c.is_alphanumeric() || c == '-' || c == '_' {
                Some(c.to_lowercase().next().unwrap())
            } else if c.is_whitespace() {
                Some('-')
            } else {
                None
            }
        })
        .collect()
}

fn anchors(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut current: Option<String> = None;
    for ev in Parser::new(text) {
        match ev {
            Event::Start(Tag::Heading { .. }) => current = Some(String::new()),
            Event::Text(t) | Event::Code(t) => {
                if let Some(h) = current.as_mut() {
                    h.push_str(&t);
                }
            }
            Event::End(TagEnd::Heading(_)) => {
                let s = slug(&current.take().unwrap());
                // GitHub numbers repeated headings: -1, -2, …
                let mut name = s.clone();
                let mut k = 1;
                while !out.insert(name.clone()) {
                    name = format!("{s}-{k}");
                    k += 1;
                }
            }
            _ => {}
        }
    }
    out
}

#[test]
fn every_relative_link_in_the_docs_resolves() {
    let mut broken = Vec::new();
    let mut count = 0;
    for file in markdown_files() {
        let text = read(&file);
        for ev in Parser::new(&text) {
            let dest = match ev {
                Event::Start(Tag::Link { dest_url, .. })
                | Event::Start(Tag::Image { dest_url, .. }) => dest_url.to_string(),
                _ => continue,
            };
            if dest.contains("://") || dest.starts_with("mailto:") {
                continue;
            }
            count += 1;
            let (path, anchor) = match dest.split_once('#') {
                Some((p, a)) => (p, Some(a)),
                None => (dest.as_str(), None),
            };
            let target = if path.is_empty() {
                file.clone()
            } else {
                file.parent().unwrap().join(path)
            };
            if !target.exists() {
                broken.push(format!("{}: {dest} (no such file)", rel(&file)));
                continue;
            }
            if let Some(a) = anchor
                && target.extension().is_some_and(|x| x == "md")
                && !anchors(&read(&target)).contains(a)
            {
                broken.push(format!(
                    "{}: {dest} (no heading #{a} in {})",
                    rel(&file),
                    rel(&target)
                ));
            }
        }
    }
    assert!(
        count > 50,
        "only {count} relative links found: is the parser reading the files?"
    );
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
}

#[test]
fn every_chapter_is_in_the_summary() {
    let src = root().join("docs/src");
    let summary = read(&src.join("SUMMARY.md"));
    let mut listed = BTreeSet::new();
    for ev in Parser::new(&summary) {
        if let Event::Start(Tag::Link { dest_url, .. }) = ev {
            listed.insert(src.join(dest_url.as_ref()));
        }
    }
    for file in markdown_files() {
        if file.starts_with(&src) && file.file_name().unwrap() != "SUMMARY.md" {
            assert!(
                listed.contains(&file),
                "{} is not in docs/src/SUMMARY.md",
                rel(&file)
            );
        }
    }
    for chapter in &listed {
        assert!(
            chapter.exists(),
            "SUMMARY.md lists {}, which does not exist",
            rel(chapter)
        );
    }
}

#[test]
fn the_readme_is_a_front_door() {
    let readme = read(&root().join("README.md"));
    let lines = readme.lines().count();
    assert!(
        lines <= 260,
        "README.md has {lines} lines: move detail into the guide (docs/src/)"
    );
    for command in ["scripts/run.sh", "scripts/test.sh"] {
        assert!(readme.contains(command), "README.md must show {command}");
    }
    // History lives in results/README.md: no commit hashes in the README
    // or the guide (seven or more hex digits with at least one letter and
    // one digit, as `git log --oneline` prints them).
    for file in markdown_files() {
        // The reference is generated; results/README.md is where history
        // lives; ARCHITECTURE.md is for developers.
        if file.starts_with(root().join("docs/src/reference"))
            || file.ends_with("results/README.md")
            || file.ends_with("ARCHITECTURE.md")
        {
            continue;
        }
        for (k, line) in read(&file).lines().enumerate() {
            for word in line.split(|c: char| !c.is_ascii_alphanumeric()) {
                let hexish = word.len() >= 7
                    && word.len() <= 12
                    && word
                        .chars()
                        .all(|c| c.is_ascii_hexdigit() && !c.is_ascii_uppercase())
                    && word.chars().any(|c| c.is_ascii_digit())
                    && word.chars().any(|c| c.is_ascii_alphabetic());
                assert!(
                    !hexish,
                    "{}:{}: `{word}` looks like a commit hash: history goes in results/README.md",
                    rel(&file),
                    k + 1
                );
            }
        }
    }
}

// --- commands ----------------------------------------------------------------

/// A documented shell block: where it is and its lines, continuations
/// joined and comments dropped.
struct Block {
    file: PathBuf,
    lines: Vec<String>,
}

fn sh_blocks() -> Vec<Block> {
    let mut out = Vec::new();
    for file in markdown_files() {
        if file.starts_with(root().join("docs/src/reference")) {
            continue; // usage lines with placeholders, checked above
        }
        let text = read(&file);
        let mut inside = false;
        let mut body = String::new();
        for ev in Parser::new(&text) {
            match ev {
                Event::Start(Tag::CodeBlock(CodeBlockKind::Fenced(lang))) => {
                    inside = matches!(lang.as_ref(), "sh" | "bash" | "console" | "shell");
                    body.clear();
                }
                Event::Start(Tag::CodeBlock(CodeBlockKind::Indented)) => {
                    panic!(
                        "{}: an indented code block: fence it (```sh or ```text)",
                        rel(&file)
                    )
                }
                Event::Text(t) if inside => body.push_str(&t),
                Event::End(TagEnd::CodeBlock) if inside => {
                    inside = false;
                    out.push(Block {
                        file: file.clone(),
                        lines: join_lines(&body),
                    });
                }
                _ => {}
            }
        }
    }
    out
}

fn join_lines(body: &str) -> Vec<String> {
    let mut lines = Vec::new();
    let mut current = String::new();
    for raw in body.lines() {
        let line = raw.trim();
        if let Some(head) = line.strip_suffix('\\') {
            current.push_str(head.trim_end());
            current.push(' ');
            continue;
        }
        current.push_str(line);
        let full = strip_comment(&current).trim().to_string();
        if !full.is_empty() {
            lines.push(full);
        }
        current.clear();
    }
    lines
}

/// The line without a trailing `# comment` (a `#` after a blank, outside
/// quotes).
fn strip_comment(line: &str) -> String {
    let mut quote = None;
    let mut prev = ' ';
    for (i, c) in line.char_indices() {
        match (quote, c) {
            (None, '\'' | '"') => quote = Some(c),
            (Some(q), c) if c == q => quote = None,
            (None, '#') if prev.is_whitespace() => return line[..i].to_string(),
            _ => {}
        }
        prev = c;
    }
    line.to_string()
}

/// What the test does with a documented line.
#[derive(Debug, PartialEq)]
enum Plan {
    /// Run `jostle` with these arguments.
    Run(Vec<String>),
    /// Parse with the real CLI only (`--help` appended), and why.
    Parse(Vec<String>, &'static str),
    /// Not a jostle command: covered elsewhere, and where.
    Elsewhere(&'static str),
}

/// Options whose values are capped in the short version: sizes, step
/// counts and frequencies, so every documented run takes seconds.
const CAPS: &[(&str, u64)] = &[
    ("-n", 600),
    ("--spheres", 600),
    ("-s", 30),
    ("--steps", 30),
    ("--save-every", 10),
    ("--checkpoint-every", 10),
    ("--frames", 3),
    // A frame of a trajectory the short run wrote (4 frames at most).
    ("--frame", 3),
    ("--every", 5),
    ("--max-n", 4096),
    ("--brute-max-n", 2048),
    ("--particles", 20_000),
    ("--pour-rate", 100_000),
    // A benchmark's one size.
    ("--sizes", 4096),
];

/// The short version of a documented command.
fn shorten(args: &[String]) -> Vec<String> {
    let mut out: Vec<String> = Vec::with_capacity(args.len());
    let mut k = 0;
    while k < args.len() {
        let a = &args[k];
        let (name, inline) = match a.split_once('=') {
            Some((n, v)) if n.starts_with('-') => (n.to_string(), Some(v.to_string())),
            _ => (a.clone(), None),
        };
        if let Some(&(_, cap)) = CAPS.iter().find(|(o, _)| *o == name) {
            let value = inline.clone().or_else(|| args.get(k + 1).cloned());
            if let Some(v) = value.as_deref().and_then(|v| v.parse::<f64>().ok()) {
                let short = (v.min(cap as f64)).round().max(1.0) as u64;
                out.push(name.clone());
                out.push(short.to_string());
                k += if inline.is_some() { 1 } else { 2 };
                continue;
            }
        }
        out.push(a.clone());
        k += 1;
    }
    // Benchmarks at their smallest.
    let sub: Vec<&str> = out.iter().take(2).map(String::as_str).collect();
    match sub.as_slice() {
        ["bench", "fall" | "chute" | "paper" | "drum"] if !out.iter().any(|a| a == "--quick") => {
            out.push("--quick".into())
        }
        // A case file's run without `-s` runs the case's own steps (the
        // silo's 60,000): capped as `-s` is.
        ["run", case]
            if case.ends_with(".toml")
                && !out
                    .iter()
                    .any(|a| a == "-s" || a == "--steps" || a.starts_with("--steps=")) =>
        {
            out.extend(["-s".into(), "30".into()])
        }
        _ => {}
    }
    out
}

fn plan(line: &str) -> Plan {
    let words = shlex::split(line).unwrap_or_else(|| panic!("cannot split `{line}` into words"));
    let (first, rest) = words.split_first().expect("a non-empty line");
    match first.as_str() {
        "jostle" | "target/release/jostle" => {
            let args = rest.to_vec();
            match args.first().map(String::as_str) {
                Some("view") => Plan::Parse(
                    args,
                    "opens a window (tests/viewer.rs drives it under Xvfb)",
                ),
                Some("bench")
                    if matches!(
                        args.get(1).map(String::as_str),
                        Some("soak" | "io" | "mpi" | "render")
                    ) =>
                {
                    Plan::Parse(
                        args,
                        "a benchmark of minutes to hours (bench soak and bench io have their own tests)",
                    )
                }
                Some("bench") if args.get(1).map(String::as_str) == Some("scale") => Plan::Parse(
                    args,
                    "every engine at two sizes, 50 s here: tests/cli.rs runs `bench scale --quick`",
                ),
                _ => Plan::Run(shorten(&args)),
            }
        }
        "mpirun" | "srun" => match words.iter().position(|w| w.ends_with("jostle")) {
            Some(i) => Plan::Parse(
                words[i + 1..].to_vec(),
                "needs an MPI build and launcher (tests/mpi.rs runs mpirun)",
            ),
            None => Plan::Elsewhere("an MPI launcher line"),
        },
        "scripts/test.sh" | "bash" if line.contains("scripts/test.sh") => {
            Plan::Elsewhere("CI runs it (.ci/run)")
        }
        "scripts/run.sh"
        | "scripts/setup.sh"
        | "scripts/web.sh"
        | "scripts/web-test.sh"
        | "scripts/python.sh"
        | "scripts/interop.sh"
        | "scripts/bench-model.sh"
        | "scripts/bench-lammps-chute.sh"
        | "scripts/viewer-soak.sh"
        | "scripts/web-bench.sh"
        | "scripts/web-screenshot.sh"
        | "scripts/docs.sh"
        | "scripts/gpu/prepare.sh" => Plan::Elsewhere(
            "a project script: scripts/test.sh runs the test ones, the others build releases",
        ),
        "cargo" | "pip" | "python" | "python3" | "maturin" | "lmp" | "mdbook" | "sbatch" | "cd"
        | "export" | "git" | "ls" | "open" | "xdg-open" => {
            Plan::Elsewhere("not jostle: a build, install or other tool's line")
        }
        other => panic!(
            "`{line}`: the docs test does not know `{other}`: teach tests/docs.rs's `plan` about it"
        ),
    }
}

#[test]
fn short_versions_keep_every_option_and_shrink_the_sizes() {
    let args: Vec<String> =
        "run -n 1000000 --response dem -s 2000000 --save-every 5000 --out heap.dump"
            .split(' ')
            .map(String::from)
            .collect();
    let short = shorten(&args);
    assert_eq!(
        short.join(" "),
        "run -n 600 --response dem -s 30 --save-every 10 --out heap.dump"
    );
    assert_eq!(
        shorten(&["run".into(), "-n=4096".into()]).join(" "),
        "run -n 600"
    );
    assert_eq!(
        join_lines("jostle run \\\n    -n 5   # five\n\n# a comment\njostle info\n"),
        vec!["jostle run -n 5".to_string(), "jostle info".to_string()]
    );
    assert!(matches!(plan("jostle view traj.dump"), Plan::Parse(..)));
    assert_eq!(
        shorten(&[
            "run".into(),
            "silo.toml".into(),
            "--out".into(),
            "f.csv".into()
        ])
        .join(" "),
        "run silo.toml --out f.csv -s 30"
    );
}

fn run_line(dir: &Path, args: &[String], what: &str) -> std::process::Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_jostle"))
        .args(args)
        .current_dir(dir)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("start jostle");
    let start = Instant::now();
    let limit = Duration::from_secs(180);
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if start.elapsed() > limit {
            child.kill().ok();
            panic!(
                "{what}: still running after {limit:?}: shorten it in tests/docs.rs's `shorten`"
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn every_documented_command_runs_in_a_short_version() {
    let blocks = sh_blocks();
    let (mut ran, mut parsed) = (0, 0);
    let fixtures = root().join("tests/fixtures");
    let docs_src = root().join("docs/src");
    for block in blocks {
        let dir = tempfile::tempdir().unwrap();
        for line in &block.lines {
            let what = format!("{}: `{line}`", rel(&block.file));
            // Documented paths into the repository resolve from the block's
            // own folder.
            let fix_paths = |args: Vec<String>| -> Vec<String> {
                args.into_iter()
                    .map(|a| {
                        if let Some(p) = a.strip_prefix("tests/fixtures/") {
                            fixtures.join(p).display().to_string()
                        } else if let Some(p) = a.strip_prefix("docs/src/") {
                            docs_src.join(p).display().to_string()
                        } else {
                            a
                        }
                    })
                    .collect()
            };
            match plan(line) {
                Plan::Run(args) => {
                    let args = fix_paths(args);
                    let start = Instant::now();
                    let o = run_line(dir.path(), &args, &what);
                    eprintln!("{:6.1} s  {what}", start.elapsed().as_secs_f64());
                    assert!(
                        o.status.success(),
                        "{what} (short version: jostle {}) failed ({}):\n{}",
                        args.join(" "),
                        o.status,
                        String::from_utf8_lossy(&o.stderr)
                    );
                    ran += 1;
                }
                Plan::Parse(mut args, _why) => {
                    args = fix_paths(args);
                    args.push("--help".into());
                    let o = run_line(dir.path(), &args, &what);
                    assert!(
                        o.status.success(),
                        "{what}: the CLI does not take it:\n{}",
                        String::from_utf8_lossy(&o.stderr)
                    );
                    parsed += 1;
                }
                Plan::Elsewhere(_) => {}
            }
        }
    }
    eprintln!("documented commands: {ran} run in short versions, {parsed} parsed");
    assert!(
        ran >= 20,
        "only {ran} documented commands ran: is the extraction reading the blocks?"
    );
}
