//! Model file format.
