#!/usr/bin/env bash
# Builds every fuzz target on the stable toolchain (run by .ci/run). A plain cargo build of the fuzz
# workspace compiles the same libFuzzer binaries as `cargo fuzz build -s none`, without coverage
# instrumentation; fuzzing itself is done with cargo-fuzz (see fuzz/README.md).
set -euo pipefail
cd "$(dirname "$0")"
cargo build --locked --bins
ls target/debug/ | grep -E '^fuzz_(stl|obj|ply|3mf|markups|pp|case)$'
