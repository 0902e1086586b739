//! Any bytes as a packing file: `PackingFile::from_json_slice` returns Ok or a `FormatError`,
//! never panics.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = frostdem_format::PackingFile::from_json_slice(data, std::path::Path::new("fuzz.json"));
});
