//! Point files: 3D Slicer markups JSON and MeshLab picked points. The shared plate case's files are
//! read and checked against the coordinates printed in them; frames, selection, skipping of undefined
//! and inactive points, exact round trips, and a corpus of broken files each with its located error.

use jawcad_core::Point3;
use jawcad_meshio::{
    read_markups_json, read_markups_json_all, read_point_list, read_pp, write_markups_json_to,
    write_point_list, write_pp_to, CoordinateSystem, MarkupSelect, MarkupsWriteOptions, MeshIoError, Place,
    PointList, PointListKind,
};
use std::path::{Path, PathBuf};

fn shared_case() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/cases/jaw_smooth_left_body");
    if p.join("C1.mrk.json").is_file() {
        Some(p)
    } else {
        println!("skipped: {} is absent", p.display());
        None
    }
}

fn p(x: f64, y: f64, z: f64) -> Point3 {
    Point3::new(x, y, z)
}

#[test]
fn shared_case_files_read_with_their_printed_coordinates() {
    let Some(dir) = shared_case() else { return };
    // (file, kind, count, first, last, label prefix), as printed in the files.
    let expect = [
        ("C1.mrk.json", PointListKind::Curve, 8, p(8.447, -42.907, 16.25), p(40.296, -2.105, 28.5), "C1-"),
        ("C2.mrk.json", PointListKind::Curve, 8, p(8.492, -43.162, 11.75), p(40.521, -2.145, 24.0), "C2-"),
        ("holes.mrk.json", PointListKind::Points, 6, p(8.447, -42.907, 16.25), p(40.296, -2.105, 28.5), "H-"),
    ];
    for (file, kind, n, first, last, prefix) in expect {
        let l = read_point_list(&dir.join(file), &MarkupSelect::Only).unwrap();
        assert_eq!(l.kind, kind, "{file}");
        assert_eq!(l.points.len(), n, "{file}");
        assert_eq!(l.points[0], first, "{file}");
        assert_eq!(l.points[n - 1], last, "{file}");
        assert_eq!(l.name, None);
        let labels: Vec<String> = (1..=n).map(|i| format!("{prefix}{i}")).collect();
        assert_eq!(l.labels, labels, "{file}");
    }
    // The fourth hole, printed as [34.242, -14.77, 24.0].
    let h = read_point_list(&dir.join("holes.mrk.json"), &MarkupSelect::Index(0)).unwrap();
    assert_eq!(h.points[3], p(34.242, -14.77, 24.0));
}

#[test]
fn shared_case_in_ras_is_the_same_points_with_x_and_y_negated() {
    let Some(dir) = shared_case() else { return };
    let text = std::fs::read_to_string(dir.join("C1.mrk.json")).unwrap();
    assert_eq!(text.matches("\"LPS\"").count(), 1);
    let ras = text.replace("\"LPS\"", "\"RAS\"");
    let l = read_markups_json(ras.as_bytes(), "C1_ras.mrk.json", &MarkupSelect::Only).unwrap();
    assert_eq!(l.points[0], p(-8.447, 42.907, 16.25));
    assert_eq!(l.points[7], p(-40.296, 2.105, 28.5));
}

const ONE: &str = r#"{"markups": [{"type": "Fiducial", "controlPoints": [
    {"label": "a", "position": [1.0, 2.0, 3.0]},
    {"label": "b", "position": [4, 5, 6], "positionStatus": "undefined"},
    {"label": "c", "positionStatus": "preview"},
    {"position": [-7.25, 8.5, -9.0], "positionStatus": "defined"}
]}]}"#;

#[test]
fn missing_frame_is_lps_missing_status_is_defined_and_undefined_points_are_skipped() {
    let l = read_markups_json(ONE.as_bytes(), "one.mrk.json", &MarkupSelect::Only).unwrap();
    assert_eq!(l.points, vec![p(1.0, 2.0, 3.0), p(-7.25, 8.5, -9.0)]);
    assert_eq!(l.labels, vec!["a".to_string(), String::new()]);
    assert_eq!(l.kind, PointListKind::Points);
    // A UTF-8 byte-order mark (Windows editors) is accepted.
    let bom = [b"\xEF\xBB\xBF".as_slice(), ONE.as_bytes()].concat();
    assert_eq!(read_markups_json(&bom, "bom.mrk.json", &MarkupSelect::Only).unwrap(), l);
}

#[test]
fn micrometre_units_are_scaled_to_mm() {
    let s = r#"{"markups": [{"type": "Curve", "coordinateSystem": "RAS", "coordinateUnits": ["um", "UCUM", "micrometer"],
        "controlPoints": [{"position": [1000, -2500, 3000]}]}]}"#;
    let l = read_markups_json(s.as_bytes(), "um.mrk.json", &MarkupSelect::Only).unwrap();
    assert_eq!(l.points, vec![p(-1.0, 2.5, 3.0)]);
}

const THREE: &str = r#"{"@schema": "https://raw.githubusercontent.com/slicer/slicer/master/Modules/Loadable/Markups/Resources/Schema/markups-schema-v1.0.0.json#",
 "markups": [
  {"type": "Curve", "name": "C1", "controlPoints": [{"position": [1, 1, 1]}, {"position": [2, 2, 2]}]},
  {"type": "ClosedCurve", "name": "C2", "controlPoints": [{"position": [3, 3, 3]}]},
  {"type": "Line", "name": "ruler", "controlPoints": [{"position": [0, 0, 0]}, {"position": [9, 0, 0]}]}
 ]}"#;

#[test]
fn several_markups_need_a_choice_by_index_or_name() {
    let e = read_markups_json(THREE.as_bytes(), "three.mrk.json", &MarkupSelect::Only).unwrap_err();
    let msg = e.to_string();
    assert!(msg.starts_with("three.mrk.json: markups: the file holds 3 markups"), "{msg}");
    assert!(msg.contains("\"C1\"") && msg.contains("\"ruler\"") && msg.contains("pick one"), "{msg}");
    let c2 = read_markups_json(THREE.as_bytes(), "three.mrk.json", &MarkupSelect::Name("C2".into())).unwrap();
    assert_eq!(
        (c2.kind, c2.points.clone(), c2.name.as_deref()),
        (PointListKind::ClosedCurve, vec![p(3.0, 3.0, 3.0)], Some("C2"))
    );
    let c1 = read_markups_json(THREE.as_bytes(), "three.mrk.json", &MarkupSelect::Index(0)).unwrap();
    assert_eq!(c1.points.len(), 2);
    // A Line is not a point list, even when picked.
    let e = read_markups_json(THREE.as_bytes(), "three.mrk.json", &MarkupSelect::Index(2)).unwrap_err();
    assert!(e.to_string().contains("markups[2].type: markup type \"Line\" is not a point list"), "{e}");
    let e =
        read_markups_json(THREE.as_bytes(), "three.mrk.json", &MarkupSelect::Name("C3".into())).unwrap_err();
    assert!(e.to_string().contains("no markup named \"C3\""), "{e}");
    let e = read_markups_json(THREE.as_bytes(), "three.mrk.json", &MarkupSelect::Index(3)).unwrap_err();
    assert!(e.to_string().contains("index 3"), "{e}");
    assert!(read_markups_json_all(THREE.as_bytes(), "three.mrk.json").is_err());
}

fn sample_lists() -> Vec<PointList> {
    vec![
        PointList {
            name: Some("C1 \"main\"".into()),
            kind: PointListKind::Curve,
            // Values that need all 17 significant digits, and tiny and huge magnitudes.
            points: vec![p(0.1 + 0.2, -1.0 / 3.0, 1e-9), p(123456.789, -0.0, 2.5e7), p(1.0, 2.0, 3.0)],
            labels: vec!["C1-1".into(), "ü & <b>".into(), String::new()],
        },
        PointList {
            name: None,
            kind: PointListKind::Points,
            points: vec![p(-4.0, 5.5, 6.25)],
            labels: vec![],
        },
    ]
}

#[test]
fn markups_json_round_trips_exactly_in_lps_and_ras() {
    let lists = sample_lists();
    for cs in [CoordinateSystem::Lps, CoordinateSystem::Ras] {
        let mut bytes = Vec::new();
        write_markups_json_to(&mut bytes, &lists, &MarkupsWriteOptions { coordinate_system: cs }).unwrap();
        let back = read_markups_json_all(&bytes, "rt.mrk.json").unwrap();
        assert_eq!(back.len(), 2);
        assert_eq!(back[0], lists[0]);
        assert_eq!(back[1].points, lists[1].points);
        assert_eq!(back[1].labels, vec![String::new()]);
        // The file itself holds the frame's numbers: RAS negates x and y.
        let doc: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
        let pos = &doc["markups"][1]["controlPoints"][0]["position"];
        let sign = if cs == CoordinateSystem::Ras { -1.0 } else { 1.0 };
        assert_eq!(pos[0].as_f64(), Some(-4.0 * sign));
        assert_eq!(pos[1].as_f64(), Some(5.5 * sign));
        assert_eq!(pos[2].as_f64(), Some(6.25));
        assert_eq!(doc["markups"][0]["coordinateSystem"].as_str(), Some(cs.name()));
    }
}

#[test]
fn picked_points_round_trip_exactly() {
    let l = &sample_lists()[0];
    let mut bytes = Vec::new();
    write_pp_to(&mut bytes, l).unwrap();
    let back = read_pp(&bytes, "rt.pp").unwrap();
    assert_eq!(back.points, l.points);
    // An empty label is written as the 1-based index.
    assert_eq!(back.labels, vec!["C1-1".to_string(), "ü & <b>".into(), "3".into()]);
    assert_eq!(back.kind, PointListKind::Points);
}

#[test]
fn files_written_by_extension_read_back_and_leave_no_temporaries() {
    let dir = tempfile::tempdir().unwrap();
    let l = &sample_lists()[0];
    for name in ["a.mrk.json", "b.pp"] {
        let path = dir.path().join(name);
        write_point_list(&path, l).unwrap();
        let back = read_point_list(&path, &MarkupSelect::Only).unwrap();
        assert_eq!(back.points, l.points, "{name}");
    }
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    let e = write_point_list(&dir.path().join("c.txt"), l).unwrap_err();
    assert!(e.to_string().contains("unknown point file format"), "{e}");
}

#[test]
fn meshlab_file_with_document_data_and_an_inactive_point() {
    // The layout MeshLab 2022.02 writes (PickedPoints::save), with a comment added.
    let pp = r#"<!DOCTYPE PickedPoints>
<PickedPoints>
 <DocumentData>
  <DateTime time="16:00:00" date="2024-01-31"/>
  <User name="planner"/>
  <DataFileName name="jaw_smooth.obj"/>
  <templateName name=""/>
 </DocumentData>
 <!-- three picks -->
 <point y="-42.907" x="8.447" active="1" z="16.25" name="1"/>
 <point y="0" x="0" active="0" z="0" name="2"/>
 <point x = '40.296' y='-2.105' z='28.5' name='3' active='1' ></point>
</PickedPoints>
"#;
    let l = read_pp(pp.as_bytes(), "picks.pp").unwrap();
    assert_eq!(l.points, vec![p(8.447, -42.907, 16.25), p(40.296, -2.105, 28.5)]);
    assert_eq!(l.labels, vec!["1".to_string(), "3".into()]);
    let e = read_markups_json(pp.as_bytes(), "picks.mrk.json", &MarkupSelect::Only).unwrap_err();
    assert!(matches!(e, MeshIoError::Format { place: Place::Line(1), .. }), "{e}");
}

/// Broken point files: (file name, content, fragments the one-line error must contain).
fn broken() -> Vec<(&'static str, String, Vec<&'static str>)> {
    let cp = |pos: &str| {
        format!(
            r#"{{"markups": [{{"type": "Curve", "controlPoints": [{{"position": [0, 0, 0]}}, {{"position": {pos}}}]}}]}}"#
        )
    };
    vec![
        ("empty.mrk.json", String::new(), vec!["whole file", "empty file"]),
        ("syntax.mrk.json", "{\"markups\": [\n  {\"type\": \"Curve\",,}\n]}".into(), vec!["line 2", "column", "invalid JSON"]),
        ("truncated.mrk.json", "{\"markups\": [{\"type\": \"Curve\"".into(), vec!["line 1", "EOF"]),
        ("array_root.mrk.json", "[1, 2]".into(), vec!["(root)", "expected a JSON object"]),
        ("no_markups.mrk.json", "{\"points\": []}".into(), vec!["(root)", "no \"markups\" array"]),
        ("markups_object.mrk.json", "{\"markups\": {}}".into(), vec!["markups: expected an array"]),
        ("no_markup.mrk.json", "{\"markups\": []}".into(), vec!["markups: the file holds no markup"]),
        ("bad_schema.mrk.json", "{\"@schema\": \"https://example.org/other-schema-v2.json\", \"markups\": []}".into(), vec!["@schema", "not a 3D Slicer markups schema"]),
        ("no_type.mrk.json", "{\"markups\": [{\"controlPoints\": []}]}".into(), vec!["markups[0]: no \"type\""]),
        ("plane.mrk.json", "{\"markups\": [{\"type\": \"Plane\"}]}".into(), vec!["markups[0].type", "\"Plane\" is not a point list"]),
        ("bad_frame.mrk.json", "{\"markups\": [{\"type\": \"Fiducial\", \"coordinateSystem\": \"IJK\"}]}".into(), vec!["markups[0].coordinateSystem", "\"IJK\""]),
        ("bad_units.mrk.json", "{\"markups\": [{\"type\": \"Fiducial\", \"coordinateUnits\": \"cm\"}]}".into(), vec!["markups[0].coordinateUnits", "\"cm\""]),
        ("two_coords.mrk.json", cp("[1, 2]"), vec!["markups[0].controlPoints[1].position", "expected 3 numbers, found 2"]),
        ("string_coord.mrk.json", cp("[1, \"2\", 3]"), vec!["markups[0].controlPoints[1].position[1]", "expected a number, found a string"]),
        ("null_position.mrk.json", cp("null"), vec!["markups[0].controlPoints[1].position", "found null"]),
        ("huge_coord.mrk.json", cp("[1, 2, 1e400]"), vec!["line 1", "number out of range"]),
        ("no_position.mrk.json", "{\"markups\": [{\"type\": \"Curve\", \"controlPoints\": [{\"label\": \"x\"}]}]}".into(), vec!["markups[0].controlPoints[0]", "no \"position\""]),
        ("bad_status.mrk.json", "{\"markups\": [{\"type\": \"Curve\", \"controlPoints\": [{\"position\": [0,0,0], \"positionStatus\": \"maybe\"}]}]}".into(), vec!["markups[0].controlPoints[0].positionStatus", "\"maybe\""]),
        ("bad_label.mrk.json", "{\"markups\": [{\"type\": \"Curve\", \"controlPoints\": [{\"position\": [0,0,0], \"label\": 7}]}]}".into(), vec!["markups[0].controlPoints[0].label", "expected a string"]),
        ("empty.pp", "  \n".into(), vec!["whole file", "empty file"]),
        ("not_xml.pp", "1 2 3\n".into(), vec!["line 1", "unexpected text"]),
        ("wrong_root.pp", "<?xml version=\"1.0\"?>\n<Points>\n</Points>".into(), vec!["line 2", "root element is <Points>"]),
        ("unclosed.pp", "<PickedPoints>\n <point x=\"1\" y=\"2\" z=\"3\"/>\n".into(), vec!["line 3", "file ends inside <PickedPoints> opened on line 1"]),
        ("mismatched.pp", "<PickedPoints>\n <DocumentData>\n</PickedPoints>".into(), vec!["line 3", "</PickedPoints> closes <DocumentData> opened on line 2"]),
        ("no_z.pp", "<PickedPoints>\n\n <point x=\"1\" y=\"2\" name=\"a\"/>\n</PickedPoints>".into(), vec!["line 3", "no \"z\" attribute"]),
        ("nan.pp", "<PickedPoints>\n <point x=\"1\" y=\"NaN\" z=\"3\"/>\n</PickedPoints>".into(), vec!["line 2", "y=\"NaN\" is not finite"]),
        ("word.pp", "<PickedPoints>\n <point x=\"1\" y=\"2\" z=\"three\"/>\n</PickedPoints>".into(), vec!["line 2", "z=\"three\" is not a number"]),
        ("bad_active.pp", "<PickedPoints>\n <point x=\"1\" y=\"2\" z=\"3\" active=\"yes\"/>\n</PickedPoints>".into(), vec!["line 2", "active=\"yes\""]),
        ("repeated_attr.pp", "<PickedPoints>\n <point x=\"1\" x=\"2\" y=\"2\" z=\"3\"/>\n</PickedPoints>".into(), vec!["line 2", "attribute \"x\" is repeated"]),
        ("unquoted.pp", "<PickedPoints>\n <point x=1 y=\"2\" z=\"3\"/>\n</PickedPoints>".into(), vec!["line 2", "no quoted value"]),
        ("bad_entity.pp", "<PickedPoints>\n<point x=\"1\" y=\"2\" z=\"3\" name=\"&nbsp;\"/>\n</PickedPoints>".into(), vec!["line 2", "unknown entity"]),
        ("nested_point.pp", "<PickedPoints>\n <DocumentData>\n  <point x=\"1\" y=\"2\" z=\"3\"/>\n </DocumentData>\n</PickedPoints>".into(), vec!["line 3", "<point> inside <DocumentData>"]),
        ("two_roots.pp", "<PickedPoints/>\n<PickedPoints/>".into(), vec!["line 2", "second root"]),
        ("comment.pp", "<PickedPoints>\n<!-- never closed\n</PickedPoints>".into(), vec!["line 2", "comment is never closed"]),
    ]
}

#[test]
fn every_broken_point_file_gives_a_located_one_line_error() {
    let dir = tempfile::tempdir().unwrap();
    for (name, content, fragments) in broken() {
        let path = dir.path().join(name);
        std::fs::write(&path, content.as_bytes()).unwrap();
        let e = match read_point_list(&path, &MarkupSelect::Only) {
            Ok(l) => panic!("{name}: read {} points, expected an error", l.points.len()),
            Err(e) => e,
        };
        let msg = e.to_string();
        println!("{msg}");
        assert!(!msg.contains('\n'), "{name}: multi-line error {msg:?}");
        assert!(msg.starts_with(&format!("{}: ", path.display())), "{msg}");
        for f in fragments {
            assert!(msg.contains(f), "{name}: error {msg:?} lacks {f:?}");
        }
    }
    // Non-UTF-8 bytes in a .pp file, on line 2.
    let bad = b"<PickedPoints>\n<point x=\"1\" y=\"2\" z=\"3\" name=\"caf\xe9\"/>\n</PickedPoints>";
    let msg = read_pp(bad, "latin1.pp").unwrap_err().to_string();
    assert_eq!(msg, "latin1.pp: line 2: not valid UTF-8");
    // A .pp file has one list: a name cannot be picked.
    let path = dir.path().join("ok.pp");
    std::fs::write(&path, "<PickedPoints/>").unwrap();
    assert!(read_point_list(&path, &MarkupSelect::Only).unwrap().points.is_empty());
    assert!(read_point_list(&path, &MarkupSelect::Name("C1".into())).is_err());
}

#[test]
fn every_prefix_and_byte_flip_of_valid_files_reads_or_errors_without_panicking() {
    let mut json = Vec::new();
    write_markups_json_to(&mut json, &sample_lists(), &MarkupsWriteOptions::default()).unwrap();
    let mut pp = Vec::new();
    write_pp_to(&mut pp, &sample_lists()[0]).unwrap();
    for (name, bytes) in [("f.mrk.json", &json), ("f.pp", &pp)] {
        for n in 0..bytes.len() {
            let cut = &bytes[..n];
            let r = if name.ends_with(".pp") {
                read_pp(cut, name)
            } else {
                read_markups_json(cut, name, &MarkupSelect::Only)
            };
            if let Err(e) = r {
                assert!(!e.to_string().contains('\n'), "{e}");
            }
        }
        for (k, flip) in [b'<', b'"', b'>', b'&', b'{', b']', 0xFF].iter().enumerate() {
            for i in (k..bytes.len()).step_by(7) {
                let mut b = bytes.clone();
                b[i] = *flip;
                let _ = if name.ends_with(".pp") {
                    read_pp(&b, name).map(|_| ())
                } else {
                    read_markups_json(&b, name, &MarkupSelect::Only).map(|_| ())
                };
            }
        }
    }
}
