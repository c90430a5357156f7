//! scratch
use jawcad_phantom::ct::*;
#[test]
fn dump() {
    let t = std::time::Instant::now();
    let ct = jaw_ct(&CtOptions::default()).unwrap();
    eprintln!("ct {:?} dims {:?}", t.elapsed(), ct.volume.dims());
    let v = &ct.volume;
    let d = v.dims();
    // write mid slices as raw PGM-ish numpy files
    let mut out = Vec::new();
    for k in 0..d[2] { for j in 0..d[1] { let i = d[0]/2 + (26.0/0.5) as usize; out.push(v.get(i,j,k).unwrap()); } }
    std::fs::write("/tmp/phantom/sag.raw", out.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>()).unwrap();
    let mut out = Vec::new();
    let kk = ((ct.truth.teeth[5].crown_center.z - v.origin().z)/0.5) as usize - 6;
    for j in 0..d[1] { for i in 0..d[0] { out.push(v.get(i,j,kk).unwrap()); } }
    std::fs::write("/tmp/phantom/ax.raw", out.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>()).unwrap();
    eprintln!("{:?}", d);
}
