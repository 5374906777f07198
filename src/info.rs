//! `dvrlab info`: what a volume file holds, as text (book appendix "Data sets").

use crate::io::SourceInfo;
use crate::volume::Volume;
use std::fmt::Write;

/// Bins of the text histogram.
pub const HISTOGRAM_BINS: usize = 16;
/// Width of the longest histogram bar, in characters.
const BAR: usize = 40;

/// Dims, type, spacing, value range, non-finite count, the source's format and notes, and a
/// text histogram of the finite values (bars on a log scale, so sparse bins stay visible).
pub fn report(name: &str, volume: &Volume, source: &SourceInfo) -> String {
    let g = volume.grid();
    let st = volume.stats();
    let [nx, ny, nz] = g.dims();
    let sp = g.spacing();
    let mut out = String::new();
    let _ = writeln!(out, "{name}");
    let _ = writeln!(out, "  format:    {}", source.format);
    let _ = writeln!(out, "  dims:      {nx} × {ny} × {nz} ({} voxels)", g.len());
    let _ = writeln!(out, "  type:      {}", volume.voxel_type().name());
    let _ = writeln!(out, "  spacing:   {} {} {}", sp.x, sp.y, sp.z);
    let _ = writeln!(out, "  range:     {} … {} (finite values)", st.min, st.max);
    let _ = writeln!(out, "  NaN/inf:   {}", st.non_finite);
    // A 2-D TF's g = 1 (`--tf2d`), under the default gradient estimator.
    if let Ok(field) = volume.normalized(None) {
        let settings = crate::gradient::GradientSettings::default();
        match crate::tf2d::gradient_scale(&field, &settings) {
            Some(g) => {
                let _ = writeln!(
                    out,
                    "  g99.5:     {g:.5} s per Δ₀ (the 99.5th percentile of ‖∇s‖·Δ₀ at the nodes, central differences: --tf2d's g = 1)"
                );
            }
            None => {
                let _ = writeln!(
                    out,
                    "  g99.5:     0 (no gradient: --tf2d's g is 0 everywhere)"
                );
            }
        }
    }
    for note in &source.notes {
        let _ = writeln!(out, "  note:      {note}");
    }
    let counts = volume.histogram(st.min, st.max, HISTOGRAM_BINS);
    let max = counts.iter().copied().max().unwrap_or(0).max(1) as f64;
    let _ = writeln!(out, "  histogram (log-scaled bars):");
    let width = (st.max - st.min) / HISTOGRAM_BINS as f64;
    for (b, &c) in counts.iter().enumerate() {
        let len = if c == 0 {
            0
        } else {
            (((c as f64).ln_1p() / max.ln_1p()) * BAR as f64).ceil() as usize
        };
        let lo = st.min + width * b as f64;
        let _ = writeln!(out, "  {lo:>12.5} | {:<BAR$} {c}", "#".repeat(len));
    }
    out
}
