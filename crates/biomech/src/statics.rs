//! Static equilibrium of the mandible: reactions at the bite point and both condyles, and the
//! scaling of muscle forces to a measured bite force.
//!
//! Method: the plate paper's "Boundary conditions" section, Eqs. 25–33, after Nelson (1986),
//! "Three dimensional computer modeling of human mandibular biomechanics" (the paper's ref. 20).
//! Nine unknowns — the tooth reaction `T`, the left condyle's `CL`, the right condyle's `CR` (each
//! x, y, z, N, acting *on* the mandible) — from six equilibrium equations (ΣF = 0, Eqs. 25–27;
//! ΣM = 0, Eqs. 28–30) and three angle assumptions (Eqs. 31–33):
//!
//! * tan α = Tz / Ty, written `cos α · Tz − sin α · Ty = 0`,
//! * tan β = Tz / Tx, written `cos β · Tz − sin β · Tx = 0`,
//! * tan γ = CLz / CLx, written `cos γ · CLz − sin γ · CLx = 0`,
//!
//! so that α, β, γ = 90° (infinite tangents) are ordinary rows. The paper uses α = 100°, β = 70°,
//! γ = 90°. Moments are taken about the midpoint of the two condyles (better conditioned than the
//! frame origin); the reported moment residual is recomputed independently about the frame origin.
//! The 9×9 system is row-equilibrated (each row scaled to unit largest entry) and solved by LU with
//! partial pivoting (nalgebra). Frame and units: the paper's frame (see [`crate::muscles`]), mm, N.

use jawcad_core::{tol, Matrix3, Point3, Vector3};
use nalgebra::{SMatrix, SVector};

use crate::error::BiomechError;
use crate::muscles::{Muscle, MuscleSet};

/// Load case of the static model: where the mandible is supported and the assumed reaction angles.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LoadCase {
    /// Bite point (tooth contact), mm, paper's frame.
    pub bite_point: Point3,
    /// Left condyle (+x side), mm, paper's frame.
    pub condyle_left: Point3,
    /// Right condyle (−x side), mm, paper's frame.
    pub condyle_right: Point3,
    /// α of Eq. 31 (degrees): tan α = Tz / Ty.
    pub alpha_deg: f64,
    /// β of Eq. 32 (degrees): tan β = Tz / Tx.
    pub beta_deg: f64,
    /// γ of Eq. 33 (degrees): tan γ = CLz / CLx.
    pub gamma_deg: f64,
    /// Names of muscles left out (detached in surgery); each must be in the muscle set.
    pub excluded: Vec<String>,
}

impl LoadCase {
    /// The paper's right-molar clenching case: α = 100°, β = 70°, γ = 90°, nothing excluded
    /// (Table 1 already lacks the left masseters). The paper gives no coordinates; the points here
    /// are read off `shared/data/mandible/artisynth_dynjaw/jaw_smooth.obj` (the mesh the default
    /// attachments belong to) and converted to the paper's frame (y → −y): each condyle is the
    /// highest vertex with |x| > 30 mm, y > 15 mm (csv frame), (±55.096, 31.519, 84.100); the bite
    /// point is the highest vertex of the right lower first-molar crown window
    /// −35 < x < −15, −15 < y < −10 mm (csv frame), (−27.380, −10.219, 49.154). Approximate
    /// landmarks, meant as a documented default, not a measurement.
    pub fn paper_right_molar() -> Self {
        Self {
            bite_point: Point3::new(-27.380, 10.219, 49.154),
            condyle_left: Point3::new(55.096, -31.519, 84.100),
            condyle_right: Point3::new(-55.096, -31.519, 84.100),
            alpha_deg: 100.0,
            beta_deg: 70.0,
            gamma_deg: 90.0,
            excluded: Vec::new(),
        }
    }
}

/// Result of [`solve_static`]: the three reactions (forces on the mandible), their magnitudes and
/// the checks.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StaticSolution {
    /// Tooth reaction `T` at the bite point, N.
    pub tooth_n: Vector3,
    /// Left condyle reaction `CL`, N.
    pub condyle_left_n: Vector3,
    /// Right condyle reaction `CR`, N.
    pub condyle_right_n: Vector3,
    /// |T|, N (the paper: 365.13 N).
    pub tooth_magnitude_n: f64,
    /// |CL|, N (the paper: 125.02 N).
    pub condyle_left_magnitude_n: f64,
    /// |CR|, N (the paper: 336.47 N).
    pub condyle_right_magnitude_n: f64,
    /// (|CL| + |CR|) / |T| (the paper: 1.26).
    pub condylar_to_tooth_ratio: f64,
    /// ‖ΣF‖ of muscles and reactions, N.
    pub force_residual_n: f64,
    /// ‖ΣM‖ about the frame origin of muscles and reactions, N·mm.
    pub moment_residual_nmm: f64,
    /// Residuals of the α, β, γ rows (`cos·z − sin·other`, N).
    pub angle_residuals_n: [f64; 3],
    /// Smallest over largest absolute LU pivot of the row-equilibrated system.
    pub pivot_ratio: f64,
    /// Names of the muscles that were applied (the set less the excluded ones).
    pub muscles_used: Vec<String>,
}

fn check_finite(what: &str, v: &[f64]) -> Result<(), BiomechError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(BiomechError::NonFinite { what: what.to_string() })
    }
}

/// Cross-product matrix: `skew(r) * f == r × f`.
fn skew(r: &Vector3) -> Matrix3 {
    Matrix3::new(0.0, -r.z, r.y, r.z, 0.0, -r.x, -r.y, r.x, 0.0)
}

/// The angle rows (Eqs. 31–33) applied to a reaction vector pair.
fn angle_rows(case: &LoadCase) -> [(f64, f64); 3] {
    let (sa, ca) = case.alpha_deg.to_radians().sin_cos();
    let (sb, cb) = case.beta_deg.to_radians().sin_cos();
    let (sg, cg) = case.gamma_deg.to_radians().sin_cos();
    [(sa, ca), (sb, cb), (sg, cg)]
}

/// Solves the plate paper's static model (Eqs. 25–33) for the tooth and condylar reactions.
///
/// Errors: non-finite input ([`BiomechError::NonFinite`]), an excluded name not in the set
/// ([`BiomechError::UnknownMuscle`]), repeated names ([`BiomechError::DuplicateMuscle`]),
/// α and β that both reduce to `Tz = 0` ([`BiomechError::ConflictingAngles`]) and any other
/// singular system ([`BiomechError::Singular`], with a hint).
pub fn solve_static(muscles: &MuscleSet, case: &LoadCase) -> Result<StaticSolution, BiomechError> {
    for (i, m) in muscles.muscles.iter().enumerate() {
        if muscles.muscles[..i].iter().any(|o| o.name == m.name) {
            return Err(BiomechError::DuplicateMuscle { name: m.name.clone() });
        }
        check_finite(&format!("muscle {} attachment", m.name), m.attachment_mm.coords.as_slice())?;
        check_finite(&format!("muscle {} force", m.name), m.force_n.as_slice())?;
    }
    check_finite("bite_point", case.bite_point.coords.as_slice())?;
    check_finite("condyle_left", case.condyle_left.coords.as_slice())?;
    check_finite("condyle_right", case.condyle_right.coords.as_slice())?;
    check_finite("alpha_deg", &[case.alpha_deg])?;
    check_finite("beta_deg", &[case.beta_deg])?;
    check_finite("gamma_deg", &[case.gamma_deg])?;
    for name in &case.excluded {
        if muscles.get(name).is_none() {
            return Err(BiomechError::UnknownMuscle { name: name.clone() });
        }
    }
    let used: Vec<&Muscle> = muscles.muscles.iter().filter(|m| !case.excluded.contains(&m.name)).collect();

    let [(sa, ca), (sb, cb), (sg, cg)] = angle_rows(case);
    // sin α = sin β = 0: both rows read Tz = 0, Tx and Ty free. Exact zero is not reached by
    // sin(k·180°) in f64, so compare against the angle tolerance (radians).
    let eps = tol::ANGLE_EPS_DEG.to_radians();
    if sa.abs() < eps && sb.abs() < eps {
        return Err(BiomechError::ConflictingAngles { alpha_deg: case.alpha_deg, beta_deg: case.beta_deg });
    }

    let o = nalgebra::center(&case.condyle_left, &case.condyle_right);
    let rb = case.bite_point - o;
    let rl = case.condyle_left - o;
    let rr = case.condyle_right - o;

    let mut a = SMatrix::<f64, 9, 9>::zeros();
    let mut b = SVector::<f64, 9>::zeros();
    let eye = Matrix3::identity();
    for (k, r) in [rb, rl, rr].iter().enumerate() {
        a.fixed_view_mut::<3, 3>(0, 3 * k).copy_from(&eye);
        a.fixed_view_mut::<3, 3>(3, 3 * k).copy_from(&skew(r));
    }
    let mut f_sum = Vector3::zeros();
    let mut m_sum = Vector3::zeros();
    for m in &used {
        f_sum += m.force_n;
        m_sum += (m.attachment_mm - o).cross(&m.force_n);
    }
    b.fixed_rows_mut::<3>(0).copy_from(&(-f_sum));
    b.fixed_rows_mut::<3>(3).copy_from(&(-m_sum));
    // Eq. 31: cos α·Tz − sin α·Ty = 0.
    a[(6, 1)] = -sa;
    a[(6, 2)] = ca;
    // Eq. 32: cos β·Tz − sin β·Tx = 0.
    a[(7, 0)] = -sb;
    a[(7, 2)] = cb;
    // Eq. 33: cos γ·CLz − sin γ·CLx = 0.
    a[(8, 3)] = -sg;
    a[(8, 5)] = cg;

    // Row equilibration: force rows (N) and moment rows (N·mm) on one scale.
    for i in 0..9 {
        let s = a.row(i).amax();
        if s > 0.0 {
            a.row_mut(i).scale_mut(1.0 / s);
            b[i] /= s;
        }
    }

    let lu = a.lu();
    let diag = lu.u().diagonal();
    let pmax = diag.amax();
    let pmin = diag.iter().fold(f64::INFINITY, |acc, d| acc.min(d.abs()));
    let pivot_ratio = if pmax > 0.0 { pmin / pmax } else { 0.0 };
    if pivot_ratio.is_nan() || pivot_ratio < tol::SOLVER_REL_TOL {
        return Err(BiomechError::Singular { pivot_ratio, hint: singular_hint(case) });
    }
    let x = lu.solve(&b).ok_or_else(|| BiomechError::Singular { pivot_ratio, hint: singular_hint(case) })?;

    let t = Vector3::new(x[0], x[1], x[2]);
    let cl = Vector3::new(x[3], x[4], x[5]);
    let cr = Vector3::new(x[6], x[7], x[8]);

    // Independent residuals, moments about the frame origin.
    let mut rf = t + cl + cr;
    let mut rm = case.bite_point.coords.cross(&t)
        + case.condyle_left.coords.cross(&cl)
        + case.condyle_right.coords.cross(&cr);
    for m in &used {
        rf += m.force_n;
        rm += m.attachment_mm.coords.cross(&m.force_n);
    }
    let tm = t.norm();
    Ok(StaticSolution {
        tooth_n: t,
        condyle_left_n: cl,
        condyle_right_n: cr,
        tooth_magnitude_n: tm,
        condyle_left_magnitude_n: cl.norm(),
        condyle_right_magnitude_n: cr.norm(),
        condylar_to_tooth_ratio: (cl.norm() + cr.norm()) / tm,
        force_residual_n: rf.norm(),
        moment_residual_nmm: rm.norm(),
        angle_residuals_n: [ca * t.z - sa * t.y, cb * t.z - sb * t.x, cg * cl.z - sg * cl.x],
        pivot_ratio,
        muscles_used: used.iter().map(|m| m.name.clone()).collect(),
    })
}

/// A likely cause for a singular system, from the geometry.
fn singular_hint(case: &LoadCase) -> String {
    let l = case.condyle_left - case.condyle_right;
    if l.norm() < tol::LENGTH_EPS_MM {
        return "the two condyles coincide".to_string();
    }
    let bl = case.bite_point - case.condyle_left;
    let br = case.bite_point - case.condyle_right;
    let lmax2 = l.norm_squared().max(bl.norm_squared()).max(br.norm_squared());
    if tol::is_degenerate_area(bl.cross(&br).norm(), lmax2) {
        return "the bite point is collinear with the condyles".to_string();
    }
    format!(
        "the angle assumptions (alpha {} deg, beta {} deg, gamma {} deg, Eqs. 31-33) leave a reaction \
         direction undetermined for this geometry",
        case.alpha_deg, case.beta_deg, case.gamma_deg
    )
}

/// Scales every muscle force by `measured_bite_n / |T|` (the paper: 91 N measured at the right
/// molar, giving its Table 2 from Table 1). Attachments and names are kept. Errors with
/// [`BiomechError::InvalidBiteForce`] when `measured_bite_n` or `|T|` is not positive and finite.
pub fn scale_to_bite(
    muscles: &MuscleSet,
    solution: &StaticSolution,
    measured_bite_n: f64,
) -> Result<MuscleSet, BiomechError> {
    if !(measured_bite_n.is_finite() && measured_bite_n > 0.0) {
        return Err(BiomechError::InvalidBiteForce {
            what: "measured_bite_n".to_string(),
            value: measured_bite_n,
        });
    }
    let t = solution.tooth_magnitude_n;
    if !(t.is_finite() && t > 0.0) {
        return Err(BiomechError::InvalidBiteForce { what: "|T|".to_string(), value: t });
    }
    Ok(scale_muscles(muscles, measured_bite_n / t))
}

/// Multiplies every muscle force by `factor` (no checks; [`scale_to_bite`] is the checked form).
pub fn scale_muscles(muscles: &MuscleSet, factor: f64) -> MuscleSet {
    MuscleSet {
        muscles: muscles
            .muscles
            .iter()
            .map(|m| Muscle { force_n: m.force_n * factor, ..m.clone() })
            .collect(),
    }
}
