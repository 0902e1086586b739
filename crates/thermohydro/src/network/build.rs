//! Building the network's parts from a packing: roles, bulk volumes, contact conductances and
//! the CSR structure (assembled by [`Network::build`](super::Network::build)).

use super::{NetworkParams, Role, contact_radius};
use crate::error::{PackingError, SolverError};
use frostdem_format::PackingFile;

/// Top face of a box packing whose `column_height` is 0 or negative [m]: a face just above the
/// floor, so that the sample-height check names the faces of an empty column (an error naming
/// the plates) instead of the bulk volume becoming zero or negative.
const MIN_COLUMN_HEIGHT_M: f64 = 1e-300;

/// The role of every particle (bottom plate, top plate, or sample element k) and the packing
/// index of each sample element.
pub(super) fn roles(packing: &PackingFile, params: &NetworkParams) -> (Vec<Role>, Vec<u32>) {
    let np = packing.particles.len();
    let mut role = Vec::with_capacity(np);
    let mut particle = Vec::new();
    for (k, p) in packing.particles.iter().enumerate() {
        let z = p.center[2];
        let r = if params.bottom_below_m.is_some_and(|b| z < b) {
            Role::Bottom
        } else if params.top_above_m.is_some_and(|t| z > t) {
            Role::Top
        } else {
            particle.push(k as u32);
            Role::Sample((particle.len() - 1) as u32)
        };
        role.push(r);
    }
    (role, particle)
}

/// The sample's bulk volume shared among its elements in proportion to r³:
/// V_i = V_sample r_i³ / Σ r³, V_sample = A (z_top − z_bottom); returns (A [m²], z_bottom,
/// z_top [m], V_i [m³]).
pub(super) fn bulk_volumes(
    packing: &PackingFile,
    params: &NetworkParams,
    radius: &[f64],
) -> Result<(f64, f64, f64, Vec<f64>), SolverError> {
    let c = &packing.container;
    let (area, z_lo0, z_hi0) = match &c.cylinder {
        Some(cyl) => (
            std::f64::consts::PI * cyl.radius * cyl.radius,
            cyl.z_min,
            cyl.z_max,
        ),
        None => (
            c.box_size[0] * c.box_size[1],
            0.0,
            c.column_height.max(MIN_COLUMN_HEIGHT_M),
        ),
    };
    let z_bottom = params.bottom_below_m.unwrap_or(z_lo0);
    let z_top = params.top_above_m.unwrap_or(z_hi0);
    if !(z_top > z_bottom) {
        return Err(PackingError::EmptySample {
            bottom_m: z_bottom,
            top_m: z_top,
        }
        .into());
    }
    let v_sample = area * (z_top - z_bottom);
    let r3: f64 = radius.iter().map(|r| r * r * r).sum();
    let volume: Vec<f64> = radius.iter().map(|r| v_sample * r * r * r / r3).collect();

    Ok((area, z_bottom, z_top, volume))
}

/// The contact conductances of a packing: sample pairs and plate contacts.
pub(super) struct Conductances {
    pub(super) pair_i: Vec<u32>,
    pub(super) pair_j: Vec<u32>,
    /// h_p = k_s a_p per sample pair [W/K].
    pub(super) h: Vec<f64>,
    /// Σ h to the bottom plate per element [W/K].
    pub(super) hb_bottom: Vec<f64>,
    /// Σ h to the top plate per element [W/K].
    pub(super) hb_top: Vec<f64>,
    /// Contacts of each element (sample and plate).
    pub(super) degree: Vec<u32>,
    pub(super) from_force: usize,
    pub(super) floored: usize,
    pub(super) plate_contacts: usize,
}

/// h = k_s a for every contact that touches a sample element (a from [`contact_radius`]); the
/// sample pairs in increasing (i, j).
pub(super) fn conductances(
    packing: &PackingFile,
    params: &NetworkParams,
    role: &[Role],
    n: usize,
) -> Result<Conductances, SolverError> {
    let mut pair_i = Vec::new();
    let mut pair_j = Vec::new();
    let mut h = Vec::new();
    let mut hb_bottom = vec![0.0; n];
    let mut hb_top = vec![0.0; n];
    let mut degree = vec![0u32; n];
    let (mut from_force, mut floored, mut plate_contacts) = (0, 0, 0);
    for (k, ct) in packing.contacts.iter().enumerate() {
        let (ri, rj) = (role[ct.i as usize], role[ct.j as usize]);
        if !matches!(ri, Role::Sample(_)) && !matches!(rj, Role::Sample(_)) {
            continue;
        }
        let (a_r, b_r) = (
            packing.particles[ct.i as usize].radius,
            packing.particles[ct.j as usize].radius,
        );
        let Some((a, forced, was_floored)) = contact_radius(params, a_r, b_r, ct) else {
            return Err(PackingError::ContactWithoutForce {
                contact: k,
                i: ct.i,
                j: ct.j,
            }
            .into());
        };
        from_force += usize::from(forced);
        floored += usize::from(was_floored);
        let hc = params.solid_conductivity * a;
        match (ri, rj) {
            (Role::Sample(x), Role::Sample(y)) => {
                let (x, y) = if x < y { (x, y) } else { (y, x) };
                pair_i.push(x);
                pair_j.push(y);
                h.push(hc);
                degree[x as usize] += 1;
                degree[y as usize] += 1;
            }
            (Role::Sample(x), other) | (other, Role::Sample(x)) => {
                plate_contacts += 1;
                degree[x as usize] += 1;
                match other {
                    Role::Bottom => hb_bottom[x as usize] += hc,
                    _ => hb_top[x as usize] += hc,
                }
            }
            _ => unreachable!(),
        }
    }
    // The pairs in increasing (first, second) end: a packing's sorted contacts (every
    // generated or imported one) give them so; others are ordered here, so that the pairs with
    // their first end in a run of elements are one run of pairs (`water::PairParts`).
    let sorted = (1..pair_i.len()).all(|p| (pair_i[p - 1], pair_j[p - 1]) < (pair_i[p], pair_j[p]));
    if !sorted {
        let mut order: Vec<usize> = (0..pair_i.len()).collect();
        order.sort_unstable_by_key(|&p| (pair_i[p], pair_j[p]));
        pair_i = order.iter().map(|&p| pair_i[p]).collect();
        pair_j = order.iter().map(|&p| pair_j[p]).collect();
        h = order.iter().map(|&p| h[p]).collect();
    }
    Ok(Conductances {
        pair_i,
        pair_j,
        h,
        hb_bottom,
        hb_top,
        degree,
        from_force,
        floored,
        plate_contacts,
    })
}

/// The CSR structure of the pair graph (counting sort by row, columns of each row increasing):
/// (row_ptr, col, csr_pair) with csr_pair[k] the pair of entry k.
pub(super) fn csr(n: usize, pair_i: &[u32], pair_j: &[u32]) -> (Vec<u32>, Vec<u32>, Vec<u32>) {
    let mut row_ptr = vec![0u32; n + 1];
    for p in 0..pair_i.len() {
        row_ptr[pair_i[p] as usize + 1] += 1;
        row_ptr[pair_j[p] as usize + 1] += 1;
    }
    for i in 0..n {
        row_ptr[i + 1] += row_ptr[i];
    }
    let nnz = row_ptr[n] as usize;
    let mut col = vec![0u32; nnz];
    let mut csr_pair = vec![0u32; nnz];
    let mut fill = row_ptr.clone();
    for p in 0..pair_i.len() {
        let (i, j) = (pair_i[p] as usize, pair_j[p] as usize);
        col[fill[i] as usize] = j as u32;
        csr_pair[fill[i] as usize] = p as u32;
        fill[i] += 1;
        col[fill[j] as usize] = i as u32;
        csr_pair[fill[j] as usize] = p as u32;
        fill[j] += 1;
    }
    // Columns of each row in increasing order (the Gauss–Seidel sweeps split rows there).
    let mut entries: Vec<(u32, u32)> = Vec::new();
    for i in 0..n {
        let (a, b) = (row_ptr[i] as usize, row_ptr[i + 1] as usize);
        entries.clear();
        entries.extend(
            col[a..b]
                .iter()
                .copied()
                .zip(csr_pair[a..b].iter().copied()),
        );
        entries.sort_unstable();
        for (k, &(c, p)) in entries.iter().enumerate() {
            col[a + k] = c;
            csr_pair[a + k] = p;
        }
    }
    (row_ptr, col, csr_pair)
}
