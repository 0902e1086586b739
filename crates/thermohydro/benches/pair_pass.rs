//! Strong scaling, 1 → 2 threads, of the explicit sub-step's water pair pass against the
//! machine's memory bandwidth and a compute-bound loop, measured side by side in one process.
//!
//! cargo bench -p frostdem-thermohydro --bench pair_pass -- --packing FILE [--reps N]
//!
//! On the network of `FILE` with the paper's plates (sample between z = 0.01 and 0.16 m) and a
//! synthetic migrating state (every element migrating, heads φ_i = −10 z_i + 0.01 sin(0.37 i)
//! [m], half-conductances 0.5 + 0.3 |sin(97 z_i)|, T_i = 1 − 50 z_i [°C], nothing pore-full),
//! each repetition runs, on a rayon pool of one thread and then on one of two:
//!
//! - `read`: the sum of a 400 MB array of f64 in blocks of 2¹⁶ (the streaming bandwidth);
//! - `suction`: the inverted Fredlund–Xing suction of every element (two powers and an
//!   exponential each, `retention::fredlund_xing_suction`; compute-bound);
//! - `parted pass`: `Migration::pass_parts` with advection and conduction (the explicit
//!   sub-step's pass from 5 · 10⁵ elements on several threads), on `PairParts` of as many
//!   parts as threads;
//! - on one thread only, `serial pass`: `Migration::pass`, the pair loop that a one-thread
//!   run's sub-step uses;
//! - on one thread only, `closure`: the phase-change closure of every element (the paper's
//!   material, W = θ_0, T_i = 1 − 50 z_i [°C], e_i on the freezing curve, so that the upper
//!   elements are on the curve and the lower ones all liquid) with dT/de
//!   (`phase_change::equilibrate`, what the implicit scheme needs) and without it
//!   (`equilibrate_state`, the explicit sub-step's), one after the other.
//!
//! Prints the median time of each over the repetitions (default 20), the ratio 2 / 1 threads,
//! the parted pass on two threads against the serial one and the closure without dT/de against
//! the one with it, and checks that all three passes give the same bits, and both closures.

use frostdem_thermohydro::model::Material;
use frostdem_thermohydro::network::{Network, NetworkParams};
use frostdem_thermohydro::phase_change::{equilibrate, equilibrate_state};
use frostdem_thermohydro::water::flux::{Conduction, Migration, PairParts};
use rayon::prelude::*;
use std::path::PathBuf;
use std::time::Instant;

mod common;
use common::{median, pools, suction_of_every_element};

/// Bytes of the streaming read: 400 MB, far beyond the caches.
const READ_BYTES: usize = 400_000_000;

fn main() {
    let mut args = std::env::args().skip(1);
    let mut packing: Option<PathBuf> = None;
    let mut reps = 20usize;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--packing" => packing = args.next().map(PathBuf::from),
            "--reps" => reps = args.next().and_then(|v| v.parse().ok()).expect("--reps N"),
            "--bench" => {}
            other => panic!("unknown argument {other}: --packing FILE [--reps N]"),
        }
    }
    let path = packing.expect("--packing FILE (a saved packing, e.g. the 10⁶ one)");
    let pk = frostdem_format::read_packing(&path).expect("a readable packing");
    let params = NetworkParams {
        bottom_below_m: Some(0.01),
        top_above_m: Some(0.16),
        ..NetworkParams::default()
    };
    let net = Network::build(&pk, &params).expect("a network");
    let n = net.n;
    let mut mig = Migration::new(n, net.g.len());
    let mut t = vec![0.0; n];
    let mut theta = vec![0.0; n];
    for i in 0..n {
        let z = net.center[i][2];
        mig.active[i] = true;
        mig.half[i] = 0.5 + 0.3 * (z * 97.0).sin().abs();
        mig.phi[i] = -10.0 * z + 0.01 * (i as f64 * 0.37).sin();
        t[i] = 1.0 - 50.0 * z;
        theta[i] = 0.2 + 0.1 * (i as f64 * 0.11).sin().abs();
    }
    // the closure's state: on the freezing curve at T_i (all liquid above its onset)
    let m = Material::from_scene(&frostdem_thermohydro::scene::Scene::paper(-7.0));
    let w = m.theta0;
    let (mut e, mut th) = (vec![0.0; n], vec![0.0; n]);
    for i in 0..n {
        let u = m.curve.unfrozen(t[i], w).0.min(w);
        let c_v = m.c_dry + m.c_ice_eq * w + (m.c_liq - m.c_ice_eq) * u;
        (e[i], th[i]) = (c_v * t[i] - m.latent * (w - u), u);
    }
    let f = frostdem_thermohydro::phase_change::relaxation_factor(m.k_ph, 0.5);
    let (mut closed, mut closed_state) = (vec![(0.0, 0.0); n], vec![(0.0, 0.0); n]);
    let (mut slope_times, mut state_times) = (Vec::new(), Vec::new());
    let big = vec![1.0f64; READ_BYTES / 8];
    let mut suction = vec![0.0; n];
    let threads = [1usize, 2];
    let pools = pools(&threads);
    let parts: Vec<PairParts> = threads.iter().map(|&k| PairParts::new(&net, k)).collect();
    let mut rates = vec![(vec![0.0; n], vec![0.0; n]); 2];
    // [what][threads]: read, suction, pair pass
    let mut times = vec![vec![Vec::new(); 2]; 3];
    let (mut serial, mut serial_times) = ((vec![0.0; n], vec![0.0; n]), Vec::new());
    for _ in 0..reps {
        for (k, pool) in pools.iter().enumerate() {
            pool.install(|| {
                let s = Instant::now();
                let sum: f64 = big.par_chunks(1 << 16).map(|c| c.iter().sum::<f64>()).sum();
                times[0][k].push(s.elapsed().as_secs_f64());
                assert_eq!(sum, big.len() as f64);

                let s = Instant::now();
                suction_of_every_element(&mut suction, &theta);
                times[1][k].push(s.elapsed().as_secs_f64());

                let (rw, re) = &mut rates[k];
                let conduct = Some(Conduction {
                    h: &net.h,
                    kfr: None,
                });
                let s = Instant::now();
                mig.pass_parts(&net, &parts[k], 1e-9, &t, Some(4.18e6), conduct, rw, re);
                times[2][k].push(s.elapsed().as_secs_f64());
                if k == 0 {
                    let conduct = Some(Conduction {
                        h: &net.h,
                        kfr: None,
                    });
                    let (rw, re) = (&mut serial.0, &mut serial.1);
                    let s = Instant::now();
                    mig.pass(&net, 1e-9, &t, Some(4.18e6), conduct, rw, re);
                    serial_times.push(s.elapsed().as_secs_f64());

                    let s = Instant::now();
                    for i in 0..n {
                        let c = equilibrate(&m, e[i], w, th[i], f, th[i]);
                        closed[i] = (c.theta_l, c.t + c.dt_de);
                    }
                    slope_times.push(s.elapsed().as_secs_f64());
                    let s = Instant::now();
                    for i in 0..n {
                        let c = equilibrate_state(&m, e[i], w, th[i], f, th[i]);
                        closed_state[i] = (c.theta_l, c.t);
                    }
                    state_times.push(s.elapsed().as_secs_f64());
                }
            });
        }
    }
    let same = (0..n).all(|i| {
        rates[0].0[i].to_bits() == rates[1].0[i].to_bits()
            && rates[0].1[i].to_bits() == rates[1].1[i].to_bits()
    });
    let serial_same = (0..n).all(|i| {
        rates[1].0[i].to_bits() == serial.0[i].to_bits()
            && rates[1].1[i].to_bits() == serial.1[i].to_bits()
    });
    assert!(
        same && serial_same,
        "the parted pass gave other bits than the pair loop"
    );
    assert!(suction.iter().all(|s| s.is_finite() && *s > 0.0));
    // the same θ_l and T with and without the slope (T + dT/de is T itself only if dT/de = 0)
    let same_closure = (0..n).all(|i| {
        let c = equilibrate(&m, e[i], w, th[i], f, th[i]);
        closed_state[i] == (c.theta_l, c.t) && closed[i] == (c.theta_l, c.t + c.dt_de)
    });
    assert!(same_closure, "the closure without dT/de gave another state");
    let frozen = th.iter().filter(|&&x| x < w).count();
    println!(
        "{n} elements, {} pairs, {reps} repetitions (1 thread, then 2, in turn)",
        net.g.len()
    );
    for (w, name) in ["read 400 MB", "suction", "parted pass"].iter().enumerate() {
        let (a, b) = (median(&times[w][0]), median(&times[w][1]));
        let extra = if w == 0 {
            format!(
                ", {:.1} / {:.1} GB/s",
                READ_BYTES as f64 / a * 1e-9,
                READ_BYTES as f64 / b * 1e-9
            )
        } else {
            String::new()
        };
        println!(
            "{name:12} 1 thread {:8.2} ms  2 threads {:8.2} ms  ratio 2/1 {:.3} ({:.2} x){extra}",
            a * 1e3,
            b * 1e3,
            b / a,
            a / b
        );
    }
    let (a, b) = (median(&serial_times), median(&times[2][1]));
    println!(
        "serial pass  1 thread {:8.2} ms  (the parted pass on 2 threads / it: {:.3}, {:.2} x)",
        a * 1e3,
        b / a,
        a / b
    );
    let (a, b) = (median(&slope_times), median(&state_times));
    println!(
        "closure      1 thread {:8.2} ms with dT/de, {:8.2} ms without ({:.3}); {frozen} of {n} elements on the curve",
        a * 1e3,
        b * 1e3,
        b / a
    );
}
