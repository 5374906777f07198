//! The emission–absorption volume rendering integral along one ray, its closed-form
//! reference solutions and its Riemann sums (lesson 1; book chapter "The volume rendering
//! integral"; viewer panel "Integral").
//!
//! Along a ray parametrised by distance s ∈ [s₀, D], with absorption k(s) and emission q(s):
//! I(D) = I₀·T(s₀,D) + ∫ q(s)·T(s,D) ds, τ(a,b) = ∫ₐᵇ k(t) dt, T = e^(−τ).

pub mod figures;
pub mod lab;
#[cfg(feature = "viewer")]
pub mod panel;
#[cfg(test)]
mod properties;
pub mod study;

use crate::lesson::{Figure, Lesson, Stage, Toggle};

/// Lesson 1's entry in the registry (`lessons::LESSONS`).
pub const LESSON: Lesson = Lesson {
    number: 1,
    title: "The volume rendering integral and its Riemann sum",
    stage: Stage::Integral,
    modules: &["integral"],
    folder: "l01_integral",
    chapters: &["01-optical-model.md", "01-riemann-sum.md"],
    program: "lesson01_integral",
    figures: &[
        Figure {
            file: "integral-convergence.png",
            caption: "error against n for every rule with each emission term on a smooth medium: only the midpoint with the segment form is second order",
        },
        Figure {
            file: "integral-piecewise.png",
            caption: "mean error against n over piecewise-constant media whose breaks fall everywhere in a segment: first order for every scheme",
        },
        Figure {
            file: "renderer-convergence.png",
            caption: "the renderer's own order: the largest pixel error of a ray-cast slab whose opacity grows along the view, against the step, for each rule",
        },
    ],
    toggles: &[STEP, RULE],
};

/// The step Δ between samples, in Δ₀.
pub const STEP: Toggle = Toggle {
    label: "step Δ/Δ₀",
    flags: &["--step"],
};

/// Where in each segment the sample falls.
pub const RULE: Toggle = Toggle {
    label: "sample rule",
    flags: &["--rule"],
};

/// A medium along one ray on [0, length]: absorption k and emission q with their exact
/// optical depth.
pub trait Medium {
    /// The ray's length D − s₀ (the ray starts at s₀ = 0).
    fn length(&self) -> f64;
    /// Absorption coefficient k(s) ≥ 0 (per unit length).
    fn k(&self, s: f64) -> f64;
    /// Emission q(s) ≥ 0 (radiance per unit length).
    fn q(&self, s: f64) -> f64;
    /// The optical depth τ(a, b) = ∫ₐᵇ k(t) dt, exactly.
    fn tau(&self, a: f64, b: f64) -> f64;
    /// The exact radiance I(D) leaving the medium for background radiance `i0`.
    fn exact(&self, i0: f64) -> f64;
    /// Whether k and q are smooth along the ray, so that each rule reaches its order; with
    /// jumps every rule is first order.
    fn is_smooth(&self) -> bool {
        true
    }
}

/// The transparency T(a, b) = e^(−τ(a,b)) of a medium between a and b.
pub fn transparency(m: &dyn Medium, a: f64, b: f64) -> f64 {
    (-m.tau(a, b)).exp()
}

/// A medium with constant k and q on each piece: pieces `[breaks[j], breaks[j+1]]`.
#[derive(Clone, Debug, PartialEq)]
pub struct PiecewiseConstant {
    breaks: Vec<f64>,
    k: Vec<f64>,
    q: Vec<f64>,
}

impl PiecewiseConstant {
    /// `breaks` strictly increasing from 0 (at least two), one k ≥ 0 and one q ≥ 0 per piece;
    /// `None` otherwise.
    pub fn new(breaks: Vec<f64>, k: Vec<f64>, q: Vec<f64>) -> Option<PiecewiseConstant> {
        let ok = breaks.len() >= 2
            && breaks[0] == 0.0
            && breaks.windows(2).all(|w| w[1] > w[0])
            && k.len() == breaks.len() - 1
            && q.len() == k.len()
            && k.iter().chain(&q).all(|v| v.is_finite() && *v >= 0.0);
        ok.then_some(PiecewiseConstant { breaks, k, q })
    }

    /// The largest k and q over all pieces, and the number of breaks inside the ray.
    pub fn bounds(&self) -> (f64, f64, usize) {
        let k = self.k.iter().cloned().fold(0.0, f64::max);
        let q = self.q.iter().cloned().fold(0.0, f64::max);
        (k, q, self.breaks.len() - 2)
    }

    fn piece(&self, s: f64) -> usize {
        let j = self.breaks.partition_point(|&b| b <= s);
        j.clamp(1, self.k.len()) - 1
    }
}

impl Medium for PiecewiseConstant {
    fn length(&self) -> f64 {
        *self.breaks.last().expect("at least two breaks")
    }
    fn k(&self, s: f64) -> f64 {
        self.k[self.piece(s)]
    }
    fn q(&self, s: f64) -> f64 {
        self.q[self.piece(s)]
    }
    fn tau(&self, a: f64, b: f64) -> f64 {
        let mut tau = 0.0;
        for (j, k) in self.k.iter().enumerate() {
            let lo = self.breaks[j].max(a);
            let hi = self.breaks[j + 1].min(b);
            if hi > lo {
                tau += k * (hi - lo);
            }
        }
        tau
    }
    fn is_smooth(&self) -> bool {
        false
    }
    fn exact(&self, i0: f64) -> f64 {
        // Each piece: I ← I·e^(−kℓ) + q·(1 − e^(−kℓ))/k, the segment form, exact here.
        let mut i = i0;
        for (j, (&k, &q)) in self.k.iter().zip(&self.q).enumerate() {
            i = segment(i, k, q, self.breaks[j + 1] - self.breaks[j]);
        }
        i
    }
}

/// Constant k and linearly varying q from `q0` at s = 0 to `q1` at s = `length`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearEmission {
    /// Absorption, constant, > 0.
    pub k: f64,
    /// Emission at the ray's start.
    pub q0: f64,
    /// Emission at the ray's end.
    pub q1: f64,
    /// Length of the ray.
    pub length: f64,
}

impl Medium for LinearEmission {
    fn length(&self) -> f64 {
        self.length
    }
    fn k(&self, _s: f64) -> f64 {
        self.k
    }
    fn q(&self, s: f64) -> f64 {
        self.q0 + (self.q1 - self.q0) * s / self.length
    }
    fn tau(&self, a: f64, b: f64) -> f64 {
        self.k * (b - a)
    }
    fn exact(&self, i0: f64) -> f64 {
        // ∫₀ᴸ (q₀ + g·s) e^(−k(L−s)) ds with u = L − s:
        // q₁(1 − E)/k − g(1 − E(1 + kL))/k², E = e^(−kL), g = (q₁ − q₀)/L.
        let (k, l) = (self.k, self.length);
        let e = (-k * l).exp();
        let g = (self.q1 - self.q0) / l;
        i0 * e + self.q1 * (1.0 - e) / k - g * (1.0 - e * (1.0 + k * l)) / (k * k)
    }
}

/// Linearly decreasing k from `k0` at s = 0 to `k1` ≤ `k0` at s = `length` with constant q:
/// τ is quadratic in s and the exact solution needs the error function.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearAbsorption {
    /// Absorption at the ray's start.
    pub k0: f64,
    /// Absorption at the ray's end, 0 ≤ k1 < k0.
    pub k1: f64,
    /// Emission, constant.
    pub q: f64,
    /// Length of the ray.
    pub length: f64,
}

/// e^(x²)·erfc(x) for x ≥ 0, without overflow (asymptotic series beyond x = 25).
fn erfcx(x: f64) -> f64 {
    if x < 25.0 {
        (x * x).exp() * libm::erfc(x)
    } else {
        let x2 = x * x;
        (1.0 - 0.5 / x2 + 0.75 / (x2 * x2)) / (x * std::f64::consts::PI.sqrt())
    }
}

impl Medium for LinearAbsorption {
    fn length(&self) -> f64 {
        self.length
    }
    fn k(&self, s: f64) -> f64 {
        self.k0 + (self.k1 - self.k0) * s / self.length
    }
    fn q(&self, _s: f64) -> f64 {
        self.q
    }
    fn tau(&self, a: f64, b: f64) -> f64 {
        // K(s) = k₀s − βs²/2 is the antiderivative of k, β = (k₀ − k₁)/L.
        let beta = (self.k0 - self.k1) / self.length;
        let big_k = |s: f64| self.k0 * s - 0.5 * beta * s * s;
        big_k(b) - big_k(a)
    }
    fn exact(&self, i0: f64) -> f64 {
        // τ(s,L) = (β/2)[(m − s)² − (m − L)²] with m = k₀/β ≥ L, so
        // ∫₀ᴸ q e^(−τ(s,L)) ds = q √(π/2β) [erfcx(a) − e^(a² − b²) erfcx(b)],
        // a = √(β/2)(m − L), b = √(β/2)·m.
        let (l, beta) = (self.length, (self.k0 - self.k1) / self.length);
        let m = self.k0 / beta;
        let r = (beta / 2.0).sqrt();
        let (a, b) = (r * (m - l), r * m);
        let emission = self.q
            * (std::f64::consts::PI / (2.0 * beta)).sqrt()
            * (erfcx(a) - (a * a - b * b).exp() * erfcx(b));
        i0 * (-self.tau(0.0, l)).exp() + emission
    }
}

/// An independent oracle: I(D) by composite 5-point Gauss–Legendre quadrature of
/// ∫ q(s)·T(s,D) ds over `panels` panels, using the medium's exact τ. For media with
/// discontinuities, pass breaks as panel edges or expect first-order error at them.
pub fn quadrature(m: &dyn Medium, i0: f64, panels: usize) -> f64 {
    const X: [f64; 5] = [
        0.0,
        -0.538_469_310_105_683,
        0.538_469_310_105_683,
        -0.906_179_845_938_664,
        0.906_179_845_938_664,
    ];
    const W: [f64; 5] = [
        0.568_888_888_888_889,
        0.478_628_670_499_366,
        0.478_628_670_499_366,
        0.236_926_885_056_189,
        0.236_926_885_056_189,
    ];
    let l = m.length();
    let h = l / panels as f64;
    let mut sum = 0.0;
    for p in 0..panels {
        let mid = (p as f64 + 0.5) * h;
        for (x, w) in X.iter().zip(W) {
            let s = mid + 0.5 * h * x;
            sum += w * 0.5 * h * m.q(s) * transparency(m, s, l);
        }
    }
    i0 * transparency(m, 0.0, l) + sum
}

/// Where a rule samples each segment, along the ray parameter t measured from the eye, the
/// renderer's convention. The lecture's s runs the other way, from the back s₀ to the eye D,
/// so a segment [sᵢ₋₁, sᵢ] meets the eye at sᵢ: the lecture's Riemann sum, sampled at sᵢ,
/// is [`Rule::Left`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Rule {
    /// The segment's end nearest the eye: the lecture's sᵢ.
    Left,
    /// The segment's end farthest from the eye: the lecture's sᵢ₋₁.
    Right,
    /// The segment's midpoint.
    Midpoint,
}

impl Rule {
    /// Every rule.
    pub const ALL: [Rule; 3] = [Rule::Left, Rule::Right, Rule::Midpoint];

    /// The name used by `--rule` and in tables.
    pub fn name(self) -> &'static str {
        match self {
            Rule::Left => "left",
            Rule::Right => "right",
            Rule::Midpoint => "midpoint",
        }
    }

    /// Parses a `--rule` name.
    pub fn from_name(name: &str) -> Option<Rule> {
        Rule::ALL.into_iter().find(|r| r.name() == name)
    }

    /// The expected order p of the global error, O(Δᵖ) on smooth media, with the emission
    /// term `emission`: 2 for the midpoint with the segment form, 1 otherwise. An end point
    /// errs by O(Δ) in position; the midpoint's position error cancels to O(Δ²), but the
    /// lecture's qΔ drops the segment's self-attenuation, −k·q·Δ²/2 per segment, which adds
    /// up to O(Δ) over the ray.
    pub fn order(self, emission: Emission) -> u32 {
        match (self, emission) {
            (Rule::Midpoint, Emission::Segment) => 2,
            _ => 1,
        }
    }

    /// Where in a segment of unit length the rule samples, from its end nearest the eye (t):
    /// 0, 1 or ½.
    pub fn offset(self) -> f64 {
        match self {
            Rule::Left => 0.0,
            Rule::Right => 1.0,
            Rule::Midpoint => 0.5,
        }
    }

    /// The same place as a fraction of the segment [sᵢ₋₁, sᵢ] along lesson 1's s, which runs
    /// from the back toward the eye: 1 − [`Rule::offset`].
    pub fn s_fraction(self) -> f64 {
        1.0 - self.offset()
    }
}

/// How a segment's emission term cᵢ is formed from the sample's k and q.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Emission {
    /// The lecture's cᵢ ≈ q·Δ: the emission of the segment, unattenuated inside it.
    Riemann,
    /// The segment form cᵢ = q·(1 − Tᵢ)/k: the exact emission of a homogeneous segment, each
    /// part attenuated by what lies between it and the segment's eye-side end. The renderer's
    /// opacity-corrected, premultiplied colour is this form.
    Segment,
}

impl Emission {
    /// Both terms.
    pub const ALL: [Emission; 2] = [Emission::Riemann, Emission::Segment];

    /// The name used in tables and plots: "q dx" or "segment".
    pub fn name(self) -> &'static str {
        match self {
            Emission::Riemann => "q dx",
            Emission::Segment => "segment",
        }
    }

    // ANCHOR: emission_terms
    /// The transparency Tᵢ = e^(−kΔ) and colour contribution cᵢ of a segment of length `dx`
    /// whose sample has absorption `k` and emission `q`: what [`integrate`] forms inline, and
    /// the lab checks' oracle for it (the closed sum's terms). Not public: lab 1 asks the
    /// student for them.
    pub(crate) fn terms(self, k: f64, q: f64, dx: f64) -> (f64, f64) {
        let t = (-k * dx).exp();
        match self {
            Emission::Riemann => (t, q * dx),
            // (1 − e^(−kΔ))/k, written with expm1 so that k → 0 gives Δ without cancellation.
            Emission::Segment if k * dx > 1e-12 => (t, q * -(-k * dx).exp_m1() / k),
            Emission::Segment => (t, q * dx),
        }
    }
    // ANCHOR_END: emission_terms
}

/// The exact segment update for constant k and q: I·e^(−kℓ) + q(1 − e^(−kℓ))/k.
fn segment(i: f64, k: f64, q: f64, len: f64) -> f64 {
    let (t, c) = Emission::Segment.terms(k, q, len);
    riemann_step(i, t, c)
}

// ANCHOR: riemann_step
/// One step of the lecture's subinterval recursion: I(sᵢ) = I(sᵢ₋₁)·Tᵢ + cᵢ.
#[inline]
pub fn riemann_step(i_prev: f64, t_i: f64, c_i: f64) -> f64 {
    i_prev * t_i + c_i
}
// ANCHOR_END: riemann_step

/// The segment terms (Tᵢ, cᵢ) for i = 1..n of n equal segments of the medium, sampled where
/// `rule` says and with the emission term `emission`.
pub fn segments(m: &dyn Medium, n: usize, rule: Rule, emission: Emission) -> Vec<(f64, f64)> {
    let dx = m.length() / n as f64;
    (0..n)
        .map(|i| {
            let s = (i as f64 + rule.s_fraction()) * dx;
            emission.terms(m.k(s), m.q(s), dx)
        })
        .collect()
}

/// I(D) by the recursion I(sᵢ) = I(sᵢ₋₁)Tᵢ + cᵢ over n equal segments, from I(s₀) = `i0`,
/// each sampled where `rule` says with the emission term `emission`. Lab 1's solution.
pub fn integrate(m: &dyn Medium, i0: f64, n: usize, rule: Rule, emission: Emission) -> f64 {
    // ANCHOR: lab_integrate
    let dx = m.length() / n as f64;
    let mut i = i0;
    for seg in 0..n {
        // Sample segment `seg` where the rule says: its k and q, then Tᵢ and cᵢ.
        let s = (seg as f64 + rule.s_fraction()) * dx;
        let (k, q) = (m.k(s), m.q(s));
        let t_i = (-k * dx).exp();
        let c_i = match emission {
            Emission::Riemann => q * dx,
            // q(1 − e^(−kΔx))/k, with expm1 so that k → 0 gives qΔx without cancellation.
            Emission::Segment if k * dx > 1e-12 => q * -(-k * dx).exp_m1() / k,
            Emission::Segment => q * dx,
        };
        i = i * t_i + c_i;
    }
    i
    // ANCHOR_END: lab_integrate
}

/// The lecture's closed sum I(D) = Σᵢ₌₀ⁿ cᵢ Πⱼ₌ᵢ₊₁ⁿ Tⱼ with c₀ = I(s₀) = `i0`; `terms[i−1]` is
/// (Tᵢ, cᵢ).
pub fn closed_sum(i0: f64, terms: &[(f64, f64)]) -> f64 {
    let n = terms.len();
    let c = |i: usize| if i == 0 { i0 } else { terms[i - 1].1 };
    (0..=n)
        .map(|i| c(i) * terms[i..].iter().map(|(t, _)| t).product::<f64>())
        .sum()
}

/// One row of a convergence study: n segments and each scheme's absolute error.
#[derive(Clone, Debug, PartialEq)]
pub struct ConvergenceRow {
    /// Number of segments.
    pub n: usize,
    /// |I_n − I_exact| for each scheme of the study, in its order.
    pub errors: Vec<f64>,
}

/// The error of each scheme — a rule with an emission term — against the exact answer as n
/// doubles, with the measured orders.
#[derive(Clone, Debug, PartialEq)]
pub struct ConvergenceStudy {
    /// The schemes compared: every rule with each emission term.
    pub schemes: Vec<(Rule, Emission)>,
    /// One row per n, n doubling.
    pub rows: Vec<ConvergenceRow>,
    /// Whether the medium was smooth (each rule's own order expected) or had jumps (first
    /// order expected of every rule).
    pub smooth: bool,
}

impl ConvergenceStudy {
    /// Runs each scheme at n = `n0`·2^j for j < `levels` against `m.exact(i0)`.
    pub fn run(m: &dyn Medium, i0: f64, n0: usize, levels: usize) -> ConvergenceStudy {
        ConvergenceStudy::run_over(&[m], i0, n0, levels)
    }

    /// As [`ConvergenceStudy::run`], each error the mean over `media`. On media with jumps
    /// one medium's error depends on where in its segment each jump falls (nothing where it
    /// falls on a boundary), so its slope wanders; over jumps spread across the segment it
    /// settles to the order.
    pub fn run_over(
        media: &[&dyn Medium],
        i0: f64,
        n0: usize,
        levels: usize,
    ) -> ConvergenceStudy {
        let schemes: Vec<(Rule, Emission)> = Emission::ALL
            .into_iter()
            .flat_map(|e| Rule::ALL.map(|r| (r, e)))
            .collect();
        let rows = (0..levels)
            .map(|j| {
                let n = n0 << j;
                let errors = schemes
                    .iter()
                    .map(|&(r, e)| {
                        let error =
                            |m: &&dyn Medium| (integrate(*m, i0, n, r, e) - m.exact(i0)).abs();
                        media.iter().map(error).sum::<f64>() / media.len() as f64
                    })
                    .collect();
                ConvergenceRow { n, errors }
            })
            .collect();
        ConvergenceStudy {
            schemes,
            rows,
            smooth: media.iter().all(|m| m.is_smooth()),
        }
    }

    /// A scheme's label: "midpoint, segment".
    pub fn label(scheme: (Rule, Emission)) -> String {
        format!("{}, {}", scheme.0.name(), scheme.1.name())
    }

    /// The measured order of each scheme: the least-squares slope of −log₂(error) against
    /// log₂(n) over the last three rows (the asymptotic regime).
    pub fn measured_orders(&self) -> Vec<f64> {
        let rows = &self.rows[self.rows.len().saturating_sub(3)..];
        (0..self.schemes.len())
            .map(|r| {
                let pts: Vec<(f64, f64)> = rows
                    .iter()
                    .map(|row| ((row.n as f64).log2(), -row.errors[r].log2()))
                    .collect();
                let mx = pts.iter().map(|p| p.0).sum::<f64>() / pts.len() as f64;
                let my = pts.iter().map(|p| p.1).sum::<f64>() / pts.len() as f64;
                let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
                let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
                sxy / sxx
            })
            .collect()
    }

    /// The order the study should measure for a scheme: its own on smooth media, 1 with
    /// jumps.
    pub fn expected_order(&self, (rule, emission): (Rule, Emission)) -> u32 {
        if self.smooth { rule.order(emission) } else { 1 }
    }

    /// The study as a text table: n, each scheme's error, and the measured orders.
    pub fn table(&self) -> String {
        let mut out = format!("{:>8}", "n");
        for &scheme in &self.schemes {
            out += &format!("  {:>18}", ConvergenceStudy::label(scheme));
        }
        out.push('\n');
        for row in &self.rows {
            out += &format!("{:>8}", row.n);
            for e in &row.errors {
                out += &format!("  {e:>18.3e}");
            }
            out.push('\n');
        }
        out += &format!("{:>8}", "order");
        for (&scheme, p) in self.schemes.iter().zip(self.measured_orders()) {
            out += &format!(
                "  {:>18}",
                format!("{p:.2} (exp {})", self.expected_order(scheme))
            );
        }
        out.push('\n');
        out
    }
}

/// The smooth medium lessons and figures use: k falls linearly from 2 to 0.5 over a ray of
/// length 2 while q = 0.8 (τ quadratic, solved with erf).
pub fn lesson_medium() -> LinearAbsorption {
    LinearAbsorption {
        k0: 2.0,
        k1: 0.5,
        q: 0.8,
        length: 2.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_forms_agree_with_quadrature() {
        let le = LinearEmission {
            k: 1.3,
            q0: 0.2,
            q1: 0.9,
            length: 1.7,
        };
        assert!((le.exact(0.4) - quadrature(&le, 0.4, 200)).abs() < 1e-12);
        let la = LinearAbsorption {
            k0: 2.0,
            k1: 0.3,
            q: 0.6,
            length: 1.5,
        };
        assert!((la.exact(0.4) - quadrature(&la, 0.4, 200)).abs() < 1e-12);
        let pc = PiecewiseConstant::new(vec![0.0, 1.0, 2.5], vec![0.5, 2.0], vec![0.3, 0.1])
            .unwrap();
        assert!((pc.exact(0.4) - quadrature(&pc, 0.4, 2000)).abs() < 1e-3);
    }

    /// Every scheme measures its order on the lesson's medium: only the midpoint with the
    /// segment form is second order (±0.1: the next term's shift at n ≈ 500).
    #[test]
    fn lesson_medium_orders() {
        let study = ConvergenceStudy::run(&lesson_medium(), 0.5, 16, 6);
        for (&scheme, p) in study.schemes.iter().zip(study.measured_orders()) {
            let want = study.expected_order(scheme) as f64;
            assert!(
                (p - want).abs() < 0.1,
                "{}: {p}",
                ConvergenceStudy::label(scheme)
            );
        }
        assert_eq!(study.schemes.len(), 6);
    }

    /// Left is the end nearest the eye, the lecture's sᵢ: on a medium whose emission is all
    /// in the segment nearest the eye, one segment's left sample sees it.
    #[test]
    fn left_samples_the_end_nearest_the_eye() {
        let m = PiecewiseConstant::new(vec![0.0, 0.5, 1.0], vec![0.0, 0.0], vec![0.0, 1.0])
            .unwrap();
        assert_eq!(integrate(&m, 0.0, 1, Rule::Left, Emission::Riemann), 1.0);
        assert_eq!(integrate(&m, 0.0, 1, Rule::Right, Emission::Riemann), 0.0);
    }
}
