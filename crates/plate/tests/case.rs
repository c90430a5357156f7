//! The case file: the template loads; every out-of-range or unknown key is an error naming that key;
//! syntax errors give line and column; flags override the file; relative paths resolve against the
//! case file's folder; the shared case loads with its 8, 8 and 6 points.

use jawcad_core::Point3;
use jawcad_meshio::{CoordinateSystem, MarkupSelect};
use jawcad_plate::case::{
    from_overrides, load_case, load_points, parse_case, template, CaseOverrides, ClinicalParams,
    OutputFormat, Parametrisation, Placement, PlateParams, PointSource, CASE_KEYS, COMMAND_LINE,
};
use jawcad_plate::PlateError;
use std::path::{Path, PathBuf};

const MINIMAL: &str = r#"version = 1
bone = "jaw.obj"
[points]
c1 = "C1.mrk.json"
holes = "holes.pp"
[plate]
width_mm = 4.62
thickness_mm = 2.0
[holes]
diameter_mm = 2.4
boss_diameter_mm = 7.0
"#;

fn case_path() -> PathBuf {
    PathBuf::from("/cases/left/case.toml")
}

/// The key and file of a `PlateError::Case`, or a panic naming what came instead.
fn case_key(r: Result<impl std::fmt::Debug, PlateError>) -> (String, String, String) {
    match r {
        Err(PlateError::Case { file, key, problem }) => (file, key, problem),
        other => panic!("expected a Case error, got {other:?}"),
    }
}

#[test]
fn template_loads_and_validates_with_the_papers_values() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("case.toml");
    std::fs::write(&path, template()).unwrap();
    let case = load_case(&path).unwrap();
    let r = from_overrides(Some(case), &CaseOverrides::default()).unwrap();
    let p = &r.params;
    assert_eq!((p.width_mm, p.thickness_mm), (4.62, 2.0));
    assert_eq!((p.hole_diameter_mm, p.boss_diameter_mm), (2.4, 7.0));
    assert_eq!(p.placement, Placement::Seated);
    assert_eq!(p.smoothing, None);
    assert_eq!(p.points_per_interval, 10);
    assert_eq!(p.countersink.head_diameter_mm, 4.2);
    assert_eq!(p.countersink.head_angle_deg, 90.0);
    assert_eq!(r.bone, dir.path().join("bone.obj"));
    assert_eq!(r.c2, Some(PointSource::file(dir.path().join("C2.mrk.json"))));
    assert_eq!(r.output_format, OutputFormat::Stl);
    // Every key of the schema appears in the template (some commented out: optional ones).
    for k in CASE_KEYS {
        let leaf = k.rsplit('.').next().unwrap();
        let section = k.split_once('.').map(|(s, _)| s);
        assert!(template().contains(&format!("{leaf} = ")), "template lacks {k}");
        if let Some(s) = section {
            assert!(template().contains(&format!("[{s}]")), "template lacks [{s}]");
        }
    }
    // Every key has a comment with a unit or choices on its line (or the next).
    assert!(template().lines().filter(|l| l.contains(" = ")).all(|l| l.contains('#')));
}

#[test]
fn defaults_and_serialised_parameters() {
    let c = parse_case(MINIMAL, &case_path()).unwrap();
    let r = from_overrides(Some(c), &CaseOverrides::default()).unwrap();
    let p = &r.params;
    assert_eq!(p.clearance_mm, 0.0);
    assert!(p.end_holes);
    assert_eq!(p.parametrisation, Parametrisation::Index);
    assert_eq!(p.section_spacing_mm, 0.3);
    // Countersink defaults: shaft = hole, head = 1.75 × shaft, height = thickness / 2, 90°.
    assert_eq!(p.countersink.shaft_diameter_mm, 2.4);
    assert!((p.countersink.head_diameter_mm - 4.2).abs() < 1e-12);
    assert_eq!(p.countersink.head_height_mm, 1.0);
    assert_eq!(r.c2, None);
    let j = serde_json::to_value(p).unwrap();
    assert_eq!(j["placement"], "seated");
    assert_eq!(j["parametrisation"], "index");
    assert_eq!(j["smoothing"], serde_json::Value::Null);
    assert_eq!(j["countersink"]["head_angle_deg"], 90.0);
    // The same through the programmatic constructor.
    let q = PlateParams::from_clinical(&ClinicalParams {
        width_mm: 4.62,
        thickness_mm: 2.0,
        hole_diameter_mm: 2.4,
        boss_diameter_mm: 7.0,
    })
    .unwrap();
    assert_eq!(&q, p);
}

#[test]
fn relative_paths_resolve_against_the_case_folder() {
    let c = parse_case(MINIMAL, &case_path()).unwrap();
    let r = from_overrides(Some(c), &CaseOverrides::default()).unwrap();
    assert_eq!(r.bone, Path::new("/cases/left/jaw.obj"));
    assert_eq!(r.c1.path(), Some(Path::new("/cases/left/C1.mrk.json")));
    assert_eq!(r.holes.path(), Some(Path::new("/cases/left/holes.pp")));
    assert_eq!(
        r.source_files,
        ["case.toml", "jaw.obj", "C1.mrk.json", "holes.pp"].map(|f| Path::new("/cases/left").join(f))
    );
    let abs = MINIMAL
        .replace("\"jaw.obj\"", "\"/data/jaw.obj\"")
        .replace("\"C1.mrk.json\"", "\"../shared/C1.mrk.json\"");
    let r = from_overrides(Some(parse_case(&abs, &case_path()).unwrap()), &CaseOverrides::default()).unwrap();
    assert_eq!(r.bone, Path::new("/data/jaw.obj"));
    assert_eq!(r.c1.path(), Some(Path::new("/cases/left/../shared/C1.mrk.json")));
    // A case file in the current folder resolves against ".".
    let r =
        from_overrides(Some(parse_case(MINIMAL, Path::new("case.toml")).unwrap()), &CaseOverrides::default())
            .unwrap();
    assert_eq!(r.bone, Path::new("./jaw.obj"));
}

#[test]
fn flags_override_the_file_and_a_design_needs_no_file() {
    let c = parse_case(MINIMAL, &case_path()).unwrap();
    let o = CaseOverrides {
        bone: Some("other.stl".into()),
        width_mm: Some(6.0),
        placement: Some(Placement::Centered),
        smoothing: Some(0.5),
        points_per_interval: Some(20),
        format: Some(OutputFormat::ThreeMf),
        c2: Some(PointSource::parse_flag("all.mrk.json#C2")),
        ..Default::default()
    };
    let r = from_overrides(Some(c.clone()), &o).unwrap();
    assert_eq!(r.bone, Path::new("other.stl"));
    assert_eq!(r.params.width_mm, 6.0);
    assert_eq!(r.params.thickness_mm, 2.0);
    assert_eq!(r.params.placement, Placement::Centered);
    assert_eq!(r.params.smoothing, Some(0.5));
    assert_eq!(r.params.points_per_interval, 20);
    assert_eq!(r.output_format, OutputFormat::ThreeMf);
    assert_eq!(
        r.c2,
        Some(PointSource::File { path: "all.mrk.json".into(), select: MarkupSelect::Name("C2".into()) })
    );
    // --no-c2 drops the file's C2.
    let with_c2 = parse_case(&MINIMAL.replace("holes = ", "c2 = \"C2.pp\"\nholes = "), &case_path()).unwrap();
    assert!(from_overrides(Some(with_c2.clone()), &CaseOverrides::default()).unwrap().c2.is_some());
    let no = CaseOverrides { no_c2: true, ..Default::default() };
    assert_eq!(from_overrides(Some(with_c2), &no).unwrap().c2, None);
    // An out-of-range flag is reported as from the command line.
    let bad = CaseOverrides { thickness_mm: Some(9.0), ..Default::default() };
    let (file, key, _) = case_key(from_overrides(Some(c), &bad));
    assert_eq!((file.as_str(), key.as_str()), (COMMAND_LINE, "plate.thickness_mm"));
    // Everything by flags, no case file.
    let all = CaseOverrides {
        bone: Some("jaw.obj".into()),
        c1: Some(PointSource::file("C1.mrk.json")),
        holes: Some(PointSource::file("holes.mrk.json")),
        width_mm: Some(4.62),
        thickness_mm: Some(2.0),
        hole_diameter_mm: Some(2.4),
        boss_diameter_mm: Some(7.0),
        ..Default::default()
    };
    let r = from_overrides(None, &all).unwrap();
    assert_eq!(r.case_file, None);
    assert_eq!(r.source_files.len(), 3);
    // Leaving out a required value names it.
    type Strip = fn(&mut CaseOverrides);
    let strips: [(Strip, &str); 7] = [
        (|o| o.bone = None, "bone"),
        (|o| o.c1 = None, "points.c1"),
        (|o| o.holes = None, "points.holes"),
        (|o| o.width_mm = None, "plate.width_mm"),
        (|o| o.thickness_mm = None, "plate.thickness_mm"),
        (|o| o.hole_diameter_mm = None, "holes.diameter_mm"),
        (|o| o.boss_diameter_mm = None, "holes.boss_diameter_mm"),
    ];
    for (strip, key) in strips {
        let mut o = all.clone();
        strip(&mut o);
        let (file, k, problem) = case_key(from_overrides(None, &o));
        assert_eq!((file.as_str(), k.as_str()), (COMMAND_LINE, key));
        assert!(problem.starts_with("required"), "{problem}");
    }
}

#[test]
fn every_out_of_range_value_names_its_key() {
    // (section, key, bad value): each below or above its documented range, or breaking a relation.
    let cases: &[(&str, &str, &str)] = &[
        ("plate", "width_mm", "0.5"),
        ("plate", "width_mm", "25"),
        ("plate", "thickness_mm", "0.1"),
        ("plate", "thickness_mm", "7.0"),
        ("plate", "clearance_mm", "-0.1"),
        ("plate", "clearance_mm", "nan"),
        ("plate", "placement", "\"floating\""),
        ("plate", "end_holes", "\"yes\""),
        ("spline", "smoothing", "1.5"),
        ("spline", "smoothing", "-0.01"),
        ("spline", "points_per_interval", "0"),
        ("spline", "points_per_interval", "201"),
        ("spline", "points_per_interval", "2.5"),
        ("spline", "parametrisation", "\"arc\""),
        ("spline", "section_spacing_mm", "0.0"),
        ("spline", "section_spacing_mm", "inf"),
        ("holes", "diameter_mm", "0.2"),
        ("holes", "diameter_mm", "\"2.4\""),
        ("holes", "boss_diameter_mm", "2.0"), // not wider than the 2.4 mm hole
        ("holes", "boss_diameter_mm", "31"),
        ("countersink", "shaft_diameter_mm", "0.1"),
        ("countersink", "head_diameter_mm", "2.0"), // not wider than the 2.4 mm shaft
        ("countersink", "head_diameter_mm", "7.5"), // wider than the 7 mm boss
        ("countersink", "head_height_mm", "0.0"),
        ("countersink", "head_height_mm", "2.0"), // not less than the 2 mm thickness
        ("countersink", "head_angle_deg", "20"),
        ("countersink", "head_angle_deg", "160"),
        ("output", "format", "\"obj\""),
    ];
    for (section, key, value) in cases {
        let src = format!("{MINIMAL}\n[{section}]\n{key} = {value}\n");
        // Sections already in MINIMAL cannot be opened twice: set the key with a dotted key instead.
        let src = if MINIMAL.contains(&format!("[{section}]")) {
            MINIMAL.replace(&format!("[{section}]\n"), &format!("[{section}]\n{key} = {value}\n"))
        } else {
            src
        };
        // A key MINIMAL already sets: replace its value.
        let src = if MINIMAL.contains(&format!("\n{key} = ")) && MINIMAL.contains(&format!("[{section}]")) {
            let mut out = String::new();
            let mut in_section = false;
            let mut done = false;
            for line in MINIMAL.lines() {
                if line.starts_with('[') {
                    in_section = line == format!("[{section}]");
                }
                if in_section && !done && line.starts_with(&format!("{key} = ")) {
                    out.push_str(&format!("{key} = {value}\n"));
                    done = true;
                } else {
                    out.push_str(line);
                    out.push('\n');
                }
            }
            out
        } else {
            src
        };
        let r =
            parse_case(&src, &case_path()).and_then(|c| from_overrides(Some(c), &CaseOverrides::default()));
        let (file, k, problem) = case_key(r);
        println!("{key} = {value}: {problem}");
        assert_eq!(k, format!("{section}.{key}"), "for {key} = {value}: {problem}");
        assert_eq!(file, "/cases/left/case.toml");
        assert!(!problem.contains('\n'));
    }
    // A clearance with centred placement.
    let src = MINIMAL.replace("[plate]\n", "[plate]\nplacement = \"centered\"\nclearance_mm = 0.5\n");
    let (_, k, _) = case_key(
        parse_case(&src, &case_path()).and_then(|c| from_overrides(Some(c), &CaseOverrides::default())),
    );
    assert_eq!(k, "plate.clearance_mm");
}

#[test]
fn top_level_keys_are_checked() {
    for (src, key, fragment) in [
        (MINIMAL.replace("version = 1", "version = 2"), "version", "not supported"),
        (MINIMAL.replace("version = 1\n", ""), "version", "missing"),
        (MINIMAL.replace("version = 1", "version = \"1\""), "version", "invalid type"),
        (MINIMAL.replace("\"jaw.obj\"", "\"jaw.txt\""), "bone", "expected a .stl"),
        (MINIMAL.replace("\"jaw.obj\"", "\"\""), "bone", "empty path"),
        (MINIMAL.replace("\"C1.mrk.json\"", "\"C1.csv\""), "points.c1", "expected a .mrk.json"),
        (MINIMAL.replace("\"C1.mrk.json\"", "42"), "points.c1", "expected a point file path"),
        (MINIMAL.replace("\"C1.mrk.json\"", "[[1, 2, 3], [4, 5]]"), "points.c1[1]", "expected [x, y, z]"),
        (MINIMAL.replace("\"C1.mrk.json\"", "[[1, 2, 3], [4, 5, nan]]"), "points.c1[1]", "not finite"),
        (
            MINIMAL.replace("\"C1.mrk.json\"", "{ file = \"a.mrk.json\", markup = -1 }"),
            "points.c1.markup",
            "0-based index",
        ),
        (MINIMAL.replace("\"C1.mrk.json\"", "{ markup = \"C1\" }"), "points.c1.file", "missing"),
        (
            MINIMAL.replace("holes = \"holes.pp\"", "holes = \"holes.pp\"\nframe = \"RAS\""),
            "points.frame",
            "inline points only",
        ),
        (
            MINIMAL.replace("\"C1.mrk.json\"", "[[1, 2, 3], [4, 5, 6]]\nframe = \"IJK\""),
            "points.frame",
            "\"IJK\"",
        ),
    ] {
        let (_, k, problem) = case_key(parse_case(&src, &case_path()));
        assert_eq!(k, key, "{problem}");
        assert!(problem.contains(fragment), "{key}: {problem:?} lacks {fragment:?}");
    }
}

#[test]
fn unknown_keys_are_named_with_their_table() {
    for (src, key) in [
        (format!("colour = \"blue\"\n{MINIMAL}"), "colour"),
        (MINIMAL.replace("[plate]\n", "[plate]\nwidth = 4.62\n"), "plate.width"),
        (MINIMAL.replace("[holes]\n", "[holes]\ncount = 6\n"), "holes.count"),
        (format!("{MINIMAL}[countersink]\nhead_angle = 90\n"), "countersink.head_angle"),
        (format!("{MINIMAL}[extras]\nx = 1\n"), "extras"),
        (format!("{MINIMAL}[output]\nformat = \"stl\"\npath = \"p.stl\"\n"), "output.path"),
        (MINIMAL.replace("bone = \"jaw.obj\"", "bone = \"jaw.obj\"\nspline.q = 10"), "spline.q"),
        (MINIMAL.replace("\"C1.mrk.json\"", "{ file = \"a.mrk.json\", name = \"C1\" }"), "points.c1.name"),
    ] {
        let (_, k, problem) = case_key(parse_case(&src, &case_path()));
        println!("{k}: {problem}");
        assert_eq!(k, key, "{problem}");
        assert!(problem.starts_with("unknown key"), "{problem}");
    }
}

#[test]
fn syntax_errors_give_line_and_column() {
    let src = "version = 1\nbone = \"jaw.obj\n[plate]\n";
    match parse_case(src, &case_path()) {
        Err(PlateError::CaseSyntax { file, problem }) => {
            assert_eq!(file, "/cases/left/case.toml");
            assert!(problem.starts_with("line 2, column "), "{problem}");
            assert!(!problem.contains('\n'));
        }
        other => panic!("{other:?}"),
    }
    // A key given twice is a TOML error too.
    let src = format!("{MINIMAL}\n[plate]\nwidth_mm = 5.0\n");
    let e = parse_case(&src, &case_path()).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, PlateError::CaseSyntax { .. }) && msg.contains("line 13"), "{msg}");
    // A missing case file.
    let e = load_case(Path::new("/nonexistent/case.toml")).unwrap_err();
    assert!(e.to_string().starts_with("/nonexistent/case.toml: "), "{e}");
}

#[test]
fn inline_points_convert_from_their_frame() {
    let src = MINIMAL.replace("\"C1.mrk.json\"", "[[1.0, -2.0, 3.0], [4, 5, 6]]\nframe = \"RAS\"");
    let r = from_overrides(Some(parse_case(&src, &case_path()).unwrap()), &CaseOverrides::default()).unwrap();
    assert_eq!(
        r.c1,
        PointSource::Inline {
            points: vec![Point3::new(1.0, -2.0, 3.0), Point3::new(4.0, 5.0, 6.0)],
            frame: CoordinateSystem::Ras
        }
    );
    assert_eq!(
        load_points(&r.c1, "c1").unwrap(),
        vec![Point3::new(-1.0, 2.0, 3.0), Point3::new(-4.0, -5.0, 6.0)]
    );
    // One point is not a curve; empty inline holes are allowed.
    let one = PointSource::Inline { points: vec![Point3::origin()], frame: CoordinateSystem::Lps };
    assert!(matches!(load_points(&one, "c1"), Err(PlateError::Points { .. })));
    let none = PointSource::Inline { points: vec![], frame: CoordinateSystem::Lps };
    assert!(load_points(&none, "holes").unwrap().is_empty());
}

#[test]
fn shared_case_loads_with_its_points() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/cases/jaw_smooth_left_body");
    if !dir.join("C1.mrk.json").is_file() {
        println!("skipped: {} is absent", dir.display());
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    // The case's README values; the bone path need not exist to load the case.
    let src = format!(
        r#"version = 1
bone = "{bone}"
[points]
c1 = "{d}/C1.mrk.json"
c2 = "{d}/C2.mrk.json"
holes = "{d}/holes.mrk.json"
[plate]
width_mm = 4.62
thickness_mm = 2.0
[holes]
diameter_mm = 2.4
boss_diameter_mm = 7.0
[countersink]
head_diameter_mm = 4.2
head_height_mm = 1.0
head_angle_deg = 90.0
"#,
        bone = dir.join("../../data/mandible/artisynth_dynjaw/jaw_smooth.obj").display(),
        d = dir.display()
    );
    let path = tmp.path().join("case.toml");
    std::fs::write(&path, src).unwrap();
    let r = from_overrides(Some(load_case(&path).unwrap()), &CaseOverrides::default()).unwrap();
    let c1 = load_points(&r.c1, "c1").unwrap();
    let c2 = load_points(r.c2.as_ref().unwrap(), "c2").unwrap();
    let holes = load_points(&r.holes, "holes").unwrap();
    assert_eq!((c1.len(), c2.len(), holes.len()), (8, 8, 6));
    assert_eq!(c1[0], Point3::new(8.447, -42.907, 16.25));
    assert_eq!(c2[7], Point3::new(40.521, -2.145, 24.0));
    assert_eq!(holes[3], Point3::new(34.242, -14.77, 24.0));
    assert_eq!(r.source_files.len(), 5);
    // A point file that is missing is an I/O error naming it.
    let missing = PointSource::file(tmp.path().join("nope.mrk.json"));
    let e = load_points(&missing, "c1").unwrap_err();
    assert!(e.to_string().contains("nope.mrk.json"), "{e}");
}

#[test]
fn repo_phantom_case_loads() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../cases/phantom_left_body/case.toml");
    if !path.is_file() {
        println!("skipped: {} is absent", path.display());
        return;
    }
    let r = from_overrides(Some(load_case(&path).unwrap()), &CaseOverrides::default()).unwrap();
    assert_eq!(r.bone, path.parent().unwrap().join("mandible.stl"));
    let n = |s: &PointSource, l: &str| load_points(s, l).unwrap().len();
    assert_eq!((n(&r.c1, "c1"), n(r.c2.as_ref().unwrap(), "c2"), n(&r.holes, "holes")), (8, 8, 8));
    assert_eq!(r.params.width_mm, 4.62);
}
