//! Makes the picks of the shipped phantom plate case (`cases/phantom_left_body/case.toml`) the way a
//! planner clicks them: rays cast onto the buccal surface of the left mandibular body of the phantom
//! (scale 1, 0.6 mm), C1 about 9 mm above the inferior border from near the midline to the angle, C2
//! 4.5 mm below it, eight screw holes on C1 (with the two end holes, a 10-hole plate). Prints the TOML `[points]` table.
//!
//! `cargo run --release -p jawcad-phantom --example phantom_plate_picks`

use jawcad_core::{Point3, Vector3};
use jawcad_mesh::bvh::Bvh;
use jawcad_phantom::mandible::{mandible, MandibleOptions};

fn main() {
    let ph = mandible(&MandibleOptions { scale: 1.0, resolution_mm: 0.6 }).expect("phantom");
    let bvh = Bvh::build(&ph.mesh);
    let lm = &ph.landmarks;
    let (me, go) = (lm.menton, lm.gonion.left);
    let along = (go - me).normalize();
    // "Up" within the body: z made perpendicular to the inferior border.
    let up = (Vector3::z() - along * along.z).normalize();
    // Buccal (outward) direction: horizontal, perpendicular to the border, away from the midline.
    let mut out = along.cross(&up).normalize();
    if out.x < 0.0 {
        out = -out;
    }
    let pick = |t: f64, height: f64| -> Point3 {
        let base = me + (go - me) * t + up * height;
        let origin = base + out * 40.0;
        let hit = bvh.ray_cast(&origin, &(-out), 80.0).expect("ray misses the phantom");
        // Round as a viewer prints them (0.001 mm).
        Point3::new(
            (hit.point.x * 1e3).round() / 1e3,
            (hit.point.y * 1e3).round() / 1e3,
            (hit.point.z * 1e3).round() / 1e3,
        )
    };
    let list = |ts: &[f64], h: f64| {
        let v: Vec<String> = ts
            .iter()
            .map(|&t| {
                let p = pick(t, h);
                format!("[{:.3}, {:.3}, {:.3}]", p.x, p.y, p.z)
            })
            .collect();
        format!("[\n    {},\n]", v.join(",\n    "))
    };
    eprintln!("menton to gonion: {:.1} mm", (go - me).norm());
    let ts: Vec<f64> = (0..8).map(|i| 0.20 + 0.75 * i as f64 / 7.0).collect();
    let holes: Vec<f64> = (0..8).map(|i| 0.29 + 0.58 * i as f64 / 7.0).collect();
    println!("[points]\nframe = \"LPS\"");
    println!("c1 = {}", list(&ts, 9.0));
    println!("c2 = {}", list(&ts, 4.5));
    println!("holes = {}", list(&holes, 9.0));
}
