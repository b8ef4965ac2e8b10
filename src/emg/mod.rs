//! EMG to excitation processing (under construction).
