//! The truth structs serialise to the JSON the CLI writes beside the phantoms.

use jawcad_phantom::arches::{arches, ArchOptions};
use jawcad_phantom::mandible::MandibleSdf;

#[test]
fn landmarks_and_arch_truth_serialise_with_named_points() {
    let l = MandibleSdf::new(1.0).unwrap().landmarks();
    let v = serde_json::to_value(&l).unwrap();
    let g = &v["gonion"]["left"];
    assert_eq!(g.as_array().map(|a| a.len()), Some(3));
    assert!((g[0].as_f64().unwrap() - l.gonion.left.x).abs() < 1e-12);
    assert!(v["muscles"]["temporalis"]["right"].is_array());
    assert!(v["frame"].as_str().unwrap().contains("condyle"));
    let a = arches(&ArchOptions { crown_subdivisions: 1, ..Default::default() }).unwrap();
    let t = serde_json::to_value(&a.truth).unwrap();
    assert_eq!(t["crowns"].as_array().unwrap().len(), 28);
    let m = &t["true_upper_to_occlusion_matrix"];
    assert_eq!(m[3][3].as_f64(), Some(1.0));
    assert_eq!(t["start_pose"]["translation_mm"][2].as_f64(), Some(5.0));
}

#[test]
fn options_read_back_from_partial_json_with_documented_defaults() {
    use jawcad_phantom::ct::{CtOptions, Teeth};
    use jawcad_phantom::mandible::MandibleOptions;
    let m: MandibleOptions = serde_json::from_str(r#"{"scale": 1.1}"#).unwrap();
    assert_eq!((m.scale, m.resolution_mm), (1.1, 0.6));
    let c: CtOptions = serde_json::from_str(r#"{"noise_hu": 5.0, "teeth": "None"}"#).unwrap();
    assert_eq!((c.noise_hu, c.voxel_mm, c.teeth), (5.0, [0.5; 3], Teeth::None));
    let a: ArchOptions =
        serde_json::from_str(r#"{"start_pose": {"rotation_deg": [1.0, 0.0, 0.0]}}"#).unwrap();
    assert_eq!(a.start_pose.translation_mm, [0.8, -1.2, 5.0]);
    assert_eq!(a.crown_subdivisions, 4);
}
