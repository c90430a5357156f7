//! Rigid motions as the row-major 4 × 4 matrices that reports and other tools exchange.

use crate::{Isometry3, Matrix3, UnitQuaternion, Vector3};

/// The row-major 4 × 4 homogeneous matrix of `iso` (last row `0 0 0 1`).
pub fn isometry_to_rows(iso: &Isometry3) -> [[f64; 4]; 4] {
    let h = iso.to_homogeneous();
    std::array::from_fn(|r| std::array::from_fn(|c| h[(r, c)]))
}

/// The rigid motion of a row-major 4 × 4 matrix, or why it is not one: non-finite entries, a last
/// row other than `0 0 0 1`, a rotation block that is not orthonormal within `ortho_tol` (largest
/// entry of `RᵀR − I`) or that reflects.
pub fn isometry_from_rows(m: &[[f64; 4]; 4], ortho_tol: f64) -> Result<Isometry3, String> {
    if m.iter().flatten().any(|v| !v.is_finite()) {
        return Err("an entry is not a finite number".into());
    }
    if m[3] != [0.0, 0.0, 0.0, 1.0] {
        return Err(format!("the last row is {:?}, not [0, 0, 0, 1]", m[3]));
    }
    let rot = Matrix3::new(m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2]);
    let err = (rot.transpose() * rot - Matrix3::identity()).abs().max();
    if err > ortho_tol {
        return Err(format!("the rotation block is not orthonormal (error {err:.2e})"));
    }
    if rot.determinant() < 0.0 {
        return Err("the rotation block is a reflection".into());
    }
    let q = UnitQuaternion::from_matrix(&rot);
    Ok(crate::Isometry3::from_parts(Vector3::new(m[0][3], m[1][3], m[2][3]).into(), q))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_round_trip_and_bad_matrices_are_named() {
        let iso = Isometry3::new(Vector3::new(1.0, -2.0, 3.5), Vector3::new(0.3, -0.2, 0.9));
        let rows = isometry_to_rows(&iso);
        assert_eq!(rows[3], [0.0, 0.0, 0.0, 1.0]);
        assert_eq!([rows[0][3], rows[1][3], rows[2][3]], [1.0, -2.0, 3.5]);
        let back = isometry_from_rows(&rows, 1e-9).unwrap();
        assert!((back.to_homogeneous() - iso.to_homogeneous()).abs().max() < 1e-12);
        let mut refl = rows;
        for r in refl.iter_mut().take(3) {
            r[0] = -r[0];
        }
        assert!(isometry_from_rows(&refl, 1e-9).unwrap_err().contains("reflection"));
        let mut scaled = rows;
        scaled[0][0] *= 1.1;
        assert!(isometry_from_rows(&scaled, 1e-9).unwrap_err().contains("orthonormal"));
    }
}
