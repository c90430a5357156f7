//! # jawcad-phantom
//!
//! Procedural, anatomically plausible test subjects with known truth.
