//! Lesson 2's figures, in the order of its registry entry ([`super::LESSON`]).

use crate::classification::{self, PRESETS};
use crate::lesson::Unavailable;
use crate::lessons::scenes::ml_render;
use crate::plot::{self};
use crate::reconstruction::Filter;

/// Lesson 2's figures; a figure whose input cannot be had is [`Unavailable`].
pub fn draw() -> Vec<Result<image::RgbImage, Unavailable>> {
    let drawn = {
        let default = classification::preset(classification::DEFAULT_PRESET).expect("exists");
        let renders = PRESETS
            .iter()
            .map(|p| {
                let tf = classification::preset(p.name).expect("exists");
                (p.name.to_string(), ml_render(&tf, Filter::Trilinear, 160))
            })
            .collect::<Vec<_>>();
        vec![
            plot::tf_picture(&default, "spectrum (default preset)"),
            plot::panels(&renders),
        ]
    };
    drawn.into_iter().map(Ok).collect()
}
