//! The job file as written: every key optional, quantities with units. The derived
//! `deny_unknown_fields` deserializers reject unknown keys and list the allowed ones.

use std::fmt;
use std::marker::PhantomData;

use serde::de::{self, Deserializer, Visitor};
use serde::Deserialize;

use crate::types::{
    CrackInitiation, DampingVelocity, GrainPreset, JointKinematics, JointNormal, JointsBetween,
    LateralStrain, ModulusMethod, Packing, PackingRelaxation, Resolution, Shape, StiffnessReading,
    TestKind, TimestepMethod,
};
use crate::units::{parse_quantity, QuantityKind};

/// A unit kind at the type level.
pub(crate) trait UnitKind {
    const KIND: QuantityKind;
    /// The newtype-struct name a [`Q`] of this kind deserializes under, so that a deserializer
    /// can tell the kind (the schema walker of `schema.rs`; the document's deserializer reads
    /// any newtype struct as its content).
    const NAME: &'static str;
}

macro_rules! kinds {
    ($($name:ident => $kind:ident),* $(,)?) => {
        $(
            #[derive(Debug, Clone, Copy)]
            pub(crate) struct $name;
            impl UnitKind for $name {
                const KIND: QuantityKind = QuantityKind::$kind;
                const NAME: &'static str = concat!("feldspar_config::quantity::", stringify!($kind));
            }
        )*

        /// The quantity kind whose [`Q`] deserializes as the newtype struct `name`.
        pub(crate) fn quantity_kind(name: &str) -> Option<QuantityKind> {
            $(
                if name == <$name as UnitKind>::NAME {
                    return Some(QuantityKind::$kind);
                }
            )*
            None
        }
    };
}

kinds! {
    LengthU => Length,
    StressU => Stress,
    VelocityU => Velocity,
    StrainRateU => StrainRate,
    AngleU => Angle,
    DensityU => Density,
    TimeU => Time,
    NumberU => Dimensionless,
}

/// A quantity of kind `K`, in the stored unit (SI; degrees for angles).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Q<K>(pub f64, PhantomData<K>);

pub(crate) type Length = Q<LengthU>;
pub(crate) type Stress = Q<StressU>;
pub(crate) type Velocity = Q<VelocityU>;
pub(crate) type StrainRate = Q<StrainRateU>;
pub(crate) type Angle = Q<AngleU>;
pub(crate) type Density = Q<DensityU>;
pub(crate) type Time = Q<TimeU>;
pub(crate) type Number = Q<NumberU>;

struct QVisitor<K>(PhantomData<K>);

impl<K: UnitKind> QVisitor<K> {
    fn number<E: de::Error>(v: f64) -> Result<Q<K>, E> {
        if v.is_nan() {
            Err(E::custom("nan is not allowed"))
        } else {
            Ok(Q(v, PhantomData))
        }
    }
}

impl<K: UnitKind> Visitor<'_> for QVisitor<K> {
    type Value = Q<K>;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let kind = K::KIND;
        if kind == QuantityKind::Dimensionless {
            f.write_str("a plain number")
        } else {
            write!(
                f,
                "{} (a number in {}, or a string such as \"{}\"; units {})",
                kind.description(),
                kind.base_unit(),
                kind.example(),
                kind.unit_list()
            )
        }
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Q<K>, E> {
        Self::number(v as f64)
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Q<K>, E> {
        Self::number(v as f64)
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Q<K>, E> {
        Self::number(v)
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Q<K>, E> {
        parse_quantity(v, K::KIND)
            .map(|x| Q(x, PhantomData))
            .map_err(E::custom)
    }
}

impl<'de, K: UnitKind> Deserialize<'de> for Q<K> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_newtype_struct(K::NAME, QVisitor(PhantomData))
    }
}

/// The seed as a TOML integer (checked for sign later).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Seed(pub i64);

impl<'de> Deserialize<'de> for Seed {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Seed;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a whole number >= 0")
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Seed, E> {
                Ok(Seed(v))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Seed, E> {
                i64::try_from(v)
                    .map(Seed)
                    .map_err(|_| E::custom("the seed must be below 2^63"))
            }
        }
        d.deserialize_i64(V)
    }
}

/// The whole job file.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default, expecting = "a table")]
pub(crate) struct RawConfig {
    pub seed: Option<Seed>,
    pub material: Option<String>,
    pub specimen: RawSpecimen,
    pub grains: RawGrains,
    pub minerals: RawMinerals,
    pub smooth_joint: Option<RawSmoothJoint>,
    pub test: RawTest,
    pub numerics: RawNumerics,
    pub output: RawOutput,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default, expecting = "a table")]
pub(crate) struct RawSpecimen {
    pub shape: Option<Shape>,
    pub resolution: Option<Resolution>,
    pub rmin: Option<Length>,
    pub rmax_ratio: Option<Number>,
    pub radius_bins: Option<RawRadiusBins>,
    pub width: Option<Length>,
    pub height: Option<Length>,
    pub diameter: Option<Length>,
    pub installation_stress: Option<Stress>,
    pub packing: Option<Packing>,
    pub packing_relaxation: Option<PackingRelaxation>,
    pub cloud_porosity: Option<Number>,
    pub installation_gap: Option<Length>,
    pub eliminate_floaters: Option<bool>,
    pub load: Option<String>,
}

/// `specimen.radius_bins`: an array of bin tables (inline or `[[specimen.radius_bins]]`).
#[derive(Debug, Default)]
pub(crate) struct RawRadiusBins(pub Vec<RawRadiusBin>);

impl<'de> Deserialize<'de> for RawRadiusBins {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawRadiusBins;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(
                    "an array of bins such as \
                     [{ lo = 1.0, hi = 1.2, volume_fraction = 0.6 }, \
                     { lo = 1.2, hi = 1.55, volume_fraction = 0.4 }]",
                )
            }
            fn visit_seq<A: de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<RawRadiusBins, A::Error> {
                let mut bins = Vec::new();
                while let Some(b) = seq.next_element::<RawRadiusBin>()? {
                    bins.push(b);
                }
                Ok(RawRadiusBins(bins))
            }
        }
        d.deserialize_seq(V)
    }
}

/// One radius bin; radii in multiples of `specimen.rmin`.
#[derive(Debug, Default, Clone, Copy, Deserialize)]
#[serde(
    deny_unknown_fields,
    default,
    expecting = "a table { lo = ..., hi = ..., volume_fraction = ... }"
)]
pub(crate) struct RawRadiusBin {
    pub lo: Option<Number>,
    pub hi: Option<Number>,
    pub volume_fraction: Option<Number>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default, expecting = "a table")]
pub(crate) struct RawGrains {
    pub enabled: Option<bool>,
    pub preset: Option<GrainPreset>,
    pub min_diameter: Option<Length>,
    pub max_diameter: Option<Length>,
}

/// `[minerals.*]`: one optional table per allowed mineral name (an unknown name is an unknown
/// key, reported with the list of minerals).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default, expecting = "a table of minerals")]
pub(crate) struct RawMinerals {
    pub quartz: Option<RawMineral>,
    pub alkali_feldspar: Option<RawMineral>,
    pub plagioclase: Option<RawMineral>,
    pub biotite: Option<RawMineral>,
    pub hornblende: Option<RawMineral>,
    pub muscovite: Option<RawMineral>,
    pub calcite: Option<RawMineral>,
}

impl RawMinerals {
    /// The given minerals, in the fixed order.
    pub fn into_list(self) -> Vec<(&'static str, RawMineral)> {
        let all = [
            ("quartz", self.quartz),
            ("alkali_feldspar", self.alkali_feldspar),
            ("plagioclase", self.plagioclase),
            ("biotite", self.biotite),
            ("hornblende", self.hornblende),
            ("muscovite", self.muscovite),
            ("calcite", self.calcite),
        ];
        all.into_iter()
            .filter_map(|(name, m)| m.map(|m| (name, m)))
            .collect()
    }
}

#[derive(Debug, Default, Clone, Deserialize)]
#[serde(
    deny_unknown_fields,
    default,
    expecting = "a table of mineral properties"
)]
pub(crate) struct RawMineral {
    pub fraction: Option<Number>,
    pub density: Option<Density>,
    pub emod: Option<Stress>,
    pub kratio: Option<Number>,
    pub fric: Option<Number>,
    pub pb_emod: Option<Stress>,
    pub pb_kratio: Option<Number>,
    pub pb_ten: Option<Stress>,
    pub pb_coh: Option<Stress>,
    pub pb_fa: Option<Angle>,
    pub pb_rmul: Option<Number>,
    pub pb_mcf: Option<Number>,
    pub min_diameter: Option<Length>,
    pub max_diameter: Option<Length>,
}

#[derive(Debug, Default, Clone, Deserialize)]
#[serde(deny_unknown_fields, default, expecting = "a table")]
pub(crate) struct RawSmoothJoint {
    pub sj_kn_factor: Option<Number>,
    pub sj_ks_factor: Option<Number>,
    pub stiffness_reading: Option<StiffnessReading>,
    pub sj_ten: Option<Stress>,
    pub sj_coh: Option<Stress>,
    pub sj_fa: Option<Angle>,
    pub sj_fric: Option<Number>,
    pub sj_da: Option<Angle>,
    pub sj_rmul: Option<Number>,
    pub kinematics: Option<JointKinematics>,
    pub normal: Option<JointNormal>,
    pub between: Option<JointsBetween>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default, expecting = "a table")]
pub(crate) struct RawTest {
    pub kind: Option<TestKind>,
    pub loading_rate: Option<Velocity>,
    pub strain_rate: Option<StrainRate>,
    pub seating_stress: Option<Stress>,
    pub stop_fraction: Option<Number>,
    pub max_strain: Option<Number>,
    pub platen_emod: Option<Stress>,
    pub platen_fric: Option<Number>,
    pub modulus_method: Option<ModulusMethod>,
    pub adaptive_rate: Option<bool>,
    pub adaptive_fast_factor: Option<Number>,
    pub record_every: Option<Number>,
    pub adaptive_ramp_steps: Option<Number>,
    pub adaptive_ramp_strain: Option<Number>,
    pub lateral_strain: Option<LateralStrain>,
    pub confining_stress: Option<Stress>,
    pub grip_length: Option<Length>,
    pub crack_initiation: Option<CrackInitiation>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default, expecting = "a table")]
pub(crate) struct RawNumerics {
    pub damping: Option<Number>,
    pub damping_velocity: Option<DampingVelocity>,
    pub timestep_safety: Option<Number>,
    pub timestep_method: Option<TimestepMethod>,
    pub rotational_inertia_scale: Option<Number>,
    pub skin: Option<Number>,
    pub active_skin: Option<Number>,
    pub energy: Option<bool>,
    pub max_overlap_ratio: Option<Number>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default, expecting = "a table")]
pub(crate) struct RawOutput {
    pub png: Option<bool>,
    pub vtk: Option<bool>,
    pub checkpoint_interval: Option<Time>,
}
