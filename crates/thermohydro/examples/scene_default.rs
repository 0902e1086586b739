//! Prints the paper's scene (−7 °C) as documented TOML: `cargo run -p frostdem-thermohydro --example scene_default`.
fn main() {
    print!(
        "{}",
        frostdem_thermohydro::Scene::paper(-7.0).to_documented_toml()
    );
}
