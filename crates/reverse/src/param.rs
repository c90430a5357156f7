//! Parametrisation of quad regions onto the unit square (to be written).
