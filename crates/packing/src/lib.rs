//! FrostDEM packing generator.
