//! Range and consistency checks of a resolved [`Config`].

use crate::error::{ConfigError, ErrorKind, Fault, Location};
use crate::types::{Config, LoadingRate, RadiusBin, Shape, TestKind, MATERIALS, MINERAL_NAMES};

/// The allowed range of a number.
#[derive(Clone, Copy)]
enum R {
    /// > 0, finite.
    Positive,
    /// >= 0, finite.
    NonNegative,
    /// >= 0, may be infinite (strengths).
    Strength,
    /// [lo, hi] (finite).
    Closed(f64, f64),
    /// [lo, hi).
    ClosedOpen(f64, f64),
    /// (lo, hi).
    Open(f64, f64),
    /// (lo, hi].
    OpenClosed(f64, f64),
    /// >= lo, finite.
    AtLeast(f64),
}

impl R {
    fn contains(self, x: f64) -> bool {
        if x.is_nan() {
            return false;
        }
        match self {
            R::Positive => x.is_finite() && x > 0.0,
            R::NonNegative => x.is_finite() && x >= 0.0,
            R::Strength => x >= 0.0,
            R::Closed(lo, hi) => x >= lo && x <= hi,
            R::ClosedOpen(lo, hi) => x >= lo && x < hi,
            R::Open(lo, hi) => x > lo && x < hi,
            R::OpenClosed(lo, hi) => x > lo && x <= hi,
            R::AtLeast(lo) => x.is_finite() && x >= lo,
        }
    }

    fn describe(self, unit: &str) -> String {
        let u = if unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}")
        };
        match self {
            R::Positive => format!("must be a finite number > 0{u}"),
            R::NonNegative => format!("must be a finite number >= 0{u}"),
            R::Strength => format!("must be >= 0{u} (inf for unbreakable)"),
            R::Closed(lo, hi) => format!("must be in [{lo}, {hi}]{u}"),
            R::ClosedOpen(lo, hi) => format!("must be in [{lo}, {hi}){u}"),
            R::Open(lo, hi) => format!("must be in ({lo}, {hi}){u}"),
            R::OpenClosed(lo, hi) => format!("must be in ({lo}, {hi}]{u}"),
            R::AtLeast(lo) => format!("must be a finite number >= {lo}{u}"),
        }
    }
}

fn check(key: &str, x: f64, unit: &str, range: R) -> Result<(), Fault> {
    if range.contains(x) {
        Ok(())
    } else {
        let got = if unit.is_empty() {
            format!("{x}")
        } else {
            format!("{x} {unit}")
        };
        Err(Fault::new(
            ErrorKind::OutOfRange,
            key,
            format!("{got} is out of range: {}", range.describe(unit)),
        ))
    }
}

impl Config {
    /// Checks every value against its allowed range and the values against each other.
    ///
    /// [`crate::parse_str`] and [`crate::load`] call this; a configuration built or changed in
    /// code can be checked with it. The error names the dotted key (its origin is empty).
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.faults()
            .map_err(|f| f.into_error("", Location::Unknown))
    }

    pub(crate) fn faults(&self) -> Result<(), Fault> {
        if self.seed > i64::MAX as u64 {
            return Err(Fault::new(
                ErrorKind::OutOfRange,
                "seed",
                format!(
                    "{} is out of range: TOML integers stop at 2^63-1",
                    self.seed
                ),
            ));
        }
        if self.material != "none" && !MATERIALS.contains(&self.material.as_str()) {
            return Err(Fault::new(
                ErrorKind::InvalidValue,
                "material",
                format!("unknown material {:?}", self.material),
            ));
        }

        let s = &self.specimen;
        check("specimen.rmin", s.rmin, "m", R::Positive)?;
        check("specimen.rmax_ratio", s.rmax_ratio, "", R::AtLeast(1.0))?;
        if s.shape == Shape::Lattice && s.rmax_ratio != 1.0 {
            return Err(Fault::new(
                ErrorKind::Conflict,
                "specimen.rmax_ratio",
                "a lattice has equal radii, so rmax_ratio must be 1",
            ));
        }
        if !s.radius_bins.is_empty() {
            if s.shape == Shape::Lattice {
                return Err(Fault::new(
                    ErrorKind::Conflict,
                    "specimen.radius_bins",
                    "a lattice has equal radii rmin, so radius_bins must be absent or empty \
                     (they are for shape = \"rectangle\" or \"disk\")",
                )
                .near("specimen.shape"));
            }
            radius_bins(&s.radius_bins, s.rmax_ratio)?;
        }
        check("specimen.width", s.width, "m", R::Positive)?;
        check("specimen.height", s.height, "m", R::Positive)?;
        check("specimen.diameter", s.diameter, "m", R::Positive)?;
        check(
            "specimen.installation_stress",
            s.installation_stress,
            "Pa",
            R::Positive,
        )?;
        check(
            "specimen.cloud_porosity",
            s.cloud_porosity,
            "",
            R::Open(0.0, 1.0),
        )?;
        check(
            "specimen.installation_gap",
            s.installation_gap,
            "m",
            R::NonNegative,
        )?;
        let (smallest, what) = match s.shape {
            Shape::Disk => (s.diameter, "diameter"),
            Shape::Rectangle | Shape::Lattice => (s.width.min(s.height), "width and height"),
        };
        // A specimen must be several particles across.
        if 4.0 * s.rmax() > smallest {
            return Err(Fault::new(
                ErrorKind::OutOfRange,
                "specimen.rmin",
                format!(
                    "particles of radius up to {} m do not fit: the specimen {what} must be at \
                     least two particle diameters ({} m)",
                    s.rmax(),
                    4.0 * s.rmax()
                ),
            ));
        }

        let g = &self.grains;
        check("grains.min_diameter", g.min_diameter, "m", R::Positive)?;
        check("grains.max_diameter", g.max_diameter, "m", R::Positive)?;
        if g.max_diameter < g.min_diameter {
            return Err(Fault::new(
                ErrorKind::OutOfRange,
                "grains.max_diameter",
                format!(
                    "{} m is smaller than grains.min_diameter ({} m)",
                    g.max_diameter, g.min_diameter
                ),
            ));
        }

        if self.minerals.is_empty() {
            return Err(Fault::new(
                ErrorKind::Missing,
                "minerals",
                "no minerals; at least one is needed",
            ));
        }
        let mut sum = 0.0;
        for (name, m) in &self.minerals {
            let key = |field: &str| format!("minerals.{name}.{field}");
            if !MINERAL_NAMES.contains(&name.as_str()) {
                return Err(Fault::new(
                    ErrorKind::UnknownKey,
                    format!("minerals.{name}"),
                    format!(
                        "unknown mineral {name:?}; allowed minerals: {}",
                        crate::units::or_list(MINERAL_NAMES.iter().copied())
                    ),
                ));
            }
            check(&key("fraction"), m.fraction, "", R::Closed(0.0, 1.0))?;
            check(&key("density"), m.linear.density, "kg/m3", R::Positive)?;
            check(&key("emod"), m.linear.emod, "Pa", R::Positive)?;
            check(&key("kratio"), m.linear.kratio, "", R::Positive)?;
            check(&key("fric"), m.linear.fric, "", R::NonNegative)?;
            check(&key("pb_emod"), m.bond.pb_emod, "Pa", R::Positive)?;
            check(&key("pb_kratio"), m.bond.pb_kratio, "", R::Positive)?;
            check(&key("pb_ten"), m.bond.pb_ten, "Pa", R::Strength)?;
            check(&key("pb_coh"), m.bond.pb_coh, "Pa", R::Strength)?;
            check(&key("pb_fa"), m.bond.pb_fa, "deg", R::ClosedOpen(0.0, 90.0))?;
            check(&key("pb_rmul"), m.bond.pb_rmul, "", R::Positive)?;
            check(&key("pb_mcf"), m.bond.pb_mcf, "", R::Closed(0.0, 1.0))?;
            if let Some(d) = m.min_diameter {
                check(&key("min_diameter"), d, "m", R::Positive)?;
            }
            if let Some(d) = m.max_diameter {
                check(&key("max_diameter"), d, "m", R::Positive)?;
            }
            let lo = m.min_diameter.unwrap_or(g.min_diameter);
            let hi = m.max_diameter.unwrap_or(g.max_diameter);
            if hi < lo {
                let field = if m.max_diameter.is_some() {
                    "max_diameter"
                } else {
                    "min_diameter"
                };
                return Err(Fault::new(
                    ErrorKind::OutOfRange,
                    key(field),
                    format!("the grain diameters of {name} are {lo} m to {hi} m: min > max"),
                ));
            }
            sum += m.fraction;
        }
        if (sum - 1.0).abs() > 1e-6 {
            let terms: Vec<String> = self
                .minerals_in_order()
                .iter()
                .map(|(n, m)| format!("{n} {}", m.fraction))
                .collect();
            return Err(Fault::new(
                ErrorKind::OutOfRange,
                "minerals",
                format!(
                    "the mineral fractions sum to {sum}, not 1 (within 1e-6): {}",
                    terms.join(" + ")
                ),
            ));
        }

        let j = &self.smooth_joint;
        let factor = if g.enabled {
            R::Positive
        } else {
            R::NonNegative
        };
        check("smooth_joint.sj_kn_factor", j.sj_kn_factor, "", factor)?;
        check("smooth_joint.sj_ks_factor", j.sj_ks_factor, "", factor)?;
        check("smooth_joint.sj_ten", j.sj_ten, "Pa", R::Strength)?;
        check("smooth_joint.sj_coh", j.sj_coh, "Pa", R::Strength)?;
        check(
            "smooth_joint.sj_fa",
            j.sj_fa,
            "deg",
            R::ClosedOpen(0.0, 90.0),
        )?;
        check("smooth_joint.sj_fric", j.sj_fric, "", R::NonNegative)?;
        check(
            "smooth_joint.sj_da",
            j.sj_da,
            "deg",
            R::ClosedOpen(0.0, 90.0),
        )?;
        check("smooth_joint.sj_rmul", j.sj_rmul, "", R::Positive)?;

        let t = &self.test;
        match t.loading_rate {
            LoadingRate::PlatenVelocity(v) => check("test.loading_rate", v, "m/s", R::Positive)?,
            LoadingRate::StrainRate(r) => check("test.strain_rate", r, "1/s", R::Positive)?,
        }
        check(
            "test.seating_stress",
            t.seating_stress,
            "Pa",
            R::NonNegative,
        )?;
        check("test.stop_fraction", t.stop_fraction, "", R::Open(0.0, 1.0))?;
        check("test.max_strain", t.max_strain, "", R::OpenClosed(0.0, 1.0))?;
        check("test.platen_emod", t.platen_emod, "Pa", R::Positive)?;
        check("test.platen_fric", t.platen_fric, "", R::NonNegative)?;
        check(
            "test.confining_stress",
            t.confining_stress,
            "Pa",
            R::NonNegative,
        )?;
        if t.kind == TestKind::Biaxial && t.confining_stress <= 0.0 {
            return Err(Fault::new(
                ErrorKind::OutOfRange,
                "test.confining_stress",
                format!(
                    "{} Pa is out of range: a biaxial test needs a confining stress > 0 \
                     (for none, use test.kind = \"ucs\")",
                    t.confining_stress
                ),
            ));
        }
        if matches!(t.kind, TestKind::Biaxial | TestKind::Tension) && s.shape == Shape::Disk {
            return Err(Fault::new(
                ErrorKind::Conflict,
                "test.kind",
                format!(
                    "a {} test needs specimen.shape = {}, not \"disk\"",
                    t.kind.name(),
                    t.kind.shapes()
                ),
            )
            .near("specimen.shape"));
        }
        if t.kind == TestKind::Tension {
            check("test.grip_length", t.grip_length, "m", R::Positive)?;
            if 2.0 * t.grip_length >= s.height {
                return Err(Fault::new(
                    ErrorKind::OutOfRange,
                    "test.grip_length",
                    format!(
                        "{} m is out of range: two grips must leave a free length, so it must \
                         be below half the height ({} m)",
                        t.grip_length,
                        0.5 * s.height
                    ),
                ));
            }
        }
        if t.kind == TestKind::Bts && s.shape != Shape::Disk {
            return Err(Fault::new(
                ErrorKind::Conflict,
                "test.kind",
                format!(
                    "a Brazilian test (\"bts\") needs specimen.shape = \"disk\", not {:?}",
                    crate::types::variant_name(&s.shape)
                ),
            )
            .near("specimen.shape"));
        }

        let n = &self.numerics;
        check("numerics.damping", n.damping, "", R::ClosedOpen(0.0, 1.0))?;
        check(
            "numerics.timestep_safety",
            n.timestep_safety,
            "",
            R::OpenClosed(0.0, 1.0),
        )?;
        check(
            "numerics.rotational_inertia_scale",
            n.rotational_inertia_scale,
            "",
            R::Closed(1.0, 100.0),
        )?;
        check("numerics.skin", n.skin, "", R::Positive)?;
        check("numerics.active_skin", n.active_skin, "", R::Positive)?;
        check(
            "numerics.max_overlap_ratio",
            n.max_overlap_ratio,
            "",
            R::OpenClosed(0.0, 1.0),
        )?;
        check(
            "test.adaptive_fast_factor",
            self.test.adaptive_fast_factor,
            "",
            R::Closed(1.0, 100.0),
        )?;

        check(
            "output.checkpoint_interval",
            self.output.checkpoint_interval,
            "s",
            R::Positive,
        )?;
        Ok(())
    }
}

/// `specimen.radius_bins` against `rmax_ratio` (already checked >= 1): each bin
/// 1 <= lo <= hi <= rmax_ratio (multiples of rmin), fractions in (0, 1] summing to 1.
fn radius_bins(bins: &[RadiusBin], rmax_ratio: f64) -> Result<(), Fault> {
    let out = |key: String, x: f64, allowed: String| {
        Err(Fault::new(
            ErrorKind::OutOfRange,
            key,
            format!("{x} is out of range: {allowed}"),
        ))
    };
    for (k, b) in bins.iter().enumerate() {
        let key = |field: &str| format!("specimen.radius_bins[{k}].{field}");
        if !R::Closed(1.0, rmax_ratio).contains(b.lo) {
            return out(
                key("lo"),
                b.lo,
                format!(
                    "must be in [1, {rmax_ratio}] (a multiple of specimen.rmin, at most \
                     specimen.rmax_ratio = {rmax_ratio})"
                ),
            );
        }
        if !R::Closed(b.lo, rmax_ratio).contains(b.hi) {
            return out(
                key("hi"),
                b.hi,
                format!(
                    "must be in [{}, {rmax_ratio}] (a multiple of specimen.rmin, from this bin's \
                     lo to specimen.rmax_ratio = {rmax_ratio})",
                    b.lo
                ),
            );
        }
        check(
            &key("volume_fraction"),
            b.volume_fraction,
            "",
            R::OpenClosed(0.0, 1.0),
        )?;
    }
    let sum: f64 = bins.iter().map(|b| b.volume_fraction).sum();
    if (sum - 1.0).abs() > 1e-6 {
        let terms: Vec<String> = bins.iter().map(|b| b.volume_fraction.to_string()).collect();
        return Err(Fault::new(
            ErrorKind::OutOfRange,
            "specimen.radius_bins",
            format!(
                "the volume fractions of the radius bins sum to {}, not 1 (within 1e-6): {}",
                (sum * 1e9).round() / 1e9,
                terms.join(" + ")
            ),
        ));
    }
    Ok(())
}
