//! Quad layout of a closed triangle mesh (to be written).
