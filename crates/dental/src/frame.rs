//! The occlusal frame shared by every dental operation.
//!
//! **Occlusal frame** (the frame of the phantom arches, `docs/phantoms.md`): x = patient left,
//! y = posterior, z = superior (toward the maxilla), mm; origin on the occlusal plane at the midline,
//! near the incisors. The lower arch's crowns point to +z, the upper arch's to −z. Scans arrive in
//! their scanner's frame; an [`ArchFrame`] carries the rigid motion from that frame to the occlusal
//! frame.

use jawcad_core::Isometry3;
use serde::Serialize;

/// Which arch.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Jaw {
    /// Maxillary arch (crowns point to −z in the occlusal frame).
    Upper,
    /// Mandibular arch (crowns point to +z in the occlusal frame).
    Lower,
}

impl Jaw {
    /// +1 for the lower arch (crowns toward +z), −1 for the upper.
    pub fn crown_sign(self) -> f64 {
        match self {
            Jaw::Lower => 1.0,
            Jaw::Upper => -1.0,
        }
    }
}

/// Where an arch scan sits relative to the occlusal frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ArchFrame {
    /// Which arch the scan is.
    pub jaw: Jaw,
    /// Rigid motion from the scan's own frame to the occlusal frame.
    pub scan_to_occlusal: Isometry3,
}

impl ArchFrame {
    /// The frame of a scan that is already in the occlusal frame (the phantom arches at the bite).
    pub fn identity(jaw: Jaw) -> Self {
        ArchFrame { jaw, scan_to_occlusal: Isometry3::identity() }
    }
}
