//! The labs' checks: they pass on the crate's implementation ([`Reference`]), report a
//! `todo!()` as not implemented, and catch the mistakes students make — each lab is fed at
//! least five typical wrong versions, and for each some check must fail with a diagnosis that
//! names the mistake (the words listed beside it). The exported student crates are checked
//! end to end by `.ci/run` (untouched, solved, and graded by `dvrlab lab grade`).

use dvrlab::labs::*;
use glam::Vec3;

// ---- The crate passes ---------------------------------------------------------------------

fn all_pass<T: ?Sized>(properties: Vec<Property<T>>, imp: &T) {
    let results = check_all(&properties, imp);
    for r in &results {
        assert_eq!(r.outcome, Outcome::Passed, "{r}");
    }
    assert!(results.len() >= 3);
}

/// Every check passes on the crate's own implementation of every stage.
#[test]
fn the_crate_passes_every_lab() {
    all_pass(integral_properties(), &Reference);
    all_pass(lookup_properties(), &Reference);
    all_pass(trilinear_properties(), &Reference);
    all_pass(normal_properties(), &Reference);
    all_pass(phong_properties(), &Reference);
    all_pass(compositing_properties(), &Reference);
    all_pass(crop_properties(), &Reference);
}

// ---- Reports, the renderer, the export -------------------------------------------------------

/// A `todo!()` stage is reported as not implemented, not as a failure or a crash.
#[test]
fn a_todo_stage_is_not_implemented() {
    struct Todo;
    impl Trilinear for Todo {
        fn trilinear(&self, _: &[f32; 8], _: Vec3) -> f32 {
            todo!("lab 3")
        }
    }
    for r in check_all(&trilinear_properties(), &Todo) {
        assert_eq!(r.outcome, Outcome::NotImplemented, "{r}");
        assert!(r.report(None).starts_with("not implemented: "));
    }
}

/// `export` writes one crate per lab: a manifest with the path dependency and the checks'
/// own harness, the student's bare `todo!()` (no hints: they come with the failing check),
/// a README with the task, the maths and the chapter, the checks and a main; with
/// solutions, the crate's body.
#[test]
fn export_writes_the_student_crates() {
    let dir = tempfile::tempdir().unwrap();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let labs = export(dir.path(), root, None, false).unwrap();
    assert_eq!(labs.len(), LABS.len());
    for (path, lab) in labs.iter().zip(&LABS) {
        let lib = std::fs::read_to_string(path.join("src/lib.rs")).unwrap();
        if let Some(shader) = lab.shader {
            // A shader lab: the method reads the student's file, which is the stub.
            let file = std::fs::read_to_string(path.join("src").join(shader.file)).unwrap();
            assert_eq!(file, shader.stub);
            assert!(
                lib.contains(&format!("student_shader({:?})", shader.file))
                    && !lib.contains("todo!("),
                "{lib}"
            );
        } else {
            assert!(
                lib.contains(&format!("todo!(\"lab {}", lab.label())),
                "{lib}"
            );
            assert_eq!(lib.matches("todo!(").count(), 1, "{lib}");
        }
        assert!(!lib.contains("Hint") && !lib.contains("// -"), "{lib}");
        assert!(lib.contains(lab.trait_path));
        let signature = lab.signature().expect("the trait declares the method");
        let balanced = |open: char, close: char| {
            signature.matches(open).count() == signature.matches(close).count()
        };
        assert!(
            signature.starts_with(&format!("fn {}(", lab.method))
                && balanced('(', ')')
                && balanced('[', ']')
                && lib.contains(&format!("{signature} {{")),
            "{signature}\n{lib}"
        );
        let checks = std::fs::read_to_string(path.join("tests/checks.rs")).unwrap();
        assert!(
            checks.contains(&format!("run_checks({:?}", lab.crate_name)),
            "{checks}"
        );
        for (name, _) in property_names(lab) {
            assert!(checks.contains(&format!("`{name}`")), "{name}");
        }
        let manifest = std::fs::read_to_string(path.join("Cargo.toml")).unwrap();
        assert!(manifest.contains("dvrlab = { path ="), "{manifest}");
        assert!(manifest.contains("harness = false"), "{manifest}");
        let readme = std::fs::read_to_string(path.join("README.md")).unwrap();
        for part in [
            lab.task,
            lab.maths,
            lab.chapter,
            lab.picture,
            "cargo test",
            "cargo run",
        ] {
            assert!(
                readme.contains(part),
                "{}: {part:?} not in\n{readme}",
                lab.crate_name
            );
        }
        assert!(
            root.join("book/src").join(lab.chapter).is_file(),
            "{}: no chapter {}",
            lab.crate_name,
            lab.chapter
        );
        assert!(path.join("Cargo.lock").is_file() && path.join("src/main.rs").is_file());
    }
    let solved = export(&dir.path().join("solved"), root, None, true).unwrap();
    // The shader lab's solved file is the crate's march loop, and its crate asks for the GPU.
    let (i, shader_lab) = LABS
        .iter()
        .enumerate()
        .find(|(_, l)| l.shader.is_some())
        .unwrap();
    let shader = shader_lab.shader.unwrap();
    let wgsl = std::fs::read_to_string(solved[i].join("src").join(shader.file)).unwrap();
    assert!(
        wgsl.starts_with("fn march_ray(") && wgsl.contains("termination()"),
        "{wgsl}"
    );
    let manifest = std::fs::read_to_string(solved[i].join("Cargo.toml")).unwrap();
    assert!(manifest.contains("features = [\"gpu\"]"), "{manifest}");
    let lib = std::fs::read_to_string(solved[2].join("src/lib.rs")).unwrap();
    assert!(
        !lib.contains("todo!(")
            && lib.contains("lerp(c0, c1, f.z)")
            && lib.contains("use dvrlab::reconstruction::lerp;"),
        "{lib}"
    );
}
