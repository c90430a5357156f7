//! Writes a few demonstration pictures: an opaque box with edges behind a translucent sphere (iso view),
//! the same from the front in perspective, and a flat-shaded box from the left.
//!
//! With an OBJ mesh as second argument (for example `../shared/data/mandible/artisynth_dynjaw/jaw_smooth.obj`)
//! it also renders that mesh from the front and the right, coloured by the signed distance (mm) to its
//! mid-sagittal plane x = centre, with a legend.
//!
//! Run: `cargo run -p jawcad-render --example render_demo [-- OUT_DIR [MESH.obj]]` (default `/tmp`).

use jawcad_core::Point3;
use jawcad_mesh::TriMesh;
use jawcad_render::{render, Layer, Projection, RenderOptions, Rgb, Shading, View};

fn cuboid(lo: [f64; 3], hi: [f64; 3]) -> TriMesh {
    let pos = (0..8)
        .map(|i| {
            Point3::new(
                if i & 1 == 0 { lo[0] } else { hi[0] },
                if i & 2 == 0 { lo[1] } else { hi[1] },
                if i & 4 == 0 { lo[2] } else { hi[2] },
            )
        })
        .collect();
    let tris = vec![
        [0, 2, 1],
        [1, 2, 3],
        [4, 5, 6],
        [5, 7, 6],
        [0, 1, 4],
        [1, 5, 4],
        [2, 6, 3],
        [3, 6, 7],
        [0, 4, 2],
        [2, 4, 6],
        [1, 3, 5],
        [3, 7, 5],
    ];
    TriMesh::new(pos, tris).expect("valid box")
}

/// A UV sphere (poles on ±z), outward.
fn uv_sphere(c: [f64; 3], r: f64, n_lat: u32, n_lon: u32) -> TriMesh {
    let mut pos = vec![Point3::new(c[0], c[1], c[2] + r)];
    for i in 1..n_lat {
        let th = std::f64::consts::PI * i as f64 / n_lat as f64;
        for j in 0..n_lon {
            let ph = 2.0 * std::f64::consts::PI * j as f64 / n_lon as f64;
            pos.push(Point3::new(
                c[0] + r * th.sin() * ph.cos(),
                c[1] + r * th.sin() * ph.sin(),
                c[2] + r * th.cos(),
            ));
        }
    }
    pos.push(Point3::new(c[0], c[1], c[2] - r));
    let s = (pos.len() - 1) as u32;
    let ring = |i: u32, j: u32| 1 + (i - 1) * n_lon + j % n_lon;
    let mut t = Vec::new();
    for j in 0..n_lon {
        t.push([0, ring(1, j), ring(1, j + 1)]);
        t.push([s, ring(n_lat - 1, j + 1), ring(n_lat - 1, j)]);
    }
    for i in 1..n_lat - 1 {
        for j in 0..n_lon {
            let (a, b, c2, d) = (ring(i, j), ring(i, j + 1), ring(i + 1, j), ring(i + 1, j + 1));
            t.push([a, c2, d]);
            t.push([a, d, b]);
        }
    }
    TriMesh::new(pos, t).expect("valid sphere")
}

/// A minimal OBJ reader (`v` and `f` lines, faces fanned).
fn load_obj(path: &str) -> TriMesh {
    let text = std::fs::read_to_string(path).expect("readable OBJ");
    let (mut pos, mut tris) = (Vec::new(), Vec::new());
    for line in text.lines() {
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let c: Vec<f64> = it.take(3).map(|s| s.parse().expect("number")).collect();
                pos.push(Point3::new(c[0], c[1], c[2]));
            }
            Some("f") => {
                let idx: Vec<u32> = it
                    .map(|s| s.split('/').next().and_then(|i| i.parse::<u32>().ok()).expect("index") - 1)
                    .collect();
                for k in 1..idx.len() - 1 {
                    tris.push([idx[0], idx[k], idx[k + 1]]);
                }
            }
            _ => {}
        }
    }
    TriMesh::new(pos, tris).expect("valid OBJ mesh")
}

fn main() {
    let dir = std::path::PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "/tmp".into()));
    let bx = cuboid([-20.0, -10.0, -15.0], [20.0, 10.0, 5.0]);
    let ball = uv_sphere([0.0, -5.0, 10.0], 15.0, 48, 96);
    let layers = [Layer::new(&bx, Rgb::TITANIUM), Layer::new(&ball, Rgb::BONE).with_opacity(0.45)];
    let base = RenderOptions { width: 640, height: 480, edges: true, ..Default::default() };
    let shots = [
        (
            "render_demo_iso.png",
            RenderOptions { title: Some("Iso, edges, translucent sphere".into()), ..base.clone() },
        ),
        (
            "render_demo_front_persp.png",
            RenderOptions {
                view: View::Front,
                projection: Projection::Perspective { fov_deg: 35.0 },
                title: Some("Front, perspective 35 deg".into()),
                ..base.clone()
            },
        ),
        (
            "render_demo_left_flat.png",
            RenderOptions {
                view: View::Custom { azimuth_deg: 60.0, elevation_deg: -20.0 },
                shading: Shading::Flat,
                background: Rgb::new(30, 30, 40),
                title: Some("azimuth 60, elevation -20, flat".into()),
                ..base
            },
        ),
    ];
    if let Some(obj) = std::env::args().nth(2) {
        let m = load_obj(&obj);
        let cx = m.bounding_box().expect("vertices").center().x;
        let d: Vec<f64> = m.positions().iter().map(|p| p.x - cx).collect();
        for (name, view) in
            [("render_demo_mesh_front.png", View::Front), ("render_demo_mesh_right.png", View::Right)]
        {
            let o = RenderOptions {
                color_map: Some(jawcad_render::ColorMap::new(
                    jawcad_render::ColorMapKind::CoolWarm,
                    "x - centre (mm)",
                )),
                view,
                title: Some(format!("{view:?}")),
                edges: true,
                ..RenderOptions::default()
            };
            let img = render(&[Layer::new(&m, Rgb::BONE).with_scalars(&d)], &o).expect("render");
            let p = dir.join(name);
            img.write_png(&p).expect("write");
            println!("wrote {}", p.display());
        }
    }
    for (name, o) in shots {
        let img = render(&layers, &o).expect("render");
        let p = dir.join(name);
        img.write_png(&p).expect("write");
        println!("wrote {}", p.display());
    }
}
