//! From a job configuration ([`Config`](crate::Config)) to the parameters of the library
//! crates: the specimen's ([`SpecimenParams`]) and the test's ([`TestParams`]).
//!
//! The option types that both sides share (the test kind, the modulus and lateral-strain
//! methods, the joint normal) and the structs (the materials, the joint set, the radius bins)
//! are the library crates' own, held by the configuration as they are; the rest is mapped here,
//! and every value comes from the job file (or its documented default, docs/job-keys.md).

use crate as cfg;
use feldspar_core::Settings;
use feldspar_lab::{SlowdownRamp, TestParams};
use feldspar_specimen::genesis::RadiusDistribution;
use feldspar_specimen::specimen::{MineralSpec, SpecimenParams, SpecimenShape};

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
        cloud_porosity: s.cloud_porosity,
        minerals,
        joint: c.smooth_joint,
        grains,
        installation_gap: s.installation_gap,
        radii: radius_distribution(s),
        eliminate_floaters: s.eliminate_floaters,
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
            max_overlap_ratio: c.numerics.max_overlap_ratio,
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
        record_every: t.record_every,
        fast_factor: if t.adaptive_rate {
            t.adaptive_fast_factor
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

    /// The genesis, test and numerics settings that were fixed constants are job keys: each
    /// reaches the library parameters, and a value out of range names its key.
    #[test]
    fn genesis_and_test_settings_reach_the_params() {
        let d = cfg::default_config();
        let (p, t) = (specimen_params(&d), test_params(&d).unwrap());
        assert_eq!(
            (p.cloud_porosity, p.installation_gap, p.eliminate_floaters),
            (0.08, 0.0, true)
        );
        assert_eq!(p.settings.max_overlap_ratio, 0.5);
        assert_eq!((t.record_every, t.fast_factor), (200, 4.0));
        let text = "[specimen]\ncloud_porosity = 0.12\ninstallation_gap = \"1 um\"\n\
                    eliminate_floaters = false\n[test]\nadaptive_fast_factor = 2\n\
                    record_every = 50\n[numerics]\nmax_overlap_ratio = 0.3\n";
        let c = cfg::parse_str(text, "set.toml", &[]).unwrap();
        let (p, t) = (specimen_params(&c), test_params(&c).unwrap());
        assert_eq!(
            (p.cloud_porosity, p.installation_gap, p.eliminate_floaters),
            (0.12, 1e-6, false)
        );
        assert_eq!(p.settings.max_overlap_ratio, 0.3);
        assert_eq!((t.record_every, t.fast_factor), (50, 2.0));
        // without the adaptive schedule the platens never go faster
        let c = cfg::parse_str("[test]\nadaptive_rate = false\n", "c.toml", &[]).unwrap();
        assert_eq!(test_params(&c).unwrap().fast_factor, 1.0);
        for (set, key) in [
            ("specimen.cloud_porosity=1", "specimen.cloud_porosity"),
            (
                "specimen.installation_gap=-1e-6",
                "specimen.installation_gap",
            ),
            ("test.record_every=0", "test.record_every"),
            ("test.record_every=2.5", "test.record_every"),
            ("test.adaptive_fast_factor=0.5", "test.adaptive_fast_factor"),
            ("numerics.max_overlap_ratio=0", "numerics.max_overlap_ratio"),
        ] {
            let e = cfg::parse_str("", "bad.toml", &[set.into()]).unwrap_err();
            assert!(e.to_string().contains(key), "{set}: {e}");
        }
    }

    /// A key only another test kind reads is checked, then 0 in the resolved job: a UCS job
    /// with a confining stress is the plain UCS job, a biaxial job keeps it.
    #[test]
    fn keys_of_other_tests_are_cleared_after_their_checks() {
        let plain = cfg::default_config();
        let ucs = |set: &str| cfg::parse_str("", "u.toml", &[set.into()]);
        assert_eq!(ucs("test.confining_stress=5e6").unwrap(), plain);
        assert_eq!(ucs("test.grip_length=0.01").unwrap(), plain);
        assert!(ucs("test.confining_stress=-5e6")
            .unwrap_err()
            .to_string()
            .contains("test.confining_stress"));
        let biaxial = cfg::parse_str(
            "[test]\nkind = \"biaxial\"\nconfining_stress = \"5 MPa\"\n",
            "b.toml",
            &[],
        )
        .unwrap();
        assert_eq!(biaxial.test.confining_stress, 5e6);
        assert_eq!(biaxial.test.grip_length, 0.0);
        let tension = cfg::parse_str("[test]\nkind = \"tension\"\n", "t.toml", &[]).unwrap();
        assert_eq!(tension.test.grip_length, 0.1 * tension.specimen.height);
        // the resolved job reads back to itself
        let again = cfg::parse_str(&biaxial.to_toml_string(), "again.toml", &[]).unwrap();
        assert_eq!(again, biaxial);
    }
}
