//! # jawcad-spline
//!
//! Splines for jawcad (work in progress: the spline helper fills this crate).
