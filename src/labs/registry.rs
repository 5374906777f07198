//! The labs' registry: [`LABS`] lists every lab in the lecture's order, each defined in its
//! lesson's folder (`lessons::lNN_name::lab`), with the crate's compiled sources its
//! solutions are cut from, and the harness an exported lab's `cargo test` runs.

use crate::labs::check::{Lab, Outcome, Property, check_all};
use crate::lessons::l01_integral::lab::integral_properties;
use crate::lessons::l02_classification::lab::lookup_properties;
use crate::lessons::l03_reconstruction::lab::trilinear_properties;
use crate::lessons::l04_normals::lab::normal_properties;
use crate::lessons::l05_illumination::lab::phong_properties;
use crate::lessons::l06_traversal::lab::compositing_properties;
use crate::lessons::l06_traversal::lab_crop::crop_properties;
use crate::lessons::l10_raycasting::lab::march_properties;
use crate::lessons::l11_tf2d_shadows::lab::lookup_2d_properties;
use std::process::ExitCode;

/// Every lab, in the lecture's order.
pub const LABS: [Lab; 9] = [
    crate::lessons::l01_integral::lab::LAB,
    crate::lessons::l02_classification::lab::LAB,
    crate::lessons::l03_reconstruction::lab::LAB,
    crate::lessons::l04_normals::lab::LAB,
    crate::lessons::l05_illumination::lab::LAB,
    crate::lessons::l06_traversal::lab::LAB,
    crate::lessons::l06_traversal::lab_crop::LAB,
    crate::lessons::l10_raycasting::lab::LAB,
    crate::lessons::l11_tf2d_shadows::lab::LAB,
];

/// The lab whose crate is called `crate_name`.
pub fn lab(crate_name: &str) -> Option<&'static Lab> {
    LABS.iter().find(|l| l.crate_name == crate_name)
}

/// The names and laws of `lab`'s properties (its [`Lab::checks`] list).
pub fn property_names(lab: &Lab) -> Vec<(&'static str, &'static str)> {
    fn names<T: ?Sized>(p: Vec<Property<T>>) -> Vec<(&'static str, &'static str)> {
        p.iter().map(|p| (p.name, p.law)).collect()
    }
    match lab.checks {
        "integral_properties" => names(integral_properties()),
        "lookup_properties" => names(lookup_properties()),
        "trilinear_properties" => names(trilinear_properties()),
        "normal_properties" => names(normal_properties()),
        "phong_properties" => names(phong_properties()),
        "compositing_properties" => names(compositing_properties()),
        "crop_properties" => names(crop_properties()),
        "march_properties" => names(march_properties()),
        "lookup_2d_properties" => names(lookup_2d_properties()),
        _ => Vec::new(),
    }
}

/// The crate's sources, compiled in, so an export needs no checkout (the solutions are these
/// files' anchored bodies).
const SOURCES: [(&str, &str); 9] = [
    (
        "src/lessons/l01_integral/mod.rs",
        include_str!("../lessons/l01_integral/mod.rs"),
    ),
    (
        "src/lessons/l02_classification/mod.rs",
        include_str!("../lessons/l02_classification/mod.rs"),
    ),
    (
        "src/lessons/l03_reconstruction/mod.rs",
        include_str!("../lessons/l03_reconstruction/mod.rs"),
    ),
    (
        "src/lessons/l04_normals/mod.rs",
        include_str!("../lessons/l04_normals/mod.rs"),
    ),
    (
        "src/lessons/l05_illumination/mod.rs",
        include_str!("../lessons/l05_illumination/mod.rs"),
    ),
    (
        "src/lessons/l06_traversal/compositing.rs",
        include_str!("../lessons/l06_traversal/compositing.rs"),
    ),
    ("src/camera.rs", include_str!("../camera.rs")),
    (
        "src/lessons/l10_raycasting/march.wgsl",
        include_str!("../lessons/l10_raycasting/march.wgsl"),
    ),
    (
        "src/lessons/l11_tf2d_shadows/tf2d.rs",
        include_str!("../lessons/l11_tf2d_shadows/tf2d.rs"),
    ),
];

/// The lines between `// ANCHOR: name` and `// ANCHOR_END: name` of a compiled source,
/// without their common indentation; `None` if the anchor is missing or empty.
pub fn solution(lab: &Lab) -> Option<String> {
    let (file, anchor) = lab.source;
    let text = SOURCES.iter().find(|(f, _)| *f == file)?.1;
    let lines: Vec<&str> = text.lines().collect();
    let start = lines
        .iter()
        .position(|l| l.trim() == format!("// ANCHOR: {anchor}"))?;
    let end = start
        + lines[start..]
            .iter()
            .position(|l| l.trim() == format!("// ANCHOR_END: {anchor}"))?;
    let body = &lines[start + 1..end];
    let indent = body
        .iter()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.len() - l.trim_start().len())
        .min()?;
    let out: Vec<String> = body
        .iter()
        .map(|l| l.get(indent..).unwrap_or("").to_string())
        .collect();
    (!out.is_empty()).then(|| out.join("\n"))
}

/// What an exported lab's `cargo test` runs (its test harness): every property of the lab
/// `crate_name` against the student's `imp`, one line per check (a failure as one block that
/// names the student's file and function), then a count. Fails unless every check passes.
pub fn run_checks<T: ?Sized>(
    crate_name: &str,
    properties: &[Property<T>],
    imp: &T,
) -> ExitCode {
    let (title, location) = match lab(crate_name) {
        Some(l) => (
            format!("lab {}, {}", l.label(), l.title_in_a_sentence()),
            l.location(),
        ),
        None => (crate_name.to_string(), "src/lib.rs".to_string()),
    };
    println!("{title}: {} checks of {location}", properties.len());
    let results = check_all(properties, imp);
    for r in &results {
        println!("{}", r.report(Some(&location)));
    }
    let count = |f: fn(&Outcome) -> bool| results.iter().filter(|r| f(&r.outcome)).count();
    let passed = count(|o| *o == Outcome::Passed);
    let failed = count(|o| matches!(o, Outcome::Failed(_)));
    let todo = count(|o| *o == Outcome::NotImplemented);
    println!(
        "{passed} passed, {failed} failed, {todo} not implemented (README.md states the task)"
    );
    if passed == results.len() {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
