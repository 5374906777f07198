//! Who may import whom. Every `crate::` path in `src/` — `use` lines, grouped uses and inline
//! paths alike, in tests too — is held against one ordered table of the crate's modules:
//! a module may name only modules above it in [`ORDER`]. So the stages follow the lecture
//! (a stage uses the core and earlier stages, never an engine, the labs or the app), nothing
//! below the app imports it, the labs never import the viewer, and there is no import
//! circle anywhere (an order admits none).

use std::collections::BTreeMap;
use std::path::Path;

/// The crate's modules in the order they may import each other, by floor: each module may
/// import only modules listed before it. An entry names a module path and covers the files
/// beneath it unless a longer entry names them; `*` stands for any one lesson folder, so
/// `lessons::*::lab` places every lesson's lab (and no lesson's lab may import another's). A
/// lesson's folder spans floors: its `mod.rs` is a stage, its figures, lab and panel sit
/// higher up, beside the engines and the views they draw with.
const ORDER: &[(&str, &[&str])] = &[
    ("core", &["volume", "data", "camera", "lesson"]),
    (
        "stages, in the lecture's order",
        &[
            "lessons::l01_integral",
            "lessons::l02_classification",
            "lessons::l03_reconstruction",
            "lessons::l04_normals",
            "lessons::l05_illumination",
            "lessons::l06_traversal",
            "lessons::l07_hardware",
            "lessons::l08_errors",
            "lessons::l09_acceleration",
            "lessons::l10_raycasting",
            "lessons::l11_tf2d_shadows",
        ],
    ),
    ("fields, files and figures", &["synthetic", "io", "plot"]),
    ("engines", &["blocks", "render", "fast", "gpu"]),
    (
        "views and the labs' runner",
        &[
            "view",
            "labs::check",
            "labs::mistakes",
            "panel",
            "lessons::scenes",
            "lessons::l08_errors::demos",
            "lessons::strategies",
        ],
    ),
    (
        "each lesson's studies, labs, figures and panel",
        &[
            "lessons::*::study",
            "lessons::*::lab",
            "lessons::l06_traversal::lab_crop",
            "lessons::*::figures",
            "lessons::*::panel",
            "lessons::*::properties",
        ],
    ),
    (
        "the registries",
        &[
            "lessons",
            "labs::registry",
            "labs::render",
            "labs::export",
            "labs::grade",
            "labs",
        ],
    ),
    (
        "the application",
        &["bench", "book", "info", "viewer", "main"],
    ),
];

/// `text` without its comments (line and block), so a doc comment's example does not count.
fn code(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while !rest.is_empty() {
        if let Some(after) = rest.strip_prefix("//") {
            rest = after.find('\n').map_or("", |i| &after[i..]);
        } else if let Some(after) = rest.strip_prefix("/*") {
            rest = after.find("*/").map_or("", |i| &after[i + 2..]);
        } else {
            let c = rest.chars().next().unwrap();
            out.push(c);
            rest = &rest[c.len_utf8()..];
        }
    }
    out
}

/// The module paths `source` names through `prefix` (`crate::` in the library, `dvrlab::` in
/// the binary, `super::` for a parent), groups `{a, b::c}` expanded at any depth: each as its
/// segments, without the prefix.
fn named(source: &str, prefix: &str) -> Vec<Vec<String>> {
    let text = code(source);
    let mut out = Vec::new();
    for (i, _) in text.match_indices(prefix) {
        let before = text[..i].chars().next_back();
        if before.is_some_and(|c| c.is_ascii_alphanumeric() || c == '_' || c == ':') {
            continue;
        }
        paths(&text[i + prefix.len()..], Vec::new(), &mut out);
    }
    out
}

/// The paths at the start of `rest` (after a `::`), each prefixed by `head`.
fn paths(rest: &str, head: Vec<String>, out: &mut Vec<Vec<String>>) {
    let rest = rest.trim_start();
    if let Some(group) = rest.strip_prefix('{') {
        let mut depth = 0;
        let mut item = String::new();
        for c in group.chars() {
            match c {
                '{' => depth += 1,
                '}' if depth == 0 => break,
                '}' => depth -= 1,
                ',' if depth == 0 => {
                    paths(&std::mem::take(&mut item), head.clone(), out);
                    continue;
                }
                _ => {}
            }
            item.push(c);
        }
        paths(&item, head, out);
        return;
    }
    let name: String = rest
        .chars()
        .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
        .collect();
    if name.is_empty() || name == "self" {
        if !head.is_empty() {
            out.push(head);
        }
        return;
    }
    let mut head = head;
    head.push(name.clone());
    match rest[name.len()..].strip_prefix("::") {
        Some(after) => paths(after, head, out),
        None => out.push(head),
    }
}

/// Each source file's module path (`lessons::l03_reconstruction::lab` for
/// `src/lessons/l03_reconstruction/lab.rs`), with its name and text; `lib.rs` left out.
fn modules(src: &Path) -> BTreeMap<String, Vec<(String, String)>> {
    let mut out: BTreeMap<String, Vec<(String, String)>> = BTreeMap::new();
    let mut stack = vec![src.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
                continue;
            }
            if path.extension().is_none_or(|e| e != "rs") {
                continue;
            }
            let rel = path.strip_prefix(src).unwrap();
            let mut segments: Vec<String> = rel
                .with_extension("")
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect();
            if segments.last().is_some_and(|s| s == "mod") {
                segments.pop();
            }
            if segments == ["lib"] {
                continue;
            }
            let text = std::fs::read_to_string(&path).unwrap();
            out.entry(segments.join("::"))
                .or_default()
                .push((rel.display().to_string(), text));
        }
    }
    out
}

/// The crate root's aliases: `pub use lessons::l03_reconstruction as reconstruction;` makes
/// `crate::reconstruction` name `lessons::l03_reconstruction`, and `pub use
/// lessons::l06_traversal::clipping;` makes `crate::clipping` name that module.
fn aliases(lib: &str) -> BTreeMap<String, String> {
    code(lib)
        .lines()
        .filter_map(|l| l.trim().strip_prefix("pub use ")?.strip_suffix(';'))
        .map(|u| match u.split_once(" as ") {
            Some((path, name)) => (name.trim().to_string(), path.trim().to_string()),
            None => (u.rsplit("::").next().unwrap().to_string(), u.to_string()),
        })
        .collect()
}

/// The ORDER entry that places `module` (the longest that matches its leading segments), as
/// (rank, floor, the entry with `*` filled in).
fn place(module: &str) -> Option<(usize, &'static str, String)> {
    let segments: Vec<&str> = module.split("::").collect();
    let mut best: Option<(usize, usize, &'static str, String)> = None;
    let mut rank = 0;
    for (floor, entries) in ORDER {
        for entry in *entries {
            let pattern: Vec<&str> = entry.split("::").collect();
            let fits = pattern.len() <= segments.len()
                && pattern
                    .iter()
                    .zip(&segments)
                    .all(|(p, s)| p == s || *p == "*");
            if fits && best.as_ref().is_none_or(|b| pattern.len() > b.0) {
                let filled = segments[..pattern.len()].join("::");
                best = Some((pattern.len(), rank, floor, filled));
            }
            rank += 1;
        }
    }
    best.map(|(_, rank, floor, filled)| (rank, floor, filled))
}

/// The module a path names: the longest of its prefixes that is a module, after the crate
/// root's aliases; `None` for an item of the crate root itself.
fn resolve(
    path: &[String],
    modules: &BTreeMap<String, Vec<(String, String)>>,
    aliases: &BTreeMap<String, String>,
) -> Option<String> {
    let mut segments: Vec<String> = Vec::new();
    if let Some(first) = path.first() {
        match aliases.get(first) {
            Some(target) => segments.extend(target.split("::").map(String::from)),
            None => segments.push(first.clone()),
        }
        segments.extend(path[1..].iter().cloned());
    }
    (1..=segments.len())
        .rev()
        .map(|n| segments[..n].join("::"))
        .find(|m| modules.contains_key(m))
        .or_else(|| segments.first().cloned())
}

/// What breaks the order: "file: module (floor) imports module (floor), which is not above it".
fn violations(
    modules: &BTreeMap<String, Vec<(String, String)>>,
    aliases: &BTreeMap<String, String>,
) -> Vec<String> {
    let mut out = Vec::new();
    for (module, files) in modules {
        let Some((mine, my_floor, my_entry)) = place(module) else {
            out.push(format!("{module} has no place in ORDER"));
            continue;
        };
        let prefix = if module == "main" {
            "dvrlab::"
        } else {
            "crate::"
        };
        for (file, text) in files {
            let mut named_paths = named(text, prefix);
            // `super::` from a folder's file names the folder's module.
            let segments: Vec<String> = module.split("::").map(String::from).collect();
            let parent = &segments[..segments.len() - 1];
            // Inside a file's inline `mod tests`, `super::` is the file's own module.
            let (outer, inner) = text.split_at(text.find("mod tests {").unwrap_or(text.len()));
            for p in named(outer, "super::") {
                named_paths.push(parent.iter().cloned().chain(p).collect());
            }
            for p in named(inner, "super::") {
                named_paths.push(segments.iter().cloned().chain(p).collect());
            }
            for path in named_paths {
                let Some(name) = resolve(&path, modules, aliases) else {
                    continue;
                };
                if name == *module {
                    continue;
                }
                match place(&name) {
                    Some((theirs, floor, entry)) if theirs > mine || (theirs == mine && entry != my_entry) => out.push(format!(
                        "{file}: {module} ({my_floor}) imports {name} ({floor}), which is not above it"
                    )),
                    Some(_) => {}
                    None => {
                        if modules.contains_key(&name) {
                            out.push(format!("{file}: {module} imports {name}, which has no place in ORDER"));
                        }
                    }
                }
            }
        }
    }
    out.sort();
    out.dedup();
    out
}

fn lib_aliases() -> BTreeMap<String, String> {
    let lib = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/lib.rs");
    aliases(&std::fs::read_to_string(lib).unwrap())
}

#[test]
fn every_import_follows_the_order() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let modules = modules(&src);
    let broken = violations(&modules, &lib_aliases());
    assert!(broken.is_empty(), "{}", broken.join("\n"));
    for (_, entries) in ORDER {
        for entry in *entries {
            assert!(
                modules.keys().any(|m| place(m).is_some_and(|(_, _, e)| {
                    e.split("::").count() == entry.split("::").count()
                        && entry
                            .split("::")
                            .zip(e.split("::"))
                            .all(|(p, s)| p == s || p == "*")
                })),
                "ORDER lists {entry}, which places no module"
            );
        }
    }
}

/// The check can fail: a stage that imports the viewer or its own lab, the labs' runner that
/// imports their registry, one lesson's lab that imports another's, a circle, grouped, nested
/// and inline paths, an alias, and a module the table does not place are all caught; a path
/// in a comment is not.
#[test]
fn a_forbidden_import_is_caught() {
    let tree = |files: &[(&str, &str)]| -> BTreeMap<String, Vec<(String, String)>> {
        files
            .iter()
            .map(|(m, t)| {
                let file = format!("{}.rs", m.replace("::", "/"));
                (m.to_string(), vec![(file, t.to_string())])
            })
            .collect()
    };
    let aliases = lib_aliases();
    let caught = |files: &[(&str, &str)]| violations(&tree(files), &aliases);
    let stage = "lessons::l03_reconstruction";
    assert_eq!(
        caught(&[(stage, "use crate::viewer::Viewer;"), ("viewer", "")]),
        [
            "lessons/l03_reconstruction.rs: lessons::l03_reconstruction (stages, in the lecture's order) imports viewer (the application), which is not above it"
        ]
    );
    assert_eq!(
        caught(&[
            (stage, "fn f() { crate::reconstruction::lab::LAB; }"),
            ("lessons::l03_reconstruction::lab", ""),
        ])
        .len(),
        1,
        "a stage naming its own lab through the crate root's alias"
    );
    assert_eq!(
        caught(&[
            ("labs::check", "fn f() { crate::labs::lab(\"x\"); }"),
            ("labs", "")
        ])
        .len(),
        1,
        "the runner calling up into the registry"
    );
    assert_eq!(
        caught(&[
            (
                "lessons::l04_normals::lab",
                "use super::super::l03_reconstruction::lab::LAB;"
            ),
            ("lessons::l03_reconstruction::lab", ""),
        ])
        .len(),
        1,
        "one lesson's lab importing another's"
    );
    assert_eq!(
        caught(&[
            (
                "lessons::l04_normals",
                "use crate::{volume::Grid, lessons::{l05_illumination::Phong}};"
            ),
            ("lessons::l05_illumination", ""),
            ("volume", ""),
        ])
        .len(),
        1,
        "a nested group naming a later stage"
    );
    assert_eq!(
        caught(&[
            ("lessons::l08_errors::demos", "use crate::lessons::Figure;"),
            ("lessons", "use crate::demos::DEMOS;"),
        ])
        .len(),
        1,
        "one side of a circle always points up"
    );
    assert_eq!(caught(&[("newcomer", "")]).len(), 1);
    assert!(
        caught(&[
            (
                "camera",
                "// crate::viewer::Viewer\nuse crate::volume::Grid;"
            ),
            ("viewer", ""),
            ("volume", ""),
        ])
        .is_empty()
    );
}
