//! Rendering: `c` (and a pose) to shape + texture to image — the synthesis hot path.
