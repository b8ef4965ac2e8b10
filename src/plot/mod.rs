//! plot module (under construction).
