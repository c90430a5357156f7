//! Thin-shell mass properties against closed forms.

use jawcad_core::Point3;
use jawcad_dental::settle::shell_mass_properties;
use jawcad_mesh::primitives::{cuboid, icosphere};

#[test]
fn sphere_shell_inertia_is_two_thirds_r_squared() {
    // Thin spherical shell: I = 2/3 m r² about any axis (closed form). The icosphere's vertices lie
    // on the sphere and its flat faces slightly inside it, so allow the tessellation error.
    let r = 2.0;
    let m = icosphere(Point3::new(1.0, -2.0, 3.0), r, 5);
    let p = shell_mass_properties(&m).unwrap();
    assert!((p.centre - Point3::new(1.0, -2.0, 3.0)).norm() < 1e-9);
    let want = 2.0 / 3.0 * r * r;
    for i in 0..3 {
        assert!((p.inertia_per_mass_mm2[(i, i)] - want).abs() / want < 2e-3, "{}", p.inertia_per_mass_mm2);
        for j in 0..3 {
            if i != j {
                assert!(p.inertia_per_mass_mm2[(i, j)].abs() < 1e-3 * want);
            }
        }
    }
    assert!((p.area_mm2 - 4.0 * std::f64::consts::PI * r * r).abs() / p.area_mm2 < 2e-3);
}

#[test]
fn box_shell_inertia_matches_the_closed_form() {
    // Hollow box a × b × c, uniform areal density: each face is a thin plate; I_xx sums
    // m_f (y² + z²) over the faces (parallel-axis theorem), which is exact for the cuboid mesh.
    let (a, b, c) = (2.0f64, 3.0f64, 5.0f64);
    let m = cuboid(Point3::new(-1.0, -1.5, -2.5), Point3::new(1.0, 1.5, 2.5));
    let p = shell_mass_properties(&m).unwrap();
    let area = 2.0 * (a * b + b * c + c * a);
    assert!((p.area_mm2 - area).abs() < 1e-12);
    // I_xx per unit mass: faces ⊥ x (area bc, at x = ±a/2): (b² + c²)/12; faces ⊥ y (area ac, at
    // y = ±b/2): c²/12 + b²/4; faces ⊥ z (area ab, at z = ±c/2): b²/12 + c²/4.
    let ixx = (2.0 * b * c * (b * b + c * c) / 12.0
        + 2.0 * a * c * (c * c / 12.0 + b * b / 4.0)
        + 2.0 * a * b * (b * b / 12.0 + c * c / 4.0))
        / area;
    let iyy = (2.0 * a * c * (a * a + c * c) / 12.0
        + 2.0 * b * c * (c * c / 12.0 + a * a / 4.0)
        + 2.0 * a * b * (a * a / 12.0 + c * c / 4.0))
        / area;
    assert!(
        (p.inertia_per_mass_mm2[(0, 0)] - ixx).abs() < 1e-12 * ixx,
        "{} vs {ixx}",
        p.inertia_per_mass_mm2[(0, 0)]
    );
    assert!((p.inertia_per_mass_mm2[(1, 1)] - iyy).abs() < 1e-12 * iyy);
    assert!(p.inertia_per_mass_mm2[(0, 1)].abs() < 1e-12);
}
