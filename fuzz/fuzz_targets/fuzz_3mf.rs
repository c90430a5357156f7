#![no_main]
//! Fuzzes the 3mf reader: it must never panic, and what it accepts must round-trip.
#[allow(unused_imports)]
use jawcad_meshio::{MeshFormat, PlyEncoding};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    jawcad_fuzz::check(data, "fuzz.3mf", MeshFormat::ThreeMf);
});
