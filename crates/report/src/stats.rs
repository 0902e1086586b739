//! Packing statistics (in progress).
