//! Who may import whom. Every `crate::` path in `src/` — `use` lines, grouped uses and inline
//! paths alike, in tests too — is held against one ordered table of the crate's modules:
//! a module may name only modules above it in [`ORDER`]. So the stages follow the lecture
//! (a stage uses the core and earlier stages, never an engine, the labs or the app), nothing
//! below the app imports it, the labs never import the viewer, and there is no import
//! circle anywhere (an order admits none).

use std::collections::BTreeMap;
use std::path::Path;

/// The crate's modules in the order they may import each other, by floor: each module may
/// import only modules listed before it. A new module must take its place here.
const ORDER: &[(&str, &[&str])] = &[
    ("core", &["volume", "data", "camera", "traversal"]),
    (
        "stages, in the lecture's order",
        &[
            "integral",
            "classification",
            "reconstruction",
            "gradient",
            "illumination",
            "compositing",
            "clipping",
            "slicing",
            "preintegration",
        ],
    ),
    ("fields, files and figures", &["synthetic", "io", "plot"]),
    ("engines", &["render", "fast", "gpu"]),
    (
        "views, labs and lessons",
        &["view", "labs", "demos", "lessons"],
    ),
    ("the application", &["bench", "info", "viewer", "main"]),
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

/// The top-level modules `source` names through `prefix` (`crate::` in the library,
/// `dvrlab::` in the binary): `prefix` followed by a name, or by a group `{a, b::c}`.
fn named(source: &str, prefix: &str) -> Vec<String> {
    let text = code(source);
    let mut out = Vec::new();
    let ident = |s: &str| -> String {
        s.trim_start()
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect()
    };
    for (i, _) in text.match_indices(prefix) {
        let before = text[..i].chars().next_back();
        if before.is_some_and(|c| c.is_ascii_alphanumeric() || c == '_') {
            continue;
        }
        let after = &text[i + prefix.len()..];
        if let Some(group) = after.strip_prefix('{') {
            let inner = &group[..group.find('}').unwrap_or(group.len())];
            out.extend(inner.split(',').map(ident).filter(|n| !n.is_empty()));
        } else {
            let name = ident(after);
            if !name.is_empty() {
                out.push(name);
            }
        }
    }
    out
}

/// Each module's sources: `src/NAME.rs`, or every file under `src/NAME/`.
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
            let top = rel
                .components()
                .next()
                .unwrap()
                .as_os_str()
                .to_string_lossy();
            let module = top.trim_end_matches(".rs").to_string();
            if module == "lib" {
                continue;
            }
            let text = std::fs::read_to_string(&path).unwrap();
            out.entry(module)
                .or_default()
                .push((rel.display().to_string(), text));
        }
    }
    out
}

/// What breaks the order: "file: module imports module (floor), which is not above it".
fn violations(modules: &BTreeMap<String, Vec<(String, String)>>) -> Vec<String> {
    let rank: BTreeMap<&str, (usize, &str)> = ORDER
        .iter()
        .flat_map(|(floor, names)| names.iter().map(move |n| (*n, *floor)))
        .enumerate()
        .map(|(i, (n, floor))| (n, (i, floor)))
        .collect();
    let mut out = Vec::new();
    for (module, files) in modules {
        let Some(&(mine, my_floor)) = rank.get(module.as_str()) else {
            out.push(format!("{module} has no place in ORDER"));
            continue;
        };
        let prefix = if module == "main" {
            "dvrlab::"
        } else {
            "crate::"
        };
        for (file, text) in files {
            for name in named(text, prefix) {
                if name == *module {
                    continue;
                }
                match rank.get(name.as_str()) {
                    Some(&(theirs, floor)) if theirs > mine => out.push(format!(
                        "{file}: {module} ({my_floor}) imports {name} ({floor}), which is not above it"
                    )),
                    Some(_) => {}
                    None => out.push(format!("{file}: {module} imports {name}, which has no place in ORDER")),
                }
            }
        }
    }
    out.sort();
    out.dedup();
    out
}

#[test]
fn every_import_follows_the_order() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let modules = modules(&src);
    let broken = violations(&modules);
    assert!(broken.is_empty(), "{}", broken.join("\n"));
    for (_, names) in ORDER {
        for n in *names {
            assert!(
                modules.contains_key(*n),
                "ORDER lists {n}, which is not a module"
            );
        }
    }
}

/// The check can fail: a stage that imports the viewer, the labs that import the viewer, a
/// circle, grouped and inline paths, and a module the table does not place are all caught;
/// a path in a comment is not.
#[test]
fn a_forbidden_import_is_caught() {
    let tree = |files: &[(&str, &str)]| -> BTreeMap<String, Vec<(String, String)>> {
        files
            .iter()
            .map(|(m, t)| (m.to_string(), vec![(format!("{m}.rs"), t.to_string())]))
            .collect()
    };
    let caught = |files: &[(&str, &str)]| violations(&tree(files));
    assert_eq!(
        caught(&[("classification", "use crate::viewer::Viewer;")]),
        [
            "classification.rs: classification (stages, in the lecture's order) imports viewer (the application), which is not above it"
        ]
    );
    assert_eq!(
        caught(&[("labs", "fn f() { crate::viewer::run(\"x\"); }")]).len(),
        1
    );
    assert_eq!(
        caught(&[(
            "gradient",
            "use crate::{volume::Grid, illumination::Phong};"
        )])
        .len(),
        1,
        "a grouped use naming a later stage"
    );
    assert_eq!(
        caught(&[
            ("demos", "use crate::lessons::Figure;"),
            ("lessons", "use crate::demos::FIGURES;"),
        ])
        .len(),
        1,
        "one side of a circle always points up"
    );
    assert_eq!(caught(&[("newcomer", "")]).len(), 1);
    assert!(
        caught(&[(
            "camera",
            "// crate::viewer::Viewer\nuse crate::volume::Grid;"
        )])
        .is_empty()
    );
}
