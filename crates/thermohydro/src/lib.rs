//! FrostDEM solver core.
