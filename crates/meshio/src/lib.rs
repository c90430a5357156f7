//! # jawcad-meshio
//!
//! Mesh file formats: STL (binary, ASCII), OBJ, PLY (ASCII, binary little and big endian), 3MF.
//! Readers are strict: every error names the file, the place in it and what is wrong.
