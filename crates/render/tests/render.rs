//! End-to-end checks of `render` against analytic projections and the documented conventions.

mod common;

use common::{cuboid, icosphere, square_y};
use jawcad_render::{
    render, render_with_report, ColorMap, ColorMapKind, Image, Layer, Projection, RenderError, RenderOptions,
    Rgb, Shading, View,
};

fn opts(w: u32, h: u32, view: View, ss: u32) -> RenderOptions {
    RenderOptions { width: w, height: h, view, supersample: ss, margin: 0.1, ..Default::default() }
}

/// Bounding box `(x0, y0, x1, y1)` (inclusive) of pixels that differ from the background.
fn coverage_box(img: &Image, bg: Rgb) -> Option<(u32, u32, u32, u32)> {
    let mut b: Option<(u32, u32, u32, u32)> = None;
    for y in 0..img.height {
        for x in 0..img.width {
            if img.rgb(x, y).unwrap() != bg {
                b = Some(match b {
                    None => (x, y, x, y),
                    Some((a, c, d, e)) => (a.min(x), c.min(y), d.max(x), e.max(y)),
                });
            }
        }
    }
    b
}

/// Number of pixels that differ from the background (with supersampling 1: pixel centres inside).
fn covered(img: &Image, bg: Rgb) -> f64 {
    let mut n = 0usize;
    for y in 0..img.height {
        for x in 0..img.width {
            if img.rgb(x, y).unwrap() != bg {
                n += 1;
            }
        }
    }
    n as f64
}

#[test]
fn unit_cube_front_view_covers_its_analytic_projection() {
    // Front orthographic, 200×100 px, margin 0.1: the cube's 1 mm × 1 mm projection is scaled to
    // 0.8 · 100 = 80 px and centred at (100, 50), so it covers x in [60, 140), y in [10, 90).
    let cube = cuboid([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]);
    for ss in [1, 2, 3] {
        let o = RenderOptions {
            background: Rgb::BLACK,
            shading: Shading::Flat,
            ..opts(200, 100, View::Front, ss)
        };
        let (img, rep) = render_with_report(&[Layer::new(&cube, Rgb::WHITE)], &o).unwrap();
        assert_eq!(coverage_box(&img, Rgb::BLACK), Some((60, 10, 139, 89)), "supersample {ss}");
        assert_eq!((rep.px_per_mm, rep.triangles, rep.layers_drawn), (80.0, 12, 1));
        assert_eq!(rep.view_direction, [0.0, -1.0, 0.0]);
        // Edges lie on pixel boundaries, so every pixel inside is fully covered and lit alike (flat face).
        let c = img.rgb(60, 10).unwrap();
        assert_eq!(img.rgb(139, 89).unwrap(), c);
        assert!(c.r > 100, "front face is lit: {c:?}");
    }
}

#[test]
fn sphere_covers_pi_r_squared() {
    // Orthographic: the projected disk has radius r · scale px, scale fitted to the vertices' extent.
    let r = 10.0;
    let s = icosphere([3.0, -2.0, 5.0], r, 5);
    let (w, h) = (320u32, 240u32);
    let ex = s.positions().iter().map(|p| p.x).fold(f64::NEG_INFINITY, f64::max)
        - s.positions().iter().map(|p| p.x).fold(f64::INFINITY, f64::min);
    let ez = s.positions().iter().map(|p| p.z).fold(f64::NEG_INFINITY, f64::max)
        - s.positions().iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
    let scale = (w as f64 * 0.8 / ex).min(h as f64 * 0.8 / ez);
    let expected = std::f64::consts::PI * (r * scale).powi(2);
    let img = render(&[Layer::new(&s, Rgb::BONE)], &opts(w, h, View::Front, 1)).unwrap();
    let got = covered(&img, Rgb::WHITE);
    assert!((got / expected - 1.0).abs() < 0.01, "covered {got} px, expected {expected:.1} px");
}

#[test]
fn perspective_sphere_subtends_its_analytic_angle() {
    // The eye is placed where the bounding sphere of the box (radius r√3) fills the field of view
    // (reduced by the margin): distance D = r√3 / sin(fov/2). The sphere itself subtends the half-angle
    // asin(r / D) and projects to a disk of radius f · tan(that), f = (0.8 · 120) / tan(fov/2).
    let r = 10.0;
    let s = icosphere([0.0, 0.0, 0.0], r, 5);
    let fov = 40f64.to_radians();
    let (w, h) = (320u32, 240u32);
    let mut o = opts(w, h, View::Front, 1);
    o.projection = Projection::Perspective { fov_deg: 40.0 };
    let img = render(&[Layer::new(&s, Rgb::BONE)], &o).unwrap();
    // The box of the (vertex) icosphere: its half-diagonal.
    let bb = s.bounding_box().unwrap();
    let big_r = 0.5 * bb.diagonal();
    let d = big_r / (0.5 * fov).sin();
    let f = 0.8 * 120.0 / (0.5 * fov).tan();
    let rad = f * (r / d).asin().tan();
    let expected = std::f64::consts::PI * rad * rad;
    let got = covered(&img, Rgb::WHITE);
    assert!((got / expected - 1.0).abs() < 0.01, "covered {got} px, expected {expected:.1} px");
}

#[test]
fn nearer_square_hides_the_farther_one_whatever_the_order() {
    // Front view looks along +y: the red square at y = -1 is nearer than the blue one at y = +1.
    let red = square_y(-1.0, 0.0, 2.0, 0.0, 2.0);
    let blue = square_y(1.0, 1.0, 3.0, 1.0, 3.0);
    let o = opts(300, 300, View::Front, 2);
    let a =
        render(&[Layer::new(&red, Rgb::new(255, 0, 0)), Layer::new(&blue, Rgb::new(0, 0, 255))], &o).unwrap();
    let b =
        render(&[Layer::new(&blue, Rgb::new(0, 0, 255)), Layer::new(&red, Rgb::new(255, 0, 0))], &o).unwrap();
    assert_eq!(a, b, "drawing order must not matter");
    // Scene [0, 3] × [0, 3] mm maps to 240 px from (30, 30): overlap [1, 2]² is px [110, 190) in x and,
    // with z up, rows [110, 190).
    for (x, y) in [(150, 150), (115, 115), (185, 185)] {
        let c = a.rgb(x, y).unwrap();
        // Red, plus a little white from the highlight.
        assert!(c.r > 100 && c.b < 40 && c.g == c.b, "overlap pixel ({x}, {y}) is {c:?}");
    }
    // Blue only: x in [190, 270), rows [30, 110).
    let c = a.rgb(230, 70).unwrap();
    assert!(c.b > 100 && c.r < 40, "{c:?}");
    // Red only, lower left.
    let c = a.rgb(70, 230).unwrap();
    assert!(c.r > 100 && c.b < 40, "{c:?}");
}

#[test]
fn named_views_show_patient_sides_where_documented() {
    // Marker cubes: red at patient left (+x), blue at patient right (-x), green posterior (+y) and up.
    let left = cuboid([4.0, -1.0, -1.0], [6.0, 1.0, 1.0]);
    let right = cuboid([-6.0, -1.0, -1.0], [-4.0, 1.0, 1.0]);
    let post = cuboid([-1.0, 4.0, 4.0], [1.0, 6.0, 6.0]);
    let layers = [
        Layer::new(&left, Rgb::new(255, 0, 0)),
        Layer::new(&right, Rgb::new(0, 0, 255)),
        Layer::new(&post, Rgb::new(0, 255, 0)),
    ];
    let dominant = |img: &Image, ch: usize| -> (f64, f64) {
        // Centroid of pixels where channel `ch` dominates.
        let (mut sx, mut sy, mut n) = (0.0, 0.0, 0.0);
        for y in 0..img.height {
            for x in 0..img.width {
                let p = img.pixel(x, y).unwrap();
                let others = (0..3).filter(|&k| k != ch).map(|k| p[k]).max().unwrap();
                if p[ch] > 60 && others == 0 {
                    sx += x as f64;
                    sy += y as f64;
                    n += 1.0;
                }
            }
        }
        assert!(n > 0.0, "colour {ch} not visible");
        (sx / n, sy / n)
    };
    let o = |v| RenderOptions { background: Rgb::BLACK, ..opts(200, 200, v, 1) };
    // Front: patient left on image right; posterior marker (raised, +z) above the centre.
    let img = render(&layers, &o(View::Front)).unwrap();
    let (rx, _) = dominant(&img, 0);
    let (bx, _) = dominant(&img, 2);
    let (_, gy) = dominant(&img, 1);
    assert!(rx > 100.0 && bx < 100.0 && gy < 100.0, "front: red x {rx}, blue x {bx}, green y {gy}");
    // Back: patient left on image left.
    let img = render(&layers, &o(View::Back)).unwrap();
    assert!(dominant(&img, 0).0 < 100.0 && dominant(&img, 2).0 > 100.0);
    // Left view (from +x): the red cube is nearest and hides the blue one; posterior is image right.
    let img = render(&layers, &o(View::Left)).unwrap();
    assert!(dominant(&img, 1).0 > 100.0);
    // Top (from +z): posterior at the top of the image.
    let img = render(&layers, &o(View::Top)).unwrap();
    assert!(dominant(&img, 1).1 < 100.0 && dominant(&img, 0).0 > 100.0);
    // Bottom (from -z): anterior at the top, so the posterior marker is low.
    let img = render(&layers, &o(View::Bottom)).unwrap();
    assert!(dominant(&img, 1).1 > 100.0 && dominant(&img, 0).0 > 100.0);
}

#[test]
fn transparent_layer_blends_over_the_opaque_surface() {
    // "Over" compositing: C = a · front + (1 - a) · back, checked against the two opaque renders.
    let red = square_y(-1.0, 0.0, 2.0, 0.0, 2.0);
    let blue = square_y(1.0, 1.0, 3.0, 1.0, 3.0);
    let o = opts(300, 300, View::Front, 1);
    let pic = |a: f64| {
        render(
            &[Layer::new(&blue, Rgb::new(0, 0, 255)), Layer::new(&red, Rgb::new(255, 0, 0)).with_opacity(a)],
            &o,
        )
        .unwrap()
    };
    let (back, front, half) = (pic(0.0), pic(1.0), pic(0.5));
    for (x, y) in [(150, 150), (170, 120)] {
        let (b, f, t) = (back.pixel(x, y).unwrap(), front.pixel(x, y).unwrap(), half.pixel(x, y).unwrap());
        for k in 0..3 {
            let want = 0.5 * f[k] as f64 + 0.5 * b[k] as f64;
            assert!((t[k] as f64 - want).abs() <= 1.0, "channel {k}: {} vs {want}", t[k]);
        }
    }
    // A transparent layer behind the opaque one is hidden: same pixels as with it switched off.
    let behind = square_y(5.0, 0.0, 3.0, 0.0, 3.0);
    let pic2 = |a: f64| {
        render(
            &[
                Layer::new(&red, Rgb::new(255, 0, 0)),
                Layer::new(&behind, Rgb::new(0, 255, 0)).with_opacity(a),
            ],
            &o,
        )
        .unwrap()
    };
    let (on, off) = (pic2(0.5), pic2(0.0));
    assert_eq!(on.rgb(60, 250), off.rgb(60, 250));
    assert_ne!(on.rgb(250, 60), off.rgb(250, 60), "the transparent layer shows where nothing hides it");
}

#[test]
fn png_round_trips_and_is_deterministic_across_thread_counts() {
    let s = icosphere([0.0, 0.0, 0.0], 5.0, 4);
    let scal: Vec<f64> = s.positions().iter().map(|p| p.z).collect();
    let cube = cuboid([3.0, -2.0, -2.0], [9.0, 2.0, 2.0]);
    let o = RenderOptions {
        width: 256,
        height: 192,
        color_map: Some(ColorMap::new(ColorMapKind::CoolWarm, "z (mm)")),
        edges: true,
        title: Some("determinism".into()),
        ..Default::default()
    };
    let layers =
        [Layer::new(&s, Rgb::BONE).with_scalars(&scal), Layer::new(&cube, Rgb::TITANIUM).with_opacity(0.4)];
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| render(&layers, &o).unwrap())
    };
    let a = run(1);
    let b = run(4);
    let pa = a.encode_png().unwrap();
    assert_eq!(pa, b.encode_png().unwrap(), "PNG bytes differ between 1 and 4 threads");
    // Decode with the png crate's decoder: same size, same pixels.
    let dec = png::Decoder::new(std::io::Cursor::new(&pa));
    let mut reader = dec.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (256, 192));
    assert_eq!(info.color_type, png::ColorType::Rgba);
    assert_eq!(&buf[..info.buffer_size()], &a.rgba[..]);
    // And through a file.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("view.png");
    a.write_png(&path).unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), pa);
}

#[test]
fn legend_shows_the_colour_bar_ends_and_text() {
    let s = icosphere([0.0, 0.0, 0.0], 5.0, 4);
    let scal: Vec<f64> = s.positions().iter().map(|p| p.x).collect();
    let o = RenderOptions {
        width: 400,
        height: 300,
        view: View::Front,
        color_map: Some(ColorMap {
            kind: ColorMapKind::Viridis,
            range: Some((-5.0, 5.0)),
            label: "distance (mm)".into(),
        }),
        ..Default::default()
    };
    let img = render(&[Layer::new(&s, Rgb::BONE).with_scalars(&scal)], &o).unwrap();
    // The bar's top row is viridis(1) = #fde725, its bottom row viridis(0) = #440154, in one column in the
    // right quarter of the picture.
    let top = Rgb::from_hex("#fde725").unwrap();
    let bottom = Rgb::from_hex("#440154").unwrap();
    let mut found = None;
    for x in 300..400 {
        let ys: Vec<u32> = (0..300).filter(|&y| img.rgb(x, y) == Some(top)).collect();
        let yb: Vec<u32> = (0..300).filter(|&y| img.rgb(x, y) == Some(bottom)).collect();
        if let (Some(&t), Some(&b)) = (ys.first(), yb.last()) {
            if b > t + 100 {
                found = Some((x, t, b));
                break;
            }
        }
    }
    let (bx, ty, by) = found.expect("no colour bar from #fde725 down to #440154 in the right quarter");
    // Text (black on white) appears right of the bar (tick labels) and above it (label).
    let black_in = |img: &Image, x0: u32, x1: u32, y0: u32, y1: u32| {
        (y0..y1)
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .filter(|&(x, y)| img.rgb(x, y) == Some(Rgb::BLACK))
            .count()
    };
    assert!(black_in(&img, bx + 20, 400, ty.saturating_sub(8), ty + 8) > 10, "no max tick label");
    assert!(black_in(&img, bx + 20, 400, by - 8, by + 8) > 10, "no min tick label");
    assert!(black_in(&img, 250, 400, 0, ty.saturating_sub(2)) > 30, "no legend label");
    // The sphere is in the plot area left of the legend: the left half has no legend colours.
    assert!((0..300).all(|y| (0..200).all(|x| img.rgb(x, y) != Some(top))));
    // Without scalars there is no legend.
    let plain = render(&[Layer::new(&s, Rgb::BONE)], &o).unwrap();
    assert_eq!(black_in(&plain, 250, 400, 0, 300), 0);
    assert_ne!(plain, img);
}

#[test]
fn edges_outline_the_silhouette_and_leave_faces_alone() {
    let cube = cuboid([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]);
    let plain = render(&[Layer::new(&cube, Rgb::BONE)], &opts(200, 100, View::Front, 2)).unwrap();
    let o = RenderOptions { edges: true, ..opts(200, 100, View::Front, 2) };
    let edged = render(&[Layer::new(&cube, Rgb::BONE)], &o).unwrap();
    // Silhouette pixels (the cube spans x [60, 140)) darken; the interior is unchanged.
    assert!(edged.rgb(60, 50).unwrap().r < 100);
    assert!(edged.rgb(139, 50).unwrap().r < 100);
    assert_eq!(edged.rgb(100, 50), plain.rgb(100, 50));
}

#[test]
fn invalid_input_gives_typed_errors() {
    let cube = cuboid([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]);
    let ok = RenderOptions::default();
    assert!(matches!(render(&[], &ok), Err(RenderError::EmptyScene)));
    let empty = jawcad_mesh::TriMesh::default();
    assert!(matches!(render(&[Layer::new(&empty, Rgb::BONE)], &ok), Err(RenderError::EmptyScene)));
    assert!(matches!(
        render(&[Layer::new(&cube, Rgb::BONE).with_opacity(0.0)], &ok),
        Err(RenderError::EmptyScene)
    ));
    let short = [0.0; 3];
    assert!(matches!(
        render(&[Layer::new(&cube, Rgb::BONE).with_scalars(&short)], &ok),
        Err(RenderError::ScalarLength { layer: 0, got: 3, expected: 8 })
    ));
    assert!(matches!(
        render(&[Layer::new(&cube, Rgb::BONE).with_opacity(f64::NAN)], &ok),
        Err(RenderError::InvalidOpacity { layer: 0, .. })
    ));
    let l = [Layer::new(&cube, Rgb::BONE)];
    let e = render(&l, &RenderOptions { width: 0, ..ok.clone() });
    assert!(matches!(e, Err(RenderError::ZeroSize { width: 0, .. })));
    let e = render(&l, &RenderOptions { height: 16385, ..ok.clone() });
    assert!(matches!(e, Err(RenderError::TooLarge { .. })));
    let e = render(&l, &RenderOptions { supersample: 0, ..ok.clone() });
    assert!(matches!(e, Err(RenderError::InvalidSupersample { factor: 0, .. })));
    let e = render(&l, &RenderOptions { width: 16384, height: 16384, supersample: 2, ..ok.clone() });
    assert!(matches!(e, Err(RenderError::TooManySamples { .. })));
    let e = render(
        &l,
        &RenderOptions {
            view: View::Custom { azimuth_deg: f64::INFINITY, elevation_deg: 0.0 },
            ..ok.clone()
        },
    );
    assert!(matches!(e, Err(RenderError::InvalidView(_))));
    let e =
        render(&l, &RenderOptions { projection: Projection::Perspective { fov_deg: 180.0 }, ..ok.clone() });
    assert!(matches!(e, Err(RenderError::InvalidView(_))));
    let e = render(&l, &RenderOptions { margin: 0.5, ..ok });
    assert!(matches!(e, Err(RenderError::InvalidOption(_))));
    let bad = Image { width: 2, height: 2, rgba: vec![0; 3] };
    assert!(matches!(bad.encode_png(), Err(RenderError::Png(_))));
}

#[test]
fn edges_mark_creases_between_faces() {
    // From azimuth 45 the cube shows its -y and +x faces, meeting at the vertical edge x = 1, y = 0,
    // which projects onto the centre column (u = 0.5 cos 45 - 0.5 sin 45 = 0).
    let cube = cuboid([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]);
    let v = View::Custom { azimuth_deg: 45.0, elevation_deg: 0.0 };
    let o = RenderOptions { shading: Shading::Flat, ..opts(200, 200, v, 2) };
    let plain = render(&[Layer::new(&cube, Rgb::BONE)], &o).unwrap();
    let edged = render(&[Layer::new(&cube, Rgb::BONE)], &RenderOptions { edges: true, ..o }).unwrap();
    let dark = |img: &Image, x: u32| img.rgb(x, 100).unwrap().r < 100;
    assert!(!dark(&plain, 99) && !dark(&plain, 100));
    assert!(dark(&edged, 99) || dark(&edged, 100), "no crease line at the centre column");
    // Away from the crease the faces are unchanged.
    assert_eq!(edged.rgb(70, 100), plain.rgb(70, 100));
    assert_eq!(edged.rgb(130, 100), plain.rgb(130, 100));
}

#[test]
fn back_faces_are_lit_two_sided_and_darker() {
    // The same square with both windings: seen from its outward side and from behind. Two-sided lighting
    // flips the normal of the back face (same hue, both lit), then darkens it.
    let front = square_y(0.0, 0.0, 1.0, 0.0, 1.0);
    let (p, t) = front.clone().into_parts();
    let back = jawcad_mesh::TriMesh::new(p, t.iter().map(|&[a, b, c]| [a, c, b]).collect()).unwrap();
    let o = RenderOptions { shading: Shading::Flat, ..opts(100, 100, View::Front, 1) };
    let f = render(&[Layer::new(&front, Rgb::new(200, 100, 50))], &o).unwrap().rgb(50, 50).unwrap();
    let b = render(&[Layer::new(&back, Rgb::new(200, 100, 50))], &o).unwrap().rgb(50, 50).unwrap();
    assert!(b.r < f.r && b.g < f.g && b.b < f.b, "back {b:?} not darker than front {f:?}");
    assert!(b.r > b.g && b.g > b.b && b.r > 60, "back face keeps its hue and is lit: {b:?}");
}

#[test]
fn real_mandible_projects_to_its_extents() {
    // ArtiSynth's dentate mandible (see shared/data/SOURCES.md): mm, z up, chin at -y, subject's left
    // at +x, i.e. the LPS axes. Orthographic views must show its box extents at the fitted scale.
    let Some(dir) = common::shared_data() else {
        eprintln!("skipped: ../shared/data is absent");
        return;
    };
    let jaw = common::load_obj(&dir.join("mandible/artisynth_dynjaw/jaw_smooth.obj"));
    let e = jaw.bounding_box().unwrap().extent();
    for (view, ew, eh) in [(View::Front, e.x, e.z), (View::Left, e.y, e.z), (View::Top, e.x, e.y)] {
        let (w, h) = (400u32, 300u32);
        let o = RenderOptions { background: Rgb::BLACK, ..opts(w, h, view, 2) };
        let img = render(&[Layer::new(&jaw, Rgb::BONE)], &o).unwrap();
        let scale = (w as f64 * 0.8 / ew).min(h as f64 * 0.8 / eh);
        let (x0, y0, x1, y1) = coverage_box(&img, Rgb::BLACK).unwrap();
        let (gw, gh) = ((x1 - x0 + 1) as f64, (y1 - y0 + 1) as f64);
        assert!((gw - ew * scale).abs() <= 1.5, "{view:?}: width {gw} px, expected {:.1}", ew * scale);
        assert!((gh - eh * scale).abs() <= 1.5, "{view:?}: height {gh} px, expected {:.1}", eh * scale);
        // Centred in the picture.
        assert!(((x0 + x1) as f64 / 2.0 - w as f64 / 2.0).abs() <= 1.0);
        assert!(((y0 + y1) as f64 / 2.0 - h as f64 / 2.0).abs() <= 1.0);
    }
}
