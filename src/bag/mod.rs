//! bag module (under construction).
