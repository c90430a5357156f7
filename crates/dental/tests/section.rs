//! Clipping-plane sections against closed forms: the regular-polygon section of a prism, the circle
//! of a sphere cut by a plane (within the polyhedral discretisation bound), an open polyline across
//! a flat grid, and the SVG drawing.

use jawcad_core::{Point3, Vector3};
use jawcad_dental::section::{section, section_svg, SectionPlane, SvgOptions};
use jawcad_mesh::primitives::{cylinder, grid, icosphere};
use std::f64::consts::PI;

#[test]
fn prism_section_is_the_regular_polygon() {
    // A 24-gon prism of circumradius 6 mm cut halfway up: area ½ n r² sin(2π/n), perimeter
    // 2 n r sin(π/n), exactly.
    let (n, r) = (24.0, 6.0);
    let m = cylinder(Point3::new(1.0, -2.0, 0.0), r, 10.0, 24);
    let s =
        section(&m, &SectionPlane { origin: Point3::new(0.0, 0.0, 4.0), normal: Vector3::z(), u_axis: None })
            .unwrap();
    assert_eq!(s.polylines.len(), 1);
    let p = &s.polylines[0];
    assert!(p.closed);
    // Each side quad is two triangles: its vertical edges and its diagonal cross the plane, the
    // diagonal's point lying on the side between the other two.
    assert_eq!(p.points.len(), 48);
    assert!(
        (p.signed_area_mm2 - 0.5 * n * r * r * (2.0 * PI / n).sin()).abs() < 1e-9,
        "{}",
        p.signed_area_mm2
    );
    assert!((p.length_mm - 2.0 * n * r * (PI / n).sin()).abs() < 1e-9);
    assert!(p.points.iter().all(|q| (q.z - 4.0).abs() < 1e-12));
    // Seen from the other side the contour runs the other way.
    let s2 = section(
        &m,
        &SectionPlane { origin: Point3::new(0.0, 0.0, 4.0), normal: -Vector3::z(), u_axis: None },
    )
    .unwrap();
    assert!(
        (s2.area_mm2 - s.area_mm2).abs() < 1e-9,
        "outer contours are counter-clockwise from the normal side"
    );
}

#[test]
fn sphere_section_is_the_circle_within_the_discretisation_bound() {
    // Icosphere R = 10 mm (level 5, edges ≤ e); plane at distance h = 4 mm from the centre, tilted.
    // True circle radius r = √(R² − h²). The polyhedron lies between the sphere and the sphere of
    // radius R − δ, δ = e²/(8R) (sagitta of the longest chord), so every section point has in-plane
    // radius in [r_in, r], r_in = √((R − δ)² − h²); the section is convex and contains the disc of
    // radius ρ = r_in cos(e / (2 r_in)), so 2πρ ≤ perimeter ≤ 2πr and πρ² ≤ area ≤ πr².
    let (big_r, h) = (10.0, 4.0);
    let c = Point3::new(3.0, 1.0, -2.0);
    let m = icosphere(c, big_r, 5);
    let e = m
        .triangles()
        .iter()
        .flat_map(|t| (0..3).map(move |k| (t[k], t[(k + 1) % 3])))
        .map(|(a, b)| (m.positions()[a as usize] - m.positions()[b as usize]).norm())
        .fold(0.0f64, f64::max);
    let n = Vector3::new(1.0, 2.0, 2.0).normalize();
    let s = section(&m, &SectionPlane { origin: c + n * h, normal: n * 3.0, u_axis: Some(Vector3::x()) })
        .unwrap();
    assert_eq!(s.polylines.len(), 1);
    let p = &s.polylines[0];
    assert!(p.closed);
    let r = (big_r * big_r - h * h).sqrt();
    let delta = e * e / (8.0 * big_r);
    let r_in = ((big_r - delta).powi(2) - h * h).sqrt();
    let rho = r_in * (e / (2.0 * r_in)).cos();
    let centre = c + n * h;
    for q in &p.points {
        assert!((n.dot(&(q - centre))).abs() < 1e-9);
        let rr = (q - centre).norm();
        assert!(rr <= r + 1e-9 && rr >= r_in - 1e-9, "{rr} not in [{r_in}, {r}]");
    }
    assert!(p.length_mm <= 2.0 * PI * r && p.length_mm >= 2.0 * PI * rho, "{}", p.length_mm);
    assert!(p.signed_area_mm2 <= PI * r * r && p.signed_area_mm2 >= PI * rho * rho, "{}", p.signed_area_mm2);
    // And the bound is tight: within 0.1 % of the circle.
    assert!((p.signed_area_mm2 / (PI * r * r) - 1.0).abs() < 1e-3);
}

#[test]
fn open_grid_gives_an_open_polyline_across_it() {
    // grid(n, h): an n × n cell grid of spacing h in the z = 0 plane from the origin.
    let g = grid(10, 1.0);
    let s =
        section(&g, &SectionPlane { origin: Point3::new(3.3, 0.0, 0.0), normal: Vector3::x(), u_axis: None })
            .unwrap();
    assert_eq!(s.polylines.len(), 1);
    let p = &s.polylines[0];
    assert!(!p.closed);
    assert!((p.length_mm - 10.0).abs() < 1e-9, "{}", p.length_mm);
    assert_eq!(p.signed_area_mm2, 0.0);
}

#[test]
fn svg_has_one_polygon_per_closed_contour_and_is_deterministic() {
    let mut m = cylinder(Point3::origin(), 5.0, 10.0, 16);
    m.append(&cylinder(Point3::new(20.0, 0.0, 0.0), 3.0, 10.0, 16));
    let s =
        section(&m, &SectionPlane { origin: Point3::new(0.0, 0.0, 5.0), normal: Vector3::z(), u_axis: None })
            .unwrap();
    assert_eq!(s.polylines.len(), 2);
    let a = section_svg(&s, &SvgOptions::default());
    let b = section_svg(&s, &SvgOptions::default());
    assert_eq!(a, b);
    assert!(a.starts_with("<svg"));
    assert_eq!(a.matches("<polygon").count(), 2);
    assert!(a.trim_end().ends_with("</svg>"));
    // 32 points in each polygon's points attribute (16 vertical edges and 16 diagonals crossed).
    for chunk in a.split("<polygon points=\"").skip(1) {
        let pts = chunk.split('"').next().unwrap();
        assert_eq!(pts.split(' ').count(), 32);
    }
    assert!(section(&m, &SectionPlane { origin: Point3::origin(), normal: Vector3::zeros(), u_axis: None })
        .is_err());
}
