//! Every input the fuzzers found a fault with (tests/fuzz/regressions/<target>/, one file per
//! finding, named for it) replayed through the fuzz targets' own checks, so that each fix
//! stays fixed without a fuzzer installed. tests/fuzz/run.sh runs the fuzzers themselves.

#[path = "fuzz/fuzz_targets/checks.rs"]
mod checks;

use std::path::Path;

#[test]
fn fuzz_regressions_stay_fixed() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz/regressions");
    type Check = fn(&[u8]);
    let targets: [(&str, Check); 5] = [
        ("nrrd", checks::nrrd),
        ("nifti", checks::nifti),
        ("raw", checks::raw),
        ("tf", checks::tf),
        ("render", checks::render),
    ];
    let mut replayed = 0;
    for (target, check) in targets {
        let Ok(entries) = std::fs::read_dir(root.join(target)) else {
            continue;
        };
        for entry in entries {
            let path = entry.unwrap().path();
            let bytes = std::fs::read(&path).unwrap();
            println!("{target}: {}", path.display());
            check(&bytes);
            replayed += 1;
        }
    }
    assert!(
        replayed >= 2,
        "the regression inputs are there ({replayed} replayed)"
    );
}

/// The seeds are valid inputs of their targets (a seed that fails to parse teaches the
/// fuzzer little): each committed NRRD and TF seed loads.
#[test]
fn fuzz_seeds_are_valid() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz/seeds");
    for name in ["raw-u8.nrrd", "float-be.nrrd", "ascii.nrrd"] {
        let spec = dvrlab::io::VolumeSpec::File(root.join("nrrd").join(name));
        dvrlab::io::load(&spec, &dvrlab::io::LoadOptions::default())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    for name in ["three.json", "one.json"] {
        let text = std::fs::read_to_string(root.join("tf").join(name)).unwrap();
        dvrlab::classification::TransferFunction::from_json(&text, Some(name))
            .unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}
