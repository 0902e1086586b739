//! Prints the statistics tables (text and Markdown) of two small packings, a deterministic
//! scatter of spheres and a simple cubic lattice, and writes their solid-fraction profile chart
//! into `target-report/charts/profile.{svg,png}`:
//! `cargo run -p frostdem-report --release --example stats_tables`.
use frostdem_format::{cubic_lattice, scatter};
use frostdem_report::stats::{
    StatsOptions, packing_stats, profile_chart, render_markdown, render_text,
};

fn main() {
    let opt = StatsOptions {
        z_bottom_plate: 0.005,
        top_plate_gap: 0.005,
        slab_count: 8,
        ..StatsOptions::default()
    };
    let a = packing_stats("scatter.json", &scatter(400), &opt).expect("scatter stats");
    let b =
        packing_stats("lattice.json", &cubic_lattice(6, 6, 8, 0.003), &opt).expect("lattice stats");
    println!("{}", render_text(&[a.clone(), b.clone()]));
    println!("{}", render_markdown(&[a.clone(), b.clone()]));
    let out =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target-report/charts/profile");
    if let Err(e) = frostdem_report::plot::write_chart(&out, &profile_chart(&[a, b])) {
        eprintln!("{e}");
        std::process::exit(2);
    }
}
