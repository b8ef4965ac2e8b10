//! ros module (under construction).
