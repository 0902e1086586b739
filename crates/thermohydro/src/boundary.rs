//! Boundaries (MODEL §1, §4.4.3): plates of prescribed temperature, impermeable unless the scene
//! opens them to water; side walls impermeable, and insulated unless the scene sets a side heat
//! exchange.
//!
//! Plate heat flow into sample element i: q_i = h̃_ib (T_b(t) − T_i) [W] (positive into the
//! sample), with h̃_ib the plate conductance of [`scaled_plate_conductance`]: the sum h_ib of the
//! conductances of i's contacts with plate b, times i's frozen-conductivity factor when the scene
//! sets a frozen conductivity, and, when the plate has a heat-transfer coefficient, in series
//! with that coefficient's share of the face. Water crosses a plate only where the scene opens
//! it (the last item below).
//!
//! Extensions beyond the paper (which holds both plates at constant temperatures in ideal
//! contact):
//! - T_b(t) follows the plate's [`TemperatureProgram`] (constant, a table, a logged CSV, or
//!   freeze–thaw cycles: `crate::scene::PlateTemperature`), evaluated by each scheme at the time
//!   its step treats the plate flow at (explicit: the sub-step's start; implicit and adaptive:
//!   the step's end).
//! - A heat-transfer coefficient h [W/(m²·K)] puts a resistance 1/(h A_i) in series with i's
//!   contacts: h̃_ib = c g/(c + g), c = φ_i h_ib, g = h A_i, where A_i = A h_ib / Σ_j h_jb is
//!   element i's share of the face area A (the sample's cross-section): the face divided among
//!   the elements touching the plate in proportion to their contact conductance with it. For a
//!   plate whose contacts conduct far better than h A, the face then passes h A (T_b − T̄) with
//!   T̄ the conductance-weighted face temperature.
//! - Side heat exchange (`[container.side]`): sample element i next to the wall exchanges
//!   q_i = g_i (T_a(t) − T_i) [W] (positive into the element) with the ambient temperature
//!   T_a(t) (a [`TemperatureProgram`] like a plate's, taken at the same time as the plates'),
//!   g_i = h A_i ([`side_conductances`]: the wall area shared among the elements whose sphere
//!   reaches within one radius of the wall, in proportion to r_i²). The exchange does not pass
//!   through soil contacts, so the frozen-conductivity factor does not scale it.
//! - Open faces (`plates.<face>.water`): a plate supplies or drains water at a prescribed
//!   pressure head ψ_b, total head φ_b = ψ_b + z_b at the sample face z_b ([`OpenFace`]); the
//!   flux into each element touching it is the Darcy law of MODEL §6 with the plate as a
//!   neighbour that holds no ice and always migrates (`crate::water::plate_flows`). The water
//!   entering carries the plate's temperature, the water leaving the element's.

use crate::scene::TemperatureProgram;

/// Plate temperatures at one instant [°C].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct PlateValues {
    /// Bottom plate temperature, if there is a bottom plate.
    pub bottom_c: Option<f64>,
    /// Top plate temperature, if there is a top plate.
    pub top_c: Option<f64>,
    /// Ambient temperature of the side exchange, if there is one.
    pub side_c: Option<f64>,
}

impl PlateValues {
    /// The (bottom, top) plate temperatures [°C], indexed by [`Face::index`] (0 for an absent
    /// plate, which no open face has): the temperature the water entering through an open plate
    /// carries.
    pub fn faces_c(&self) -> [f64; 2] {
        [self.bottom_c.unwrap_or(0.0), self.top_c.unwrap_or(0.0)]
    }
}

/// The side heat exchange of the model: the ambient temperature program and each element's
/// conductance to it.
#[derive(Clone, Debug, PartialEq)]
pub struct SideFace {
    /// T_a(t).
    pub program: TemperatureProgram,
    /// g_i = h A_i [W/K] of each sample element (0 away from the wall; [`side_conductances`]).
    pub g: Vec<f64>,
}

/// One plate of the model: its temperature program and its series conductances.
#[derive(Clone, Debug, PartialEq)]
pub struct PlateFace {
    /// T_b(t).
    pub program: TemperatureProgram,
    /// g_i = h A_i [W/K] of each sample element touching the plate (0 elsewhere); empty: ideal
    /// contact (no series resistance).
    pub robin: Vec<f64>,
}

/// The model's plates (`None`: no plate on that face, an insulated face).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Plates {
    /// The bottom plate.
    pub bottom: Option<PlateFace>,
    /// The top plate.
    pub top: Option<PlateFace>,
    /// The side heat exchange (`None`: an insulated side).
    pub side: Option<SideFace>,
    /// The plates open to water (empty: a closed system, the paper's).
    pub open: Vec<OpenFace>,
}

/// Which plate of the sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Face {
    /// The bottom plate (index 0 of the boundary water totals).
    Bottom,
    /// The top plate (index 1).
    Top,
}

impl Face {
    /// The index of this face in the (bottom, top) water totals.
    pub fn index(self) -> usize {
        match self {
            Face::Bottom => 0,
            Face::Top => 1,
        }
    }

    /// The scene's name of the face (`bottom`, `top`).
    pub fn name(self) -> &'static str {
        match self {
            Face::Bottom => "bottom",
            Face::Top => "top",
        }
    }
}

/// A plate open to water: its prescribed total head and the sample elements touching it.
#[derive(Clone, Debug, PartialEq)]
pub struct OpenFace {
    /// Which plate.
    pub face: Face,
    /// Total head of the plate's water φ_b = ψ_b + z_b [m]: the prescribed pressure head ψ_b
    /// (−s_b/(ρ_w g) for a suction s_b) at the sample face's elevation z_b (the network's
    /// `z_bottom` or `z_top`).
    pub head_m: f64,
    /// The sample elements touching the plate (sample indices, increasing).
    pub elements: Vec<u32>,
    /// Their water transport factors with the plate G_ib = h_ib/K [m] (the plate contacts'
    /// conductance sum over the conductivity, as the pairs' G = h/K).
    pub g: Vec<f64>,
}

impl OpenFace {
    /// The open face of plate `face` at total head `head_m` [m] over the elements with a
    /// nonzero plate contact sum `h_ib` [W/K], G_ib = h_ib/K with `conductivity` = K
    /// [W/(m·K)]; `None` if no element touches the plate.
    pub fn new(face: Face, head_m: f64, h_ib: &[f64], conductivity: f64) -> Option<OpenFace> {
        let elements: Vec<u32> = (0..h_ib.len() as u32)
            .filter(|&i| h_ib[i as usize] > 0.0)
            .collect();
        if elements.is_empty() {
            return None;
        }
        let g = elements
            .iter()
            .map(|&i| h_ib[i as usize] / conductivity)
            .collect();
        Some(OpenFace {
            face,
            head_m,
            elements,
            g,
        })
    }
}

impl Plates {
    /// The plate temperatures at time `t` [s].
    pub fn values_at(&self, t: f64) -> PlateValues {
        PlateValues {
            bottom_c: self.bottom.as_ref().map(|f| f.program.value_c(t)),
            top_c: self.top.as_ref().map(|f| f.program.value_c(t)),
            side_c: self.side.as_ref().map(|f| f.program.value_c(t)),
        }
    }

    /// The first breakpoint of any program (plates and ambient) later than `t` [s] (where a
    /// boundary temperature changes slope), if any.
    pub fn next_breakpoint_s(&self, t: f64) -> Option<f64> {
        [&self.bottom, &self.top]
            .into_iter()
            .flatten()
            .map(|f| &f.program)
            .chain(self.side.as_ref().map(|f| &f.program))
            .filter_map(|p| p.next_breakpoint_s(t))
            .reduce(f64::min)
    }

    /// Whether a plate's temperature changes over time (the ambient's is not looked at).
    pub fn vary(&self) -> bool {
        [&self.bottom, &self.top]
            .into_iter()
            .flatten()
            .any(|f| !f.program.is_constant())
    }

    /// The series conductances of both faces, for [`PlateConductances`].
    fn robin(&self) -> (&[f64], &[f64]) {
        fn r(f: &Option<PlateFace>) -> &[f64] {
            f.as_ref().map_or(&[][..], |f| &f.robin[..])
        }
        (r(&self.bottom), r(&self.top))
    }

    /// The plate conductances of a network's contact sums `hb`, `ht` with these plates' series
    /// conductances.
    pub fn conductances<'a>(&'a self, hb: &'a [f64], ht: &'a [f64]) -> PlateConductances<'a> {
        let (rb, rt) = self.robin();
        PlateConductances {
            bottom: hb,
            top: ht,
            robin_bottom: rb,
            robin_top: rt,
            side: self.side.as_ref().map_or(&[][..], |f| &f.g[..]),
        }
    }
}

/// Per element: the contact conductance sums with each plate [W/K] and the series conductances
/// g_i = h A_i [W/K] (empty: ideal contact).
#[derive(Clone, Copy, Debug)]
pub struct PlateConductances<'a> {
    /// h_ib of the bottom plate.
    pub bottom: &'a [f64],
    /// h_it of the top plate.
    pub top: &'a [f64],
    /// g_i of the bottom plate (empty: ideal contact).
    pub robin_bottom: &'a [f64],
    /// g_i of the top plate (empty: ideal contact).
    pub robin_top: &'a [f64],
    /// g_i = h A_i of the side exchange (empty: insulated side).
    pub side: &'a [f64],
}

/// The side wall of a sample: cylinder or box walls (sample heights from `z_bottom` to `z_top`).
/// For each element, `d_i` is the horizontal distance from its centre to the nearest wall [m].
///
/// g_i = h A_i [W/K] of every element: the wall area A = P H (P the perimeter: 2πR for the
/// packing's cylinder of radius R, 2(L_x + L_y) for a box packing without one; H = z_top −
/// z_bottom the sample height) shared among the wall elements, those whose sphere reaches within
/// one radius of the wall (d_i − r_i ≤ r_i), in proportion to their projected area r_i²:
/// A_i = A r_i² / Σ_wall r_j², 0 for the others. `h` [W/(m²·K)], `radius` r_i [m], `dist` d_i [m],
/// `perimeter` P [m], `height` H [m].
pub fn side_conductances(
    h: f64,
    perimeter: f64,
    height: f64,
    radius: &[f64],
    dist: &[f64],
) -> Vec<f64> {
    let wall = |i: usize| dist[i] <= 2.0 * radius[i];
    let total: f64 = (0..radius.len())
        .filter(|&i| wall(i))
        .map(|i| radius[i] * radius[i])
        .sum();
    let area = perimeter * height;
    (0..radius.len())
        .map(|i| {
            if total > 0.0 && wall(i) {
                h * area * radius[i] * radius[i] / total
            } else {
                0.0
            }
        })
        .collect()
}

/// g_i = h A_i [W/K] for every element: A_i = A h_ib / Σ_j h_jb (module doc), `area` = A [m²],
/// `h` [W/(m²·K)], `h_ib` the contact conductance sums with the plate [W/K].
pub fn robin_conductances(h: f64, area: f64, h_ib: &[f64]) -> Vec<f64> {
    let total: f64 = h_ib.iter().sum();
    h_ib.iter()
        .map(|&x| {
            if total > 0.0 {
                h * area * x / total
            } else {
                0.0
            }
        })
        .collect()
}

/// Plate conductance of sample element i as every integrator uses it [W/K]:
/// c = φ_i h_ib, where h_ib [W/K] is the sum of i's (network-scaled) contact conductances
/// with plate b and φ_i = 1 + (K_fr/K − 1)(W_i − θ_l,i)/W_i is i's frozen-conductivity factor
/// ([`crate::heat::frozen_factor`], lagged like the pair factors), given in `fk` (`None`: no
/// frozen conductivity, φ_i = 1); with a series conductance g_i (`robin` not empty) the plate
/// conductance is h̃_ib = c g_i/(c + g_i), else c.
///
/// The plate holds no soil state of its own, so the contact takes the factor of the one soil
/// element it touches (the harmonic pair mean with both ends at φ_i is φ_i): a frozen element
/// against the cold plate conducts at K_fr all the way to the plate. Sign convention: h̃_ib ≥ 0;
/// the heat flow into i is h̃_ib (T_b − T_i).
#[inline]
pub fn scaled_plate_conductance(h_ib: &[f64], robin: &[f64], fk: Option<&[f64]>, i: usize) -> f64 {
    let c = match fk {
        Some(f) => h_ib[i] * f[i],
        None => h_ib[i],
    };
    if robin.is_empty() || c == 0.0 {
        c
    } else {
        let g = robin[i];
        c * g / (c + g)
    }
}

/// The elements with a nonzero conductance to each face (bottom plate, top plate, side), in
/// increasing order: the only ones [`add_plate_flows`] adds to. Built once per network (the
/// integrators' work arrays hold them), so the flows of a step need no scan of every element.
#[derive(Clone, Debug, Default)]
pub struct BoundaryElements {
    faces: [Vec<u32>; 3],
}

impl BoundaryElements {
    /// The elements of `pc` with a nonzero bottom, top and side conductance.
    pub fn of(pc: &PlateConductances<'_>) -> Self {
        let nonzero = |c: &[f64]| {
            (0..c.len())
                .filter(|&i| c[i] != 0.0)
                .map(|i| i as u32)
                .collect()
        };
        BoundaryElements {
            faces: [nonzero(pc.bottom), nonzero(pc.top), nonzero(pc.side)],
        }
    }
}

/// Adds the boundary heat flows to `rate` [W] and returns the (bottom, top, side) totals [W].
/// rate_i += h̃_ib (T_b − T_i) + h̃_it (T_t − T_i) + g_i (T_a − T_i), h̃ from
/// [`scaled_plate_conductance`] with the element factors `fk`, g_i the side conductances (the
/// side total is 0 without a side exchange); each face's terms over its elements of `at`
/// ([`BoundaryElements::of`] `pc`), in increasing element index.
#[inline]
pub fn add_plate_flows(
    pv: &PlateValues,
    pc: &PlateConductances<'_>,
    fk: Option<&[f64]>,
    t: &[f64],
    rate: &mut [f64],
    at: &BoundaryElements,
) -> [f64; 3] {
    let mut total = [0.0; 3];
    let faces = [
        (pv.bottom_c, pc.bottom, pc.robin_bottom),
        (pv.top_c, pc.top, pc.robin_top),
        (pv.side_c, pc.side, &[][..]),
    ];
    for (face, (tp, c, robin)) in faces.into_iter().enumerate() {
        let Some(tp) = tp else { continue };
        for &i in &at.faces[face] {
            let i = i as usize;
            // the side's g_i as it is; a plate's through its frozen factor and series
            // conductance
            let h = if face == 2 {
                c[i]
            } else {
                scaled_plate_conductance(c, robin, fk, i)
            };
            let q = h * (tp - t[i]);
            rate[i] += q;
            total[face] += q;
        }
    }
    total
}

/// Total boundary heat flows (bottom, top, side) [W] into the sample at temperatures `t`, with
/// the element factors `fk` of [`scaled_plate_conductance`] (the terms of [`add_plate_flows`]).
pub fn plate_flows(
    pv: &PlateValues,
    pc: &PlateConductances<'_>,
    fk: Option<&[f64]>,
    t: &[f64],
) -> [f64; 3] {
    let sum = |h: &[f64], g: &[f64], tp: f64| -> f64 {
        (0..t.len())
            .map(|i| scaled_plate_conductance(h, g, fk, i) * (tp - t[i]))
            .sum()
    };
    let qb = pv
        .bottom_c
        .map_or(0.0, |tb| sum(pc.bottom, pc.robin_bottom, tb));
    let qt = pv.top_c.map_or(0.0, |tt| sum(pc.top, pc.robin_top, tt));
    let qs = pv.side_c.map_or(0.0, |ta| {
        pc.side.iter().zip(t).map(|(g, ti)| g * (ta - ti)).sum()
    });
    [qb, qt, qs]
}

/// Diagonal boundary coupling of element i [W/K]: Σ_b h̃_ib over the plates that exist
/// ([`scaled_plate_conductance`] with the element factors `fk`), plus g_i with a side exchange.
#[inline]
pub fn plate_diag(
    pv: &PlateValues,
    pc: &PlateConductances<'_>,
    fk: Option<&[f64]>,
    i: usize,
) -> f64 {
    let plates = (if pv.bottom_c.is_some() {
        scaled_plate_conductance(pc.bottom, pc.robin_bottom, fk, i)
    } else {
        0.0
    }) + (if pv.top_c.is_some() {
        scaled_plate_conductance(pc.top, pc.robin_top, fk, i)
    } else {
        0.0
    });
    match (pv.side_c, pc.side.get(i)) {
        (Some(_), Some(g)) => plates + g,
        _ => plates,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::PlateTemperature;

    /// The ambient's breakpoints are landed on like a plate's, and its value is the side's.
    #[test]
    fn the_ambient_program_has_breakpoints_and_values() {
        let plates = Plates {
            side: Some(SideFace {
                program: PlateTemperature::Table(vec![[0.0, 4.0], [60.0, -10.0]]).program(),
                g: vec![1.0],
            }),
            ..Plates::default()
        };
        assert_eq!(plates.next_breakpoint_s(0.0), Some(3600.0));
        assert_eq!(plates.values_at(1800.0).side_c, Some(-3.0));
        assert!(!plates.vary(), "the plates' columns stay off");
    }

    /// The flows over the boundary elements: each element takes its faces' terms h̃ (T_face − T_i)
    /// (plates with series conductances and frozen factors, a side), an element off every face
    /// nothing, and the totals are [`plate_flows`]' sums over every element bit for bit.
    #[test]
    fn the_plate_flows_over_the_boundary_elements_are_every_elements_terms() {
        // element 6 touches no face
        let hb = [0.3, 0.0, 1.7e-3, 0.0, 0.0, 2.2, 0.0];
        let ht = [0.0, 0.0, 0.0, 4.4, 0.9, 0.0, 0.0];
        let side = [0.0, 0.05, 0.0, 0.0, 0.7, 1e-4, 0.0];
        let (rb, rt): ([f64; 7], [f64; 0]) = ([0.5; 7], []);
        let t = [10.0, -3.5, 0.25, 7.125, -0.6, 1.0, 3.0];
        let fk = [1.0, 2.0, 0.5, 1.25, 3.0, 1.5, 1.0];
        let pv = PlateValues {
            bottom_c: Some(1.0),
            top_c: Some(-7.0),
            side_c: Some(4.0),
        };
        for (robin_bottom, fk) in [
            (&rb[..], None),
            (&rb[..], Some(&fk[..])),
            (&[][..], Some(&fk[..])),
        ] {
            let pc = PlateConductances {
                bottom: &hb,
                top: &ht,
                robin_bottom,
                robin_top: &rt,
                side: &side,
            };
            let at = BoundaryElements::of(&pc);
            assert_eq!(at.faces, [vec![0, 2, 5], vec![3, 4], vec![1, 4, 5]]);
            let mut rate = [0.125; 7];
            let q = add_plate_flows(&pv, &pc, fk, &t, &mut rate, &at);
            for i in 0..7 {
                // the three faces' terms in order (a face the element does not touch adds 0)
                let want = 0.125
                    + scaled_plate_conductance(&hb, robin_bottom, fk, i) * (1.0 - t[i])
                    + scaled_plate_conductance(&ht, &rt, fk, i) * (-7.0 - t[i])
                    + side[i] * (4.0 - t[i]);
                assert_eq!(rate[i].to_bits(), want.to_bits(), "element {i}");
            }
            assert_eq!(rate[6], 0.125);
            assert!(rate[..6].iter().all(|&r| r != 0.125), "{rate:?}");
            let sums = plate_flows(&pv, &pc, fk, &t);
            assert_eq!(q.map(f64::to_bits), sums.map(f64::to_bits));
            assert!(q.iter().all(|&x| x != 0.0), "{q:?}");
        }
    }

    /// The wall share: the area P H among the elements within two radii of the wall, in
    /// proportion to r²; the others get nothing.
    #[test]
    fn side_conductances_share_the_wall_by_projected_area() {
        let g = side_conductances(2.0, 0.5, 0.1, &[1e-3, 2e-3, 1e-3], &[1.5e-3, 3e-3, 2.5e-3]);
        let area = 0.05;
        assert!((g[0] - 2.0 * area / 5.0).abs() < 1e-15);
        assert!((g[1] - 2.0 * area * 4.0 / 5.0).abs() < 1e-15);
        assert_eq!(g[2], 0.0);
    }
}
