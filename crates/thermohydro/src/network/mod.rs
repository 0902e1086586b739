//! The contact network, built once per run (MODEL §4): sample elements, their equivalent volumes,
//! Hertz contact conductances, plate couplings, CSR adjacency and the virtual steady
//! conductivity test.
//!
//! - Equivalent volumes: the sample's bulk volume is the cross-section times the height between
//!   the plates; the cross-section is the packing's cylinder (π R²) or, for packings without a
//!   cylinder (synthetic chains and lattices), the container box (x · y). Without a bottom
//!   (top) plate the sample starts (ends) at the cylinder's z_min (z_max), or 0 (the column
//!   height) without a cylinder. V_i = V_sample r_i³ / Σ_k r_k³, so Σ V_i = V_sample.
//! - Contact radius: a_ij = (3 F_n R*/(4E*))^(1/3) where the contact holds a normal force, else
//!   a_ij = sqrt(R* max(δ_ij, 0)); never below a_min = factor · R*. R* = r_i r_j/(r_i + r_j).
//! - Conductance h_ij = f · k_s a_ij [W/K], k_s from Maxwell–Eucken (Eq. 10 solved for k_1),
//!   f = 1 (`hertz-paper`) or f = K/k_eff,Hertz (`hertz-calibrated`).
//! - Water transport factor G_ij = h_ij/K [m].

use crate::error::{PackingError, SolverError};
use crate::linalg::{CgInfo, CgParams, CgWork, LaplacianSystem, cg_in_place};
use crate::scene::{ConductanceMode, ContactRadius, Scene};
use frostdem_format::PackingFile;

mod build;

/// Parameters of the network build (plain struct; [`NetworkParams::from_scene`] fills it).
#[derive(Clone, Debug, PartialEq)]
pub struct NetworkParams {
    /// Bottom plate: particles with centre z below this [m]; None = no bottom plate.
    pub bottom_below_m: Option<f64>,
    /// Top plate: particles with centre z above this [m]; None = no top plate.
    pub top_above_m: Option<f64>,
    /// Bulk conductivity K [W/(m·K)] (calibration target, and G = h/K); default 1.32.
    pub conductivity: f64,
    /// Contact conductivity k_s [W/(m·K)]; default Maxwell–Eucken of the defaults ≈ 2.148.
    pub solid_conductivity: f64,
    /// Effective modulus E* [Pa]; default 1e8.
    pub effective_modulus: f64,
    /// a_min / R* [-]; default 0.05.
    pub min_radius_factor: f64,
    /// Scaling mode; default `hertz-calibrated`.
    pub mode: ConductanceMode,
    /// Contact radius source; default `auto`.
    pub contact_radius: ContactRadius,
    /// Accept isolated sample particles; default false.
    pub allow_isolated: bool,
    /// CG parameters of the virtual conductivity test; default tol 1e-12, max_iter 20000.
    pub cg: CgParams,
}

impl Default for NetworkParams {
    fn default() -> Self {
        NetworkParams::from_scene(&Scene::paper(-7.0))
    }
}

impl NetworkParams {
    /// The network parameters of a scene.
    pub fn from_scene(scene: &Scene) -> Self {
        let h = &scene.heat;
        NetworkParams {
            bottom_below_m: scene.plates.bottom.as_ref().map(|p| p.height_m),
            top_above_m: scene.plates.top.as_ref().map(|p| p.height_m),
            conductivity: h.conductivity,
            solid_conductivity: maxwell_eucken_solid(
                h.conductivity,
                h.air_conductivity,
                h.air_fraction,
            ),
            effective_modulus: h.effective_modulus_pa,
            min_radius_factor: h.min_contact_radius_factor,
            mode: h.conductance,
            contact_radius: h.contact_radius,
            allow_isolated: h.allow_isolated,
            cg: NETWORK_CG,
        }
    }
}

/// CG parameters of the virtual conductivity test's steady solve: relative tolerance 1e-12,
/// 20,000 iterations, Jacobi (the test needs k_eff to far more digits than a time step needs
/// its Newton corrections).
pub const NETWORK_CG: CgParams = CgParams {
    tol: 1e-12,
    max_iter: 20000,
    precond: crate::linalg::Preconditioner::Jacobi,
};

/// Solid conductivity k_1 [W/(m·K)] from Maxwell–Eucken (Eq. 10) given the measured K, the minor
/// phase conductivity k_2 and its volume ratio v_2 (v_1 = 1 − v_2):
/// K = (k_1 v_1 + k_2 v_2 · 3k_1/(2k_1 + k_2)) / (v_1 + v_2 · 3k_1/(2k_1 + k_2)), which is the
/// quadratic 2 v_1 k_1² + (v_1 k_2 + 3 v_2 k_2 − 2 K v_1 − 3 K v_2) k_1 − K v_1 k_2 = 0 (positive root).
pub fn maxwell_eucken_solid(k: f64, k2: f64, v2: f64) -> f64 {
    let v1 = 1.0 - v2;
    let a = 2.0 * v1;
    let b = v1 * k2 + 3.0 * v2 * k2 - 2.0 * k * v1 - 3.0 * k * v2;
    let c = -k * v1 * k2;
    (-b + (b * b - 4.0 * a * c).sqrt()) / (2.0 * a)
}

/// [`contact_radius`] of every contact of a packing, in the packing's order [m] (NaN where the
/// source is `force` and the contact has none).
pub fn contact_radii(packing: &frostdem_format::PackingFile, params: &NetworkParams) -> Vec<f64> {
    packing
        .contacts
        .iter()
        .map(|c| {
            let (ri, rj) = (
                packing.particles[c.i as usize].radius,
                packing.particles[c.j as usize].radius,
            );
            contact_radius(params, ri, rj, c).map_or(f64::NAN, |(a, _, _)| a)
        })
        .collect()
}

/// Contact radius a_ij [m] of contact `ct` between spheres of radii `ri`, `rj` [m] (MODEL §4):
/// a = (3 F_n R*/(4E*))^(1/3) where the contact holds a normal force (and the source is `auto`
/// or `force`), a = R* with the source `uniform`, else a = sqrt(R* max(δ, 0)); raised to a_min = `min_radius_factor` · R*,
/// R* = r_i r_j/(r_i + r_j). Returns `(a, from force, raised to a_min)`, or `None` if the
/// source is `force` and the contact has no force.
pub fn contact_radius(
    params: &NetworkParams,
    ri: f64,
    rj: f64,
    ct: &frostdem_format::Contact,
) -> Option<(f64, bool, bool)> {
    let rstar = ri * rj / (ri + rj);
    let (a, forced) = match (params.contact_radius, ct.normal_force) {
        (ContactRadius::Auto | ContactRadius::Force, Some(f)) => (
            (3.0 * f * rstar / (4.0 * params.effective_modulus)).cbrt(),
            true,
        ),
        (ContactRadius::Force, None) => return None,
        (ContactRadius::Uniform, _) => (rstar, false),
        _ => ((rstar * ct.overlap.max(0.0)).sqrt(), false),
    };
    let amin = params.min_radius_factor * rstar;
    Some(if a < amin {
        (amin, forced, true)
    } else {
        (a, forced, false)
    })
}

/// What a particle is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// Sample element with this index.
    Sample(u32),
    /// Bottom plate particle.
    Bottom,
    /// Top plate particle.
    Top,
}

/// Result of the virtual steady conductivity test.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct KEffTest {
    /// k_eff = q L/(A ΔT) [W/(m·K)].
    pub k_eff: f64,
    /// Heat flow q through the hot band [W] at ΔT = 1 K.
    pub flux_w: f64,
    /// Distance L between the mean heights of the two bands [m].
    pub length_m: f64,
    /// Cross-section A [m²].
    pub area_m2: f64,
    /// Elements held at 1 K (bottom band) and 0 K (top band).
    pub n_bottom: usize,
    /// Elements in the top band.
    pub n_top: usize,
    /// CG statistics.
    pub cg: CgInfo,
}

/// Distribution of the contact conductances (for `frostdem stats`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ConductanceSummary {
    /// Internal contacts.
    pub contacts: usize,
    /// Sample–plate contacts.
    pub plate_contacts: usize,
    /// Minimum h [W/K].
    pub min_w_per_k: f64,
    /// Median h [W/K].
    pub median_w_per_k: f64,
    /// Maximum h [W/K].
    pub max_w_per_k: f64,
    /// Mean coordination number of the sample elements (internal + plate contacts).
    pub mean_coordination: f64,
    /// Contacts whose radius came from a force.
    pub from_force: usize,
    /// Contacts whose radius was raised to a_min.
    pub floored: usize,
}

/// The contact network of a packing.
#[derive(Clone, Debug)]
pub struct Network {
    /// Number of sample elements.
    pub n: usize,
    /// Role of every packing particle.
    pub role: Vec<Role>,
    /// Packing index of each sample element.
    pub particle: Vec<u32>,
    /// Centre of each sample element [m].
    pub center: Vec<[f64; 3]>,
    /// Radius of each sample element [m].
    pub radius: Vec<f64>,
    /// Equivalent volume V_i [m³].
    pub volume: Vec<f64>,
    /// First element of each internal pair (i < j, sample indices); the pairs are in
    /// increasing (i, j).
    pub pair_i: Vec<u32>,
    /// Second element of each internal pair.
    pub pair_j: Vec<u32>,
    /// Conductance h_p [W/K] of each internal pair (as used: scaled).
    pub h: Vec<f64>,
    /// Water transport factor G_p = h_p/K [m].
    pub g: Vec<f64>,
    /// CSR row pointers over sample elements.
    pub row_ptr: Vec<u32>,
    /// CSR neighbour of each entry.
    pub col: Vec<u32>,
    /// CSR entry → pair index.
    pub csr_pair: Vec<u32>,
    /// Σ conductance [W/K] of each element to the bottom plate.
    pub hb_bottom: Vec<f64>,
    /// Σ conductance [W/K] of each element to the top plate.
    pub hb_top: Vec<f64>,
    /// Cross-section [m²].
    pub area: f64,
    /// Bottom face of the sample [m] (origin of reported heights).
    pub z_bottom: f64,
    /// Top face of the sample [m].
    pub z_top: f64,
    /// Contact conductivity k_s [W/(m·K)].
    pub solid_conductivity: f64,
    /// Conductivity K [W/(m·K)] used for G = h/K.
    pub conductivity: f64,
    /// k_eff of the unscaled Hertz network [W/(m·K)] (NaN if the test could not run).
    pub k_eff_hertz: f64,
    /// Scaling factor applied to all conductances.
    pub factor: f64,
    /// The virtual test of the unscaled network, if it ran.
    pub k_eff_test: Option<KEffTest>,
    /// Number of contacts whose radius came from a force.
    pub from_force: usize,
    /// Number raised to a_min.
    pub floored: usize,
    /// Plate contacts.
    pub plate_contacts: usize,
}

impl Network {
    /// Builds the network. Fails if there is no sample element, if a sample particle has no
    /// contact (unless allowed), or if `hertz-calibrated` cannot run its virtual test.
    pub fn build(packing: &PackingFile, params: &NetworkParams) -> Result<Network, SolverError> {
        let (role, particle) = build::roles(packing, params);
        let np = packing.particles.len();
        let n = particle.len();
        if n == 0 {
            return Err(PackingError::NoSample {
                particles: np,
                bottom_below_m: params.bottom_below_m,
                top_above_m: params.top_above_m,
            }
            .into());
        }
        let center: Vec<[f64; 3]> = particle
            .iter()
            .map(|&k| packing.particles[k as usize].center)
            .collect();
        let radius: Vec<f64> = particle
            .iter()
            .map(|&k| packing.particles[k as usize].radius)
            .collect();
        let (area, z_bottom, z_top, volume) = build::bulk_volumes(packing, params, &radius)?;
        let c = build::conductances(packing, params, &role, n)?;
        if let (false, Some(i)) = (params.allow_isolated, c.degree.iter().position(|&d| d == 0)) {
            return Err(SolverError::IsolatedParticle {
                particle: particle[i] as usize,
                center: center[i],
            });
        }
        let (row_ptr, col, csr_pair) = build::csr(n, &c.pair_i, &c.pair_j);
        let g = vec![0.0; c.h.len()];
        let mut net = Network {
            n,
            role,
            particle,
            center,
            radius,
            volume,
            pair_i: c.pair_i,
            pair_j: c.pair_j,
            h: c.h,
            g,
            row_ptr,
            col,
            csr_pair,
            hb_bottom: c.hb_bottom,
            hb_top: c.hb_top,
            area,
            z_bottom,
            z_top,
            solid_conductivity: params.solid_conductivity,
            conductivity: params.conductivity,
            k_eff_hertz: f64::NAN,
            factor: 1.0,
            k_eff_test: None,
            from_force: c.from_force,
            floored: c.floored,
            plate_contacts: c.plate_contacts,
        };
        net.calibrate(params)?;
        Ok(net)
    }

    /// The virtual conductivity test on the Hertz conductances, then with `hertz-calibrated` the
    /// factor that makes k_eff = K applied to every conductance; G = h/K.
    fn calibrate(&mut self, params: &NetworkParams) -> Result<(), SolverError> {
        let net = self;
        let test = effective_conductivity(net, &net.h, &params.cg);
        match (&test, params.mode) {
            (Ok(t), _) if t.k_eff > 0.0 && t.k_eff.is_finite() => {
                net.k_eff_hertz = t.k_eff;
                if params.mode == ConductanceMode::HertzCalibrated {
                    net.factor = params.conductivity / t.k_eff;
                }
            }
            (Ok(t), ConductanceMode::HertzCalibrated) => {
                return Err(SolverError::Calibration(format!(
                    "k_eff = {} W/(m·K): the bands are not connected through the network; use heat.conductance = \"hertz-paper\"",
                    t.k_eff
                )));
            }
            (Err(e), ConductanceMode::HertzCalibrated) => {
                return Err(SolverError::Calibration(format!(
                    "{e}; use heat.conductance = \"hertz-paper\""
                )));
            }
            _ => {}
        }
        net.k_eff_test = test.ok();
        if net.factor != 1.0 {
            let f = net.factor;
            net.h.iter_mut().for_each(|x| *x *= f);
            net.hb_bottom.iter_mut().for_each(|x| *x *= f);
            net.hb_top.iter_mut().for_each(|x| *x *= f);
        }
        net.g = net.h.iter().map(|x| x / params.conductivity).collect();
        Ok(())
    }

    /// The network of the same sample on a moved packing (MODEL §11): the particles of
    /// `packing` in the order of the packing this network was built from, each keeping its
    /// role (a plate particle stays a plate particle however far it moved); centres and radii
    /// from `packing`; the conductances h = f k_s a of its contacts (a from [`contact_radius`],
    /// f this network's scaling factor, not calibrated anew), G = h/K, the CSR structure and
    /// the plate sums rebuilt. The equivalent volumes V_i, the cross-section and the faces are
    /// this network's: the solver's state is per reference volume and carries over unchanged.
    /// Fails as [`Network::build`] does on a particle count that differs, a contact without
    /// the force its source needs, or an isolated element.
    pub fn rebuilt(
        &self,
        packing: &PackingFile,
        params: &NetworkParams,
    ) -> Result<Network, SolverError> {
        if packing.particles.len() != self.role.len() {
            return Err(SolverError::Mechanics(format!(
                "the moved packing has {} particles, the run's {}",
                packing.particles.len(),
                self.role.len()
            )));
        }
        let n = self.n;
        let c = build::conductances(packing, params, &self.role, n)?;
        let center: Vec<[f64; 3]> = self
            .particle
            .iter()
            .map(|&k| packing.particles[k as usize].center)
            .collect();
        if let (false, Some(i)) = (params.allow_isolated, c.degree.iter().position(|&d| d == 0)) {
            return Err(SolverError::IsolatedParticle {
                particle: self.particle[i] as usize,
                center: center[i],
            });
        }
        let (row_ptr, col, csr_pair) = build::csr(n, &c.pair_i, &c.pair_j);
        let f = self.factor;
        let scale = |v: Vec<f64>| -> Vec<f64> {
            if f == 1.0 {
                v
            } else {
                v.into_iter().map(|x| x * f).collect()
            }
        };
        let h = scale(c.h);
        let g = h.iter().map(|x| x / self.conductivity).collect();
        Ok(Network {
            center,
            radius: self
                .particle
                .iter()
                .map(|&k| packing.particles[k as usize].radius)
                .collect(),
            pair_i: c.pair_i,
            pair_j: c.pair_j,
            h,
            g,
            row_ptr,
            col,
            csr_pair,
            hb_bottom: scale(c.hb_bottom),
            hb_top: scale(c.hb_top),
            from_force: c.from_force,
            floored: c.floored,
            plate_contacts: c.plate_contacts,
            ..self.clone()
        })
    }

    /// Conductivity of the network as used [W/(m·K)]: k_eff,Hertz × factor.
    pub fn k_eff(&self) -> f64 {
        self.k_eff_hertz * self.factor
    }

    /// Height of element i above the sample's bottom face [m].
    #[inline]
    pub fn height(&self, i: usize) -> f64 {
        self.center[i][2] - self.z_bottom
    }

    /// Conductance distribution (as used) and coordination.
    pub fn conductance_summary(&self) -> ConductanceSummary {
        let mut hs = self.h.clone();
        hs.sort_by(|a, b| a.total_cmp(b));
        let pick = |q: f64| {
            if hs.is_empty() {
                f64::NAN
            } else {
                hs[((hs.len() - 1) as f64 * q).round() as usize]
            }
        };
        ConductanceSummary {
            contacts: self.h.len(),
            plate_contacts: self.plate_contacts,
            min_w_per_k: pick(0.0),
            median_w_per_k: pick(0.5),
            max_w_per_k: pick(1.0),
            mean_coordination: (2 * self.h.len() + self.plate_contacts) as f64 / self.n as f64,
            from_force: self.from_force,
            floored: self.floored,
        }
    }
}

/// Virtual steady conductivity test on the sample elements with conductances `h` (one per
/// internal pair of `net`): the elements within one mean radius of the lowest (highest) sample
/// centre are held at 1 K (0 K), the steady temperature of the others is solved (CG), and
/// k_eff = q L/(A ΔT) with q the heat flow leaving the hot band, L the distance between the two
/// bands' mean heights and A the cross-section. For a simple cubic lattice of spacing d with
/// conductance h per bond this is exactly h/d.
pub fn effective_conductivity(
    net: &Network,
    h: &[f64],
    cg: &CgParams,
) -> Result<KEffTest, SolverError> {
    steady_test(net, h, cg).map(|(t, _)| t)
}

/// Local conductivity profile of the network [W/(m·K)]: the virtual steady test of
/// [`effective_conductivity`] (bottom band 1 K, top band 0 K), then, for each height interval
/// `[edges[s], edges[s+1])`, k_s = −q / (A g_s) with q the heat flow through the column, A the
/// cross-section and g_s the least-squares slope dT/dz of the free elements whose centre lies in
/// the interval (in steady state the same q crosses every level, so k_s is the conductivity
/// the slab would need to carry it with its own gradient; the harmonic mean of the k_s over equal
/// slabs is ≈ k_eff). NaN for an interval with fewer than two free elements or no gradient.
pub fn conductivity_profile(
    net: &Network,
    h: &[f64],
    cg: &CgParams,
    edges: &[f64],
) -> Result<Vec<f64>, SolverError> {
    let (test, temp) = steady_test(net, h, cg)?;
    let ns = edges.len().saturating_sub(1);
    // Σ1, Σz, ΣT, Σz², ΣzT per interval.
    let mut acc = vec![[0.0f64; 5]; ns];
    for (&t, c) in temp.iter().zip(&net.center) {
        let Some(t) = t else { continue };
        let z = c[2];
        let Some(s) = (0..ns).find(|&s| z >= edges[s] && z < edges[s + 1]) else {
            continue;
        };
        let a = &mut acc[s];
        a[0] += 1.0;
        a[1] += z;
        a[2] += t;
        a[3] += z * z;
        a[4] += z * t;
    }
    Ok(acc
        .iter()
        .map(|a| {
            let n = a[0];
            let var = a[3] - a[1] * a[1] / n.max(1.0);
            if n < 2.0 || var <= 0.0 {
                return f64::NAN;
            }
            let slope = (a[4] - a[1] * a[2] / n) / var;
            if slope < 0.0 {
                -test.flux_w / (test.area_m2 * slope)
            } else {
                f64::NAN
            }
        })
        .collect())
}

/// The virtual steady test: its result and the temperature of each sample element (`None` for
/// the elements of the two held bands).
fn steady_test(
    net: &Network,
    h: &[f64],
    cg: &CgParams,
) -> Result<(KEffTest, Vec<Option<f64>>), SolverError> {
    let n = net.n;
    let zmin = net
        .center
        .iter()
        .map(|c| c[2])
        .fold(f64::INFINITY, f64::min);
    let zmax = net
        .center
        .iter()
        .map(|c| c[2])
        .fold(f64::NEG_INFINITY, f64::max);
    let rmean = net.radius.iter().sum::<f64>() / n as f64;
    // band: 1 = hot (bottom), 2 = cold (top), 0 = free
    let band: Vec<u8> = net
        .center
        .iter()
        .map(|c| {
            if c[2] < zmin + rmean {
                1
            } else if c[2] > zmax - rmean {
                2
            } else {
                0
            }
        })
        .collect();
    let n_bottom = band.iter().filter(|&&b| b == 1).count();
    let n_top = band.iter().filter(|&&b| b == 2).count();
    if n_bottom == 0 || n_top == 0 || zmax - zmin < 2.0 * rmean {
        return Err(SolverError::Calibration(format!(
            "the sample ({n} elements, heights {zmin:.4}..{zmax:.4} m) is too thin for two separate bands"
        )));
    }
    let fixed_t = |i: usize| if band[i] == 1 { 1.0 } else { 0.0 };
    let free: Vec<bool> = band.iter().map(|&b| b == 0).collect();
    let mut b = vec![0.0; n];
    for p in 0..h.len() {
        let (i, j) = (net.pair_i[p] as usize, net.pair_j[p] as usize);
        if free[i] && !free[j] {
            b[i] += h[p] * fixed_t(j);
        }
        if free[j] && !free[i] {
            b[j] += h[p] * fixed_t(i);
        }
    }
    let diag = vec![0.0; n];
    let mut coef = vec![0.0; net.col.len()];
    crate::linalg::scatter_pairs(h, &net.csr_pair, &mut coef);
    let sys = LaplacianSystem {
        diag: &diag,
        coef: &coef,
        row_ptr: &net.row_ptr,
        col: &net.col,
        free: Some(&free),
    };
    let mut x = vec![0.0; n];
    let mut work = CgWork::new(n);
    let info = cg_in_place(&sys, &b, &mut x, cg, &mut work)?;
    let temp = |i: usize| if free[i] { x[i] } else { fixed_t(i) };
    let mut q = 0.0;
    for p in 0..h.len() {
        let (i, j) = (net.pair_i[p] as usize, net.pair_j[p] as usize);
        if band[i] == 1 && band[j] != 1 {
            q += h[p] * (1.0 - temp(j));
        }
        if band[j] == 1 && band[i] != 1 {
            q += h[p] * (1.0 - temp(i));
        }
    }
    let mean_z = |k: u8| {
        let (s, c) = net
            .center
            .iter()
            .zip(&band)
            .filter(|(_, b)| **b == k)
            .fold((0.0, 0usize), |(s, c), (x, _)| (s + x[2], c + 1));
        s / c as f64
    };
    let length = mean_z(2) - mean_z(1);
    let k_eff = q * length / net.area;
    let temps = (0..n).map(|i| free[i].then_some(x[i])).collect();
    Ok((
        KEffTest {
            k_eff,
            flux_w: q,
            length_m: length,
            area_m2: net.area,
            n_bottom,
            n_top,
            cg: info,
        },
        temps,
    ))
}
