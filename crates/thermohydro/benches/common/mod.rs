//! What the thermohydro benches share.

/// The median of `v` (the upper one of an even count).
pub fn median(v: &[f64]) -> f64 {
    let mut w = v.to_vec();
    w.sort_by(f64::total_cmp);
    w[w.len() / 2]
}

/// One rayon pool per entry of `threads`, of that many threads.
pub fn pools(threads: &[usize]) -> Vec<rayon::ThreadPool> {
    threads
        .iter()
        .map(|&k| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(k)
                .build()
                .expect("a thread pool")
        })
        .collect()
}

/// The inverted Fredlund–Xing suction (θ_s = 0.45, a = 2·10⁴ Pa, n = 1.5, m = 1) of every
/// element's θ into `out`, in blocks of 2,048 on the current rayon pool: two powers and an
/// exponential per element, a compute-bound loop.
pub fn suction_of_every_element(out: &mut [f64], theta: &[f64]) {
    use frostdem_thermohydro::retention::fredlund_xing_suction;
    use rayon::prelude::*;
    out.par_chunks_mut(2048).enumerate().for_each(|(b, out)| {
        for (o, x) in out.iter_mut().enumerate() {
            *x = fredlund_xing_suction(0.45, 2.0e4, 1.5, 1.0, theta[b * 2048 + o]).0;
        }
    });
}
