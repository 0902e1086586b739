//! Draws the example charts (`frostdem_report::plot::gallery`) as SVG and PNG into
//! `target-report/charts/` (or the directory given as the first argument):
//! `cargo run -p frostdem-report --release --example gallery`.
use std::path::PathBuf;

fn main() {
    let out = std::env::args_os().nth(1).map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target-report/charts"),
        PathBuf::from,
    );
    for (name, chart) in frostdem_report::plot::gallery::charts() {
        if let Err(e) = frostdem_report::plot::write_chart(&out.join(name), &chart) {
            eprintln!("{e}");
            std::process::exit(2);
        }
    }
    println!("charts in {}", out.display());
}
