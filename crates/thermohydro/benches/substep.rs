//! Strong scaling, 1 → 2 threads, of the whole explicit sub-step, measured in one process in
//! alternation with a compute-bound loop, so that both ratios see the same minutes of the
//! machine.
//!
//! cargo bench -p frostdem-thermohydro --bench substep -- --packing FILE
//!     [--scene FILE] [--segment S] [--rounds R]
//!
//! Builds the scene (default `fixtures/scenes/scale-1e6.toml`) with the explicit scheme on the
//! packing `FILE` and advances one simulation in segments of `S` simulated seconds (default 5:
//! ten sub-steps at the 10⁶ column's water limit), each on a rayon pool of one or of two
//! threads. A round (`R` of them, default 10, after one warm-up segment on each pool) runs
//!
//!   sub-step 2 t, loop 1 t, sub-step 1 t, loop 2 t, sub-step 1 t, loop 2 t, sub-step 2 t, loop 1 t
//!
//! where the loop is the inverted Fredlund–Xing suction of every element, five times over
//! (`retention::fredlund_xing_suction`: two powers and an exponential per element, no memory
//! traffic to speak of), so drift within a round cancels to first order. Prints per round the
//! 1 t / 2 t ratio of the sub-steps' wall time and of the loop's, then their medians, the wall
//! time per sub-step on each pool and the ratio of the two medians (how much of the machine's
//! own two-core gain the sub-step gets). The sub-step ratio compares the wall time per sub-step
//! (a segment's count follows the water limit, which moves by about one sub-step in ten).

use frostdem_thermohydro::Simulation;
use frostdem_thermohydro::scene::{PackingSource, Scene, Scheme};
use std::path::PathBuf;
use std::time::Instant;

mod common;
use common::{median, pools, suction_of_every_element};

fn main() {
    let mut args = std::env::args().skip(1);
    let mut packing: Option<PathBuf> = None;
    let mut scene_file = PathBuf::from("fixtures/scenes/scale-1e6.toml");
    let mut segment = 5.0f64;
    let mut rounds = 10usize;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--packing" => packing = args.next().map(PathBuf::from),
            "--scene" => scene_file = args.next().map(PathBuf::from).expect("--scene FILE"),
            "--segment" => {
                segment = args
                    .next()
                    .and_then(|v| v.parse().ok())
                    .expect("--segment S")
            }
            "--rounds" => {
                rounds = args
                    .next()
                    .and_then(|v| v.parse().ok())
                    .expect("--rounds R")
            }
            "--bench" => {}
            other => panic!(
                "unknown argument {other}: --packing FILE [--scene FILE] [--segment S] [--rounds R]"
            ),
        }
    }
    // cargo runs benches in the package's directory; the scene path is the workspace's
    if scene_file.is_relative() && !scene_file.exists() {
        scene_file = PathBuf::from("../..").join(&scene_file);
    }
    let path = packing.expect("--packing FILE (a saved packing, e.g. the 10⁶ one)");
    let mut scene = Scene::from_file(&scene_file).expect("a readable scene");
    scene.time.scheme = Scheme::Explicit;
    scene.output.snapshot_min = vec![];
    scene.packing = PackingSource::Path(path.clone());
    let pk = frostdem_format::read_packing(&path).expect("a readable packing");
    let mut sim = Simulation::new(&scene, &pk).expect("a simulation");
    let n = sim.model.net.n;
    let pools = pools(&[1, 2]);
    let theta: Vec<f64> = (0..n)
        .map(|i| 0.2 + 0.1 * (i as f64 * 0.11).sin().abs())
        .collect();
    let mut suction = vec![0.0; n];
    // one segment of the simulation on pool k: (wall [s], sub-steps)
    let mut segment_on = |k: usize| -> (f64, u64) {
        let Simulation {
            model,
            state,
            stepper,
            ..
        } = &mut sim;
        let before = stepper.stats.substeps;
        let s = Instant::now();
        pools[k]
            .install(|| stepper.advance(model, state, segment))
            .expect("an explicit segment");
        (s.elapsed().as_secs_f64(), stepper.stats.substeps - before)
    };
    let mut loop_on = |k: usize| -> f64 {
        let s = Instant::now();
        pools[k].install(|| {
            for _ in 0..5 {
                suction_of_every_element(&mut suction, &theta);
            }
        });
        s.elapsed().as_secs_f64()
    };
    segment_on(1);
    segment_on(0);
    println!(
        "{n} elements, segments of {segment} s, {rounds} rounds (sub-step 2 t, loop 1 t, sub-step 1 t, loop 2 t, sub-step 1 t, loop 2 t, sub-step 2 t, loop 1 t)"
    );
    println!("round  sub-steps  sub-step 1 t / 2 t  loop 1 t / 2 t  sub-step ratio / loop ratio");
    let (mut r_sub, mut r_loop) = (Vec::new(), Vec::new());
    let (mut per1, mut per2) = (Vec::new(), Vec::new());
    for round in 0..rounds {
        let (a2, na2) = segment_on(1);
        let l1a = loop_on(0);
        let (a1, na1) = segment_on(0);
        let l2a = loop_on(1);
        let (b1, nb1) = segment_on(0);
        let l2b = loop_on(1);
        let (b2, nb2) = segment_on(1);
        let l1b = loop_on(0);
        assert!(
            na1 > 0 && na2 > 0 && nb1 > 0 && nb2 > 0,
            "a segment took no sub-step"
        );
        // wall time per sub-step on each pool (the water limit moves the count by one or so)
        let (p1, p2) = (
            (a1 + b1) / (na1 + nb1) as f64,
            (a2 + b2) / (na2 + nb2) as f64,
        );
        let sub = p1 / p2;
        let lp = (l1a + l1b) / (l2a + l2b);
        r_sub.push(sub);
        r_loop.push(lp);
        per1.push(p1);
        per2.push(p2);
        println!(
            "{round:5}  {:9}  {sub:18.3}  {lp:14.3}  {:.3}",
            na1 + na2 + nb1 + nb2,
            sub / lp
        );
    }
    assert!(suction.iter().all(|s| s.is_finite() && *s > 0.0));
    let ratios: Vec<f64> = r_sub.iter().zip(&r_loop).map(|(a, b)| a / b).collect();
    println!(
        "median: sub-step 1 t / 2 t {:.3} x, loop {:.3} x, sub-step / loop {:.3}; wall per sub-step 1 t {:.2} ms, 2 t {:.2} ms",
        median(&r_sub),
        median(&r_loop),
        median(&ratios),
        median(&per1) * 1e3,
        median(&per2) * 1e3
    );
}
