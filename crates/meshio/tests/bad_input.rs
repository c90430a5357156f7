//! The bad-input corpus: every broken file gives a clear one-line error naming the file, the place
//! and the problem; the two bad-but-readable meshes read; lying sizes are refused without allocating.

use jawcad_meshio::{bad_input_cases, read_mesh, write_bad_input_corpus, Expected};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::collections::HashMap;

/// Records the largest single allocation made by the current thread, to prove that a lying header
/// does not make the reader allocate what it claims.
struct PeakAlloc;

thread_local! {
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

#[allow(unsafe_code)]
// SAFETY: every call is forwarded unchanged to the system allocator, which upholds the GlobalAlloc
// contract; the bookkeeping touches only a const-initialised thread-local `Cell` (no allocation,
// no destructor), and `try_with` tolerates thread teardown.
unsafe impl GlobalAlloc for PeakAlloc {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let _ = LARGEST.try_with(|c| c.set(c.get().max(l.size())));
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        let _ = LARGEST.try_with(|c| c.set(c.get().max(l.size())));
        unsafe { System.alloc_zeroed(l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        let _ = LARGEST.try_with(|c| c.set(c.get().max(new)));
        unsafe { System.realloc(p, l, new) }
    }
}

#[global_allocator]
static GLOBAL: PeakAlloc = PeakAlloc;

#[test]
fn every_broken_file_gives_one_line_error_with_file_place_and_problem() {
    let dir = tempfile::tempdir().unwrap();
    let paths = write_bad_input_corpus(dir.path()).unwrap();
    let cases = bad_input_cases();
    assert_eq!(paths.len(), cases.len());
    assert!(cases.len() >= 20);
    for (case, path) in cases.iter().zip(&paths) {
        LARGEST.with(|c| c.set(0));
        let r = read_mesh(path);
        let largest = LARGEST.with(|c| c.get());
        // No case is bigger than a few kB, so no honest reader needs more than 1 MB at once.
        assert!(largest < 1 << 20, "{}: allocated {largest} bytes at once", case.file_name);
        match (&case.expected, r) {
            (Expected::Error(fragments), Err(e)) => {
                let msg = e.to_string();
                println!("{msg}");
                assert!(!msg.contains('\n'), "{}: multi-line error {msg:?}", case.file_name);
                assert!(msg.starts_with(&format!("{}: ", path.display())), "{msg}");
                for f in *fragments {
                    assert!(msg.contains(f), "{}: error {msg:?} lacks {f:?}", case.file_name);
                }
            }
            (Expected::Error(_), Ok(m)) => {
                panic!("{}: read {} triangles, expected an error", case.file_name, m.n_triangles())
            }
            (Expected::BadMesh(_), Err(e)) => panic!("{}: must read, got {e}", case.file_name),
            (Expected::BadMesh(_), Ok(m)) => match case.file_name {
                "nonmanifold_fan.stl" => {
                    assert_eq!((m.n_vertices(), m.n_triangles()), (5, 3));
                    let mut uses: HashMap<(u32, u32), usize> = HashMap::new();
                    for t in m.triangles() {
                        for k in 0..3 {
                            let (a, b) = (t[k], t[(k + 1) % 3]);
                            *uses.entry((a.min(b), a.max(b))).or_default() += 1;
                        }
                    }
                    assert_eq!(uses.values().filter(|&&n| n == 3).count(), 1);
                }
                "all_degenerate.stl" => {
                    assert_eq!(m.n_triangles(), 3);
                    assert_eq!(m.area(), 0.0);
                }
                other => panic!("unexpected bad-mesh case {other}"),
            },
        }
    }
}

#[test]
fn unknown_extension_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("scan.xyz");
    std::fs::write(&p, b"1 2 3\n").unwrap();
    let msg = read_mesh(&p).unwrap_err().to_string();
    assert!(msg.starts_with(&p.display().to_string()) && msg.contains("unknown mesh format"), "{msg}");
    let missing = dir.path().join("missing.stl");
    let msg = read_mesh(&missing).unwrap_err().to_string();
    assert!(msg.starts_with(&missing.display().to_string()) && !msg.contains('\n'), "{msg}");
}
