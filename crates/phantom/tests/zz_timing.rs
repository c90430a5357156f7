//! temporary timing
#[test]
fn timing() {
    use jawcad_phantom::{arches::*, ct::*, mandible::*};
    let what = std::env::var("WHAT").unwrap_or_default();
    if what == "m" {
        let t = std::time::Instant::now();
        let m = mandible(&MandibleOptions::default()).unwrap();
        eprintln!("mandible default: {:?} ({} triangles)", t.elapsed(), m.mesh.n_triangles());
    }
    if what == "c" {
    let t = std::time::Instant::now();
    let c = jaw_ct(&CtOptions::default()).unwrap();
    eprintln!("ct default: {:?} dims {:?}", t.elapsed(), c.volume.dims());
    }
    if what == "a" {
    let t = std::time::Instant::now();
    let a = arches(&ArchOptions::default()).unwrap();
    eprintln!("arches default: {:?} ({} + {} triangles, {} contacts)", t.elapsed(), a.upper.n_triangles(), a.lower.n_triangles(), a.truth.contacts.len());
    }
}
