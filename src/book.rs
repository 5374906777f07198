//! What the book shows that the crate makes: every lesson's figures, the troubleshooting
//! gallery, and the tables it includes (measured, or read from the registries), so no
//! figure or number is typed into a chapter. `dvrlab figures DIR` writes them.

use crate::labs::LABS;
use crate::lessons::l03_reconstruction::study::reconstruction_table;
use crate::lessons::{LESSONS, Written};
use std::path::Path;

/// The tables the book includes, each a path under the figures folder and its Markdown:
/// measured by the crate, like the figures, so no number is typed into a chapter.
pub fn tables() -> Vec<(&'static str, String)> {
    vec![
        (
            "lesson03/reconstruction-rms.md",
            reconstruction_table(crate::synthetic::ML_DEFAULT_N, 24),
        ),
        ("labs/table.md", labs_table()),
    ]
}

/// Writes every figure the book shows into `dir`: each lesson's under `dir/lessonNN/`, the
/// troubleshooting gallery under `dir/appendix/`, and the [`tables`]. Deterministic on
/// the CPU (the GPU panels depend on the driver).
pub fn write_figures(dir: &Path) -> anyhow::Result<Written> {
    let mut all = Written::default();
    for lesson in LESSONS {
        let w = crate::lessons::write_figures(
            lesson,
            &dir.join(format!("lesson{:02}", lesson.number)),
        )?;
        all.paths.extend(w.paths);
        all.skipped.extend(w.skipped);
    }
    let appendix = dir.join("appendix");
    std::fs::create_dir_all(&appendix)?;
    for (file, img) in crate::demos::troubleshooting_images(200) {
        let path = appendix.join(file);
        img.save_with_format(&path, image::ImageFormat::Png)?;
        all.paths.push(path);
    }
    for (file, text) in tables() {
        let path = dir.join(file);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent)?;
        }
        std::fs::write(&path, text)?;
        all.paths.push(path);
    }
    Ok(all)
}

/// The labs page's table, one row per lab of [`LABS`]: its number, what the student writes,
/// and the chapter (with its lesson's title) that teaches the maths.
pub fn labs_table() -> String {
    let mut out = String::from("| lab | you write | the maths it rests on |\n|---|---|---|\n");
    for lab in &LABS {
        let lesson = LESSONS.iter().find(|l| l.chapters.contains(&lab.chapter));
        let title = lesson.map_or(lab.chapter, |l| l.title);
        out += &format!(
            "| {} | `{}`: {} | [{title}]({}) |\n",
            lab.label(),
            lab.location().rsplit(", ").next().unwrap_or(lab.method),
            lab.title,
            lab.chapter
        );
    }
    out
}
