//! Bonded-material genesis in the manner of PFC (fistPkg25 `mpMake`,
//! docs/reference/grain-structure-and-genesis.md, genesis).
//!
//! 1. **Vessel and grain cloud.** Radii are drawn from the [`RadiusDistribution`] (uniform in
//!    [R_min, R_max], or PFC `ball distribute` bins of given area fractions) until the disks
//!    cover (1 - n_c) of the vessel (cloud porosity n_c, PFC's `pk_nc`, default 0.08 for grain
//!    scaling); centres are placed at random, overlaps allowed. The particle count is fixed here.
//! 2. **Relaxation.** Overlaps are removed geometrically (Jacobi push-apart sweeps of
//!    `push_apart.rs`, the one of the grain structure's packing with other settings) with all
//!    radii scaled by a common factor, shrunk until the cloud relaxes free of overlaps. This
//!    plays the role of PFC's isotropic relaxation phase (`_mpPackIsoState`) and is much cheaper
//!    than cycling stiff contacts from a heavily overlapped cloud. The stage stops at the first
//!    scale that relaxes: pushing the geometric packing towards jamming costs more (about 30 s of
//!    56,722 disks) than the extra DEM steps it saves (measured with `examples/pack.rs`).
//! 3. **Grain scaling to the material pressure P_m** (`pk_procCode = 1`): the DEM with
//!    frictionless linear contacts in a vessel of frictionless walls; radii are multiplied by
//!    (1 + alpha), alpha = dim A (P_m - P) / sum_c k_n (R_1 + R_2) d, cycling to equilibrium
//!    (mean force ratio below `pk_ARatLimit` = 8e-3) between scalings, until
//!    |P - P_m| / P_m <= `pk_PTol` (0.01). P is the average (measurement) stress.
//! 4. **Floaters** (PFC 4 / Potyondy & Cundall 2004, optional, on by default): particles with
//!    fewer than 3 load-carrying contacts are grown by 2 % at a time (at most 5 times) and the
//!    assembly re-equilibrated.
//!
//! Only the static end state of the packing matters, so its dynamics are chosen for speed:
//! every disk gets the same mass (that of the smallest disk at the packing density, its moment
//! of inertia m R^2 / 2 from its own radius), so that no disk lags behind the time step that the
//! smallest one sets, and stages 3 and 4 relax with FIRE ([`crate::fire`],
//! [`PackingRelaxation::Fire`], the default) instead of PFC's local damping. FIRE halves the
//! steps at 14,000-57,000 disks and its step count grows little with the number of disks;
//! PFC's way stays available as [`PackingRelaxation::LocalDamping`] with the coefficient
//! [`PackingParams::damping`] (0.5 by default; at 14,204 disks 0.5 reached the end state in
//! 19,250 steps against 27,500 at PFC's usual 0.7 and 23,750 at 0.3). Both stop on the same
//! criteria (pressure within `pk_PTol`, mean force ratio below 8e-3). The specimen sets the
//! real densities afterwards.
//!
//! Because grain scaling multiplies the drawn radii by a common factor, the final radii are the
//! drawn ones times that factor (reported in [`PackingReport::radius_scale`]), as in PFC.

use crate::fire::Fire;
use crate::push_apart::{push_apart, Containment, PushApart, Region, Share, Sweeps, Tolerance};
use feldspar_core::{DampingVelocity, Engine, LinearMaterial, Settings, TimestepMethod, Wall};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Parameters of the packing procedure.
#[derive(Clone, Debug)]
pub struct PackingParams {
    /// Vessel width (m); the vessel spans [0, width] x [0, height].
    pub width: f64,
    /// Vessel height (m).
    pub height: f64,
    /// Smallest drawn radius (m).
    pub rmin: f64,
    /// R_max / R_min.
    pub rmax_ratio: f64,
    /// Cloud porosity n_c (PFC `pk_nc`).
    pub cloud_porosity: f64,
    /// Material pressure P_m (Pa), the locked-in isotropic stress.
    pub installation_stress: f64,
    /// Relative tolerance on P_m (PFC `pk_PTol`).
    pub stress_tolerance: f64,
    /// Effective modulus of the packing contacts (Pa).
    pub emod: f64,
    /// kn/ks of the packing contacts.
    pub kratio: f64,
    /// Density used while packing (kg/m^3).
    pub density: f64,
    /// Grow floaters until they have 3 contacts.
    pub eliminate_floaters: bool,
    /// Random seed.
    pub seed: u64,
    /// Verlet skin as a fraction of R_min.
    pub skin_ratio: f64,
    /// How the packing DEM relaxes (FIRE by default).
    pub relaxation: PackingRelaxation,
    /// Local damping coefficient of the packing DEM with [`PackingRelaxation::LocalDamping`]
    /// (0.5 in the specimen builder; FIRE runs undamped).
    pub damping: f64,
    /// How the cloud's radii are drawn.
    pub radii: RadiusDistribution,
}

/// One bin of a [`RadiusDistribution::Bins`] distribution (PFC `ball distribute ... bin`):
/// radii uniform in [`lo`, `hi`] x R_min, the bin's disks covering `volume_fraction` of the
/// solid area.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RadiusBin {
    /// Smallest radius of the bin, as a multiple of R_min (>= 1).
    pub lo: f64,
    /// Largest radius of the bin, as a multiple of R_min (>= `lo`, <= R_max / R_min).
    pub hi: f64,
    /// Fraction of the solid area (PFC's volume fraction in 2D) held by the bin; the fractions
    /// of all bins sum to 1.
    pub volume_fraction: f64,
}

/// Distribution from which the cloud's radii are drawn.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum RadiusDistribution {
    /// Uniform in [R_min, R_max] by number (PFC `ball generate radius` and the default of
    /// `ball distribute`; the study's choice).
    #[default]
    Uniform,
    /// PFC `ball distribute ... bin`: each bin gets its share of the solid area, radii uniform
    /// by number within a bin. Weighting the small radii packs more disks in the same area.
    Bins(Vec<RadiusBin>),
}

impl RadiusDistribution {
    /// Check the bins against R_max / R_min = `rmax_ratio`: each `1 <= lo <= hi <= rmax_ratio`,
    /// fractions positive and summing to 1 within 1e-6.
    pub fn validate(&self, rmax_ratio: f64) -> Result<(), String> {
        let RadiusDistribution::Bins(bins) = self else {
            return Ok(());
        };
        if bins.is_empty() {
            return Err("at least one radius bin is needed".into());
        }
        let tol = 1e-9 * rmax_ratio;
        for (k, b) in bins.iter().enumerate() {
            if !(b.lo >= 1.0 - tol && b.hi >= b.lo && b.hi <= rmax_ratio + tol) {
                return Err(format!(
                    "bin {}: radii {} to {} x rmin must satisfy 1 <= lo <= hi <= rmax_ratio = {rmax_ratio}",
                    k + 1,
                    b.lo,
                    b.hi
                ));
            }
            if !(b.volume_fraction > 0.0 && b.volume_fraction <= 1.0) {
                return Err(format!(
                    "bin {}: volume_fraction {} must be in (0, 1]",
                    k + 1,
                    b.volume_fraction
                ));
            }
        }
        let sum: f64 = bins.iter().map(|b| b.volume_fraction).sum();
        if (sum - 1.0).abs() > 1e-6 {
            return Err(format!("the volume fractions sum to {sum}, not 1"));
        }
        Ok(())
    }

    /// Draw radii until they cover `target` (m^2): by bin in order, each bin until its share.
    fn draw(&self, rng: &mut ChaCha8Rng, rmin: f64, rmax_ratio: f64, target: f64) -> Vec<f64> {
        let uniform = [RadiusBin {
            lo: 1.0,
            hi: rmax_ratio,
            volume_fraction: 1.0,
        }];
        let bins: &[RadiusBin] = match self {
            RadiusDistribution::Uniform => &uniform,
            RadiusDistribution::Bins(b) => b,
        };
        let mut radii = Vec::new();
        for b in bins {
            let share = b.volume_fraction * target;
            let mut covered = 0.0;
            while covered < share {
                let r = if b.hi > b.lo {
                    rmin * rng.gen_range(b.lo..b.hi)
                } else {
                    rmin * b.lo
                };
                covered += std::f64::consts::PI * r * r;
                radii.push(r);
            }
        }
        radii
    }
}

/// What the packing achieved.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PackingReport {
    /// Number of particles.
    pub particles: usize,
    /// Porosity 1 - sum(pi R^2)/A of the vessel.
    pub porosity: f64,
    /// Factor by which grain scaling multiplied the drawn radii.
    pub radius_scale: f64,
    /// Final pressure (Pa).
    pub pressure: f64,
    /// DEM steps used.
    pub steps: u64,
    /// Grain-scaling iterations.
    pub scaling_iterations: usize,
    /// Floaters before elimination.
    pub floaters_before: usize,
    /// Floaters after elimination.
    pub floaters_after: usize,
    /// Final mean force ratio.
    pub force_ratio: f64,
    /// How the packing relaxed.
    pub relaxation: PackingRelaxation,
}

/// Errors of specimen genesis.
#[derive(Debug, thiserror::Error)]
pub enum GenesisError {
    /// A parameter is out of range.
    #[error("invalid packing parameter {key}: {msg}")]
    Param {
        /// The parameter.
        key: &'static str,
        /// What is allowed.
        msg: String,
    },
    /// The DEM failed.
    #[error("packing failed: {0}")]
    Engine(#[from] feldspar_core::EngineError),
}

impl PackingParams {
    /// A `width` x `height` vessel with radii from `rmin` and the specimen builder's other
    /// settings: R_max/R_min 1.55 (the study), n_c 0.08, P_m 0.1 MPa within 1 %, packing modulus
    /// P_m / 2e-3, kappa* 1.5, density 2650 kg/m^3, floaters grown, seed 1, skin 0.25 R_min,
    /// FIRE relaxation (local damping 0.5 if switched to it), uniform radii.
    pub fn new(width: f64, height: f64, rmin: f64) -> PackingParams {
        PackingParams {
            width,
            height,
            rmin,
            rmax_ratio: 1.55,
            cloud_porosity: 0.08,
            installation_stress: 0.1e6,
            stress_tolerance: 0.01,
            emod: 0.1e6 / 2e-3,
            kratio: 1.5,
            density: 2650.0,
            eliminate_floaters: true,
            seed: 1,
            skin_ratio: 0.25,
            relaxation: PackingRelaxation::Fire,
            damping: 0.5,
            radii: RadiusDistribution::Uniform,
        }
    }

    fn validate(&self) -> Result<(), GenesisError> {
        let bad = |key, msg: &str| {
            Err(GenesisError::Param {
                key,
                msg: msg.to_string(),
            })
        };
        if !(self.rmin > 0.0 && self.rmin.is_finite()) {
            return bad("rmin", "must be a positive length");
        }
        if !(self.rmax_ratio >= 1.0 && self.rmax_ratio.is_finite()) {
            return bad("rmax_ratio", "must be >= 1");
        }
        if !(self.width > 4.0 * self.rmin * self.rmax_ratio
            && self.height > 4.0 * self.rmin * self.rmax_ratio)
        {
            return bad("width/height", "must be at least 4 particle radii");
        }
        if !(0.0..0.5).contains(&self.cloud_porosity) {
            return bad("cloud_porosity", "must be in [0, 0.5)");
        }
        if self.installation_stress.is_nan() || self.installation_stress <= 0.0 {
            return bad("installation_stress", "must be > 0");
        }
        let n = self.width * self.height * (1.0 - self.cloud_porosity)
            / (std::f64::consts::PI * (self.rmin * (1.0 + self.rmax_ratio) / 2.0).powi(2));
        if n > 5.0e6 {
            return bad(
                "rmin",
                &format!("gives about {n:.0} particles; the limit is 5,000,000"),
            );
        }
        Ok(())
    }
}

/// Pack a rectangular vessel; returns the engine (particles with material 0, four vessel walls
/// 0 = bottom, 1 = right, 2 = top, 3 = left, frictionless linear contacts) at equilibrium under
/// P_m, and a report.
pub fn pack_rectangle(pp: &PackingParams) -> Result<(Engine, PackingReport), GenesisError> {
    // all stages step on rayon's pool, whose workers stay awake between passes
    feldspar_core::reduce::on_pool(|| pack_rectangle_here(pp))
}

fn pack_rectangle_here(pp: &PackingParams) -> Result<(Engine, PackingReport), GenesisError> {
    pp.validate()?;
    let mut rng = ChaCha8Rng::seed_from_u64(pp.seed);
    let (w, h) = (pp.width, pp.height);
    let area = w * h;
    let rmax = pp.rmin * pp.rmax_ratio;
    // 1. cloud
    let target = (1.0 - pp.cloud_porosity) * area;
    let radii = pp.radii.draw(&mut rng, pp.rmin, pp.rmax_ratio, target);
    let covered: f64 = radii.iter().map(|r| std::f64::consts::PI * r * r).sum();
    let mut x: Vec<[f64; 2]> = radii
        .iter()
        .map(|_| [rng.gen_range(0.0..w), rng.gen_range(0.0..h)])
        .collect();
    // 2. geometric relaxation: shrink from 72 % coverage until the cloud relaxes
    let cov0 = covered / area;
    let mut scale = (0.72 / cov0).sqrt();
    // overlaps up to 1 % of R_min are left to the DEM stage (soft packing contacts resolve them
    // in a few steps); a stricter tolerance stalls the Jacobi sweeps on large packings
    let tol = 1e-2 * pp.rmin;
    let mut r: Vec<f64> = Vec::with_capacity(radii.len());
    let mut iterations = 2000;
    loop {
        r.clear();
        r.extend(radii.iter().map(|r0| r0 * scale));
        let relaxed = relax(&mut x, &r, w, h, tol, iterations);
        tracing::debug!(scale, relaxed, "genesis: geometric relaxation");
        if relaxed || scale < 0.5 {
            break;
        }
        // the random cloud has not spread yet: shrink and keep relaxing
        scale *= 0.95;
        iterations = 500;
    }
    let ok_scale = scale;
    let ok_x = x;
    tracing::debug!(
        scale = ok_scale,
        disks = ok_x.len(),
        "genesis: geometric stage done"
    );
    // 3. DEM grain scaling
    let settings = Settings {
        damping: pp.damping,
        damping_velocity: DampingVelocity::HalfStep,
        timestep_safety: 0.8,
        timestep_method: TimestepMethod::Pfc,
        skin: pp.skin_ratio * pp.rmin,
        active_skin: None,
        fixed_dt: None,
        max_overlap_ratio: 0.5,
        track_energy: false,
    };
    let mut e = Engine::new(settings);
    let m = e.add_material(LinearMaterial {
        emod: pp.emod,
        kratio: pp.kratio,
        fric: 0.0,
        density: pp.density,
    });
    for (p, r0) in ok_x.iter().zip(&radii) {
        e.add_particle(*p, r0 * ok_scale, m);
    }
    let mut wall = |a: [f64; 2], b: [f64; 2]| {
        let mut wl = Wall::new(a, b, pp.emod);
        wl.fric = 0.0;
        e.add_wall(wl);
    };
    let pad = 2.0 * rmax;
    wall([-pad, 0.0], [w + pad, 0.0]);
    wall([w, -pad], [w, h + pad]);
    wall([w + pad, h], [-pad, h]);
    wall([0.0, h + pad], [0.0, -pad]);
    e.sort_spatially();
    // equal masses (module docs): that of the smallest disk
    let r_small = e.particles().r.iter().cloned().fold(f64::MAX, f64::min);
    let m_small = pp.density * std::f64::consts::PI * r_small * r_small;
    for i in 0..e.particles().len() {
        e.set_mass(i, m_small);
    }
    e.prepare()?;
    let mut report = PackingReport {
        radius_scale: ok_scale,
        relaxation: pp.relaxation,
        ..Default::default()
    };
    scale_to_pressure(&mut e, area, pp, &mut report)?;
    // 4. floaters
    report.floaters_before = floaters(&e);
    if pp.eliminate_floaters {
        for _ in 0..5 {
            let c = e.coordination();
            let fl: Vec<usize> = (0..c.len()).filter(|&i| c[i] < 3).collect();
            if fl.is_empty() {
                break;
            }
            for &i in &fl {
                let r = e.particles().r[i] * 1.02;
                e.set_radius(i, r);
            }
            e.invalidate();
            settle(&mut e, pp.relaxation, 8e-3, 20_000)?;
        }
        scale_to_pressure(&mut e, area, pp, &mut report)?;
    }
    report.floaters_after = floaters(&e);
    report.particles = e.particles().len();
    report.porosity = 1.0
        - e.particles()
            .r
            .iter()
            .map(|r| std::f64::consts::PI * r * r)
            .sum::<f64>()
            / area;
    report.pressure = e.mean_pressure(area);
    report.steps = e.steps();
    report.force_ratio = e.mean_force_ratio();
    Ok((e, report))
}

/// Particles with fewer than 3 load-carrying contacts.
pub fn floaters(e: &Engine) -> usize {
    e.coordination().iter().filter(|&&c| c < 3).count()
}

/// alpha = dim A (P_m - P) / sum_c k_n (R_1 + R_2) d over load-carrying ball-ball contacts
/// (fistPkg's grain-scaling factor); `None` when no contact carries load.
fn scaling_factor(e: &Engine, area: f64, target: f64, p: f64) -> Option<f64> {
    let mut denom = 0.0;
    for c in e.linear() {
        if c.fn_ > 0.0 {
            let (i, j) = (c.i as usize, c.j as usize);
            let d = ((e.particles().x[j][0] - e.particles().x[i][0]).powi(2)
                + (e.particles().x[j][1] - e.particles().x[i][1]).powi(2))
            .sqrt();
            denom += c.kn * (e.particles().r[i] + e.particles().r[j]) * d;
        }
    }
    (denom > 0.0).then(|| 2.0 * area * (target - p) / denom)
}

fn scale_radii(e: &mut Engine, alpha: f64) {
    e.scale_radii(1.0 + alpha);
}

/// Grain scaling to P_m: first a servo that rescales the radii every 10 steps by a tenth of
/// the grain-scaling factor (capped at 1e-4), then equilibrium iterations with the full factor
/// until |P - P_m|/P_m <= tolerance at a mean force ratio below 8e-3.
fn scale_to_pressure(
    e: &mut Engine,
    area: f64,
    pp: &PackingParams,
    report: &mut PackingReport,
) -> Result<(), GenesisError> {
    let target = pp.installation_stress;
    e.prepare()?;
    let rmax = e.particles().r.iter().cloned().fold(0.0, f64::max);
    let mut grown = 0.0;
    // servo phase
    let mut relax = Relaxer::new(pp.relaxation);
    for k in 0..20_000u64 {
        relax.cycle(e, 10)?;
        let p = e.mean_pressure(area);
        if k % 50 == 49 {
            let ratio = e.mean_force_ratio();
            tracing::trace!(
                step = e.steps(),
                pressure = p,
                ratio,
                "genesis: grain-scaling servo"
            );
            // local damping goes on to the equilibrium iterations only once the pack is
            // nearly still (each costs thousands of steps otherwise); FIRE settles within a
            // few hundred steps from where the pressure arrives, so it does not wait
            let still = ratio < 2e-2 || pp.relaxation == PackingRelaxation::Fire;
            if (p - target).abs() <= 2.0 * pp.stress_tolerance * target && still {
                break;
            }
        }
        // faster growth while the pack is loose
        let cap = if p < 0.1 * target {
            1e-3
        } else if p < 0.5 * target {
            3e-4
        } else {
            1e-4
        };
        let alpha = scaling_factor(e, area, target, p)
            .map(|a| 0.1 * a)
            .unwrap_or(cap)
            .clamp(-1e-4, cap);
        scale_radii(e, alpha);
        report.radius_scale *= 1.0 + alpha;
        grown += alpha.abs() * rmax;
        if grown > 0.1 * e.settings().skin {
            e.invalidate();
            grown = 0.0;
        }
    }
    // equilibrium iterations
    for _ in 0..30 {
        let used = settle(e, pp.relaxation, 8e-3, 30_000)?;
        let p = e.mean_pressure(area);
        // the fields are evaluated only when the event is enabled
        tracing::debug!(
            steps = used,
            pressure = p,
            ratio = e.mean_force_ratio(),
            "genesis: equilibrium iteration"
        );
        if (p - target).abs() <= pp.stress_tolerance * target {
            break;
        }
        let alpha = scaling_factor(e, area, target, p)
            .unwrap_or(1e-3)
            .clamp(-5e-3, 5e-3);
        scale_radii(e, alpha);
        report.radius_scale *= 1.0 + alpha;
        report.scaling_iterations += 1;
        e.invalidate();
    }
    Ok(())
}

/// How the packing stages step towards their static states.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(
    rename_all = "snake_case",
    expecting = "one of \"fire\" or \"local_damping\""
)]
pub enum PackingRelaxation {
    /// FIRE ([`crate::fire`]): undamped motion with velocity mixing and a reset whenever the
    /// power turns negative. The default: half the steps of local damping at 14,000-57,000
    /// disks, and a step count that hardly grows with the number of disks (see [`crate::fire`]).
    #[default]
    Fire,
    /// PFC's local damping with the coefficient [`PackingParams::damping`] (the procedure of
    /// fistPkg, and of Feldspar's specimens before 2026-12-16).
    LocalDamping,
}

/// Steps an engine with the packing's [`PackingRelaxation`].
struct Relaxer {
    fire: Option<Fire>,
}

impl Relaxer {
    fn new(how: PackingRelaxation) -> Relaxer {
        Relaxer {
            fire: (how == PackingRelaxation::Fire).then(Fire::new),
        }
    }

    /// `n` steps; afterwards the particles' resultant forces are up to date.
    fn cycle(&mut self, e: &mut Engine, n: u64) -> Result<(), GenesisError> {
        match &mut self.fire {
            Some(f) => {
                for _ in 0..n {
                    f.step(e)?;
                }
            }
            None => e.cycle(n)?,
        }
        Ok(())
    }
}

/// Relax until the mean force ratio is below `ratio` (checked every 50 steps) or `max_steps`,
/// with FIRE (started afresh) or local damping.
fn settle(
    e: &mut Engine,
    how: PackingRelaxation,
    ratio: f64,
    max_steps: u64,
) -> Result<u64, GenesisError> {
    e.prepare()?;
    let start = e.steps();
    let mut relax = Relaxer::new(how);
    while e.steps() - start < max_steps {
        relax.cycle(e, 50)?;
        if e.mean_force_ratio() <= ratio {
            break;
        }
    }
    Ok(e.steps() - start)
}

/// Cycle with the engine's own local damping until the mean force ratio is below `ratio`
/// (checked every 50 steps) or `max_steps`; returns the steps taken.
pub fn equilibrate(e: &mut Engine, ratio: f64, max_steps: u64) -> Result<u64, GenesisError> {
    settle(e, PackingRelaxation::LocalDamping, ratio, max_steps)
}

/// Share factor of the cloud's Jacobi push-apart: each sweep closes a pair's overlap by this
/// fraction when both disks move (1 would over-shoot where several overlaps push a disk).
const CLOUD_STEP: f64 = 0.6;

/// The cloud's push-apart ([`crate::push_apart`]) in the vessel `[0, w] x [0, h]`: Jacobi sweeps
/// moving disk i by `CLOUD_STEP δ_ij R_j / (R_i + R_j)` per overlap (the smaller disk moves
/// more), whole disks kept in the vessel, at most `max_iter` sweeps; true when the largest
/// overlap (or reach out of the vessel) fell below `tol`. The result does not depend on the
/// number of threads.
fn relax(x: &mut [[f64; 2]], r: &[f64], w: f64, h: f64, tol: f64, max_iter: usize) -> bool {
    let problem = PushApart {
        region: Region::Rect {
            lo: [0.0, 0.0],
            hi: [w, h],
        },
        containment: Containment::Disk,
        sweeps: Sweeps::Jacobi { step: CLOUD_STEP },
        share: Share::Radius,
        tolerance: Tolerance::Absolute(tol),
        max_sweeps: max_iter,
        growth: None,
    };
    push_apart(x, r, &problem).converged
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_bins() -> RadiusDistribution {
        RadiusDistribution::Bins(vec![
            RadiusBin {
                lo: 1.0,
                hi: 1.1,
                volume_fraction: 0.7,
            },
            RadiusBin {
                lo: 1.4,
                hi: 1.55,
                volume_fraction: 0.3,
            },
        ])
    }

    #[test]
    fn bins_get_their_share_of_the_solid_area() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let rmin = 1e-4;
        let target = 0.04 * 0.04;
        let radii = two_bins().draw(&mut rng, rmin, 1.55, target);
        let area = |r: &f64| std::f64::consts::PI * r * r;
        let total: f64 = radii.iter().map(area).sum();
        let small: f64 = radii.iter().filter(|&&r| r <= 1.1 * rmin).map(area).sum();
        assert!(total >= target && total < target * 1.001);
        assert!((small / total - 0.7).abs() < 2e-3, "{}", small / total);
        assert!(radii
            .iter()
            .all(|&r| (rmin..=1.1 * rmin).contains(&r) || (1.4 * rmin..=1.55 * rmin).contains(&r)));
        // weighting the area towards small radii gives more disks than uniform radii
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let uniform = RadiusDistribution::Uniform.draw(&mut rng, rmin, 1.55, target);
        assert!(radii.len() as f64 > 1.1 * uniform.len() as f64);
        assert!(uniform.iter().all(|&r| (rmin..1.55 * rmin).contains(&r)));
    }

    /// FIRE and local damping stop on the same criteria; FIRE must get there in fewer steps,
    /// to a packing of the same pressure, porosity and connectivity.
    #[test]
    fn fire_packs_like_local_damping_in_fewer_steps() {
        let run = |relaxation| {
            let pp = PackingParams {
                relaxation,
                seed: 4,
                ..PackingParams::new(0.02, 0.02, 2.5e-4)
            };
            let (e, rep) = pack_rectangle(&pp).unwrap();
            let z = e.coordination().iter().map(|&c| c as f64).sum::<f64>()
                / e.particles().len() as f64;
            (rep, z)
        };
        let (fire, z_fire) = run(PackingRelaxation::Fire);
        let (local, z_local) = run(PackingRelaxation::LocalDamping);
        for r in [&fire, &local] {
            assert!((r.pressure - 0.1e6).abs() <= 0.011e6, "{r:?}");
            assert!(r.force_ratio <= 8e-3, "{r:?}");
        }
        assert_eq!(fire.particles, local.particles);
        assert!(
            (fire.porosity - local.porosity).abs() < 3e-3,
            "{fire:?} {local:?}"
        );
        assert!(
            (z_fire - z_local).abs() < 0.1 * z_local,
            "{z_fire} {z_local}"
        );
        assert!(
            (fire.steps as f64) < 0.8 * local.steps as f64,
            "FIRE {} steps, local damping {}",
            fire.steps,
            local.steps
        );
    }

    #[test]
    fn bad_bins_are_refused_with_the_reason() {
        let bin = |lo, hi, f| RadiusBin {
            lo,
            hi,
            volume_fraction: f,
        };
        let check = |bins: Vec<RadiusBin>, what: &str| {
            let msg = RadiusDistribution::Bins(bins).validate(1.55).unwrap_err();
            assert!(msg.contains(what), "{msg}");
        };
        check(vec![], "at least one");
        check(vec![bin(0.9, 1.2, 1.0)], "1 <= lo");
        check(vec![bin(1.0, 1.6, 1.0)], "1 <= lo");
        check(vec![bin(1.3, 1.2, 1.0)], "1 <= lo");
        check(vec![bin(1.0, 1.2, 0.0)], "volume_fraction");
        check(vec![bin(1.0, 1.2, 0.5), bin(1.2, 1.5, 0.4)], "sum to");
        assert!(two_bins().validate(1.55).is_ok());
        assert!(RadiusDistribution::Uniform.validate(1.0).is_ok());
    }

    #[test]
    fn a_binned_packing_keeps_its_radii_in_the_scaled_bins() {
        let pp = PackingParams {
            eliminate_floaters: false,
            seed: 5,
            radii: two_bins(),
            ..PackingParams::new(0.012, 0.012, 4e-4)
        };
        let (e, rep) = pack_rectangle(&pp).unwrap();
        assert!((rep.pressure - 0.1e6).abs() <= 0.011e6, "{rep:?}");
        let s = rep.radius_scale;
        let r0 = pp.rmin * s;
        // radii are drawn in the bins and scaled by the common factor (floaters not grown)
        assert!(e.particles().r.iter().all(|&r| (r >= r0 * (1.0 - 1e-9)
            && r <= 1.1 * r0 * (1.0 + 1e-9))
            || (r >= 1.4 * r0 * (1.0 - 1e-9) && r <= 1.55 * r0 * (1.0 + 1e-9))));
        // and the same seed gives the same packing
        let (e2, _) = pack_rectangle(&pp).unwrap();
        assert_eq!(e.state_hash(), e2.state_hash());
    }
}
