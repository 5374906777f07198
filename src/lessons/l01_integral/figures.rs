//! Lesson 1's figures, in the order of its registry entry ([`super::LESSON`]).

use super::study::{piecewise_study, renderer_convergence, renderer_convergence_steps};
use crate::integral::{self, ConvergenceStudy};
use crate::lesson::Unavailable;
use crate::plot::{self, PALETTE, Series};

/// Lesson 1's figures; a figure whose input cannot be had is [`Unavailable`].
pub fn draw() -> Vec<Result<image::RgbImage, Unavailable>> {
    let drawn = vec![
        study_plot(
            "Smooth medium: k falls 2 -> 0.5, q = 0.8, I0 = 0.5",
            &ConvergenceStudy::run(&integral::lesson_medium(), 0.5, 4, 11),
        ),
        study_plot(
            "Piecewise-constant media, mean over 512, I0 = 0.5",
            &piecewise_study(0.5),
        ),
        renderer_plot(),
    ];
    drawn.into_iter().map(Ok).collect()
}

/// The renderer's convergence ([`renderer_convergence`]) as a log–log plot of error against
/// step, with each rule's measured slope.
fn renderer_plot() -> image::RgbImage {
    let study = renderer_convergence((0.05, 0.6), renderer_convergence_steps);
    let series: Vec<Series> = study
        .iter()
        .enumerate()
        .map(|(r, (rule, rows))| {
            let (first, last) = (rows[0], rows[rows.len() - 1]);
            let slope =
                (first.error / last.error).ln() / (first.step as f64 / last.step as f64).ln();
            let (cr, cg, cb) = PALETTE[r];
            Series {
                name: format!(
                    "{}: measured {slope:.2}, expected {}",
                    rule.name(),
                    rule.order(integral::Emission::Segment)
                ),
                color: plot::rgb(cr, cg, cb),
                points: rows.iter().map(|r| (r.step as f64, r.error)).collect(),
            }
        })
        .collect();
    plot::loglog(
        "Ray caster, slab with alpha rising along the view",
        "step (voxels)",
        "max pixel error",
        &series,
    )
}

fn study_plot(title: &str, study: &ConvergenceStudy) -> image::RgbImage {
    let series: Vec<Series> = study
        .schemes
        .iter()
        .enumerate()
        .map(|(r, &scheme)| {
            let (cr, cg, cb) = PALETTE[r];
            Series {
                name: format!(
                    "{}: measured {:.2}, expected {}",
                    ConvergenceStudy::label(scheme),
                    study.measured_orders()[r],
                    study.expected_order(scheme)
                ),
                color: plot::rgb(cr, cg, cb),
                points: study
                    .rows
                    .iter()
                    .map(|row| (row.n as f64, row.errors[r]))
                    .collect(),
            }
        })
        .collect();
    plot::loglog(title, "segments n", "|I_n - I(D)|", &series)
}
