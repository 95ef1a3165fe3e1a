//! The core (geometry, config, hand, segmentation, objects, surface, planning) knows nothing of the shell
//! (ros, bag, sim, eval, plot) nor of DDS, files or the async runtime (docs/DESIGN.md §7).
//! Read from the sources, so a new `use` that crosses the line fails here.

use std::path::{Path, PathBuf};

const CORE: [&str; 7] = [
    "geometry.rs",
    "config.rs",
    "objects.rs",
    "surface.rs",
    "hand",
    "segmentation",
    "planning",
];
const SHELL: [&str; 6] = ["ros", "bag", "sim", "eval", "plot", "files"];
/// Crates and std modules only the shell may use.
const OUTSIDE: [&str; 8] = [
    "ros2_client",
    "mcap",
    "tokio",
    "std::fs",
    "std::net",
    "memmap2",
    "resvg",
    "indicatif",
];

fn rust_files(p: &Path, out: &mut Vec<PathBuf>) {
    if p.is_dir() {
        for e in std::fs::read_dir(p).unwrap() {
            rust_files(&e.unwrap().path(), out);
        }
    } else if p.extension().is_some_and(|x| x == "rs") {
        out.push(p.to_path_buf());
    }
}

/// The shell module or outside crate a line of code names, if any (comments aside).
fn crossing(line: &str) -> Option<String> {
    let code = line.split("//").next().unwrap_or_default();
    SHELL
        .iter()
        .map(|m| format!("crate::{m}"))
        .chain(OUTSIDE.iter().map(|c| c.to_string()))
        .find(|w| {
            code.match_indices(w.as_str()).any(|(i, _)| {
                let after = code[i + w.len()..].chars().next();
                let before = code[..i].chars().next_back();
                !after.is_some_and(|c| c.is_alphanumeric() || c == '_')
                    && !before.is_some_and(|c| c.is_alphanumeric() || c == '_')
            })
        })
}

#[test]
fn no_core_module_uses_the_shell() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    for c in CORE {
        rust_files(&src.join(c), &mut files);
    }
    assert!(files.len() >= 20, "{files:?}");
    let mut crossings = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        for (n, line) in text.lines().enumerate() {
            let hit = crossing(line);
            if let Some(w) = hit {
                crossings.push(format!("{}:{}: {w}", f.display(), n + 1));
            }
        }
    }
    assert!(crossings.is_empty(), "core → shell: {crossings:#?}");
}

#[test]
fn the_check_sees_a_crossing_and_only_a_crossing() {
    assert_eq!(
        crossing("use crate::ros::msgs::GraspPlan;").as_deref(),
        Some("crate::ros")
    );
    assert_eq!(
        crossing("    let t = tokio::time::sleep(d);").as_deref(),
        Some("tokio")
    );
    assert_eq!(crossing("use crate::rosette::X; // crate::ros"), None);
    assert_eq!(crossing("use crate::surface::SurfacePatch;"), None);
}
