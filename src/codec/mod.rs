//! The low-bandwidth codec: bit I/O, the paper's two-class quantiser, better modes, and the
//! phone-stream mode.
