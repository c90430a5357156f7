//! Prints how long each phantom takes with its default options (wall-clock; run under
//! `/usr/bin/time` for CPU time): `cargo run --release -p jawcad-phantom --example phantom_timing`.
//! Input: the default options of each generator. No peer exists to compare with.

use jawcad_phantom::arches::{arches, ArchOptions};
use jawcad_phantom::ct::{jaw_ct, CtOptions};
use jawcad_phantom::mandible::{mandible, MandibleOptions};
use std::time::Instant;

fn main() -> Result<(), jawcad_phantom::PhantomError> {
    let t = Instant::now();
    let m = mandible(&MandibleOptions::default())?;
    println!("mandible (0.6 mm): {:.3} s, {} triangles", t.elapsed().as_secs_f64(), m.mesh.n_triangles());
    let t = Instant::now();
    let a = arches(&ArchOptions::default())?;
    println!(
        "arches (level 4): {:.3} s, {} + {} triangles",
        t.elapsed().as_secs_f64(),
        a.upper.n_triangles(),
        a.lower.n_triangles()
    );
    let t = Instant::now();
    let c = jaw_ct(&CtOptions::default())?;
    println!("jaw CT (0.5 mm): {:.3} s, {:?} voxels", t.elapsed().as_secs_f64(), c.volume.dims());
    Ok(())
}
