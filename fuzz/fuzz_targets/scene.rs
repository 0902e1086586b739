//! Any bytes as a scene file: `Scene::from_toml_str` returns Ok or a `SceneError`, never panics.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = frostdem_thermohydro::Scene::from_toml_str(text, std::path::Path::new("fuzz.toml"));
    }
});
