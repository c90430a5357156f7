//! The `jawcad` command-line tool: thin adapters over the jawcad libraries.

fn main() {
    println!("jawcad {}", jawcad_core::VERSION);
}
