//! Lesson 8's figures, in the order of its registry entry ([`super::LESSON`]).

use crate::lesson::Unavailable;

/// Lesson 8's figures; a figure whose input cannot be had is [`Unavailable`].
pub fn draw() -> Vec<Result<image::RgbImage, Unavailable>> {
    super::demos::figure_images(super::demos::SIZE)
}
