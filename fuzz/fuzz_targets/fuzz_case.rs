#![no_main]
//! Fuzzes the plate case-file parser: it must never panic; what it accepts resolves (with the defaults)
//! to parameters that pass their own validation, or to a keyed error.
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(src) = std::str::from_utf8(data) else { return };
    if let Ok(case) = jawcad_plate::case::parse_case(src, Path::new("fuzz/case.toml")) {
        if let Ok(r) = jawcad_plate::case::from_overrides(Some(case), &Default::default()) {
            assert!(r.params.validate().is_ok());
        }
    }
});
