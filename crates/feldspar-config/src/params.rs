//! From a job configuration ([`Config`](crate::Config)) to the parameters of the library
//! crates: the specimen's ([`SpecimenParams`]) and the test's ([`TestParams`]).
//!
//! The option types that both sides share (the test kind, the modulus and lateral-strain
//! methods, the joint normal) and the structs (the materials, the joint set, the radius bins)
//! are the library crates' own, held by the configuration as they are; the rest is mapped here.

use crate as cfg;
use feldspar_core::Settings;
use feldspar_lab::{SlowdownRamp, TestParams};
use feldspar_specimen::genesis::RadiusDistribution;
use feldspar_specimen::specimen::{MineralSpec, SpecimenParams, SpecimenShape};

/// Porosity of genesis' initial cloud of disks (PFC `pk_nc`; fistPkg's PB example uses 0.08):
/// the disks are drawn at this porosity before the relaxation and the grain scaling to the
/// installation stress.
pub const CLOUD_POROSITY: f64 = 0.08;
/// Bonding gap (m): pairs whose gap is at most this are bonded at installation (fistPkg
/// `pbm_igap` = 0, so only touching pairs are bonded).
pub const INSTALLATION_GAP: f64 = 0.0;
/// Whether genesis grows floaters (disks with fewer than three contacts) until they have three,
/// as fistPkg does before bonding.
pub const ELIMINATE_FLOATERS: bool = true;
/// The largest overlap, as a fraction of the smaller radius, before a run stops as numerically
/// unstable (an overlap of half a radius is far beyond any quasi-static contact).
pub const MAX_OVERLAP_RATIO: f64 = 0.5;
/// Steps between the recorded points of a test's curve (curve.csv, the figures, the moduli).
pub const RECORD_EVERY: u64 = 200;
/// The adaptive loading's speed-up until the first crack (`test.adaptive_rate`): the platens
/// move this many times faster, then ramp down to the loading rate (docs/loading-rate.md).
pub const ADAPTIVE_FAST_FACTOR: f64 = 4.0;

/// Specimen parameters of a job. Minerals come in the configuration's fixed mineral order.
pub fn specimen_params(c: &cfg::Config) -> SpecimenParams {
    let s = &c.specimen;
    let minerals: Vec<MineralSpec> = c
        .minerals_in_order()
        .into_iter()
        .filter(|(_, m)| m.fraction > 0.0 || c.minerals.len() == 1)
        .map(|(name, m)| MineralSpec {
            name: name.to_string(),
            linear: m.linear,
            bond: m.bond,
            fraction: if c.minerals.len() == 1 {
                1.0
            } else {
                m.fraction
            },
            grain_diameters: c
                .grain_diameters(name)
                .filter(|_| m.min_diameter.is_some() || m.max_diameter.is_some()),
        })
        .collect();
    let shape = match s.shape {
        cfg::Shape::Rectangle => SpecimenShape::Rectangle {
            width: s.width,
            height: s.height,
        },
        cfg::Shape::Disk => SpecimenShape::Disk {
            diameter: s.diameter,
        },
        cfg::Shape::Lattice => SpecimenShape::Lattice {
            width: s.width,
            height: s.height,
        },
    };
    let grains =
        (c.grains.enabled && s.shape != cfg::Shape::Lattice).then(|| match c.grains.preset {
            Some(p) => p.diameters(),
            None => (c.grains.min_diameter, c.grains.max_diameter),
        });
    let rmin = c.rmin();
    SpecimenParams {
        shape,
        rmin,
        rmax_ratio: s.rmax_ratio,
        installation_stress: s.installation_stress,
        cloud_porosity: CLOUD_POROSITY,
        minerals,
        joint: c.smooth_joint,
        grains,
        installation_gap: INSTALLATION_GAP,
        radii: radius_distribution(s),
        eliminate_floaters: ELIMINATE_FLOATERS,
        packing_relaxation: s.packing_relaxation,
        seed: c.seed,
        settings: Settings {
            damping: c.numerics.damping,
            damping_velocity: c.numerics.damping_velocity,
            timestep_safety: c.numerics.timestep_safety,
            timestep_method: c.numerics.timestep_method,
            skin: c.numerics.skin * rmin,
            active_skin: Some(c.numerics.active_skin * rmin),
            fixed_dt: None,
            max_overlap_ratio: MAX_OVERLAP_RATIO,
            track_energy: c.numerics.energy,
        },
    }
}

/// The radius distribution of genesis: `specimen.radius_bins` (multiples of rmin) as PFC
/// `ball distribute` bins, or uniform in [rmin, rmin * rmax_ratio] when there are none.
fn radius_distribution(s: &cfg::SpecimenConfig) -> RadiusDistribution {
    if s.radius_bins.is_empty() {
        RadiusDistribution::Uniform
    } else {
        RadiusDistribution::Bins(s.radius_bins.clone())
    }
}

/// Test parameters of a job; `None` when `test.kind = "none"`.
pub fn test_params(c: &cfg::Config) -> Option<TestParams> {
    let t = &c.test;
    if t.kind == cfg::TestKind::None {
        return None;
    }
    let kind = t.kind;
    Some(TestParams {
        kind,
        platen_velocity: c.platen_velocity(),
        seating_stress: t.seating_stress,
        stop_fraction: t.stop_fraction,
        max_strain: t.max_strain,
        platen_emod: t.platen_emod,
        platen_fric: t.platen_fric,
        modulus_method: t.modulus_method,
        record_every: RECORD_EVERY,
        fast_factor: if t.adaptive_rate {
            ADAPTIVE_FAST_FACTOR
        } else {
            1.0
        },
        ramp: match t.adaptive_ramp {
            cfg::AdaptiveRamp::Strain(e) => SlowdownRamp::Strain(e),
            cfg::AdaptiveRamp::Steps(n) => SlowdownRamp::Steps(n),
        },
        lateral_strain: t.lateral_strain,
        inertia_scale: c.numerics.rotational_inertia_scale,
        confining_stress: if kind == cfg::TestKind::Biaxial {
            t.confining_stress
        } else {
            0.0
        },
        grip_length: if kind == cfg::TestKind::Tension {
            t.grip_length
        } else {
            0.0
        },
        crack_initiation: t.crack_initiation,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{PackingRelaxation, RadiusBin};

    #[test]
    fn radius_bins_reach_the_specimen_params() {
        let text = "[specimen]\nrmax_ratio = 1.55\nradius_bins = [\
            { lo = 1.0, hi = 1.2, volume_fraction = 0.6 }, \
            { lo = 1.2, hi = 1.55, volume_fraction = 0.4 }]\n";
        let c = cfg::parse_str(text, "bins.toml", &[]).unwrap();
        let p = specimen_params(&c);
        assert_eq!(
            p.radii,
            RadiusDistribution::Bins(vec![
                RadiusBin {
                    lo: 1.0,
                    hi: 1.2,
                    volume_fraction: 0.6
                },
                RadiusBin {
                    lo: 1.2,
                    hi: 1.55,
                    volume_fraction: 0.4
                },
            ])
        );
        assert_eq!(p.radii.validate(p.rmax_ratio), Ok(()));
        assert_eq!((p.rmin, p.rmax_ratio), (0.4e-3, 1.55));
    }

    #[test]
    fn no_radius_bins_is_uniform() {
        let p = specimen_params(&cfg::default_config());
        assert_eq!(p.radii, RadiusDistribution::Uniform);
        let c = cfg::parse_str("[specimen]\nradius_bins = []\n", "empty.toml", &[]).unwrap();
        assert_eq!(specimen_params(&c).radii, RadiusDistribution::Uniform);
    }

    #[test]
    fn packing_relaxation_reaches_the_specimen_params() {
        let p = specimen_params(&cfg::default_config());
        assert_eq!(p.packing_relaxation, PackingRelaxation::Fire);
        let c = cfg::parse_str(
            "[specimen]\npacking_relaxation = \"local_damping\"\n",
            "local.toml",
            &[],
        )
        .unwrap();
        assert_eq!(
            specimen_params(&c).packing_relaxation,
            PackingRelaxation::LocalDamping
        );
    }
}
