//! Regenerates the committed fixture packings in `fixtures/` (see `fixtures/README.md`):
//!
//! `cargo run --release -p frostdem-packing --example make_fixtures`

use frostdem_packing::{GENERATOR_VERSION, PackingParams, generate};
use std::path::PathBuf;

/// Seed of every fixture.
const SEED: u64 = 20_260_101;

fn main() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures");
    let fixtures = [
        // name, cylinder diameter [m], column height [m], particles deposited
        ("tiny-column.json", 0.015, 0.03, 240u32),
        ("small-column.json", 0.025, 0.06, 1_500u32),
    ];
    for (name, diameter, height, count) in fixtures {
        let params = PackingParams::scaled_column(diameter, height, count);
        let packing = match generate(&params, SEED, &mut |_| {}) {
            Ok(p) => p,
            Err(e) => {
                eprintln!("{name}: {e}");
                std::process::exit(1);
            }
        };
        let path = dir.join(name);
        if let Err(e) = frostdem_format::write_packing(&path, &packing) {
            eprintln!("{e}");
            std::process::exit(1);
        }
        let s = &packing.summary;
        println!(
            "{name}: {} particles, {} contacts, height {:.5} m, solid fraction {:.4}, force balance {:.2e} (generator {GENERATOR_VERSION}, seed {SEED})",
            packing.particles.len(),
            packing.contacts.len(),
            packing.container.column_height,
            s["solid_fraction"],
            s["force_balance_rel_error"],
        );
    }
}
