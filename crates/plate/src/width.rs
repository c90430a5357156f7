//! The plate's half-width along C1: bosses (discs of diameter D) around the screw holes and rounded
//! disc-shaped ends (the plate paper, section "Placement of the hole", Eqs. 13–15 and Fig. 6).
//!
//! The paper's rule, with `k` the distance from the section centre `c_n` to the nearest hole centre,
//! `H` half the plate width and `R = D/2`:
//!
//! ```text
//! 𝐇_n = H                               if k > R          (Eq. 14)
//! 𝐇_n = R · sin(acos(k / R)) = √(R² − k²) if k ≤ R          (Eq. 15)
//! ```
//!
//! **Why `max` by default.** Taken literally, Eq. 14 *narrows* the plate near the rim of a boss: as
//! `k → R`, `√(R² − k²) → 0 < H`, so just inside the disc the plate is thinner than the plain strap
//! and at `k = R` it has zero width — a notch on each side of every hole, exactly where the paper
//! wants extra margin against stress concentration. The intent ("an additional margin around the
//! screw holes", "the height is increased") is the union of the strap and the disc, whose outline is
//! `max(H, √(R² − k²))`. [`BossRule::Max`] (the default) does that; [`BossRule::PaperLiteral`] keeps
//! Eq. 14 as printed for reproducing the paper.
//!
//! **Ends.** With [`EndShape::Rounded`] each end of the plate is a disc of diameter D (Fig. 6): its
//! centre is the point of C1 at arc length R from the end (where the paper's end holes `h_1`, `h_n`
//! of Eq. 13 go; [`end_disc_centres`] gives them), the disc counts as a boss, and the sections between
//! the disc centre and the end follow the circle itself, `√(R² − k²)`, down to the tip. The circle
//! reaches zero width at the very end; the half-width there is held at `tip_half_width_mm` so that the
//! end cap of the swept solid stays a proper rectangle (no zero-area triangles).
//!
//! Distances are Euclidean in the bone mesh's frame (mm), as in the paper.

use jawcad_core::Point3;

/// The shape of the two ends of the plate.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[non_exhaustive]
pub enum EndShape {
    /// Square ends: the half-width at the ends follows the boss rule only.
    Square,
    /// Rounded disc ends of the boss diameter (the paper's Fig. 6); see the module documentation.
    Rounded {
        /// The smallest half-width at the very tip (mm, > 0), where the circle itself reaches zero.
        tip_half_width_mm: f64,
    },
}

/// How the half-width inside a boss is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize)]
#[non_exhaustive]
pub enum BossRule {
    /// `max(H, √(R² − k²))`: the union of the strap and the disc (the default; see the module docs).
    #[default]
    Max,
    /// Eq. 14 as printed: `√(R² − k²)` whenever `k ≤ R`, narrower than the strap near the rim.
    PaperLiteral,
}

/// Options of [`half_widths_with`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct WidthOptions {
    /// Half the plate width away from holes, `H` (mm; the paper: 4.62 / 2).
    pub half_width_mm: f64,
    /// Diameter of the boss around each hole and of the end discs, `D` (mm).
    pub boss_diameter_mm: f64,
    /// The shape of the ends.
    pub ends: EndShape,
    /// The rule inside a boss.
    pub boss: BossRule,
}

/// Half-widths (mm), one per sample of `c1`, with the default [`BossRule::Max`]. See
/// [`half_widths_with`].
pub fn half_widths(
    c1: &[Point3],
    hole_centres: &[Point3],
    half_width_mm: f64,
    boss_diameter_mm: f64,
    ends: EndShape,
) -> Vec<f64> {
    half_widths_with(
        c1,
        hole_centres,
        &WidthOptions { half_width_mm, boss_diameter_mm, ends, boss: BossRule::Max },
    )
}

/// Half-widths (mm), one per sample of `c1`, by Eqs. 14–15 with the options' boss rule and ends.
/// The values are not validated here: [`crate::sweep::sweep_plate`] rejects non-positive ones.
pub fn half_widths_with(c1: &[Point3], hole_centres: &[Point3], opts: &WidthOptions) -> Vec<f64> {
    let r = 0.5 * opts.boss_diameter_mm;
    let h = opts.half_width_mm;
    let mut centres: Vec<Point3> = hole_centres.to_vec();
    let ends = match opts.ends {
        EndShape::Rounded { tip_half_width_mm } => {
            end_disc_centres_with_index(c1, opts.boss_diameter_mm).map(|e| (e, tip_half_width_mm))
        }
        EndShape::Square => None,
    };
    if let Some(((cs, _), _)) = ends {
        centres.extend_from_slice(&cs);
    }
    let boss = |k: f64| -> f64 {
        if r <= 0.0 || k > r {
            h
        } else {
            let d = r * (1.0 - k / r).max(0.0).sqrt() * (1.0 + k / r).sqrt();
            match opts.boss {
                BossRule::Max => h.max(d),
                BossRule::PaperLiteral => d,
            }
        }
    };
    let mut out: Vec<f64> = c1
        .iter()
        .map(|p| {
            let k = centres.iter().map(|c| (p - c).norm()).fold(f64::INFINITY, f64::min);
            boss(k)
        })
        .collect();
    if let Some(((cs, [i0, i1]), tip)) = ends {
        // Between the end and the disc centre the outline is the circle itself (the rounded end).
        let circle = |p: &Point3, c: &Point3| {
            let k = (p - c).norm();
            (r * r - k * k).max(0.0).sqrt().max(tip)
        };
        for (i, p) in c1.iter().enumerate().take(i0 + 1) {
            if (p - cs[0]).norm() <= r {
                out[i] = circle(p, &cs[0]);
            }
        }
        for (i, p) in c1.iter().enumerate().skip(i1) {
            if (p - cs[1]).norm() <= r {
                out[i] = circle(p, &cs[1]);
            }
        }
    }
    out
}

/// Cumulative arc length of the polyline `c1` at each sample (mm), starting at 0.
pub fn arc_lengths(c1: &[Point3]) -> Vec<f64> {
    let mut s = Vec::with_capacity(c1.len());
    let mut acc = 0.0;
    for (i, p) in c1.iter().enumerate() {
        if i > 0 {
            acc += (p - c1[i - 1]).norm();
        }
        s.push(acc);
    }
    s
}

/// The centres of the two end discs: the points of C1 at arc length `D/2` from each end (at most half
/// the length of C1, so the two never cross). `None` for fewer than two samples.
pub fn end_disc_centres(c1: &[Point3], boss_diameter_mm: f64) -> Option<[Point3; 2]> {
    end_disc_centres_with_index(c1, boss_diameter_mm).map(|(c, _)| c)
}

/// The end disc centres with, for each, the index of the last sample on the end's side of it (start)
/// and the first sample on the end's side of it (end).
fn end_disc_centres_with_index(c1: &[Point3], boss_diameter_mm: f64) -> Option<([Point3; 2], [usize; 2])> {
    if c1.len() < 2 {
        return None;
    }
    let s = arc_lengths(c1);
    let total = *s.last()?;
    let r = (0.5 * boss_diameter_mm).clamp(0.0, 0.5 * total);
    let at = |target: f64| -> (Point3, usize) {
        // The segment [i, i+1] holding arc length `target`.
        let i = match s.partition_point(|&x| x <= target) {
            0 => 0,
            k => (k - 1).min(c1.len() - 2),
        };
        let seg = s[i + 1] - s[i];
        let f = if seg > 0.0 { ((target - s[i]) / seg).clamp(0.0, 1.0) } else { 0.0 };
        (c1[i] + (c1[i + 1] - c1[i]) * f, i)
    };
    let (p0, i0) = at(r);
    let (p1, j) = at(total - r);
    Some(([p0, p1], [i0, j + 1]))
}
