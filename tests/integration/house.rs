//! What Cargo cannot check about the layers (docs/DESIGN.md §7): Cargo's dependency graph keeps
//! each crate to the crates below it; these tests keep the files inside each crate in order.
//! - the core crate depends, even through others, on no DDS, async, file-format or drawing crate;
//! - the import graph (files as nodes, `use` and paths as edges, a `mod.rs`'s re-exports followed
//!   to the file that defines the name) has no cycle, and no file uses a module of a higher
//!   layer of its crate;
//! - no function of the crates or the binary is over 80 lines, and none returns
//!   `Result<_, String>`.
//!
//! The source is read as rustfmt writes it: a function ends at the first `}` at its own indent.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The source roots: each crate's `src/` and the binary's.
fn source_roots() -> Vec<PathBuf> {
    let mut roots: Vec<PathBuf> = std::fs::read_dir(Path::new(ROOT).join("crates"))
        .unwrap()
        .map(|e| e.unwrap().path().join("src"))
        .collect();
    roots.sort();
    roots.push(Path::new(ROOT).join("src"));
    roots
}

fn rust_files(p: &Path, out: &mut Vec<PathBuf>) {
    if p.is_dir() {
        let mut entries: Vec<_> = std::fs::read_dir(p)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        entries.sort();
        for e in entries {
            rust_files(&e, out);
        }
    } else if p.extension().is_some_and(|x| x == "rs") {
        out.push(p.to_path_buf());
    }
}

/// A file's code without comments, string contents and `#[cfg(test)]` modules: what the
/// checks below read.
fn code_of(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut skip_to: Option<String> = None;
    let mut test_next = false;
    for line in text.lines() {
        if let Some(end) = &skip_to {
            if line == end {
                skip_to = None;
            }
            out.push(String::new());
            continue;
        }
        let code = strip(line);
        let t = code.trim();
        if t == "#[cfg(test)]" {
            test_next = true;
            out.push(String::new());
            continue;
        }
        if test_next && t.starts_with("mod ") && t.ends_with('{') {
            let indent = &line[..line.len() - line.trim_start().len()];
            skip_to = Some(format!("{indent}}}"));
            out.push(String::new());
            test_next = false;
            continue;
        }
        test_next = false;
        out.push(code);
    }
    out
}

/// One line without its `//` comment and with string literals emptied.
fn strip(line: &str) -> String {
    let mut out = String::new();
    let mut chars = line.chars().peekable();
    let mut in_str = false;
    while let Some(c) = chars.next() {
        match (in_str, c) {
            (false, '/') if chars.peek() == Some(&'/') => break,
            (false, '"') => {
                in_str = true;
                out.push('"');
            }
            (true, '\\') => {
                chars.next();
            }
            (true, '"') => {
                in_str = false;
                out.push('"');
            }
            (true, _) => {}
            (false, _) => out.push(c),
        }
    }
    out
}

// ---- the import graph ----

/// A source file's module path in its crate: `session/stream.rs` → [session, stream];
/// `lib.rs`, `main.rs` → []; `node/mod.rs` → [node].
fn module_of(root: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(root).unwrap().with_extension("");
    let mut m: Vec<String> = rel
        .iter()
        .map(|s| s.to_string_lossy().into_owned())
        .collect();
    if matches!(m.last().map(String::as_str), Some("mod" | "lib" | "main")) {
        m.pop();
    }
    m
}

/// Every `use` path of a file's code, braces expanded, and every `crate::`/`super::` path
/// written inline.
fn paths_in(code: &[String]) -> Vec<String> {
    let text = code.join("\n");
    let mut paths = Vec::new();
    let mut rest = text.as_str();
    while let Some(i) = find_use(rest) {
        let after = &rest[i..];
        let end = after.find(';').unwrap_or(after.len());
        let stmt: String = after[4..end].split_whitespace().collect();
        expand("", &stmt, &mut paths);
        rest = &after[end.min(after.len())..];
    }
    let bytes = text.as_bytes();
    for start in ["crate::", "super::"] {
        for (i, _) in text.match_indices(start) {
            if i > 0
                && (bytes[i - 1].is_ascii_alphanumeric()
                    || bytes[i - 1] == b'_'
                    || bytes[i - 1] == b':')
            {
                continue;
            }
            let p: String = text[i..]
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
                .collect();
            paths.push(p.trim_end_matches(':').to_string());
        }
    }
    paths
}

fn find_use(text: &str) -> Option<usize> {
    text.match_indices("use ").map(|(i, _)| i).find(|&i| {
        let line_start = text[..i].rfind('\n').map_or(0, |n| n + 1);
        let before = text[line_start..i].trim();
        before.is_empty() || before == "pub" || before.starts_with("pub(")
    })
}

/// `a::{b, c::{d, e}}` → `a::b`, `a::c::d`, `a::c::e`.
fn expand(prefix: &str, s: &str, out: &mut Vec<String>) {
    let s = s.trim().trim_end_matches(',');
    if let Some(open) = s.find('{') {
        let head = format!("{prefix}{}", &s[..open]);
        let inner = &s[open + 1..s.rfind('}').unwrap_or(s.len())];
        let mut depth = 0;
        let mut part = String::new();
        for c in inner.chars() {
            match c {
                '{' => depth += 1,
                '}' => depth -= 1,
                ',' if depth == 0 => {
                    expand(&head, &part, out);
                    part.clear();
                    continue;
                }
                _ => {}
            }
            part.push(c);
        }
        if !part.trim().is_empty() {
            expand(&head, &part, out);
        }
    } else if !s.is_empty() {
        let name = s.split(" as ").next().unwrap_or(s);
        out.push(
            format!("{prefix}{name}")
                .trim_end_matches("::self")
                .to_string(),
        );
    }
}

struct Crate {
    root: PathBuf,
    /// Module path → file.
    files: BTreeMap<Vec<String>, PathBuf>,
    /// A `mod.rs`/`lib.rs` module's re-exports: (module, name) → the path it stands for.
    reexports: BTreeMap<(Vec<String>, String), Vec<String>>,
    code: BTreeMap<PathBuf, Vec<String>>,
}

impl Crate {
    fn read(root: &Path) -> Crate {
        let mut list = Vec::new();
        rust_files(root, &mut list);
        let mut c = Crate {
            root: root.to_path_buf(),
            files: BTreeMap::new(),
            reexports: BTreeMap::new(),
            code: BTreeMap::new(),
        };
        for f in list {
            let code = code_of(&std::fs::read_to_string(&f).unwrap());
            let module = module_of(root, &f);
            if is_hub(&f) {
                for line in code
                    .iter()
                    .filter(|l| l.trim_start().starts_with("pub use "))
                {
                    let mut ps = Vec::new();
                    expand(
                        "",
                        line.trim()
                            .trim_start_matches("pub use ")
                            .trim_end_matches(';'),
                        &mut ps,
                    );
                    for p in ps {
                        let segs = absolute(&module, &p);
                        if let Some(name) = segs.last() {
                            c.reexports.insert((module.clone(), name.clone()), segs);
                        }
                    }
                }
            }
            c.files.insert(module, f.clone());
            c.code.insert(f, code);
        }
        c
    }

    /// The file that defines what a path names, following re-exports.
    fn resolve(&self, segs: &[String], hops: usize) -> Option<&PathBuf> {
        let n = (0..=segs.len())
            .rev()
            .find(|&n| self.files.contains_key(&segs[..n]))?;
        let file = &self.files[&segs[..n]];
        if n < segs.len() && is_hub(file) && hops < 8 {
            if let Some(target) = self.reexports.get(&(segs[..n].to_vec(), segs[n].clone())) {
                let mut t = target.clone();
                t.extend_from_slice(&segs[n + 1..]);
                if t.as_slice() != segs {
                    return self.resolve(&t, hops + 1).or(Some(file));
                }
            }
        }
        Some(file)
    }

    /// Edges from each file to the files its paths name (not itself, not through its own
    /// `mod` declarations).
    fn edges(&self) -> BTreeMap<PathBuf, BTreeSet<PathBuf>> {
        let mut edges = BTreeMap::new();
        for (f, code) in &self.code {
            let module = module_of(&self.root, f);
            let mut to = BTreeSet::new();
            for p in paths_in(code) {
                if !(p.starts_with("crate::")
                    || p.starts_with("super::")
                    || p.starts_with("self::"))
                {
                    continue;
                }
                let segs = absolute(&module, &p);
                if let Some(t) = self.resolve(&segs, 0) {
                    if t != f && !(is_hub(f) && module_of(&self.root, t).starts_with(&module)) {
                        to.insert(t.clone());
                    }
                }
            }
            edges.insert(f.clone(), to);
        }
        edges
    }
}

fn is_hub(f: &Path) -> bool {
    matches!(
        f.file_name().and_then(|n| n.to_str()),
        Some("mod.rs" | "lib.rs" | "main.rs")
    )
}

/// A path as segments from the crate root, seen from `module`.
fn absolute(module: &[String], path: &str) -> Vec<String> {
    let mut segs: Vec<String> = path
        .split("::")
        .filter(|s| !s.is_empty())
        .map(String::from)
        .collect();
    // In a hub (`a/mod.rs`) and in `a/b.rs` alike, `self` is the file's own module and
    // `super` its parent.
    let mut base: Vec<String> = module.to_vec();
    match segs.first().map(String::as_str) {
        Some("crate") => {
            segs.remove(0);
            segs
        }
        Some("super") | Some("self") => {
            while segs.first().map(String::as_str) == Some("super") {
                segs.remove(0);
                base.pop();
            }
            if segs.first().map(String::as_str) == Some("self") {
                segs.remove(0);
            }
            base.extend(segs);
            base
        }
        _ => {
            // A path relative to this module (`use stream::X` in a mod.rs).
            base.extend(segs);
            base
        }
    }
}

/// The cycles of a graph (its strongly connected components of more than one file).
fn cycles(edges: &BTreeMap<PathBuf, BTreeSet<PathBuf>>) -> Vec<Vec<PathBuf>> {
    let nodes: Vec<&PathBuf> = edges.keys().collect();
    let reach = |from: &PathBuf| {
        let mut seen = BTreeSet::new();
        let mut stack = vec![from.clone()];
        while let Some(n) = stack.pop() {
            for m in edges.get(&n).into_iter().flatten() {
                if seen.insert(m.clone()) {
                    stack.push(m.clone());
                }
            }
        }
        seen
    };
    let reaches: BTreeMap<&PathBuf, BTreeSet<PathBuf>> =
        nodes.iter().map(|n| (*n, reach(n))).collect();
    let mut done = BTreeSet::new();
    let mut out = Vec::new();
    for n in &nodes {
        if done.contains(*n) || !reaches[n].contains(*n) {
            continue;
        }
        let comp: Vec<PathBuf> = nodes
            .iter()
            .filter(|m| reaches[n].contains(**m) && reaches[**m].contains(*n))
            .map(|m| (*m).clone())
            .collect();
        done.extend(comp.iter().cloned());
        out.push(comp);
    }
    out
}

/// Each crate's layers, lowest first, by top-level module: a file may use its own layer's
/// files and lower ones'. Files in no layer (the crate root, `error.rs`) are only in the cycle
/// check.
fn layers(crate_name: &str) -> &'static [&'static str] {
    match crate_name {
        "preshape-core" => &[
            "param",
            "geometry",
            "hand",
            "surface",
            "segmentation",
            "objects",
            "config",
            "planning",
            "obstacles",
            "pipeline",
        ],
        "preshape-ros" => &["wire", "bag", "session", "node", "tools"],
        _ => &[],
    }
}

fn rel(p: &Path) -> String {
    p.strip_prefix(ROOT).unwrap_or(p).display().to_string()
}

#[test]
fn the_import_graph_has_no_cycle_and_no_edge_to_a_higher_layer() {
    let mut found_cycles = Vec::new();
    let mut upward = Vec::new();
    let mut edge_count = 0;
    for root in source_roots() {
        let c = Crate::read(&root);
        let edges = c.edges();
        edge_count += edges.values().map(BTreeSet::len).sum::<usize>();
        for cyc in cycles(&edges) {
            found_cycles.push(cyc.iter().map(|p| rel(p)).collect::<Vec<_>>());
        }
        let name = root
            .parent()
            .unwrap()
            .file_name()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        let order = layers(&name);
        let layer = |f: &Path| {
            let m = module_of(&root, f);
            m.first()
                .and_then(|top| order.iter().position(|l| l == top))
        };
        for (from, tos) in &edges {
            for to in tos {
                if let (Some(a), Some(b)) = (layer(from), layer(to)) {
                    if b > a {
                        upward.push(format!("{} → {}", rel(from), rel(to)));
                    }
                }
            }
        }
    }
    assert!(
        edge_count > 150,
        "the graph looks empty: {edge_count} edges"
    );
    assert!(
        found_cycles.is_empty() && upward.is_empty(),
        "import cycles: {found_cycles:#?}\nedges to a higher layer: {upward:#?}"
    );
}

#[test]
fn the_graph_sees_cycles_and_reexports() {
    // A tiny crate in memory: a ↔ b through a hub's re-export, c alone.
    let mut edges = BTreeMap::new();
    edges.insert(PathBuf::from("a"), BTreeSet::from([PathBuf::from("b")]));
    edges.insert(PathBuf::from("b"), BTreeSet::from([PathBuf::from("a")]));
    edges.insert(PathBuf::from("c"), BTreeSet::from([PathBuf::from("a")]));
    assert_eq!(
        cycles(&edges),
        vec![vec![PathBuf::from("a"), PathBuf::from("b")]]
    );
    let mut ps = Vec::new();
    expand(
        "",
        "crate::{wire::{dds,qos},session::Session as S}",
        &mut ps,
    );
    assert_eq!(
        ps,
        [
            "crate::wire::dds",
            "crate::wire::qos",
            "crate::session::Session"
        ]
    );
    let m = vec!["session".to_string(), "stream".to_string()];
    assert_eq!(
        absolute(&m, "super::job::plan_pair"),
        ["session", "job", "plan_pair"]
    );
    assert_eq!(
        absolute(&m[..1], "stream::Session"),
        ["session", "stream", "Session"]
    );
}

// ---- functions and signatures ----

/// Every function over `max` lines: (file:line, name, lines).
fn long_functions(max: usize) -> Vec<(String, usize)> {
    let mut out = Vec::new();
    for root in source_roots() {
        let mut files = Vec::new();
        rust_files(&root, &mut files);
        if let Some(build) = root
            .parent()
            .map(|c| c.join("build.rs"))
            .filter(|b| b.exists())
        {
            files.push(build);
        }
        for f in files {
            let code = code_of(&std::fs::read_to_string(&f).unwrap());
            for (start, len, name) in functions(&code) {
                if len > max {
                    out.push((format!("{}:{} {name}", rel(&f), start + 1), len));
                }
            }
        }
    }
    out
}

/// (first line, lines, name) of every function whose body rustfmt opened on a line of its own.
fn functions(code: &[String]) -> Vec<(usize, usize, String)> {
    let mut out = Vec::new();
    for (i, line) in code.iter().enumerate() {
        let t = line.trim_start();
        let Some(at) = t.find("fn ") else { continue };
        let head = &t[..at];
        let is_fn = head.split_whitespace().all(|w| {
            [
                "pub",
                "pub(crate)",
                "pub(super)",
                "const",
                "async",
                "unsafe",
                "extern",
            ]
            .contains(&w)
                || w.starts_with("pub(")
        });
        if !is_fn {
            continue;
        }
        let name: String = t[at + 3..]
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        let indent = &line[..line.len() - t.len()];
        let close = format!("{indent}}}");
        // A declaration without a body (a trait's) ends with `;` before any `{`.
        let opens = code[i..]
            .iter()
            .position(|l| l.contains('{') || l.trim_end().ends_with(';'));
        if opens.is_some_and(|k| !code[i + k].contains('{')) {
            continue;
        }
        if line.matches('{').count() > 0 && line.matches('{').count() == line.matches('}').count() {
            out.push((i, 1, name));
        } else if let Some(end) = code[i..].iter().position(|l| l.trim_end() == close) {
            out.push((i, end + 1, name));
        }
    }
    out
}

#[test]
fn no_function_is_over_80_lines() {
    let long = long_functions(80);
    assert!(
        long.is_empty(),
        "{} functions over 80 lines: {long:#?}",
        long.len()
    );
}

#[test]
fn the_length_check_measures_functions() {
    let code: Vec<String> = "fn a() {\n    x();\n}\n    pub(crate) fn b(\n        y: u8,\n    ) -> u8 {\n        y\n    }\nfn c();\n"
        .lines()
        .map(String::from)
        .collect();
    let f = functions(&code);
    assert_eq!(f, vec![(0, 3, "a".into()), (3, 5, "b".into())]);
    assert!(long_functions(1000).is_empty());
    assert!(
        long_functions(3).len() > 100,
        "the sources have short functions only?"
    );
}

#[test]
fn no_public_signature_returns_a_string_error() {
    let mut found = Vec::new();
    for root in source_roots() {
        let mut files = Vec::new();
        rust_files(&root, &mut files);
        for f in files {
            let code = code_of(&std::fs::read_to_string(&f).unwrap());
            let text: String = code
                .join("\n")
                .split_whitespace()
                .collect::<Vec<_>>()
                .join(" ");
            let compact = text.replace(", String>", ",String>");
            for (i, _) in compact.match_indices(",String>") {
                let before = &compact[..i];
                if before
                    .rfind("Result<")
                    .is_some_and(|r| !before[r..].contains('>') && !before[r..].contains(';'))
                {
                    let from = before.rfind("fn ").unwrap_or(0);
                    found.push(format!(
                        "{}: {}",
                        rel(&f),
                        &compact[from..(i + 8).min(compact.len())]
                    ));
                }
            }
        }
    }
    assert!(found.is_empty(), "Result<_, String>: {found:#?}");
}

// ---- the core's dependencies ----

#[test]
fn the_core_depends_on_no_shell_crate_even_through_others() {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    // This machine's platform only: the others' crates need not be downloaded.
    let rustc = std::process::Command::new("rustc")
        .arg("-vV")
        .output()
        .expect("rustc -vV");
    let host = String::from_utf8_lossy(&rustc.stdout)
        .lines()
        .find_map(|l| l.strip_prefix("host: ").map(str::to_string))
        .expect("rustc names its host");
    let out = std::process::Command::new(cargo)
        .args([
            "metadata",
            "--format-version",
            "1",
            "--offline",
            "--filter-platform",
            &host,
        ])
        .current_dir(ROOT)
        .output()
        .expect("cargo metadata");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let nodes = meta["resolve"]["nodes"].as_array().unwrap();
    let name_of = |id: &str| id_name(&meta, id);
    let core = nodes
        .iter()
        .find(|n| name_of(n["id"].as_str().unwrap()) == "preshape-core")
        .unwrap();
    // Normal (not dev) dependencies, followed to the end.
    let mut seen = BTreeSet::new();
    let mut stack = vec![core["id"].as_str().unwrap().to_string()];
    while let Some(id) = stack.pop() {
        let node = nodes.iter().find(|n| n["id"] == id.as_str()).unwrap();
        for d in node["deps"].as_array().unwrap() {
            let normal = d["dep_kinds"]
                .as_array()
                .unwrap()
                .iter()
                .any(|k| k["kind"].is_null());
            let dep = d["pkg"].as_str().unwrap().to_string();
            if normal && seen.insert(name_of(&dep)) {
                stack.push(dep);
            }
        }
    }
    assert!(
        seen.contains("nalgebra") && seen.contains("rstar"),
        "{seen:?}"
    );
    for shell in [
        "ros2-client",
        "rustdds",
        "tokio",
        "mcap",
        "resvg",
        "indicatif",
        "clap",
        "preshape-files",
        "preshape-sim",
        "preshape-ros",
    ] {
        assert!(!seen.contains(shell), "preshape-core depends on {shell}");
    }
}

fn id_name(meta: &serde_json::Value, id: &str) -> String {
    meta["packages"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["id"] == id)
        .map(|p| p["name"].as_str().unwrap().to_string())
        .unwrap_or_default()
}

/// A hub's line that is not docs, attributes, modules or re-exports: logic in a `mod.rs`, or in
/// a `lib.rs` whose crate has other files.
fn hub_logic(code: &[String]) -> Vec<String> {
    let mut out = Vec::new();
    let mut in_use = false;
    for line in code {
        let t = line.trim();
        let starts = [
            "mod ",
            "pub mod ",
            "pub(crate) mod ",
            "pub use ",
            "use ",
            "#![",
            "#[",
            "include!(",
        ];
        if t.is_empty() || in_use {
            in_use = in_use && !t.ends_with(';');
            continue;
        }
        if starts.iter().any(|s| t.starts_with(s)) {
            in_use = (t.starts_with("pub use ") || t.starts_with("use ")) && !t.ends_with(';');
            continue;
        }
        out.push(t.to_string());
    }
    out
}

#[test]
fn mod_files_hold_docs_and_reexports_only() {
    let mut found = Vec::new();
    let mut hubs = 0;
    for root in source_roots() {
        let mut files = Vec::new();
        rust_files(&root, &mut files);
        for f in files.iter().filter(|f| {
            let name = f.file_name().and_then(|n| n.to_str());
            name == Some("mod.rs") || (name == Some("lib.rs") && files.len() > 1)
        }) {
            hubs += 1;
            let code = code_of(&std::fs::read_to_string(f).unwrap());
            for l in hub_logic(&code) {
                found.push(format!("{}: {l}", rel(f)));
            }
        }
    }
    assert!(hubs >= 15, "{hubs} hubs");
    assert!(found.is_empty(), "logic in hubs: {found:#?}");
    let code: Vec<String> = [
        "//! docs",
        "mod a;",
        "pub use a::{",
        "    B,",
        "};",
        "fn f() {}",
    ]
    .map(String::from)
    .to_vec();
    assert_eq!(hub_logic(&code_of(&code.join("\n"))), ["fn f() {}"]);
}
