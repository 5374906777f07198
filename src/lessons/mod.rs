//! The lessons, one folder each in the lecture's order, and the registry that lists them:
//! [`LESSONS`] is what the lesson programs, the figure writer, the viewer's panels, the book
//! test and the labs read. A folder holds its lesson whole — the stage (its `mod.rs`, with the
//! registry entry), its lab, figures, viewer panel and tests.

pub mod l01_integral;
pub mod l02_classification;
pub mod l03_reconstruction;
pub mod l04_normals;
pub mod l05_illumination;
pub mod l06_traversal;
pub mod l07_hardware;
pub mod l08_errors;
pub mod l09_acceleration;
pub mod l10_raycasting;
pub mod l11_tf2d_shadows;
mod scenes;
#[cfg(test)]
mod strategies;

pub use crate::lesson::{Figure, Lesson, Stage, Toggle, Unavailable};
use std::path::{Path, PathBuf};

/// Every lesson, in the lecture's order.
pub const LESSONS: &[Lesson] = &[
    l01_integral::LESSON,
    l02_classification::LESSON,
    l03_reconstruction::LESSON,
    l04_normals::LESSON,
    l05_illumination::LESSON,
    l06_traversal::LESSON,
    l07_hardware::LESSON,
    l08_errors::LESSON,
    l09_acceleration::LESSON,
    l10_raycasting::LESSON,
    l11_tf2d_shadows::LESSON,
];

/// The lesson with this number.
pub fn lesson(number: u32) -> Option<&'static Lesson> {
    LESSONS.iter().find(|l| l.number == number)
}

/// Every lesson's viewer panel, in the registry's order.
#[cfg(feature = "viewer")]
pub fn panels() -> Vec<Box<dyn crate::panel::LessonPanel>> {
    vec![
        Box::<l01_integral::panel::Panel>::default(),
        Box::<l02_classification::panel::Panel>::default(),
        Box::<l03_reconstruction::panel::Panel>::default(),
        Box::<l04_normals::panel::Panel>::default(),
        Box::<l05_illumination::panel::Panel>::default(),
        Box::<l06_traversal::panel::Panel>::default(),
        Box::<l07_hardware::panel::Panel>::default(),
        Box::<l08_errors::panel::Panel>::default(),
        Box::<l09_acceleration::panel::Panel>::default(),
        Box::<l10_raycasting::panel::Panel>::default(),
        Box::<l11_tf2d_shadows::panel::Panel>::default(),
    ]
}

/// The figures of `lesson`, in the order of its registry entry; a figure whose input cannot
/// be had is [`Unavailable`].
pub fn figures(lesson: &Lesson) -> Vec<Result<image::RgbImage, Unavailable>> {
    match lesson.stage {
        Stage::Integral => l01_integral::figures::draw(),
        Stage::Classification => l02_classification::figures::draw(),
        Stage::Reconstruction => l03_reconstruction::figures::draw(),
        Stage::Normals => l04_normals::figures::draw(),
        Stage::Illumination => l05_illumination::figures::draw(),
        Stage::Traversal => l06_traversal::figures::draw(),
        Stage::Hardware => l07_hardware::figures::draw(),
        Stage::Errors => l08_errors::figures::draw(),
        Stage::Acceleration => l09_acceleration::figures::draw(),
        Stage::RayCasting => l10_raycasting::figures::draw(),
        Stage::Tf2dShadows => l11_tf2d_shadows::figures::draw(),
    }
}

/// What [`write_figures`] wrote, and what it could not.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Written {
    /// The figures written, in the registry's order.
    pub paths: Vec<PathBuf>,
    /// The figures not written, with why.
    pub skipped: Vec<Unavailable>,
}

impl Written {
    /// The paths, or an error naming every figure not written: for a caller that asked for
    /// these figures (a lesson program, `dvrlab figures`), where a missing one is a failure.
    pub fn all(self) -> anyhow::Result<Vec<PathBuf>> {
        if self.skipped.is_empty() {
            return Ok(self.paths);
        }
        let lines: Vec<String> = self.skipped.iter().map(|u| u.to_string()).collect();
        anyhow::bail!(
            "{} of {} figures not written:\n  {}",
            self.skipped.len(),
            self.paths.len() + self.skipped.len(),
            lines.join("\n  ")
        )
    }
}

/// Writes the figures of `lesson` into `dir` (created if missing). A figure that cannot be
/// drawn is not written (a stale file of that name is removed) and is listed in
/// [`Written::skipped`].
pub fn write_figures(lesson: &Lesson, dir: &Path) -> anyhow::Result<Written> {
    std::fs::create_dir_all(dir)?;
    let images = figures(lesson);
    anyhow::ensure!(
        images.len() == lesson.figures.len(),
        "lesson {} makes {} figures but lists {}",
        lesson.number,
        images.len(),
        lesson.figures.len()
    );
    let mut written = Written::default();
    for (fig, img) in lesson.figures.iter().zip(images) {
        let path = dir.join(fig.file);
        match img {
            Ok(img) => {
                img.save_with_format(&path, image::ImageFormat::Png)?;
                written.paths.push(path);
            }
            Err(unavailable) => {
                if path.exists() {
                    std::fs::remove_file(&path)?;
                }
                written.skipped.push(unavailable);
            }
        }
    }
    Ok(written)
}

/// The output folder of a lesson program: its first argument, else `dvrlab-out/<program>`.
pub fn output_dir(lesson: &Lesson) -> PathBuf {
    std::env::args_os()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new("dvrlab-out").join(lesson.program))
}
