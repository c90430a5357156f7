//! Same input, same output whatever the thread count (check and repair use rayon).

mod check_util;

use check_util::*;
use jawcad_mesh::check::{check, CheckOptions, SelfIntersectionMode};
use jawcad_mesh::repair::{repair, RepairOptions};

#[test]
fn check_and_repair_do_not_depend_on_the_thread_count() {
    let mut m = uv_sphere(10.0, 64, 128);
    remove_north_cap(&mut m, 10.0, 64, 8);
    let mut s = soup(&m);
    s.append(&soup(&torus(30.0, 4.0, 64, 32)));
    let opts = RepairOptions { max_hole_diameter_mm: 20.0, ..Default::default() };
    let co = CheckOptions { max_intersection_pairs: 5, self_intersections: SelfIntersectionMode::Check };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let (out, rep) = repair(&s, &opts).unwrap();
            let r = check(&out, &co);
            (out, rep, r)
        })
    };
    let (m1, rep1, r1) = run(1);
    let (m3, rep3, r3) = run(3);
    assert_eq!(m1, m3);
    assert_eq!(rep1, rep3);
    assert_eq!(r1, r3);
    // The run did something: welded, filled the cap, and left a closed genus-0 + genus-1 pair.
    assert_eq!(rep1.holes_filled.len(), 1);
    assert_eq!((r1.components, r1.genus, r1.outward), (2, Some(1), Some(true)));
    assert_eq!(r1.angle_deg.mean.to_bits(), r3.angle_deg.mean.to_bits());
}
