//! The statistics of one packing ([`PackingStats`]) and their computation ([`packing_stats`]).

use super::coordination::{counted, sample_coordination};
use super::{
    Coordination, Fabric, MAX_PROFILE_SLABS, NetworkSlab, Profile, Slab, StatsError, StatsOptions,
    Summary, coordination_numbers, fabric, network_profile, solid_fraction_profile,
    sphere_slab_volume, summarize,
};
use frostdem_format::{Contact, PackingFile};
use serde::Serialize;
use std::f64::consts::PI;

/// A distribution: its name, unit, summary and (not serialised) values.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Distribution {
    /// Name, snake_case (for example `"radius"`, `"contact_conductance"`).
    pub name: String,
    /// Unit of the values (for example `"m"`, `"W/K"`, `"-"`).
    pub unit: String,
    /// Quantile summary.
    pub summary: Summary,
    /// The values (for the Kolmogorov–Smirnov comparison; not serialised).
    #[serde(skip)]
    pub values: Vec<f64>,
}

impl Distribution {
    /// A distribution of `values` (its summary computed here).
    pub fn new(name: impl Into<String>, unit: impl Into<String>, values: Vec<f64>) -> Distribution {
        Distribution {
            name: name.into(),
            unit: unit.into(),
            summary: summarize(&values),
            values,
        }
    }
}

/// A named scalar with its unit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Scalar {
    /// Name, snake_case (for example `"effective_conductivity"`).
    pub name: String,
    /// Unit (for example `"W/(m K)"`, `"-"`).
    pub unit: String,
    /// The value.
    pub value: f64,
}

/// The statistics of one packing (see the module documentation for the definitions).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PackingStats {
    /// Label of the packing (for example its file name), the column heading in tables.
    pub name: String,
    /// All particles.
    pub particle_count: usize,
    /// Particles between the plates (the sample).
    pub sample_count: usize,
    /// Particles of the bottom plate (centre below `z_bottom_plate`).
    pub bottom_plate_count: usize,
    /// Particles of the top plate (centre above `z_top_plate`).
    pub top_plate_count: usize,
    /// Contacts counted (all, after `min_overlap`).
    pub contact_count: usize,
    /// Contacts with at least one sample particle.
    pub sample_contact_count: usize,
    /// Height of the column \[m\] (from the container).
    pub column_height: f64,
    /// Bottom plate height \[m\].
    pub z_bottom_plate: f64,
    /// Top plate height \[m\].
    pub z_top_plate: f64,
    /// Bottom of the overall height range \[m\].
    pub z_min: f64,
    /// Top of the overall height range \[m\].
    pub z_max: f64,
    /// Container cross-section \[m²\].
    pub cross_section: f64,
    /// Container volume over the overall height range \[m³\].
    pub reference_volume: f64,
    /// Volume of the spheres inside the overall height range \[m³\].
    pub particle_volume: f64,
    /// Overall solid fraction \[−\].
    pub solid_fraction: f64,
    /// Solid fraction between the plates \[−\].
    pub sample_solid_fraction: f64,
    /// Solid-fraction profile along the height, over the overall range.
    pub profile: Vec<Slab>,
    /// Vertical profile of the contact network (slabs of `network_slab_thickness` over the
    /// overall range): particles, contacts, mean coordination, mean normal force.
    pub network_profile: Vec<NetworkSlab>,
    /// Further vertical profiles added by the caller (one value per slab of `network_profile`).
    pub extra_profiles: Vec<Profile>,
    /// Coordination of the sample particles.
    pub coordination: Coordination,
    /// Fabric of the sample contacts (`None` without contacts).
    pub fabric: Option<Fabric>,
    /// Distributions: `radius` \[m\] and `coordination` \[−\] of the sample particles, `overlap` \[m\]
    /// of the sample contacts, `normal_force` \[N\] where the file has forces, then any added.
    pub distributions: Vec<Distribution>,
    /// Further scalars added by the caller.
    pub extra_scalars: Vec<Scalar>,
}

impl PackingStats {
    /// Adds a distribution (for example `("contact_conductance", "W/K", values)` from the
    /// solver); a distribution of the same name is replaced.
    pub fn add_distribution(
        &mut self,
        name: impl Into<String>,
        unit: impl Into<String>,
        values: Vec<f64>,
    ) {
        let d = Distribution::new(name, unit, values);
        replace_or_push(&mut self.distributions, d, |x| &x.name);
    }

    /// Adds a scalar (for example `("effective_conductivity", "W/(m K)", k)`); a scalar of the
    /// same name is replaced.
    pub fn add_scalar(&mut self, name: impl Into<String>, unit: impl Into<String>, value: f64) {
        let s = Scalar {
            name: name.into(),
            unit: unit.into(),
            value,
        };
        replace_or_push(&mut self.extra_scalars, s, |x| &x.name);
    }

    /// Adds a vertical profile, one value per slab of [`Self::network_profile`] (for example
    /// `("contact_radius", "m", values)`); a profile of the same name is replaced.
    pub fn add_profile(
        &mut self,
        name: impl Into<String>,
        unit: impl Into<String>,
        values: Vec<f64>,
    ) {
        let p = Profile {
            name: name.into(),
            unit: unit.into(),
            values,
        };
        replace_or_push(&mut self.extra_profiles, p, |x| &x.name);
    }

    /// Every vertical network profile as `(name, unit, values per slab)`: `normal_force_mean`
    /// \[N\], `coordination_mean` \[−\], then the added ones.
    pub fn network_profiles(&self) -> Vec<(String, String, Vec<f64>)> {
        let mut v = vec![
            (
                "normal_force_mean".to_string(),
                "N".to_string(),
                self.network_profile
                    .iter()
                    .map(|s| s.mean_normal_force)
                    .collect(),
            ),
            (
                "coordination_mean".to_string(),
                "-".to_string(),
                self.network_profile
                    .iter()
                    .map(|s| s.mean_coordination)
                    .collect(),
            ),
        ];
        v.extend(
            self.extra_profiles
                .iter()
                .map(|p| (p.name.clone(), p.unit.clone(), p.values.clone())),
        );
        v
    }

    /// The distribution named `name`, if any.
    pub fn distribution(&self, name: &str) -> Option<&Distribution> {
        self.distributions.iter().find(|d| d.name == name)
    }

    /// Every scalar of the statistics as `(name, unit, value)`, in table order (counts as
    /// floats). Distribution summaries and the profile are not included.
    pub fn scalars(&self) -> Vec<Scalar> {
        let s = |name: &str, unit: &str, value: f64| Scalar {
            name: name.into(),
            unit: unit.into(),
            value,
        };
        let mut v = vec![
            s("particle_count", "-", self.particle_count as f64),
            s("sample_count", "-", self.sample_count as f64),
            s("bottom_plate_count", "-", self.bottom_plate_count as f64),
            s("top_plate_count", "-", self.top_plate_count as f64),
            s("contact_count", "-", self.contact_count as f64),
            s(
                "sample_contact_count",
                "-",
                self.sample_contact_count as f64,
            ),
            s("column_height", "m", self.column_height),
            s("z_bottom_plate", "m", self.z_bottom_plate),
            s("z_top_plate", "m", self.z_top_plate),
            s("solid_fraction", "-", self.solid_fraction),
            s("sample_solid_fraction", "-", self.sample_solid_fraction),
            s("coordination_mean", "-", self.coordination.mean),
            s(
                "coordination_mean_without_rattlers",
                "-",
                self.coordination.mean_without_rattlers,
            ),
            s("rattler_count", "-", self.coordination.rattler_count as f64),
            s("rattler_fraction", "-", self.coordination.rattler_fraction),
            s(
                "under_coordinated_count",
                "-",
                self.coordination.under_coordinated_count as f64,
            ),
        ];
        if let Some(f) = &self.fabric {
            v.extend([
                s("fabric_f1", "-", f.eigenvalues[0]),
                s("fabric_f2", "-", f.eigenvalues[1]),
                s("fabric_f3", "-", f.eigenvalues[2]),
                s("fabric_fzz", "-", f.f_zz),
                s("fabric_anisotropy", "-", f.anisotropy),
                s("fabric_deviatoric_anisotropy", "-", f.deviatoric_anisotropy),
            ]);
        }
        v.extend(self.extra_scalars.iter().cloned());
        v
    }
}

/// Computes the statistics of `packing`, labelled `name` (see the module documentation).
pub fn packing_stats(
    name: &str,
    packing: &PackingFile,
    opt: &StatsOptions,
) -> Result<PackingStats, StatsError> {
    check_contact_indices(packing)?;
    let f = Frame::of(packing, opt)?;
    let n = packing.particles.len();

    // Plates and sample.
    let zc: Vec<f64> = packing.particles.iter().map(|p| p.center[2]).collect();
    let in_sample: Vec<bool> = zc
        .iter()
        .map(|&z| z >= f.z_bottom_plate && z <= f.z_top_plate)
        .collect();
    let bottom_plate_count = zc.iter().filter(|&&z| z < f.z_bottom_plate).count();
    let top_plate_count = zc.iter().filter(|&&z| z > f.z_top_plate).count();
    let sample_count = in_sample.iter().filter(|&&s| s).count();

    // Solid fraction.
    let volume_in = |lo: f64, hi: f64| -> f64 {
        packing
            .particles
            .iter()
            .map(|p| sphere_slab_volume(p.center[2], p.radius, lo, hi))
            .sum()
    };
    let reference_volume = f.area * (f.z_max - f.z_min);
    let particle_volume = volume_in(f.z_min, f.z_max);
    let sample_solid_fraction =
        volume_in(f.z_bottom_plate, f.z_top_plate) / (f.area * (f.z_top_plate - f.z_bottom_plate));
    let profile = solid_fraction_profile(packing, f.area, f.z_min, f.z_max, f.thickness);
    let network_profile = network_profile(
        packing,
        f.z_min,
        f.z_max,
        opt.network_slab_thickness,
        opt.min_overlap,
    );

    // Contacts and coordination.
    let contacts: Vec<&Contact> = packing
        .contacts
        .iter()
        .filter(|c| counted(c, opt.min_overlap))
        .collect();
    let sample_contacts: Vec<&Contact> = contacts
        .iter()
        .copied()
        .filter(|c| in_sample[c.i as usize] || in_sample[c.j as usize])
        .collect();
    let z_all = coordination_numbers(packing, opt.min_overlap);
    let z_sample: Vec<u32> = (0..n).filter(|&k| in_sample[k]).map(|k| z_all[k]).collect();
    let pairs: Vec<(usize, usize)> = contacts
        .iter()
        .map(|c| (c.i as usize, c.j as usize))
        .collect();
    let coordination = sample_coordination(&in_sample, &z_sample, &pairs, opt.rattler_threshold);
    let fabric = fabric(sample_contacts.iter().map(|c| c.branch));
    let distributions = base_distributions(packing, &in_sample, &z_sample, &sample_contacts);

    Ok(PackingStats {
        name: name.to_string(),
        particle_count: n,
        sample_count,
        bottom_plate_count,
        top_plate_count,
        contact_count: contacts.len(),
        sample_contact_count: sample_contacts.len(),
        column_height: packing.container.column_height,
        z_bottom_plate: f.z_bottom_plate,
        z_top_plate: f.z_top_plate,
        z_min: f.z_min,
        z_max: f.z_max,
        cross_section: f.area,
        reference_volume,
        particle_volume,
        solid_fraction: particle_volume / reference_volume,
        sample_solid_fraction,
        profile,
        network_profile,
        extra_profiles: Vec::new(),
        coordination,
        fabric,
        distributions,
        extra_scalars: Vec::new(),
    })
}

/// Refuses a contact naming a particle the packing does not have.
fn check_contact_indices(packing: &PackingFile) -> Result<(), StatsError> {
    let n = packing.particles.len();
    for (index, c) in packing.contacts.iter().enumerate() {
        if c.i as usize >= n || c.j as usize >= n {
            return Err(StatsError::ContactIndex {
                index,
                i: c.i,
                j: c.j,
                count: n,
            });
        }
    }
    Ok(())
}

/// Where the statistics of a packing are taken, checked: the plate faces, the container
/// cross-section and height range, and the solid-fraction slab thickness (all SI).
struct Frame {
    /// Top of the bottom plate \[m\].
    z_bottom_plate: f64,
    /// Bottom of the top plate \[m\].
    z_top_plate: f64,
    /// Container cross-section \[m²\].
    area: f64,
    /// Bottom of the overall height range \[m\].
    z_min: f64,
    /// Top of the overall height range \[m\].
    z_max: f64,
    /// Thickness of the solid-fraction slabs \[m\].
    thickness: f64,
}

impl Frame {
    /// The frame of `packing` under `opt`, or the first option or container that is unusable
    /// (plates out of order, no slabs, a degenerate container, a slab thickness ≤ 0, or more
    /// than [`MAX_PROFILE_SLABS`] slabs).
    fn of(packing: &PackingFile, opt: &StatsOptions) -> Result<Frame, StatsError> {
        let cont = &packing.container;
        let z_bottom_plate = opt.z_bottom_plate;
        let z_top_plate = opt
            .z_top_plate
            .unwrap_or(cont.column_height - opt.top_plate_gap);
        if !(z_bottom_plate.is_finite() && z_top_plate.is_finite() && z_top_plate > z_bottom_plate)
        {
            return Err(StatsError::PlatesOutOfOrder {
                bottom: z_bottom_plate,
                top: z_top_plate,
            });
        }
        if opt.slab_thickness.is_none() && opt.slab_count == 0 {
            return Err(StatsError::InvalidOption {
                option: "slab_count",
                message: "must be at least 1".into(),
            });
        }
        if let Some(t) = opt.slab_thickness
            && !(t > 0.0 && t.is_finite())
        {
            return Err(StatsError::InvalidOption {
                option: "slab_thickness",
                message: format!("must be > 0 m, got {t}"),
            });
        }
        let (area, z_min, z_max) = match &cont.cylinder {
            Some(c) => (PI * c.radius * c.radius, c.z_min, c.z_max),
            None => (cont.box_size[0] * cont.box_size[1], 0.0, cont.column_height),
        };
        if !(area > 0.0
            && area.is_finite()
            && z_max > z_min
            && z_min.is_finite()
            && z_max.is_finite())
        {
            return Err(StatsError::DegenerateContainer { area, z_min, z_max });
        }
        let thickness = opt
            .slab_thickness
            .unwrap_or((z_max - z_min) / opt.slab_count as f64);
        if !(opt.network_slab_thickness > 0.0 && opt.network_slab_thickness.is_finite()) {
            return Err(StatsError::InvalidOption {
                option: "network_slab_thickness",
                message: format!("must be > 0 m, got {}", opt.network_slab_thickness),
            });
        }
        for (profile, t) in [
            ("solid fraction", thickness),
            ("network", opt.network_slab_thickness),
        ] {
            let count = (z_max - z_min) / t;
            if count.is_nan() || count > MAX_PROFILE_SLABS as f64 {
                return Err(StatsError::TooManySlabs {
                    profile,
                    z_min,
                    z_max,
                    thickness: t,
                    count,
                });
            }
        }
        Ok(Frame {
            z_bottom_plate,
            z_top_plate,
            area,
            z_min,
            z_max,
            thickness,
        })
    }
}

/// The base distributions: `radius` \[m\] and `coordination` \[−\] of the sample particles,
/// `overlap` \[m\] of the sample contacts, and `normal_force` \[N\] where the file has forces.
fn base_distributions(
    packing: &PackingFile,
    in_sample: &[bool],
    z_sample: &[u32],
    sample_contacts: &[&Contact],
) -> Vec<Distribution> {
    let mut distributions = vec![
        Distribution::new(
            "radius",
            "m",
            packing
                .particles
                .iter()
                .zip(in_sample)
                .filter(|(_, s)| **s)
                .map(|(p, _)| p.radius)
                .collect(),
        ),
        Distribution::new(
            "coordination",
            "-",
            z_sample.iter().map(|&z| z as f64).collect(),
        ),
        Distribution::new(
            "overlap",
            "m",
            sample_contacts.iter().map(|c| c.overlap).collect(),
        ),
    ];
    let forces: Vec<f64> = sample_contacts
        .iter()
        .filter_map(|c| c.normal_force)
        .collect();
    if !forces.is_empty() {
        distributions.push(Distribution::new("normal_force", "N", forces));
    }
    distributions
}

/// Puts `item` in the place of the entry of `list` with the same name (`name_of`), or appends it.
fn replace_or_push<T>(list: &mut Vec<T>, item: T, name_of: impl Fn(&T) -> &String) {
    match list.iter_mut().find(|x| name_of(x) == name_of(&item)) {
        Some(slot) => *slot = item,
        None => list.push(item),
    }
}
