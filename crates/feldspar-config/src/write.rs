//! Writing a resolved configuration back as a job file: every value spelled out, plain SI
//! numbers, one comment per value with its unit.

use std::fmt::Write as _;

use crate::types::{variant_name as name, AdaptiveRamp, Config, LoadingRate};

/// A float as a TOML number: the shortest text that reads back as the same `f64` (`inf`,
/// `-inf` and `nan` as TOML spells them). Job files, `--set` overrides and the calibration's
/// overrides are written with it.
pub fn toml_number(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { "inf" } else { "-inf" }.into()
    } else {
        format!("{x:?}")
    }
}

fn string(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

struct W(String);

impl W {
    fn header(&mut self, name: &str) {
        let _ = write!(self.0, "\n[{name}]\n");
    }

    fn raw(&mut self, key: &str, value: &str, comment: &str) {
        let line = format!("{key} = {value}");
        if comment.is_empty() {
            let _ = writeln!(self.0, "{line}");
        } else {
            let _ = writeln!(self.0, "{line:<32} # {comment}");
        }
    }

    fn f(&mut self, key: &str, x: f64, comment: &str) {
        self.raw(key, &toml_number(x), comment);
    }

    fn s(&mut self, key: &str, v: &str, comment: &str) {
        self.raw(key, &string(v), comment);
    }

    fn u(&mut self, key: &str, n: u64, comment: &str) {
        self.raw(key, &n.to_string(), comment);
    }

    fn b(&mut self, key: &str, v: bool, comment: &str) {
        self.raw(key, if v { "true" } else { "false" }, comment);
    }
}

impl Config {
    /// The configuration as a job file that spells out every value (defaults and preset values
    /// included) as plain SI numbers (angles in degrees). Loading it gives back an equal
    /// `Config`.
    pub fn to_toml_string(&self) -> String {
        let mut w = W(String::new());
        w.0.push_str(
            "# Feldspar job file, fully resolved: every value spelled out, SI units (angles in deg).\n",
        );
        w.raw("seed", &self.seed.to_string(), "random seed");
        w.s("material", &self.material, "preset the minerals came from");

        let s = &self.specimen;
        w.header("specimen");
        w.s("shape", &name(&s.shape), "rectangle | disk | lattice");
        w.s(
            "resolution",
            &name(&s.resolution),
            "quick | paper (rmin below wins)",
        );
        w.f("rmin", s.rmin, "m, minimum particle radius");
        w.f("rmax_ratio", s.rmax_ratio, "Rmax/Rmin");
        if !s.radius_bins.is_empty() {
            let bins: Vec<String> = s
                .radius_bins
                .iter()
                .map(|b| {
                    format!(
                        "{{ lo = {}, hi = {}, volume_fraction = {} }}",
                        toml_number(b.lo),
                        toml_number(b.hi),
                        toml_number(b.volume_fraction)
                    )
                })
                .collect();
            w.raw(
                "radius_bins",
                &format!("[{}]", bins.join(", ")),
                "x rmin, area fractions (PFC ball distribute bins)",
            );
        }
        w.f("width", s.width, "m");
        w.f("height", s.height, "m");
        w.f("diameter", s.diameter, "m (disk)");
        w.f("installation_stress", s.installation_stress, "Pa (pk_Pm)");
        w.s(
            "packing",
            &name(&s.packing),
            "grain_scaling (boundary_contraction is not implemented)",
        );
        w.s(
            "packing_relaxation",
            &name(&s.packing_relaxation),
            "fire | local_damping",
        );
        w.f(
            "cloud_porosity",
            s.cloud_porosity,
            "porosity of genesis' initial cloud",
        );
        w.f(
            "installation_gap",
            s.installation_gap,
            "m, pairs this close are bonded (pbm_igap)",
        );
        w.b(
            "eliminate_floaters",
            s.eliminate_floaters,
            "grow disks with fewer than 3 contacts",
        );
        if let Some(p) = &s.load {
            w.s("load", &p.to_string_lossy(), "saved specimen to load");
        }

        let g = &self.grains;
        w.header("grains");
        w.b("enabled", g.enabled, "grain structure with smooth joints");
        if let Some(p) = g.preset {
            w.s(
                "preset",
                &name(&p),
                "grain-size series (sets the diameters)",
            );
        }
        w.f("min_diameter", g.min_diameter, "m");
        w.f("max_diameter", g.max_diameter, "m");

        for (name, m) in self.minerals_in_order() {
            w.header(&format!("minerals.{name}"));
            w.f("fraction", m.fraction, "area fraction");
            w.f("density", m.linear.density, "kg/m3");
            w.f("emod", m.linear.emod, "Pa, contact E*");
            w.f("kratio", m.linear.kratio, "kn/ks");
            w.f("fric", m.linear.fric, "friction coefficient");
            w.f("pb_emod", m.bond.pb_emod, "Pa, parallel-bond modulus");
            w.f("pb_kratio", m.bond.pb_kratio, "parallel-bond kn/ks");
            w.f("pb_ten", m.bond.pb_ten, "Pa, bond tensile strength");
            w.f("pb_coh", m.bond.pb_coh, "Pa, bond cohesion");
            w.f("pb_fa", m.bond.pb_fa, "deg, bond friction angle");
            w.f("pb_rmul", m.bond.pb_rmul, "bond radius multiplier");
            w.f("pb_mcf", m.bond.pb_mcf, "moment-contribution factor");
            if let Some(d) = m.min_diameter {
                w.f("min_diameter", d, "m, grain size of this mineral");
            }
            if let Some(d) = m.max_diameter {
                w.f("max_diameter", d, "m, grain size of this mineral");
            }
        }
        // Minerals under names outside the fixed list cannot pass validation; written anyway so
        // that nothing is lost silently.
        for (name, m) in &self.minerals {
            if crate::MINERAL_NAMES.contains(&name.as_str()) {
                continue;
            }
            w.header(&format!("minerals.{}", string(name)));
            w.f("fraction", m.fraction, "");
        }

        let j = &self.smooth_joint;
        w.header("smooth_joint");
        w.f(
            "sj_kn_factor",
            j.sj_kn_factor,
            "on the reference normal stiffness",
        );
        w.f(
            "sj_ks_factor",
            j.sj_ks_factor,
            "on the reference shear stiffness",
        );
        w.s("stiffness_reading", &name(&j.reading), "A | B");
        w.f("sj_ten", j.sj_ten, "Pa, bond tensile strength");
        w.f("sj_coh", j.sj_coh, "Pa, bond cohesion");
        w.f("sj_fa", j.sj_fa, "deg, bond friction angle");
        w.f("sj_fric", j.sj_fric, "friction coefficient");
        w.f("sj_da", j.sj_da, "deg, dilation angle");
        w.f("sj_rmul", j.sj_rmul, "radius multiplier");
        w.s(
            "kinematics",
            &name(&j.kinematics),
            "contact_point (PFC) | centres (YADE JCFpm: no moments)",
        );
        w.s(
            "normal",
            &name(&j.normal),
            "crossed_edge (PFC: the grain edge the centre line crosses) | sites",
        );
        w.s(
            "between",
            &name(&j.between),
            "grains (every grain boundary) | minerals (only between minerals)",
        );

        let t = &self.test;
        w.header("test");
        w.s(
            "kind",
            &name(&t.kind),
            "ucs | bts | biaxial | tension | none",
        );
        match t.loading_rate {
            LoadingRate::PlatenVelocity(v) => w.f("loading_rate", v, "m/s, each platen"),
            LoadingRate::StrainRate(r) => w.f("strain_rate", r, "1/s"),
        }
        w.f("seating_stress", t.seating_stress, "Pa");
        w.f("stop_fraction", t.stop_fraction, "of peak, post-peak");
        w.f("max_strain", t.max_strain, "axial strain limit");
        w.f("platen_emod", t.platen_emod, "Pa");
        w.f("platen_fric", t.platen_fric, "friction coefficient");
        w.s(
            "modulus_method",
            &name(&t.modulus_method),
            "secant50 | tangent50 | linear_fit",
        );
        w.s(
            "lateral_strain",
            &name(&t.lateral_strain),
            "circles | outermost",
        );
        w.f("confining_stress", t.confining_stress, "Pa, biaxial");
        w.f("grip_length", t.grip_length, "m, direct tension");
        w.s(
            "crack_initiation",
            &name(&t.crack_initiation),
            "volumetric | crack_count",
        );
        w.b("adaptive_rate", t.adaptive_rate, "");
        w.f(
            "adaptive_fast_factor",
            t.adaptive_fast_factor,
            "x the loading rate until the first crack",
        );
        w.u(
            "record_every",
            t.record_every,
            "steps between the curve's points",
        );
        match t.adaptive_ramp {
            AdaptiveRamp::Strain(e) => w.f(
                "adaptive_ramp_strain",
                e,
                "axial strain of the slow-down ramp",
            ),
            AdaptiveRamp::Steps(n) => w.u("adaptive_ramp_steps", n, "steps of the slow-down ramp"),
        }

        let n = &self.numerics;
        w.header("numerics");
        w.f("damping", n.damping, "local damping");
        w.s(
            "damping_velocity",
            &name(&n.damping_velocity),
            "half_step | predicted",
        );
        w.f(
            "timestep_safety",
            n.timestep_safety,
            "on the critical time step",
        );
        w.s(
            "timestep_method",
            &name(&n.timestep_method),
            "eigenvalue | pfc",
        );
        w.f(
            "rotational_inertia_scale",
            n.rotational_inertia_scale,
            "disks' moments of inertia x this in tests, [1, 100]",
        );
        w.f("skin", n.skin, "Verlet skin, fraction of rmin");
        w.f(
            "active_skin",
            n.active_skin,
            "open candidates farther than this sleep (exact), fraction of rmin",
        );
        w.b("energy", n.energy, "track energy terms");
        w.f(
            "max_overlap_ratio",
            n.max_overlap_ratio,
            "largest overlap / smaller radius before a run stops",
        );

        let o = &self.output;
        w.header("output");
        w.b("png", o.png, "");
        w.b("vtk", o.vtk, "");
        w.f("checkpoint_interval", o.checkpoint_interval, "s");
        w.0
    }
}
