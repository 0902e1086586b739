//! Accuracy study through the real binary (filled in below).
