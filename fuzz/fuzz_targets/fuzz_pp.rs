#![no_main]
//! Fuzzes the MeshLab picked-points reader: it must never panic, and every point it returns is finite.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(l) = jawcad_meshio::read_pp(data, "fuzz.pp") {
        assert!(l.points.iter().all(|p| p.coords.iter().all(|c| c.is_finite())));
    }
});
