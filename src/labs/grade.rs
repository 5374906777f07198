//! `dvrlab lab grade DIR`: an instructor's view of a student's export — every lab's checks
//! run, and one table row per check.

use crate::labs::registry::LABS;
use std::path::Path;
use std::process::Command;

/// How one check came out in a student's lab.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Grade {
    /// The check passed.
    Passed,
    /// It failed; the diagnosis's last line (the mistake it names).
    Failed(String),
    /// The stage is still `todo!()`.
    NotImplemented,
    /// The lab does not build; cargo's first error.
    DoesNotCompile(String),
    /// The lab's folder is not in the export.
    Missing,
}

impl Grade {
    /// The result column: "passed", "FAILED", "not implemented", "does not compile",
    /// "missing".
    pub fn result(&self) -> &'static str {
        match self {
            Grade::Passed => "passed",
            Grade::Failed(_) => "FAILED",
            Grade::NotImplemented => "not implemented",
            Grade::DoesNotCompile(_) => "does not compile",
            Grade::Missing => "missing",
        }
    }

    /// The diagnosis column (empty where there is none).
    pub fn diagnosis(&self) -> &str {
        match self {
            Grade::Failed(why) | Grade::DoesNotCompile(why) => why,
            _ => "",
        }
    }
}

/// One row of the table: a lab's check, or the whole lab where it has no check results.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GradeRow {
    /// The lab's label ("4", "6 (bonus)").
    pub lab: String,
    /// The check's name ("—" for a lab that does not build or is missing).
    pub check: String,
    /// How it came out.
    pub grade: Grade,
}

/// The grades of the lab output `stdout` (what its `cargo test` printed): one per check line
/// (`passed: `, `not implemented: `, `FAILED: ` and the block under it).
pub fn parse_checks(stdout: &str) -> Vec<(String, Grade)> {
    let mut out: Vec<(String, Grade)> = Vec::new();
    let mut block: Option<(String, Vec<String>)> = None;
    let flush = |block: &mut Option<(String, Vec<String>)>, out: &mut Vec<(String, Grade)>| {
        if let Some((name, lines)) = block.take() {
            let why = lines.last().cloned().unwrap_or_default();
            out.push((name, Grade::Failed(why)));
        }
    };
    for line in stdout.lines() {
        if let Some(rest) = line.strip_prefix("  ") {
            if let Some((_, lines)) = &mut block
                && !rest.starts_with("in src/")
            {
                lines.push(rest.trim().to_string());
            }
            continue;
        }
        flush(&mut block, &mut out);
        if let Some(name) = line.strip_prefix("passed: ") {
            out.push((name.trim().to_string(), Grade::Passed));
        } else if let Some(rest) = line.strip_prefix("not implemented: ") {
            let name = rest.split_whitespace().next().unwrap_or("").to_string();
            out.push((name, Grade::NotImplemented));
        } else if let Some(rest) = line.strip_prefix("FAILED: ") {
            let name = rest.split_whitespace().next().unwrap_or("").to_string();
            block = Some((name, Vec::new()));
        }
    }
    flush(&mut block, &mut out);
    out
}

/// Runs `cargo test --test checks` in each lab folder of the export `dir` (offline: the labs
/// build from the cargo cache) and returns one row per check.
///
/// The labs build into `target_dir`, or `dir/target`: one per export, never shared with
/// another export, because every export's labs have the same crate names, and cargo,
/// finding a same-named crate already built there from files older than that build, runs
/// the other student's checks (an inherited `CARGO_TARGET_DIR` is overridden for the same
/// reason). A shader lab builds into `shader_target_dir` where given: its crate is the same in
/// every export (the student's WGSL is read when its checks run), so exports may share it.
pub fn grade(
    dir: &Path,
    target_dir: Option<&Path>,
    shader_target_dir: Option<&Path>,
) -> anyhow::Result<Vec<GradeRow>> {
    if !dir.is_dir() {
        anyhow::bail!("{} is not a folder (a `dvrlab lab export`)", dir.display());
    }
    let target = match target_dir {
        Some(t) => t.to_path_buf(),
        None => dir.join("target"),
    };
    let mut rows = Vec::new();
    for lab in &LABS {
        let root = dir.join(lab.crate_name);
        let whole = |grade: Grade| GradeRow {
            lab: lab.label(),
            check: "—".into(),
            grade,
        };
        if !root.join("Cargo.toml").is_file() {
            rows.push(whole(Grade::Missing));
            continue;
        }
        let output = Command::new(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()))
            .args(["test", "--offline", "--quiet", "--test", "checks"])
            .current_dir(&root)
            .env("RUST_BACKTRACE", "0")
            .env(
                "CARGO_TARGET_DIR",
                match (lab.shader, shader_target_dir) {
                    (Some(_), Some(shared)) => shared,
                    _ => target.as_path(),
                },
            )
            .output()
            .map_err(|e| anyhow::anyhow!("cannot run cargo in {}: {e}", root.display()))?;
        let stdout = String::from_utf8_lossy(&output.stdout);
        let checks = parse_checks(&stdout);
        if checks.is_empty() {
            let stderr = String::from_utf8_lossy(&output.stderr);
            let first = stderr
                .lines()
                .find(|l| l.starts_with("error"))
                .unwrap_or("no check ran")
                .to_string();
            rows.push(whole(Grade::DoesNotCompile(first)));
            continue;
        }
        rows.extend(checks.into_iter().map(|(check, grade)| GradeRow {
            lab: lab.label(),
            check,
            grade,
        }));
    }
    Ok(rows)
}

/// The table `dvrlab lab grade` prints: lab, check, result and diagnosis, in aligned columns,
/// then a count per lab of the checks passed.
pub fn grade_table(rows: &[GradeRow]) -> String {
    let width = |f: &dyn Fn(&GradeRow) -> usize, head: &str| {
        rows.iter()
            .map(f)
            .max()
            .unwrap_or(0)
            .max(head.chars().count())
    };
    let w_lab = width(&|r| r.lab.chars().count(), "lab");
    let w_check = width(&|r| r.check.chars().count(), "check");
    let w_result = width(&|r| r.grade.result().len(), "result");
    let line = |lab: &str, check: &str, result: &str, why: &str| {
        let pad = |s: &str, w: usize| format!("{s}{}", " ".repeat(w - s.chars().count()));
        format!(
            "{} | {} | {} | {why}",
            pad(lab, w_lab),
            pad(check, w_check),
            pad(result, w_result)
        )
        .trim_end()
        .to_string()
    };
    let mut out = line("lab", "check", "result", "diagnosis") + "\n";
    out += &format!(
        "{}-+-{}-+-{}-+-{}\n",
        "-".repeat(w_lab),
        "-".repeat(w_check),
        "-".repeat(w_result),
        "-".repeat(9)
    );
    for r in rows {
        out += &line(&r.lab, &r.check, r.grade.result(), r.grade.diagnosis());
        out += "\n";
    }
    let mut labs: Vec<&str> = rows.iter().map(|r| r.lab.as_str()).collect();
    labs.dedup();
    let summary: Vec<String> = labs
        .iter()
        .map(|l| {
            let of: Vec<&GradeRow> = rows.iter().filter(|r| r.lab == *l).collect();
            let passed = of.iter().filter(|r| r.grade == Grade::Passed).count();
            let total = of.iter().filter(|r| r.check != "—").count();
            format!("lab {l}: {passed}/{total}")
        })
        .collect();
    out += &format!("checks passed: {}\n", summary.join(", "));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lab_output_parses_into_one_grade_per_check() {
        let stdout = "lab 4, normals: 3 checks of src/lib.rs, Student::central_normal\n\
                      passed: first\n\
                      FAILED: second — the law\n  in src/lib.rs, Student::central_normal\n  \
                      yours 2, expected 1\n  divide by 2h\n\
                      not implemented: third (the stage is still as exported)\n\
                      1 passed, 1 failed, 1 not implemented\n";
        assert_eq!(
            parse_checks(stdout),
            vec![
                ("first".to_string(), Grade::Passed),
                ("second".to_string(), Grade::Failed("divide by 2h".into())),
                ("third".to_string(), Grade::NotImplemented),
            ]
        );
    }

    #[test]
    fn the_table_aligns_its_columns_and_counts_per_lab() {
        let rows = vec![
            GradeRow {
                lab: "1".into(),
                check: "a_check".into(),
                grade: Grade::Passed,
            },
            GradeRow {
                lab: "1".into(),
                check: "b".into(),
                grade: Grade::Failed("why".into()),
            },
            GradeRow {
                lab: "2".into(),
                check: "—".into(),
                grade: Grade::Missing,
            },
        ];
        let t = grade_table(&rows);
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines[0], "lab | check   | result  | diagnosis");
        assert_eq!(lines[3], "1   | b       | FAILED  | why");
        assert_eq!(lines[4], "2   | —       | missing |");
        assert_eq!(lines[5], "checks passed: lab 1: 1/2, lab 2: 0/0");
    }
}
