#![no_main]
//! Fuzzes the 3D Slicer markups reader: it must never panic, and every point it returns is finite.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(lists) = jawcad_meshio::read_markups_json_all(data, "fuzz.mrk.json") {
        for l in &lists {
            assert!(l.points.iter().all(|p| p.coords.iter().all(|c| c.is_finite())));
            assert_eq!(l.points.len(), l.labels.len());
        }
    }
});
