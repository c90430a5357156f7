//! `jawcad biomech`: the plate paper's static bite-force model (crate `jawcad-biomech`).

use crate::Ctx;
use anyhow::Result;
use clap::Args;
use jawcad_biomech::{scale_to_bite, solve_static, table1, LoadCase};
use jawcad_core::Provenance;
use std::path::PathBuf;

/// `jawcad biomech`.
#[derive(Args)]
pub struct BiomechArgs {
    /// Measured bite force at the bite point (N); every muscle force is scaled so the tooth reaction
    /// equals it (the paper: 91 N at the right molar). Without it, Table 1's forces are reported as they are.
    #[arg(long)]
    pub bite_force: Option<f64>,
    /// Tooth reaction's lateral angle α (degrees; the paper: 100).
    #[arg(long, default_value_t = 100.0)]
    pub alpha: f64,
    /// Tooth reaction's frontal angle β (degrees; the paper: 70).
    #[arg(long, default_value_t = 70.0)]
    pub beta: f64,
    /// Left condyle reaction's angle γ with the x axis (degrees; the paper: 90).
    #[arg(long, default_value_t = 90.0)]
    pub gamma: f64,
    /// Muscles left out (detached in surgery), by the paper's name, e.g. `--exclude MPL`; repeatable.
    #[arg(long)]
    pub exclude: Vec<String>,
    /// JSON report: the solution, the (scaled) muscle forces and provenance.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

/// Runs `jawcad biomech`.
pub fn run(a: BiomechArgs, _ctx: &Ctx) -> Result<()> {
    let muscles = table1();
    let mut case = LoadCase::paper_right_molar();
    case.alpha_deg = a.alpha;
    case.beta_deg = a.beta;
    case.gamma_deg = a.gamma;
    case.excluded = a.exclude.clone();
    let sol = solve_static(&muscles, &case)?;
    let scaled = match a.bite_force {
        Some(b) => Some(scale_to_bite(&muscles, &sol, b)?),
        None => None,
    };
    outln!(
        "tooth reaction      |T|  = {:10.3} N  ({:.3}, {:.3}, {:.3})",
        sol.tooth_magnitude_n,
        sol.tooth_n.x,
        sol.tooth_n.y,
        sol.tooth_n.z
    );
    outln!("left condyle        |CL| = {:10.3} N", sol.condyle_left_magnitude_n);
    outln!("right condyle       |CR| = {:10.3} N", sol.condyle_right_magnitude_n);
    outln!("condylar-to-tooth ratio  = {:10.4}", sol.condylar_to_tooth_ratio);
    outln!("residuals: force {:.2e} N, moment {:.2e} N·mm", sol.force_residual_n, sol.moment_residual_nmm);
    if let Some(s) = &scaled {
        outln!();
        outln!("muscle forces scaled to a {:.2} N bite (N):", a.bite_force.unwrap_or_default());
        for m in &s.muscles {
            outln!("  {:<6} {:9.2} {:9.2} {:9.2}", m.name, m.force_n.x, m.force_n.y, m.force_n.z);
        }
    }
    if let Some(path) = &a.report {
        let prov = Provenance::new(
            "biomech",
            serde_json::json!({ "load_case": case, "bite_force_n": a.bite_force }),
        );
        let json = serde_json::to_string_pretty(&serde_json::json!({
            "solution": sol,
            "muscles": muscles,
            "scaled_muscles": scaled,
            "provenance": prov,
        }))?;
        jawcad_core::write_atomic(path, |w| w.write_all(json.as_bytes()))
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    }
    Ok(())
}
