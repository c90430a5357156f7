//! The whole reconstruction: quad layout → parametrisation → G1 network fit → quality, with the
//! knot spans per patch raised until the deviation meets a tolerance.
//!
//! The paper fits by hand (PTC Creo): degree 5, control points about 7 mm apart, G1 between
//! patches, max deviation 0.18 mm and RMSE 0.08 mm. Here the layout's patch size plays the part of
//! the control spacing, and [`ReconstructOptions::tolerance_mm`] the part of the operator looking at
//! the deviation map: with a tolerance, spans per patch side go 1, 2, ... up to `max_spans` until the
//! measured maximum deviation (both directions) is within it.

use crate::fit::{fit_network, FitOptions, FitReport, PatchNetwork};
use crate::layout::{quad_layout, LayoutOptions, LayoutReport};
use crate::network::QuadLayout;
use crate::param::parametrize;
use crate::quality::{measure, QualityOptions, QualityReport};
use crate::ReverseError;
use jawcad_core::Progress;
use jawcad_mesh::TriMesh;

/// Options of [`reconstruct`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ReconstructOptions {
    /// The quad layout (patch size).
    pub layout: LayoutOptions,
    /// The fit (degree, spans, weights). With a tolerance, `fit.spans` is the first span count
    /// tried.
    pub fit: FitOptions,
    /// Raise the spans per patch side until the maximum deviation is at most this (mm); `None`:
    /// fit once with `fit.spans`.
    pub tolerance_mm: Option<f64>,
    /// The most spans per patch side tried with a tolerance.
    pub max_spans: usize,
    /// How the quality is measured.
    pub quality: QualityOptions,
}

impl Default for ReconstructOptions {
    fn default() -> Self {
        Self {
            // 4 mm quads: at the paper's 7 mm the harmonic maps squeeze the quads that wrap the
            // coronoid tips of the shared mandible and the maximum deviation stays near 1 mm
            // (docs/nurbs.md); at 4 mm with 2–3 spans all of the paper's figures are met.
            layout: LayoutOptions { patch_size_mm: 4.0, ..LayoutOptions::default() },
            fit: FitOptions { spans: 2, ..FitOptions::default() },
            tolerance_mm: Some(0.2),
            max_spans: 4,
            quality: QualityOptions::default(),
        }
    }
}

/// One fit tried.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Attempt {
    /// Spans per patch side.
    pub spans: usize,
    /// Its maximum deviation (mm).
    pub max_mm: f64,
    /// Its RMSE (mm).
    pub rmse_mm: f64,
    /// Its largest G1 angle (degrees).
    pub g1_max_deg: f64,
}

/// What [`reconstruct`] did and measured.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ReconstructReport {
    /// The layout's figures.
    pub layout: LayoutReport,
    /// The kept fit's figures.
    pub fit: FitReport,
    /// The kept fit's measured quality.
    pub quality: QualityReport,
    /// Every fit tried, in order.
    pub attempts: Vec<Attempt>,
    /// Whether the tolerance (if any) was met.
    pub tolerance_met: Option<bool>,
    /// Wall time of the whole reconstruction (s).
    pub seconds: f64,
}

/// The reconstruction and the layout it was built on (for reports and drawings).
#[derive(Debug, Clone)]
pub struct Reconstruction {
    /// The layout.
    pub layout: QuadLayout,
    /// The fitted patches.
    pub network: PatchNetwork,
}

/// Reconstructs a closed triangle mesh as a G1 network of B-spline patches.
pub fn reconstruct(
    mesh: &TriMesh,
    opts: &ReconstructOptions,
    progress: &dyn Progress,
) -> Result<(Reconstruction, ReconstructReport), ReverseError> {
    let t0 = std::time::Instant::now();
    progress.stage("quad layout", 0);
    let (layout, layout_report) = quad_layout(mesh, &opts.layout)?;
    progress.finish();
    progress.stage("parametrisation", 0);
    let param = parametrize(&layout)?;
    progress.finish();
    let first = opts.fit.spans.max(1);
    let last = match opts.tolerance_mm {
        Some(_) => opts.max_spans.max(first),
        None => first,
    };
    let mut attempts = Vec::new();
    let mut best: Option<(PatchNetwork, FitReport, QualityReport)> = None;
    for spans in first..=last {
        progress.stage(&format!("fit ({spans} spans per side)"), 0);
        let fopts = FitOptions { spans, ..opts.fit.clone() };
        let (net, fit) = fit_network(&layout, &param, &fopts)?;
        let q = measure(&layout, &net, &opts.quality);
        progress.finish();
        attempts.push(Attempt {
            spans,
            max_mm: q.deviation.max_mm,
            rmse_mm: q.deviation.rmse_mm,
            g1_max_deg: q.g1_max_deg,
        });
        let met = opts.tolerance_mm.is_some_and(|t| q.deviation.max_mm <= t);
        let better = best.as_ref().is_none_or(|b| q.deviation.max_mm < b.2.deviation.max_mm);
        if better {
            best = Some((net, fit, q));
        }
        if met {
            break;
        }
    }
    let Some((network, fit, quality)) = best else {
        return Err(ReverseError::Fit("no fit was made".into()));
    };
    let tolerance_met = opts.tolerance_mm.map(|t| quality.deviation.max_mm <= t);
    let report = ReconstructReport {
        layout: layout_report,
        fit,
        quality,
        attempts,
        tolerance_met,
        seconds: t0.elapsed().as_secs_f64(),
    };
    Ok((Reconstruction { layout, network }, report))
}
