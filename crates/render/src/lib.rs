//! # jawcad-render
//!
//! An offscreen software renderer: meshes in colours, scalar colour maps with legends, to PNG.
