//! The docs say what is true now: every file they name exists, the README stays a front door,
//! history stays in git, and the code map lists every source file with what its own docs say
//! (`PRESHAPE_WRITE_CODE_MAP=1 cargo test --release --test integration code_map` rewrites it).

use std::path::{Path, PathBuf};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The top-level entries a path in the docs may start with.
const TOP: [&str; 13] = [
    "crates/",
    "src/",
    "tests/",
    "docs/",
    "config/",
    "bags/",
    "msg/",
    "scripts/",
    "benches/",
    "examples/",
    "vendor/",
    ".ci/",
    "Cargo.toml",
];

fn files_under(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut entries: Vec<PathBuf> = entries.map(|e| e.unwrap().path()).collect();
    entries.sort();
    for p in entries {
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if name.starts_with('.') && name != ".ci" || name == "target" {
            continue;
        }
        if p.is_dir() {
            files_under(&p, out);
        } else {
            out.push(p);
        }
    }
}

fn docs() -> Vec<PathBuf> {
    let mut d = vec![
        Path::new(ROOT).join("README.md"),
        Path::new(ROOT).join("vendor/README.md"),
    ];
    let mut more = Vec::new();
    files_under(&Path::new(ROOT).join("docs"), &mut more);
    d.extend(
        more.into_iter()
            .filter(|p| p.extension().is_some_and(|e| e == "md")),
    );
    d
}

/// The `code` spans and link targets of a Markdown text.
fn named(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (i, part) in text.split('`').enumerate() {
        if i % 2 == 1 && !part.contains('\n') {
            out.push(part.to_string());
        }
    }
    for piece in text.split("](").skip(1) {
        if let Some(end) = piece.find(')') {
            out.push(piece[..end].to_string());
        }
    }
    out
}

/// Whether a named thing is meant as a repository path: it starts at a top-level entry, or is
/// a link to a Markdown page or a figure.
fn as_path(token: &str) -> Option<String> {
    let t = token
        .split_whitespace()
        .next()?
        .trim_end_matches([',', '.', ':']);
    let t = t.split('#').next()?;
    if t.contains("://") || t.contains('*') || t.contains('{') || t.contains('<') {
        return None;
    }
    if TOP.iter().any(|top| t.starts_with(top)) {
        return Some(t.to_string());
    }
    let ext = Path::new(t).extension().and_then(|e| e.to_str());
    matches!(ext, Some("md" | "png")).then(|| t.to_string())
}

#[test]
fn every_file_the_docs_name_exists() {
    let mut missing = Vec::new();
    let mut checked = 0;
    for doc in docs() {
        let text = std::fs::read_to_string(&doc).unwrap();
        for token in named(&text) {
            let Some(path) = as_path(&token) else {
                continue;
            };
            checked += 1;
            // A link is relative to its page; a code span names a path from the root.
            let from_page = doc.parent().unwrap().join(&path);
            let from_root = Path::new(ROOT).join(&path);
            if !from_page.exists() && !from_root.exists() {
                missing.push(format!(
                    "{}: {path}",
                    doc.strip_prefix(ROOT).unwrap().display()
                ));
            }
        }
    }
    assert!(checked > 60, "only {checked} paths named");
    assert!(
        missing.is_empty(),
        "named but not in the repository: {missing:#?}"
    );
}

#[test]
fn the_path_check_tells_paths_from_other_names() {
    assert_eq!(
        as_path("crates/preshape-core/src/lib.rs").as_deref(),
        Some("crates/preshape-core/src/lib.rs")
    );
    assert_eq!(
        as_path("docs/ROS.md#parameters").as_deref(),
        Some("docs/ROS.md")
    );
    assert_eq!(as_path("ROS.md").as_deref(), Some("ROS.md"));
    assert_eq!(as_path("/striper/view_a/points"), None);
    assert_eq!(as_path("preshape_msgs/msg/GraspPlan"), None);
    assert_eq!(as_path("~/grasp_plan"), None);
    assert_eq!(named("see `a/b` and [x](y.md)."), ["a/b", "y.md"]);
}

#[test]
fn the_readme_is_a_front_door() {
    let text = std::fs::read_to_string(Path::new(ROOT).join("README.md")).unwrap();
    let lines = text.lines().count();
    assert!(lines < 250, "README.md has {lines} lines");
    // Its first lines are the two commands.
    let first = text
        .lines()
        .position(|l| l.starts_with("cargo run --release -- replay"))
        .unwrap();
    assert!(
        first < 25
            && text
                .lines()
                .nth(first + 1)
                .unwrap()
                .starts_with("scripts/test")
    );
    assert!(
        !text.contains("NOTES-ros2"),
        "the README cites a file outside the repository"
    );
}

#[test]
fn the_docs_keep_no_history() {
    let mut found = Vec::new();
    for doc in docs() {
        let text = std::fs::read_to_string(&doc).unwrap();
        for (n, line) in text.lines().enumerate() {
            let lower = line.to_lowercase();
            let words = [
                "last round",
                "slow period",
                "this session",
                "(was ",
                "; was ",
                "used to grow",
                "before this",
                "an earlier session",
            ];
            let hash = line.split(|c: char| !c.is_ascii_alphanumeric()).any(|w| {
                w.len() == 7
                    && w.chars()
                        .all(|c| c.is_ascii_hexdigit() && !c.is_ascii_uppercase())
                    && w.chars().any(|c| c.is_ascii_digit())
                    && w.chars().any(|c| c.is_ascii_alphabetic())
            });
            if hash || words.iter().any(|w| lower.contains(w)) || lower.contains("notes-ros2") {
                found.push(format!(
                    "{}:{}: {line}",
                    doc.strip_prefix(ROOT).unwrap().display(),
                    n + 1
                ));
            }
        }
    }
    assert!(found.is_empty(), "history in the docs: {found:#?}");
}

/// The code map as the sources say it: each crate, then each of its source files with the
/// first sentence of its `//!` docs.
fn code_map() -> String {
    let mut out = String::from(
        "# Code map\n\nEvery source file, by crate, with the first sentence of its own docs. Generated: \
         `PRESHAPE_WRITE_CODE_MAP=1 cargo test --release --test integration code_map` rewrites it, \
         and the test fails when it is out of step with the tree.\n",
    );
    let mut roots: Vec<(String, PathBuf)> = std::fs::read_dir(Path::new(ROOT).join("crates"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .map(|p| {
            (
                format!("crates/{}", p.file_name().unwrap().to_string_lossy()),
                p,
            )
        })
        .collect();
    roots.sort();
    roots.push(("preshape (the binary)".into(), PathBuf::from(ROOT)));
    for (name, dir) in roots {
        out.push_str(&format!("\n## {name}\n\n| file | what |\n| --- | --- |\n"));
        let mut files = Vec::new();
        for sub in ["src", "build.rs", "examples", "benches", "tests"] {
            let p = dir.join(sub);
            if p.is_file() {
                files.push(p);
            } else {
                files_under(&p, &mut files);
            }
        }
        for f in files
            .iter()
            .filter(|f| f.extension().is_some_and(|e| e == "rs" || e == "py"))
        {
            let rel = f.strip_prefix(ROOT).unwrap().display().to_string();
            out.push_str(&format!("| `{rel}` | {} |\n", first_sentence(f)));
        }
    }
    out
}

/// The first sentence of a file's module docs (`//!`, or a Python docstring or comment).
fn first_sentence(f: &Path) -> String {
    let text = std::fs::read_to_string(f).unwrap();
    // A Python file's docstring: its lines up to the first blank one or the closing quotes.
    if let Some(rest) = text.trim_start().strip_prefix("\"\"\"") {
        let body = rest.split("\"\"\"").next().unwrap_or_default();
        let para = body.split("\n\n").next().unwrap_or_default();
        return sentence(&para.split_whitespace().collect::<Vec<_>>().join(" "));
    }
    let doc: Vec<&str> = text
        .lines()
        .skip_while(|l| l.starts_with("#!") || l.trim().is_empty())
        .map_while(|l| {
            let t = l.trim_start();
            t.strip_prefix("//!")
                .or_else(|| t.strip_prefix("#"))
                .or_else(|| t.strip_prefix("///"))
        })
        .map(str::trim)
        .take_while(|l| !l.is_empty())
        .collect();
    sentence(&doc.join(" "))
}

/// A text's first sentence, for a table cell.
fn sentence(doc: &str) -> String {
    let doc = doc.trim();
    let end = doc
        .match_indices(". ")
        .map(|(i, _)| i + 1)
        .next()
        .unwrap_or(doc.len());
    let s = doc[..end].replace('|', "\\|");
    if s.is_empty() {
        "(no docs)".into()
    } else {
        s
    }
}

#[test]
fn the_code_map_lists_every_source_file() {
    let want = code_map();
    let path = Path::new(ROOT).join("docs/CODE-MAP.md");
    if std::env::var_os("PRESHAPE_WRITE_CODE_MAP").is_some() {
        std::fs::write(&path, &want).unwrap();
    }
    let have = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(want.lines().count() > 150, "{want}");
    assert!(
        !want.contains("(no docs)"),
        "a source file has no module docs:\n{want}"
    );
    assert!(
        have == want,
        "docs/CODE-MAP.md is out of step with the tree: run PRESHAPE_WRITE_CODE_MAP=1 cargo test --release --test integration code_map"
    );
}
