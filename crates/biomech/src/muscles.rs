//! Muscles as named force vectors with attachment points, the plate paper's Table 1 as the default
//! force set, and a documented default attachment set.
//!
//! **Forces** — Table 1 of the plate paper ("Muscle force value is used to solve the mechanistic
//! model"; 12 muscles, N). The paper takes the right-molar clenching forces from the literature
//! (its refs. 16–19, after Nelson 1986, its ref. 20) and already leaves out the left superficial and
//! deep masseters, which were detached in surgery.
//!
//! **Attachments** — the paper gives none. The default set is the jaw *insertion* points of the
//! ArtiSynth "dynjaw" model (Hannam, Stavness, Lloyd, Fels, J Biomech 41(5):1069–76, 2008), from
//! `shared/data/refs/artisynth_dynjaw_masticatory_muscles.csv` (columns `insertion_{x,y,z}_mm`),
//! itself derived from GitHub `artisynth/artisynth_models` at commit bcda2050,
//! `src/artisynth/models/dynjaw/geometry/`. Licence (SOURCES.md): "ArtiSynth Models licence
//! (BSD-style; publications must cite Hannam, Stavness, Lloyd, Fels, J Biomech 41(5):1069–76, 2008)".
//! The 16 rows are embedded below as numbers; the file itself is not copied.
//!
//! **Frame** — the csv's frame is the CBCT frame of `jaw_smooth.obj`: mm, +x the subject's left,
//! +y posterior (the chin at −y), +z up. Table 1's signs put +x to the subject's left too (the right
//! medial pterygoid pulls medially, +x), +z up (all elevators positive), but +y **anterior** (the
//! posterior temporalis pulls towards −y, the lateral pterygoid towards +y). The *paper's frame*
//! used throughout this crate is therefore (x, −y, z) of the csv: +x left, +y anterior, +z up, mm
//! and N. It is a mirror image of a right-handed frame; equilibrium (ΣF = 0, ΣM = 0 with
//! `r × F` computed componentwise) is invariant under the mirror, so the reaction magnitudes are
//! those of the physical jaw. [`default_attachment`] returns points already in the paper's frame.
//!
//! **Name mapping** (paper → csv): SMR → RSM, DMR → RDM, MPR → RMP, ATR → RAT, MTR → RMT,
//! PTR → RPT, ILPR → RIP, MPL → LMP, ATL → LAT, MTL → LMT, PTL → LPT, ILPL → LIP. The csv's
//! LSM/LDM (left masseters, absent from Table 1) and LSP/RSP (superior lateral pterygoids) are
//! reachable through [`default_attachment`] by their csv codes.

use jawcad_core::{Point3, Vector3};

/// Side of the mandible a muscle acts on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Side {
    /// The subject's left (+x in the paper's frame).
    Left,
    /// The subject's right (−x in the paper's frame).
    Right,
}

/// One muscle: a named force vector applied at its attachment on the mandible.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Muscle {
    /// The paper's abbreviation (e.g. `SMR`, `ILPL`).
    pub name: String,
    /// Which side it acts on.
    pub side: Side,
    /// Attachment (insertion) point on the mandible, mm, paper's frame.
    pub attachment_mm: Point3,
    /// Force the muscle applies to the mandible, N, paper's frame.
    pub force_n: Vector3,
}

/// A set of muscles acting on the mandible.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize)]
pub struct MuscleSet {
    /// The muscles, in the order given.
    pub muscles: Vec<Muscle>,
}

impl MuscleSet {
    /// The muscle with this name, if any.
    pub fn get(&self, name: &str) -> Option<&Muscle> {
        self.muscles.iter().find(|m| m.name == name)
    }

    /// Sum of all muscle forces, N.
    pub fn total_force_n(&self) -> Vector3 {
        self.muscles.iter().fold(Vector3::zeros(), |acc, m| acc + m.force_n)
    }
}

/// Table 1 of the plate paper: (paper name, csv code, side, force X, Y, Z in N, paper's frame).
pub const TABLE1: [(&str, &str, Side, [f64; 3]); 12] = [
    ("SMR", "RSM", Side::Right, [-28.38, 57.44, 121.19]),
    ("DMR", "RDM", Side::Right, [-32.08, -21.03, 44.53]),
    ("MPR", "RMP", Side::Right, [71.36, 54.77, 116.14]),
    ("ATR", "RAT", Side::Right, [-17.19, 5.07, 113.96]),
    ("MTR", "RMT", Side::Right, [-14.01, -31.55, 52.81]),
    ("PTR", "RPT", Side::Right, [-9.28, -38.14, 21.14]),
    ("ILPR", "RIP", Side::Right, [12.63, 15.17, -3.49]),
    ("MPL", "LMP", Side::Left, [-50.97, 39.12, 82.96]),
    ("ATL", "LAT", Side::Left, [13.65, 4.03, 90.54]),
    ("MTL", "LMT", Side::Left, [14.22, -32.03, 53.61]),
    ("PTL", "LPT", Side::Left, [6.13, -25.21, 13.98]),
    ("ILPL", "LIP", Side::Left, [-27.35, 32.87, -7.56]),
];

/// Jaw insertion points of the ArtiSynth dynjaw muscles, **csv frame** (mm; +x left, +y
/// posterior, +z up), copied from `artisynth_dynjaw_masticatory_muscles.csv` columns
/// `muscle, insertion_x_mm, insertion_y_mm, insertion_z_mm` (all 16 rows).
pub const ARTISYNTH_INSERTIONS_CSV_FRAME: [(&str, [f64; 3]); 16] = [
    ("LAT", [37.592, 7.875, 57.658]),
    ("LMT", [46.971, -0.188, 79.894]),
    ("LPT", [46.668, -0.278, 79.978]),
    ("LSM", [47.121, 18.192, 31.11]),
    ("LDM", [46.861, 17.136, 55.412]),
    ("LMP", [43.232, 21.824, 31.289]),
    ("LSP", [48.228, 30.935, 79.786]),
    ("LIP", [48.595, 30.883, 77.556]),
    ("RAT", [-37.592, 7.875, 57.658]),
    ("RMT", [-46.971, -0.188, 79.894]),
    ("RPT", [-46.668, -0.278, 79.978]),
    ("RSM", [-47.121, 18.192, 31.11]),
    ("RDM", [-46.861, 17.136, 55.412]),
    ("RMP", [-43.232, 21.824, 31.289]),
    ("RSP", [-48.228, 30.935, 79.786]),
    ("RIP", [-48.595, 30.883, 77.556]),
];

/// Converts a point from the csv (CBCT) frame to the paper's frame: (x, y, z) → (x, −y, z).
pub fn csv_to_paper_frame(p: [f64; 3]) -> Point3 {
    Point3::new(p[0], -p[1], p[2])
}

/// Default attachment of a muscle, paper's frame (mm), looked up by the paper's name (`SMR`, ...)
/// or the csv's code (`RSM`, `LSM`, ...). `None` for an unknown name.
pub fn default_attachment(name: &str) -> Option<Point3> {
    let code = TABLE1.iter().find(|row| row.0 == name).map_or(name, |row| row.1);
    ARTISYNTH_INSERTIONS_CSV_FRAME.iter().find(|row| row.0 == code).map(|row| csv_to_paper_frame(row.1))
}

/// The plate paper's Table 1 (12 muscles, N, paper's frame) with the default ArtiSynth attachments.
pub fn table1() -> MuscleSet {
    let muscles = TABLE1
        .iter()
        .filter_map(|&(name, code, side, f)| {
            let p = ARTISYNTH_INSERTIONS_CSV_FRAME.iter().find(|row| row.0 == code)?;
            Some(Muscle {
                name: name.to_string(),
                side,
                attachment_mm: csv_to_paper_frame(p.1),
                force_n: Vector3::new(f[0], f[1], f[2]),
            })
        })
        .collect();
    MuscleSet { muscles }
}
