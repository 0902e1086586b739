//! Prints the scene key reference (docs/scene-keys.md) from the keys declared in
//! `crates/thermohydro/src/scene/types.rs`:
//! `cargo run -p frostdem-thermohydro --example scene_keys > docs/scene-keys.md`.
fn main() {
    print!("{}", frostdem_thermohydro::scene::render::keys_markdown());
}
