//! `dvrlab lab export DIR`: one standalone student crate per lab.

use crate::labs::check::Lab;
use crate::labs::registry::{LABS, property_names, solution};
use std::path::{Path, PathBuf};

/// The build profile every exported lab crate gets: the settings of dvrlab's own
/// `[profile.dev]` (a test checks they agree), so a lab sharing the project's target directory
/// reuses its build of dvrlab instead of compiling a second copy.
const DEV_PROFILE: &str = "[profile.dev]\nopt-level = 1\ndebug = \"line-tables-only\"\n\n\
                           [profile.dev.package.\"*\"]\ndebug = false\n\n\
                           [profile.dev.package.dvrlab]\ndebug = \"line-tables-only\"\n";

/// Writes one standalone student crate per lab under `dir/<crate_name>/` and returns their
/// folders. Each depends on the dvrlab crate at `dvrlab` (a path) with its lock file, so it
/// builds offline from the cargo cache; its `.cargo/config.toml` points its target directory
/// at `target_dir` when given (sharing the project's build). The method's body is a bare
/// `todo!()` — the task and the maths are in the crate's README.md, the hints come with the
/// check that fails — or, with `solutions`, the crate's own solution, copied from the
/// anchored body of its source. A shader lab's method reads the student's WGSL file (the stub,
/// or the solution) when it runs, so its crate is the same in every export and exports can
/// share its build. `cargo test` there runs the lab's checks, one line each
/// (its `tests/checks.rs` is a harness of its own); `cargo run` draws the lab's picture.
pub fn export(
    dir: &Path,
    dvrlab: &Path,
    target_dir: Option<&Path>,
    solutions: bool,
) -> anyhow::Result<Vec<PathBuf>> {
    let lock = std::fs::read_to_string(dvrlab.join("Cargo.lock")).ok();
    let mut out = Vec::new();
    for lab in &LABS {
        let root = dir.join(lab.crate_name);
        std::fs::create_dir_all(root.join("src"))?;
        std::fs::create_dir_all(root.join("tests"))?;
        std::fs::create_dir_all(root.join(".cargo"))?;
        std::fs::write(root.join("Cargo.toml"), manifest(lab, dvrlab))?;
        if let Some(lock) = &lock {
            std::fs::write(root.join("Cargo.lock"), lock)?;
        }
        let config = match target_dir {
            Some(t) => format!("[build]\ntarget-dir = {:?}\n", t.display().to_string()),
            None => String::new(),
        };
        std::fs::write(root.join(".cargo/config.toml"), config)?;
        std::fs::write(root.join("src/lib.rs"), lib(lab, solutions)?)?;
        if let Some(shader) = lab.shader {
            let text = if solutions {
                solution(lab)
                    .map(|s| s + "\n")
                    .ok_or_else(|| anyhow::anyhow!("{}: no solution anchor", lab.crate_name))?
            } else {
                shader.stub.to_string()
            };
            std::fs::write(root.join("src").join(shader.file), text)?;
        }
        std::fs::write(root.join("tests/checks.rs"), checks(lab))?;
        std::fs::write(root.join("src/main.rs"), main(lab))?;
        std::fs::write(root.join("README.md"), readme(lab))?;
        out.push(root);
    }
    Ok(out)
}

fn manifest(lab: &Lab, dvrlab: &Path) -> String {
    format!(
        "[package]\nname = \"{name}\"\nversion = \"0.1.0\"\nedition = \"2024\"\npublish = false\n\n\
         [lib]\ntest = false\ndoctest = false\n\n\
         [[bin]]\nname = \"{name}\"\npath = \"src/main.rs\"\ntest = false\n\n\
         # The checks print one line each, so they run in a harness of their own.\n\
         [[test]]\nname = \"checks\"\nharness = false\n\n\
         [dependencies]\ndvrlab = {{ path = {path:?}, default-features = false{features} }}\nglam = \"0.34\"\nanyhow = \"1\"\n\n\
         [features]\n# `cargo run --features viewer` opens the viewer with your stage swapped in.\nviewer = [\"dvrlab/viewer\"]\n\n\
         # The checks and the render run real volumes: unoptimised they would take minutes.\n\
         # The same profile as dvrlab's own, so a shared target directory shares its build.\n\
         {profile}\n\
         # A standalone crate, not a member of any workspace around it.\n[workspace]\n",
        name = lab.crate_name,
        path = dvrlab.display().to_string(),
        features = if lab.shader.is_some() {
            ", features = [\"gpu\"]"
        } else {
            ""
        },
        profile = DEV_PROFILE,
    )
}

/// The student's `src/lib.rs`: the stage as `todo!()`, or the crate's solution.
fn lib(lab: &Lab, solutions: bool) -> anyhow::Result<String> {
    let body = if let Some(shader) = lab.shader {
        format!("        dvrlab::labs::student_shader({:?})", shader.file)
    } else if solutions {
        let s = solution(lab)
            .ok_or_else(|| anyhow::anyhow!("{}: no solution anchor", lab.crate_name))?;
        s.lines()
            .map(|l| {
                if l.is_empty() {
                    String::new()
                } else {
                    format!("        {l}")
                }
            })
            .collect::<Vec<_>>()
            .join("\n")
    } else {
        format!(
            "        todo!(\"lab {}: {}\")",
            lab.label(),
            lab.title_in_a_sentence()
        )
    };
    let signature = lab
        .signature()
        .ok_or_else(|| anyhow::anyhow!("{}: no method in its trait", lab.crate_name))?;
    let imports = if solutions && !lab.solution_imports.is_empty() {
        format!("{}\n{}", lab.imports, lab.solution_imports)
    } else {
        lab.imports.to_string()
    };
    Ok(format!(
        "//! Lab {n}: {title}.\n//!\n\
         //! README.md states the task and the maths; `cargo test` checks your `{method}`,\n\
         //! `cargo run` draws it beside the crate's.\n\n\
         #![allow(unused_imports, unused_variables)]\n\n{imports}\n\n\
         /// Your implementation of the stage.\npub struct Student;\n\n\
         impl {trait_path} for Student {{\n    {signature} {{\n{body}\n    }}\n}}\n",
        n = lab.label(),
        title = lab.title,
        method = match lab.shader {
            Some(s) => format!("src/{}", s.file),
            None => lab.method.to_string(),
        },
        trait_path = lab.trait_path,
        signature = signature,
    ))
}

/// `tests/checks.rs`: the lab's checks against the student's stage, one line each.
fn checks(lab: &Lab) -> String {
    let laws: String = property_names(lab)
        .iter()
        .map(|(name, law)| format!("//! - `{name}`: {law}\n"))
        .collect();
    format!(
        "//! The checks of lab {n}, each a law your stage must obey:\n//!\n{laws}//!\n\
         //! `cargo test` prints one line per check: passed, not implemented, or what it saw\n\
         //! and the mistake that gives it.\n\n\
         use std::process::ExitCode;\n\n\
         fn main() -> ExitCode {{\n    dvrlab::labs::run_checks({name:?}, &dvrlab::labs::{list}(), &{name}::Student)\n}}\n",
        n = lab.label(),
        name = lab.crate_name,
        list = lab.checks,
    )
}

/// `src/main.rs`: the lab's picture.
fn main(lab: &Lab) -> String {
    format!(
        "//! Draws lab {n}'s picture with your stage beside the crate's into {stem}.png (with\n\
         //! `--features viewer` and a display, opens the viewer instead); README.md says what\n\
         //! it should show.\n\n\
         use std::sync::Arc;\n\n\
         fn main() -> anyhow::Result<()> {{\n    let stages = dvrlab::labs::Stages {{\n        {stage}: Some(Arc::new({name}::Student)),\n        ..Default::default()\n    }};\n    \
         #[cfg(feature = \"viewer\")]\n    if dvrlab::viewer::has_display() {{\n        \
         return dvrlab::viewer::run_with_source(\"marschner-lobb:41\", Some(Arc::new(stages)));\n    }}\n    \
         dvrlab::labs::run_lab({name:?}, stages)\n}}\n",
        n = lab.label(),
        name = lab.crate_name,
        stage = lab.stage,
        stem = lab.image_stem(),
    )
}

/// The lab's README.md: the task, the maths, how to test and run it, what the picture shows.
fn readme(lab: &Lab) -> String {
    let chapter = lab.chapter.trim_end_matches(".md");
    let (file_of_stage, language, declaration) = lab.declaration().unwrap_or_default();
    let untouched = match lab.shader {
        Some(s) => format!("`src/{}` is as exported", s.file),
        None => "the stage is `todo!()`".into(),
    };
    format!(
        "# Lab {n}: {title}\n\n\
         ## The task\n\n{task}\n\n\
         In `{file_of_stage}`:\n\n```{language}\n{declaration}\n```\n\n{interface}\
         ## The maths\n\n{maths}\n\n\
         The book's chapter `{chapter}` (in dvrlab's `book/`, `book/src/{file}`) teaches it.\n\n\
         ## Checking it\n\n\
         `cargo test` runs the lab's {count} checks and prints one line for each: `passed`,\n\
         `not implemented` while {untouched}, or `FAILED` with what the check saw —\n\
         yours against the expected value — and the mistake that gives it. The checks are\n\
         listed, with their laws, at the top of `tests/checks.rs`.\n\n\
         ## The picture\n\n\
         `cargo run` writes `{stem}.png`. {picture}\n\n\
         With a display, `cargo run --features viewer` opens dvrlab's viewer with your stage\n\
         swapped in.\n",
        n = lab.label(),
        title = lab.title,
        task = lab.task,
        interface = match lab.shader {
            Some(s) => format!(
                "What the shader around your function gives it (`shaders/march_interface.wgsl`):\n\n```wgsl\n{}```\n\n",
                s.interface
            ),
            None => String::new(),
        },
        file_of_stage = file_of_stage,
        language = language,
        declaration = declaration,
        maths = lab.maths,
        file = lab.chapter,
        count = property_names(lab).len(),
        untouched = untouched,
        stem = lab.image_stem(),
        picture = lab.picture,
    )
}

#[cfg(test)]
mod tests {
    use super::DEV_PROFILE;

    /// The settings lines (comments and blank lines dropped) of `toml`'s sections whose
    /// header starts with `[profile.dev`.
    fn dev_profile_settings(toml: &str) -> Vec<&str> {
        let mut inside = false;
        let mut lines = Vec::new();
        for line in toml.lines().map(str::trim) {
            if line.starts_with('[') {
                inside = line.starts_with("[profile.dev");
            }
            if inside && !line.is_empty() && !line.starts_with('#') {
                lines.push(line);
            }
        }
        lines
    }

    #[test]
    fn exported_labs_build_with_the_projects_dev_profile() {
        let project = include_str!("../../Cargo.toml");
        assert_eq!(
            dev_profile_settings(DEV_PROFILE),
            dev_profile_settings(project)
        );
        assert!(
            !dev_profile_settings(project).is_empty(),
            "Cargo.toml has a [profile.dev]"
        );
    }
}
