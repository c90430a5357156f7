//! Curve helpers of the plate designer (the plate paper's "cubic-spline data interpolation" and
//! "cubic smoothing spline" steps): each coordinate of a 3-D polyline is interpolated or smoothed
//! against a parameter, by default the paper's `ns = 1, 2, …, n`; plus resampling of a polyline at
//! uniform arc-length spacing.
//!
//! Methods: MATLAB `spline` (not-a-knot, [`crate::cubic_spline`]) and MATLAB `csaps`
//! ([`crate::csaps()`], Reinsch 1967 / de Boor ch. XIV), applied to the three coordinates at once with
//! one shared `p` (csaps's N-D behaviour, and what the paper does column by column with one `P`).
//! Resampling is by linear interpolation along the polyline's cumulative chord length.
//!
//! Coordinates stay in the caller's frame (mm); nothing here changes frames.

use crate::{cubic_spline, CsapsOptions, CsapsWorkspace, Derivative, SmoothScale, SplineError};
use jawcad_core::Point3;

/// The spline parameter assigned to the points of a polyline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Parametrisation {
    /// `ns = 1, 2, …, n`, as the plate paper does. The smoothing then treats every pick as equally
    /// far from its neighbours, whatever their distance.
    #[default]
    #[serde(rename = "index")]
    Index,
    /// Cumulative chord length (mm) from the first point: better for unevenly spaced picks, since the
    /// curve's speed no longer jumps where picks are dense. Consecutive duplicate points are an error
    /// (the sites would not be strictly increasing).
    #[serde(rename = "chord")]
    ChordLength,
}

impl Parametrisation {
    /// Parses the names used in case files and reports: `index` or `chord`.
    pub fn from_name(s: &str) -> Option<Parametrisation> {
        match s {
            "index" => Some(Parametrisation::Index),
            "chord" => Some(Parametrisation::ChordLength),
            _ => None,
        }
    }
}

/// Options of [`interpolate_polyline_with`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct InterpolateOptions {
    /// Points inserted between each consecutive pair (the paper's `q`).
    pub per_interval: usize,
    /// Parameter of the points.
    pub parametrisation: Parametrisation,
}

/// Options of [`smooth_polyline`].
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct SmoothOptions {
    /// The smoothing parameter `p ∈ [0, 1]` (the paper's `P`); `None`: csaps's automatic choice.
    pub smooth: Option<f64>,
    /// One positive weight per point; `None`: all ones.
    pub weights: Option<Vec<f64>>,
    /// How `smooth` is read (raw MATLAB `p`, or csaps's normalised scale).
    pub scale: SmoothScale,
    /// Parameter of the points.
    pub parametrisation: Parametrisation,
}

/// Result of [`smooth_polyline`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SmoothedPolyline {
    /// The smoothed points, one per input point (the spline evaluated at the sites), mm.
    pub points: Vec<Point3>,
    /// The smoothing parameter `p` used (csaps's choice when none was given).
    pub smooth: f64,
    /// The parameter value of each point (`1..=n` or chord length in mm).
    pub sites: Vec<f64>,
}

/// Options of [`resample_polyline`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Resample {
    /// Exactly this many points (at least 2), equally spaced in arc length, both ends included.
    Count(usize),
    /// Spacing as close as possible to this arc length (mm, > 0): `round(L / step) + 1` points
    /// (at least 2), equally spaced, both ends included.
    StepMm(f64),
}

/// Flattens points to `n × 3` and checks them for non-finite coordinates.
fn flatten(points: &[Point3]) -> Result<Vec<f64>, SplineError> {
    let mut v = Vec::with_capacity(points.len() * 3);
    for (index, p) in points.iter().enumerate() {
        for component in 0..3 {
            let value = p[component];
            if !value.is_finite() {
                return Err(SplineError::NonFiniteValue { index, component, value });
            }
            v.push(value);
        }
    }
    Ok(v)
}

/// The parameter values of `points` (assumed finite).
fn sites_of(points: &[Point3], par: Parametrisation) -> Vec<f64> {
    match par {
        Parametrisation::Index => (1..=points.len()).map(|i| i as f64).collect(),
        Parametrisation::ChordLength => cumulative_length(points),
    }
}

/// Cumulative chord length, starting at 0.
fn cumulative_length(points: &[Point3]) -> Vec<f64> {
    let mut s = Vec::with_capacity(points.len());
    let mut acc = 0.0;
    for (i, p) in points.iter().enumerate() {
        if i > 0 {
            acc += (p - points[i - 1]).norm();
        }
        s.push(acc);
    }
    s
}

/// Paper step: cubic-spline interpolation through `points` against ns = 1..n, inserting `per_interval`
/// points between each consecutive pair (output len = (n-1)*(per_interval+1)+1, passes through every
/// input point).
pub fn interpolate_polyline(points: &[Point3], per_interval: usize) -> Result<Vec<Point3>, SplineError> {
    interpolate_polyline_with(
        points,
        &InterpolateOptions { per_interval, parametrisation: Parametrisation::Index },
    )
}

/// [`interpolate_polyline`] with a choice of parametrisation. The inserted points are equally spaced
/// in the parameter within each interval; the input points are reproduced exactly.
pub fn interpolate_polyline_with(
    points: &[Point3],
    opts: &InterpolateOptions,
) -> Result<Vec<Point3>, SplineError> {
    let values = flatten(points)?;
    let sites = sites_of(points, opts.parametrisation);
    let pp = cubic_spline(&sites, &values, 3)?;
    let n = points.len();
    let q = opts.per_interval;
    let total = (n - 1)
        .checked_mul(q + 1)
        .and_then(|v| v.checked_add(1))
        .ok_or_else(|| SplineError::InvalidResample(format!("{q} points per interval is too many")))?;
    let mut at = Vec::with_capacity(total);
    for i in 0..n - 1 {
        let (a, b) = (sites[i], sites[i + 1]);
        at.push(a);
        for k in 1..=q {
            at.push(a + (b - a) * (k as f64) / ((q + 1) as f64));
        }
    }
    at.push(sites[n - 1]);
    let v = pp.eval(&at, Derivative::Value)?;
    let mut out: Vec<Point3> = v.chunks_exact(3).map(|c| Point3::new(c[0], c[1], c[2])).collect();
    // The pp reproduces the data up to rounding; put the input points back bit-exactly.
    for (i, p) in points.iter().enumerate() {
        out[i * (q + 1)] = *p;
    }
    Ok(out)
}

/// Paper step: csaps smoothing of each coordinate against ns = 1..n, evaluated at the sites; returns
/// the smoothed points and the p used (auto when `opts.smooth` is None).
pub fn smooth_polyline(points: &[Point3], opts: &SmoothOptions) -> Result<SmoothedPolyline, SplineError> {
    let values = flatten(points)?;
    let sites = sites_of(points, opts.parametrisation);
    let mut out = vec![0.0; values.len()];
    let smooth = CsapsWorkspace::new().fit_values_into(
        &sites,
        &values,
        3,
        &CsapsOptions { smooth: opts.smooth, weights: opts.weights.clone(), scale: opts.scale },
        &mut out,
    )?;
    Ok(SmoothedPolyline {
        points: out.chunks_exact(3).map(|c| Point3::new(c[0], c[1], c[2])).collect(),
        smooth,
        sites,
    })
}

/// Resamples a polyline (`>= 2` finite points) at equal arc-length spacing along its straight
/// segments (the polyline itself, not a spline through it), both end points included. Zero-length
/// segments (repeated points) are allowed; a polyline of zero total length is an error.
pub fn resample_polyline(points: &[Point3], spacing: Resample) -> Result<Vec<Point3>, SplineError> {
    if points.len() < 2 {
        return Err(SplineError::TooFewPoints { what: "polyline resampling", need: 2, got: points.len() });
    }
    flatten(points)?;
    let s = cumulative_length(points);
    let length = s[s.len() - 1];
    if !(length > 0.0 && length.is_finite()) {
        return Err(SplineError::InvalidResample(format!("the polyline's length is {length} mm")));
    }
    let count = match spacing {
        Resample::Count(c) if c >= 2 => c,
        Resample::Count(c) => {
            return Err(SplineError::InvalidResample(format!("{c} points asked for; at least 2 are needed")))
        }
        Resample::StepMm(step) if step > 0.0 && step.is_finite() => {
            let k = (length / step).round();
            if k > (usize::MAX / 2) as f64 {
                return Err(SplineError::InvalidResample(format!(
                    "step {step} mm gives too many points for {length} mm"
                )));
            }
            (k as usize).max(1) + 1
        }
        Resample::StepMm(step) => {
            return Err(SplineError::InvalidResample(format!("step {step} mm must be finite and positive")))
        }
    };
    let mut out = Vec::with_capacity(count);
    out.push(points[0]);
    let mut seg = 0;
    for k in 1..count - 1 {
        let target = length * (k as f64) / ((count - 1) as f64);
        while seg + 2 < s.len() && s[seg + 1] < target {
            seg += 1;
        }
        let (a, b) = (s[seg], s[seg + 1]);
        let t = if b > a { ((target - a) / (b - a)).clamp(0.0, 1.0) } else { 0.0 };
        out.push(points[seg] + (points[seg + 1] - points[seg]) * t);
    }
    out.push(points[points.len() - 1]);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f64, y: f64, z: f64) -> Point3 {
        Point3::new(x, y, z)
    }

    #[test]
    fn resample_l_shape() {
        let pts = [p(0.0, 0.0, 0.0), p(10.0, 0.0, 0.0), p(10.0, 0.0, 0.0), p(10.0, 10.0, 0.0)];
        let r = resample_polyline(&pts, Resample::Count(5)).unwrap();
        let want =
            [p(0.0, 0.0, 0.0), p(5.0, 0.0, 0.0), p(10.0, 0.0, 0.0), p(10.0, 5.0, 0.0), p(10.0, 10.0, 0.0)];
        assert_eq!(r.len(), 5);
        for (a, b) in r.iter().zip(&want) {
            assert!((a - b).norm() < 1e-12, "{a} vs {b}");
        }
        // 20 mm at a 3 mm step: round(6.67) = 7 intervals of 20/7 mm.
        let r = resample_polyline(&pts, Resample::StepMm(3.0)).unwrap();
        assert_eq!(r.len(), 8);
        for w in r.windows(2) {
            let d = (w[1] - w[0]).norm();
            // Chords across the corner are shorter than the arc length between them.
            assert!(d <= 20.0 / 7.0 + 1e-12 && d > 2.0, "{d}");
        }
        assert!((r[1] - p(20.0 / 7.0, 0.0, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn resample_rejects_bad_requests() {
        let pts = [p(0.0, 0.0, 0.0), p(1.0, 0.0, 0.0)];
        assert!(matches!(resample_polyline(&pts, Resample::Count(1)), Err(SplineError::InvalidResample(_))));
        assert!(matches!(
            resample_polyline(&pts, Resample::StepMm(0.0)),
            Err(SplineError::InvalidResample(_))
        ));
        assert!(matches!(
            resample_polyline(&[pts[0], pts[0]], Resample::Count(3)),
            Err(SplineError::InvalidResample(_))
        ));
        assert!(matches!(
            resample_polyline(&pts[..1], Resample::Count(3)),
            Err(SplineError::TooFewPoints { .. })
        ));
    }

    #[test]
    fn chord_length_keeps_unevenly_spaced_collinear_picks() {
        // Picks on a straight line at uneven spacing: against chord length every coordinate is linear
        // in the parameter, so any smoothing returns the picks; against the index it is not.
        let pts: Vec<Point3> =
            [0.0, 1.0, 1.5, 6.0, 7.0, 12.0].iter().map(|&s| p(3.0 + 0.6 * s, 1.0 - 0.8 * s, 5.0)).collect();
        let chord = smooth_polyline(
            &pts,
            &SmoothOptions {
                smooth: Some(0.2),
                parametrisation: Parametrisation::ChordLength,
                ..Default::default()
            },
        )
        .unwrap();
        for (a, b) in chord.points.iter().zip(&pts) {
            assert!((a - b).norm() < 1e-9);
        }
        assert!((chord.sites[5] - 12.0).abs() < 1e-12);
        let index =
            smooth_polyline(&pts, &SmoothOptions { smooth: Some(0.2), ..Default::default() }).unwrap();
        assert!((index.points[3] - pts[3]).norm() > 0.1);
        assert_eq!(index.sites, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    }

    #[test]
    fn interpolation_lengths_and_errors() {
        let pts = [p(0.0, 0.0, 0.0), p(1.0, 2.0, 0.0), p(2.0, 0.0, 1.0), p(4.0, 1.0, 1.0)];
        let out = interpolate_polyline_with(
            &pts,
            &InterpolateOptions { per_interval: 3, parametrisation: Parametrisation::ChordLength },
        )
        .unwrap();
        assert_eq!(out.len(), 13);
        assert_eq!(out[4], pts[1]);
        assert_eq!(interpolate_polyline(&pts, 0).unwrap(), pts.to_vec());
        assert!(matches!(
            interpolate_polyline(&[p(0.0, f64::NAN, 0.0), pts[1]], 2),
            Err(SplineError::NonFiniteValue { index: 0, component: 1, .. })
        ));
        assert!(matches!(interpolate_polyline(&pts[..1], 2), Err(SplineError::TooFewPoints { .. })));
        assert!(matches!(
            interpolate_polyline_with(
                &[pts[0], pts[1], pts[1]],
                &InterpolateOptions { per_interval: 1, parametrisation: Parametrisation::ChordLength }
            ),
            Err(SplineError::NotIncreasing { index: 2, .. })
        ));
    }
}
