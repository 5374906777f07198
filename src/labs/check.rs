//! The labs' checks runner: a [`Property`] is a law a student's stage must obey, and
//! [`check_one`] holds any implementation to it and turns a failure into the diagnosis a
//! student reads. Each lesson's `lab.rs` lists its lab's properties on top of this.

use proptest::prelude::*;
use proptest::test_runner::{
    Config, RngAlgorithm, TestCaseError, TestError, TestRng, TestRunner,
};
use std::panic::AssertUnwindSafe;

/// The crate's own implementation of every stage (the labs' solutions).
#[derive(Clone, Copy, Debug, Default)]
pub struct Reference;

// ---- Checks ---------------------------------------------------------------------------------

/// A law a stage must obey, checked against any implementation `T`.
pub struct Property<T: ?Sized> {
    /// Its name (a Rust identifier).
    pub name: &'static str,
    /// The law, in words.
    pub law: &'static str,
    /// The check: `Err` is the diagnosis — what was seen, labelled *yours* and *expected*,
    /// and the mistake it points to — one line per sentence.
    pub run: fn(&T) -> Result<(), String>,
}

/// How a check came out.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// The law holds.
    Passed,
    /// It does not: the diagnosis.
    Failed(String),
    /// The implementation is still `todo!()`.
    NotImplemented,
}

/// One check's result.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckResult {
    /// The property's name.
    pub name: &'static str,
    /// The law.
    pub law: &'static str,
    /// The outcome.
    pub outcome: Outcome,
}

impl CheckResult {
    /// The diagnosis of a failed check.
    pub fn diagnosis(&self) -> Option<&str> {
        match &self.outcome {
            Outcome::Failed(why) => Some(why),
            _ => None,
        }
    }

    /// The report a student reads: one line when it passed or is not implemented; for a
    /// failure the law, then `location` (the student's file and function) and the
    /// diagnosis, indented.
    pub fn report(&self, location: Option<&str>) -> String {
        match &self.outcome {
            Outcome::Passed => format!("passed: {}", self.name),
            Outcome::NotImplemented => {
                format!(
                    "not implemented: {} (the stage is still as exported)",
                    self.name
                )
            }
            Outcome::Failed(why) => {
                let mut out = format!("FAILED: {} — {}", self.name, self.law);
                if let Some(at) = location {
                    out += &format!("\n  in {at}");
                }
                for line in why.lines() {
                    out += &format!("\n  {line}");
                }
                out
            }
        }
    }
}

impl std::fmt::Display for CheckResult {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str(&self.report(None))
    }
}

thread_local! {
    /// Set while this thread runs a check: a student's panics are reported in the result,
    /// not printed (nor backtraced) one by one.
    static QUIET: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Installs, once, a panic hook that stays silent on threads running a check and defers to
/// the previous hook everywhere else.
fn quiet_checks() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !QUIET.with(|q| q.get()) {
                previous(info);
            }
        }));
    });
}

/// The message of a panic's payload.
fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "a panic".into())
}

/// Whether a message is `todo!()`'s.
fn is_todo(message: &str) -> bool {
    message.contains("not yet implemented")
}

/// Calls a student's stage, turning a panic into `Err("your code panicked: …")`; a `todo!()` goes on
/// unwinding, so the whole check reports "not implemented".
pub(crate) fn call<R>(f: impl FnOnce() -> R) -> Result<R, String> {
    std::panic::catch_unwind(AssertUnwindSafe(f)).map_err(|payload| {
        let message = panic_message(payload.as_ref());
        if is_todo(&message) {
            std::panic::resume_unwind(payload);
        }
        format!("your code panicked: {message}")
    })
}

/// Runs one property against `imp`, catching panics (a `todo!()` is "not implemented").
pub fn check_one<T: ?Sized>(property: &Property<T>, imp: &T) -> CheckResult {
    quiet_checks();
    QUIET.with(|q| q.set(true));
    let result = std::panic::catch_unwind(AssertUnwindSafe(|| (property.run)(imp)));
    QUIET.with(|q| q.set(false));
    let outcome = match result {
        Ok(Ok(())) => Outcome::Passed,
        Ok(Err(why)) if is_todo(&why) => Outcome::NotImplemented,
        Ok(Err(why)) => Outcome::Failed(why),
        Err(panic) => {
            let message = panic_message(panic.as_ref());
            if is_todo(&message) {
                Outcome::NotImplemented
            } else {
                Outcome::Failed(format!("your code panicked: {message}"))
            }
        }
    };
    CheckResult {
        name: property.name,
        law: property.law,
        outcome,
    }
}

/// Runs every property against `imp`.
pub fn check_all<T: ?Sized>(properties: &[Property<T>], imp: &T) -> Vec<CheckResult> {
    properties.iter().map(|p| check_one(p, imp)).collect()
}

/// A deterministic property runner: the same cases in every run, so a class sees the same
/// counterexamples; a failure is the test's own message for the smallest case found.
pub(crate) fn cases<S: Strategy>(
    strategy: S,
    test: impl Fn(S::Value) -> Result<(), TestCaseError>,
) -> Result<(), String> {
    let config = Config {
        cases: 128,
        failure_persistence: None,
        max_shrink_iters: 512,
        ..Config::default()
    };
    let rng = TestRng::deterministic_rng(RngAlgorithm::ChaCha);
    TestRunner::new_with_rng(config, rng)
        .run(&strategy, test)
        .map_err(|e| match e {
            TestError::Fail(why, _) | TestError::Abort(why) => why.message().to_string(),
        })
}

/// A failed case with `message` as its diagnosis.
pub(crate) fn fail(message: String) -> TestCaseError {
    TestCaseError::fail(message)
}

/// `x` to four significant digits (scientific below 10⁻³ and from 10⁵).
pub(crate) fn num(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        format!("{x}")
    } else if x.abs() < 1e-3 || x.abs() >= 1e5 {
        format!("{x:.3e}")
    } else {
        let digits = (3 - x.abs().log10().floor() as i32).max(0) as usize;
        format!("{x:.digits$}")
    }
}

/// A vector to four significant digits per component.
pub(crate) fn vec3(v: glam::Vec3) -> String {
    format!(
        "({}, {}, {})",
        num(v.x as f64),
        num(v.y as f64),
        num(v.z as f64)
    )
}

/// An RGBA value to four significant digits per component.
pub(crate) fn vec4(v: glam::Vec4) -> String {
    format!(
        "({}, {}, {}, {})",
        num(v.x as f64),
        num(v.y as f64),
        num(v.z as f64),
        num(v.w as f64)
    )
}

/// Whether two RGBA values agree to 1e-5 per channel (a table lookup's f32 rounding).
pub(crate) fn same_rgba(a: glam::Vec4, b: glam::Vec4) -> bool {
    (a - b).abs().max_element() < 1e-5
}

/// Whether `a` and `b` agree to a relative `tol` (with `tol` as the absolute floor).
pub(crate) fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + b.abs())
}

// ---- The registry ---------------------------------------------------------------------------

/// One lab.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Lab {
    /// Lab number = its lesson's number (a bonus lab shares its lesson's).
    pub number: u32,
    /// A bonus exercise beside the lesson's main lab.
    pub bonus: bool,
    /// The student crate's name.
    pub crate_name: &'static str,
    /// Title.
    pub title: &'static str,
    /// What to implement, in a paragraph of the lab's README.
    pub task: &'static str,
    /// The maths it rests on, in a paragraph of the lab's README (the student derives the
    /// code from it).
    pub maths: &'static str,
    /// The book chapter that teaches the stage (a file of `book/src/`).
    pub chapter: &'static str,
    /// What the lab's `cargo run` draws and how to read it.
    pub picture: &'static str,
    /// The trait (path from the crate root).
    pub trait_path: &'static str,
    /// The method the student writes.
    pub method: &'static str,
    /// What the student's `lib.rs` imports.
    pub imports: &'static str,
    /// What the solution needs beyond [`Lab::imports`] (the crate's helpers it calls, which
    /// the student's version does not get).
    pub solution_imports: &'static str,
    /// The compiled solution: the source file (from the crate root) and the anchor around
    /// the method's body.
    pub source: (&'static str, &'static str),
    /// The field of [`crate::labs::Stages`] the student's implementation fills.
    pub stage: &'static str,
    /// The function of this module listing the lab's properties (what its tests call).
    pub checks: &'static str,
    /// For a lab written in WGSL, the student's shader file; `None` for a Rust lab. A shader
    /// lab runs on the GPU: its crate asks for dvrlab's `gpu` feature.
    pub shader: Option<Shader>,
}

/// A shader lab's file: the student writes WGSL in `src/<file>`, which the trait method reads
/// when the checks run ([`student_shader`]), so the lab's compiled crate is the same in every
/// export.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shader {
    /// The file's name in the lab crate's `src/`.
    pub file: &'static str,
    /// Its untouched content, as exported: a check that finds it reports "not implemented".
    pub stub: &'static str,
    /// What the shader around the student's code gives it (WGSL, shown in the README).
    pub interface: &'static str,
}

/// The student's shader `src/<file>` of the lab crate being run (cargo names the crate's folder
/// in `CARGO_MANIFEST_DIR` when it runs its checks or its picture; else the current folder's
/// `src/`). A file that cannot be read panics with its path, which a check reports.
pub fn student_shader(file: &str) -> String {
    let root = std::env::var_os("CARGO_MANIFEST_DIR")
        .map(std::path::PathBuf::from)
        .unwrap_or_default();
    let path = root.join("src").join(file);
    std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

impl Lab {
    /// "6", or "6 (bonus)".
    pub fn label(&self) -> String {
        if self.bonus {
            format!("{} (bonus)", self.number)
        } else {
            self.number.to_string()
        }
    }

    /// The method's signature as the trait declares it (and the student's impl writes it),
    /// read from the trait's compiled source: `fn name(…) -> …`, continuation lines indented
    /// as inside an impl block.
    pub fn signature(&self) -> Option<String> {
        let name = self.trait_path.rsplit("::").next()?;
        LAB_SOURCES.iter().find_map(|text| {
            let body = &text[text.find(&format!("pub trait {name} {{"))?..];
            let start = body.find(&format!("fn {}(", self.method))?;
            // The declaration ends at the first `;` outside brackets (`[f32; 8]` holds one).
            let mut depth = 0i32;
            let end = start
                + body[start..].char_indices().find_map(|(i, c)| {
                    match c {
                        '(' | '[' => depth += 1,
                        ')' | ']' => depth -= 1,
                        ';' if depth == 0 => return Some(i),
                        _ => {}
                    }
                    None
                })?;
            Some(body[start..end].to_string())
        })
    }

    /// The title inside a sentence: its first letter lower-cased, names kept ("the Riemann
    /// sum", "the GPU ray caster's march loop").
    pub fn title_in_a_sentence(&self) -> String {
        let mut chars = self.title.chars();
        chars
            .next()
            .map_or_else(String::new, |c| c.to_lowercase().chain(chars).collect())
    }

    /// Where the student writes the stage: "src/lib.rs, Student::front_to_back", or for a
    /// shader lab its file and WGSL function, "src/march.wgsl, march_ray".
    pub fn location(&self) -> String {
        match self.shader {
            Some(s) => format!(
                "src/{}, {}",
                s.file,
                self.wgsl_function().unwrap_or_default()
            ),
            None => format!("src/lib.rs, Student::{}", self.method),
        }
    }

    /// A shader lab's WGSL function, as its stub declares it: "march_ray".
    fn wgsl_function(&self) -> Option<&'static str> {
        let stub = self.shader?.stub;
        let start = stub.find("fn ")? + 3;
        let end = start + stub[start..].find('(')?;
        Some(&stub[start..end])
    }

    /// What the student writes, as the README shows it: the file, the code block's language
    /// and the declaration (a Rust lab's method signature; a shader lab's WGSL function line).
    pub fn declaration(&self) -> Option<(String, &'static str, String)> {
        match self.shader {
            Some(s) => {
                let line = s.stub.lines().find(|l| l.starts_with("fn "))?;
                Some((
                    format!("src/{}", s.file),
                    "wgsl",
                    line.trim_end_matches(" {").to_string(),
                ))
            }
            None => Some((
                "src/lib.rs".into(),
                "rust",
                self.signature()?.replace("\n    ", "\n"),
            )),
        }
    }

    /// The stem of the PNG its `cargo run` writes: `lab03`, or `lab06b` for a bonus.
    pub fn image_stem(&self) -> &'static str {
        self.crate_name.split('_').next().unwrap_or(self.crate_name)
    }
}

/// The labs' own sources, compiled in, where each trait declares its method.
const LAB_SOURCES: [&str; 9] = [
    include_str!("../lessons/l01_integral/lab.rs"),
    include_str!("../lessons/l02_classification/lab.rs"),
    include_str!("../lessons/l03_reconstruction/lab.rs"),
    include_str!("../lessons/l04_normals/lab.rs"),
    include_str!("../lessons/l05_illumination/lab.rs"),
    include_str!("../lessons/l06_traversal/lab.rs"),
    include_str!("../lessons/l06_traversal/lab_crop.rs"),
    include_str!("../lessons/l10_raycasting/lab.rs"),
    include_str!("../lessons/l11_tf2d_shadows/lab.rs"),
];
