//! FrostDEM reports: line charts rendered to SVG and PNG ([`plot`]) and packing statistics
//! ([`stats`]).
//!
//! Plotting is pure Rust (SVG written here, rasterised with `resvg`) and uses only the font
//! embedded in this crate (DejaVu Sans, see `assets/DejaVuSans-LICENSE.txt`), so figures look the
//! same on every machine and need no system fonts.
#![warn(missing_docs)]
// Units are written in brackets ([m], [W/K]); they are not intra-doc links.
#![allow(rustdoc::broken_intra_doc_links)]

mod font;
pub mod plot;
pub mod stats;

pub use font::{FONT_FAMILY, text_width};
