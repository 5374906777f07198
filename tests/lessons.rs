//! The lessons registry is the one list: every lesson has its program declared in Cargo.toml
//! at `lessons/<program>.rs`, its folder under `src/lessons/` and its chapters in `book/src/`
//! carrying its number, and writes exactly the figures it lists, none of them blank.

use dvrlab::lessons::{LESSONS, write_figures};
use std::path::Path;

mod support;

#[test]
fn registry_is_numbered_in_order() {
    for (i, l) in LESSONS.iter().enumerate() {
        assert_eq!(l.number as usize, i + 1, "{}", l.title);
        assert!(
            !l.toggles.is_empty() && !l.figures.is_empty(),
            "lesson {}",
            l.number
        );
    }
}

#[test]
fn programs_and_modules_exist() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let manifest = std::fs::read_to_string(root.join("Cargo.toml")).unwrap();
    for l in LESSONS {
        let path = format!("lessons/{}.rs", l.program);
        assert!(root.join(&path).is_file(), "{path} is missing");
        let decl = format!("name = \"{}\"\npath = \"{path}\"", l.program);
        assert!(
            manifest.contains(&decl),
            "Cargo.toml does not declare the example {}",
            l.program
        );
        assert!(
            l.program.starts_with(&format!("lesson{:02}_", l.number)),
            "{}",
            l.program
        );
        let folder = root.join("src/lessons").join(l.folder);
        assert!(
            folder.join("mod.rs").is_file(),
            "lesson {}: src/lessons/{}/mod.rs",
            l.number,
            l.folder
        );
        assert!(
            l.folder.starts_with(&format!("l{:02}_", l.number)),
            "{}",
            l.folder
        );
        // Each stage module is the crate root's name for a module of the folder, or an engine.
        let lib = std::fs::read_to_string(root.join("src/lib.rs")).unwrap();
        for m in l.modules {
            let aliased = lib.lines().any(|line| {
                line.starts_with(&format!("pub use lessons::{}", l.folder))
                    && (line.ends_with(&format!(" as {m};"))
                        || line.ends_with(&format!("::{m};")))
            });
            assert!(
                aliased
                    || root.join(format!("src/{m}.rs")).is_file()
                    || root.join(format!("src/{m}/mod.rs")).is_file(),
                "lesson {}: {m} is neither a module of its folder nor one of src/",
                l.number
            );
        }
        for c in l.chapters {
            assert!(
                root.join("book/src").join(c).is_file(),
                "lesson {}: book/src/{c}",
                l.number
            );
            assert!(
                c.starts_with(&format!("{:02}-", l.number)),
                "lesson {}'s chapter {c} carries another number",
                l.number
            );
        }
    }
}

#[test]
fn every_lesson_writes_its_figures() {
    let dir = tempfile::tempdir().unwrap();
    for l in LESSONS {
        let written = write_figures(l, dir.path()).unwrap();
        // Only a GPU figure may be missing, and only where no adapter opens (or the build has
        // no GPU support) and none is required.
        let gpu_required = support::gpu_required();
        for u in &written.skipped {
            assert!(
                !gpu_required && u.reason.contains("no GPU"),
                "lesson {}: {u}",
                l.number
            );
            assert!(
                !dir.path().join(&u.file).exists(),
                "{u}, yet the file is there"
            );
            eprintln!("lesson {}: {u}", l.number);
        }
        let drawn = l
            .figures
            .iter()
            .filter(|f| !written.skipped.iter().any(|u| u.file == f.file));
        assert_eq!(written.paths.len(), drawn.clone().count());
        for (p, f) in written.paths.iter().zip(drawn) {
            assert!(p.ends_with(f.file));
            let img = image::open(p).unwrap().to_rgb8();
            // Not one flat colour: at least 2 % of pixels differ from the first.
            let first = *img.get_pixel(0, 0);
            let varied = img.pixels().filter(|q| **q != first).count();
            assert!(
                varied * 50 > (img.width() * img.height()) as usize,
                "{} is nearly flat",
                f.file
            );
        }
    }
}
