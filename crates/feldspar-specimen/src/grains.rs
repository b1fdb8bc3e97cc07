//! # Grain structure: polygonal grains that tile a specimen
//!
//! Pure 2D geometry, independent of the DEM engine: this module builds the polygonal grains of a
//! grain-based model (GBM, `docs/reference/grain-structure-and-genesis.md`) and answers the
//! questions
//! the overlay needs (which grain holds a point, what is the normal of the boundary between two
//! grains). All lengths are in metres; points are `[x, y]`.
//!
//! ## Design decision: power diagram of a grain-disk packing
//!
//! The grains are the cells of the **power (Laguerre) diagram** of a dense packing of grain disks,
//! one disk per grain, each site weighted by its radius squared (`w_i = r_i^2`). Grain `i` is the
//! set of points `p` of the domain whose power distance `|p - x_i|^2 - r_i^2` to disk `i` is the
//! smallest. Why:
//!
//! * it is **space-filling** and every cell is **convex** (an intersection of half-planes, clipped
//!   to the convex domain);
//! * for two disks that do not overlap, the power line lies between them, so each cell contains
//!   (almost all of) its disk and **cell sizes follow the grain-size distribution** of the disks,
//!   like Potyondy's disk-packing dual (docs/reference/grain-structure-and-genesis.md), which
//!   Voronoi cells of the centres do not do for mixed sizes;
//! * the boundary between cells `a` and `b` is a straight segment of the line
//!   `|p - x_a|^2 - r_a^2 = |p - x_b|^2 - r_b^2`, which is **perpendicular to `x_b - x_a`**, so the
//!   boundary normal is exactly `unit(x_b - x_a)` ([`GrainStructure::boundary_normal`]) for two
//!   grains that share an edge. An interface contact near a triple junction may join balls of two
//!   grains that share no edge, or its centre line may pass through a third grain; its joint
//!   therefore takes the normal of the edge its centre line actually crosses
//!   ([`GrainStructure::crossed_edge`]).
//!
//! ## Construction ([`GrainStructure::build`])
//!
//! 1. **Sizes.** Grain-disk diameters are drawn until their total disk area is about
//!    [`PACKING_FILL`] (0.85) of the domain area, from each mineral's own distribution when given
//!    ([`MineralTarget::size`]), else from the common one ([`GrainParams::sizes`]).
//! 2. **Packing.** The disks are placed at random in the domain (centres strictly inside) and
//!    their overlaps are relaxed by the deterministic geometric push-apart of
//!    `push_apart.rs` (the one of genesis' cloud, with other settings): at most
//!    [`RELAX_SWEEPS`] coloured Gauss-Seidel sweeps (each disk moves by its area-weighted share of
//!    its overlaps, over-relaxed), the disks growing from half size over the first sweeps. Disks
//!    may protrude across the domain boundary, as the grains of a specimen cut from a rock do.
//!    With broad sizes (series C to E in an 80 x 40 mm specimen) the packing ends practically
//!    overlap-free (overlaps below 0.1 % of a radius); a fill of 0.85 is close to the jamming
//!    density of narrow size ranges, so series A keeps small overlaps (mean about 1 % of the
//!    smaller radius, a few pairs up to about 30 %). Power cells do not need an overlap-free
//!    packing: an overlap only moves the shared edge into the lens of the two disks. A last pass
//!    moves any centre that lies inside a larger disk (a small disk pinned against the boundary
//!    by a large one) so that every site lies strictly inside its own cell.
//! 3. **Cells.** Each power cell is the domain's polygon (a rectangle, or a
//!    [`DISK_DOMAIN_SIDES`]-gon inscribed in a disk domain) clipped by the half-planes of nearby
//!    sites, searched ring by ring on a bin grid until a safe-radius test proves that no unseen
//!    site can cut the cell. (Empty cells, which the last packing pass rules out, would be
//!    dropped.)
//! 4. **Minerals.** Without per-mineral sizes the grains are shuffled (seeded) and each is given
//!    to the mineral with the largest remaining area deficit (target area minus polygon area given
//!    so far), which keeps every mineral's area within about one grain of its target.
//!    With per-mineral sizes a grain has the mineral its disk was drawn for. Power cells give the
//!    voids between disks preferentially to the smaller disk of a pair (the power line divides a
//!    gap in proportion to the *other* disk's radius) and the boundary cuts large grains more, so
//!    polygon-area fractions drift from the disk-area ones (coarse alkali feldspar came out near
//!    0.42 for a 0.50 target). Steps 1 to 3 are therefore repeated (up to
//!    [`MINERAL_CORRECTION_PASSES`] times, deterministically) with each mineral's disk-area share
//!    multiplied by target / achieved, and the pass closest to the targets is kept; what remains
//!    is the realization noise of about one large grain.
//!
//! Random numbers come from ChaCha8 streams seeded with [`GrainParams::seed`]: one stream for the
//! sizes, one for the positions, one for the minerals. The same parameters give a bit-identical
//! structure for any number of threads (and on any platform, up to the last bits of the
//! `sin`/`cos` that place the vertices of a disk domain's polygon); changing only the mineral
//! fractions (without per-mineral sizes) keeps the geometry and changes only the labels.
//!
//! Note on sizes: because the disks fill only about 0.85 of the domain, a cell is on average about
//! `1 / 0.85` of its disk's area, so the mean equivalent-circle diameter of the grains runs about
//! 9 % above the mean drawn disk diameter (1.09 mm for series A, 2.17 mm for C, 4.36 mm for E in an
//! 80 x 40 mm rectangle); cells cut by the domain boundary are smaller than interior ones.

mod geometry;
pub(crate) mod grid;
pub(crate) mod packing;
mod power;
#[cfg(test)]
mod tests;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::push_apart::Region;
use geometry::{convex_contains, signed_area, NONE};
use grid::BinGrid;
use packing::{draw_diameters, free_covered_sites, relax, shuffle, Sampler};

/// Number of sides of the polygon that stands for a [`Domain::Disk`] (vertices on the circle).
pub const DISK_DOMAIN_SIDES: usize = 256;

/// Total grain-disk area drawn, as a fraction of the domain area (step 1 of the construction).
pub const PACKING_FILL: f64 = 0.85;

/// Largest number of grains [`GrainStructure::build`] accepts.
pub const MAX_GRAINS: usize = 2_000_000;

/// Largest number of push-apart sweeps of the packing (step 2); fewer when it converges.
pub const RELAX_SWEEPS: usize = packing::RELAX_ITERATIONS;

/// Tolerance on the sum of area fractions.
pub const FRACTION_SUM_TOLERANCE: f64 = 1e-6;

/// With per-mineral sizes: at most this many rebuilds with corrected disk-area shares (module
/// documentation, step 4), stopping early at [`MINERAL_FRACTION_GOAL`].
pub const MINERAL_CORRECTION_PASSES: usize = 4;

/// With per-mineral sizes: the rebuilds stop once every mineral's polygon-area fraction is this
/// close to its target.
pub const MINERAL_FRACTION_GOAL: f64 = 0.005;

/// The specimen region that the grains tile.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Domain {
    /// Axis-aligned rectangle `[xmin, xmax] x [ymin, ymax]`.
    Rectangle {
        /// Left edge (m).
        xmin: f64,
        /// Bottom edge (m).
        ymin: f64,
        /// Right edge (m).
        xmax: f64,
        /// Top edge (m).
        ymax: f64,
    },
    /// Disk, tiled as the inscribed polygon of [`DISK_DOMAIN_SIDES`] sides.
    Disk {
        /// Centre x (m).
        cx: f64,
        /// Centre y (m).
        cy: f64,
        /// Radius (m).
        radius: f64,
    },
}

impl Domain {
    /// Checks that the domain is finite and not degenerate.
    pub fn validate(&self) -> Result<(), GrainError> {
        match *self {
            Domain::Rectangle {
                xmin,
                ymin,
                xmax,
                ymax,
            } => {
                let finite = [xmin, ymin, xmax, ymax].iter().all(|v| v.is_finite())
                    && (xmax - xmin).is_finite()
                    && (ymax - ymin).is_finite();
                if !finite || xmax <= xmin || ymax <= ymin {
                    return Err(GrainError::DegenerateRectangle {
                        xmin,
                        ymin,
                        xmax,
                        ymax,
                    });
                }
            }
            Domain::Disk { cx, cy, radius } => {
                if !(cx.is_finite() && cy.is_finite() && radius.is_finite() && radius > 0.0) {
                    return Err(GrainError::InvalidDiskDomain { cx, cy, radius });
                }
            }
        }
        Ok(())
    }

    /// Area of the exact shape (`pi r^2` for a disk).
    pub fn area(&self) -> f64 {
        match *self {
            Domain::Rectangle {
                xmin,
                ymin,
                xmax,
                ymax,
            } => (xmax - xmin) * (ymax - ymin),
            Domain::Disk { radius, .. } => std::f64::consts::PI * radius * radius,
        }
    }

    /// Area of [`Domain::polygon`], the region the grains tile exactly.
    pub fn polygon_area(&self) -> f64 {
        match *self {
            Domain::Rectangle { .. } => self.area(),
            Domain::Disk { radius, .. } => {
                let n = DISK_DOMAIN_SIDES as f64;
                0.5 * n * radius * radius * (std::f64::consts::TAU / n).sin()
            }
        }
    }

    /// The domain as a counter-clockwise convex polygon: the rectangle's four corners, or the
    /// [`DISK_DOMAIN_SIDES`]-gon inscribed in the disk (first vertex at angle 0).
    pub fn polygon(&self) -> Vec<[f64; 2]> {
        match *self {
            Domain::Rectangle {
                xmin,
                ymin,
                xmax,
                ymax,
            } => vec![[xmin, ymin], [xmax, ymin], [xmax, ymax], [xmin, ymax]],
            Domain::Disk { cx, cy, radius } => (0..DISK_DOMAIN_SIDES)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / DISK_DOMAIN_SIDES as f64;
                    [cx + radius * a.cos(), cy + radius * a.sin()]
                })
                .collect(),
        }
    }

    /// Lower-left and upper-right corners of the bounding box.
    pub fn bounds(&self) -> ([f64; 2], [f64; 2]) {
        match *self {
            Domain::Rectangle {
                xmin,
                ymin,
                xmax,
                ymax,
            } => ([xmin, ymin], [xmax, ymax]),
            Domain::Disk { cx, cy, radius } => {
                ([cx - radius, cy - radius], [cx + radius, cy + radius])
            }
        }
    }

    /// True when `p` lies in the exact shape (boundary included).
    pub fn contains(&self, p: [f64; 2]) -> bool {
        match *self {
            Domain::Rectangle {
                xmin,
                ymin,
                xmax,
                ymax,
            } => p[0] >= xmin && p[0] <= xmax && p[1] >= ymin && p[1] <= ymax,
            Domain::Disk { cx, cy, radius } => {
                (p[0] - cx).powi(2) + (p[1] - cy).powi(2) <= radius * radius
            }
        }
    }

    /// Smallest extent: the rectangle's shorter side or the disk's diameter.
    pub fn min_extent(&self) -> f64 {
        match *self {
            Domain::Rectangle {
                xmin,
                ymin,
                xmax,
                ymax,
            } => (xmax - xmin).min(ymax - ymin),
            Domain::Disk { radius, .. } => 2.0 * radius,
        }
    }
}

/// Grain-size distribution of the grain disks (diameters in metres).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GrainSizeDistribution {
    /// diameters uniform in [min, max]
    Uniform {
        /// Smallest diameter (m), > 0.
        min_diameter: f64,
        /// Largest diameter (m), >= `min_diameter`.
        max_diameter: f64,
    },
    /// table of (diameter, area fraction) classes
    ///
    /// Each class is one diameter (m, > 0) and the fraction (>= 0, all summing to 1) of the grain
    /// area it makes up. Disks are drawn class by class with number probabilities proportional
    /// to `fraction / diameter^2`, so that the classes' areas follow the fractions.
    Table(Vec<(f64, f64)>),
}

impl GrainSizeDistribution {
    /// Checks the distribution; `context` names it in the error (e.g. `"sizes"`).
    pub fn validate(&self, context: &str) -> Result<(), GrainError> {
        match self {
            GrainSizeDistribution::Uniform {
                min_diameter,
                max_diameter,
            } => {
                for (name, v) in [
                    ("min_diameter", min_diameter),
                    ("max_diameter", max_diameter),
                ] {
                    if !(v.is_finite() && *v > 0.0) {
                        return Err(GrainError::InvalidDiameter {
                            parameter: format!("{context}.{name}"),
                            value: *v,
                        });
                    }
                }
                if min_diameter > max_diameter {
                    return Err(GrainError::InvalidDiameterRange {
                        parameter: context.to_string(),
                        min: *min_diameter,
                        max: *max_diameter,
                    });
                }
            }
            GrainSizeDistribution::Table(classes) => {
                if classes.is_empty() {
                    return Err(GrainError::EmptyTable {
                        parameter: context.to_string(),
                    });
                }
                for (k, (d, f)) in classes.iter().enumerate() {
                    if !(d.is_finite() && *d > 0.0) {
                        return Err(GrainError::InvalidDiameter {
                            parameter: format!("{context}[{k}].diameter"),
                            value: *d,
                        });
                    }
                    if !(f.is_finite() && (0.0..=1.0).contains(f)) {
                        return Err(GrainError::InvalidFraction {
                            parameter: format!("{context}[{k}].area_fraction"),
                            value: *f,
                        });
                    }
                }
                let sum: f64 = classes.iter().map(|c| c.1).sum();
                if (sum - 1.0).abs() > FRACTION_SUM_TOLERANCE {
                    return Err(GrainError::FractionSum {
                        parameter: format!("{context} area fractions"),
                        sum,
                    });
                }
            }
        }
        Ok(())
    }

    /// Number probability of each class of a [`GrainSizeDistribution::Table`] (empty for
    /// `Uniform`).
    pub fn class_number_probabilities(&self) -> Vec<f64> {
        match self {
            GrainSizeDistribution::Uniform { .. } => Vec::new(),
            GrainSizeDistribution::Table(classes) => {
                let raw: Vec<f64> = classes.iter().map(|(d, f)| f / (d * d)).collect();
                let sum: f64 = raw.iter().sum();
                if sum > 0.0 {
                    raw.iter().map(|r| r / sum).collect()
                } else {
                    vec![0.0; raw.len()]
                }
            }
        }
    }

    /// Mean diameter by number (the mean of the drawn disk diameters).
    pub fn mean_diameter(&self) -> f64 {
        match self {
            GrainSizeDistribution::Uniform {
                min_diameter,
                max_diameter,
            } => 0.5 * (min_diameter + max_diameter),
            GrainSizeDistribution::Table(classes) => self
                .class_number_probabilities()
                .iter()
                .zip(classes)
                .map(|(p, (d, _))| p * d)
                .sum(),
        }
    }

    /// Mean disk area `pi d^2 / 4` by number.
    pub fn mean_disk_area(&self) -> f64 {
        let quarter_pi = 0.25 * std::f64::consts::PI;
        match self {
            GrainSizeDistribution::Uniform {
                min_diameter: a,
                max_diameter: b,
            } => quarter_pi * (a * a + a * b + b * b) / 3.0,
            GrainSizeDistribution::Table(classes) => self
                .class_number_probabilities()
                .iter()
                .zip(classes)
                .map(|(p, (d, _))| p * quarter_pi * d * d)
                .sum(),
        }
    }

    /// Smallest diameter that can be drawn.
    pub fn min_diameter(&self) -> f64 {
        match self {
            GrainSizeDistribution::Uniform { min_diameter, .. } => *min_diameter,
            GrainSizeDistribution::Table(classes) => classes
                .iter()
                .filter(|c| c.1 > 0.0)
                .map(|c| c.0)
                .fold(f64::INFINITY, f64::min),
        }
    }

    /// Largest diameter that can be drawn.
    pub fn max_diameter(&self) -> f64 {
        match self {
            GrainSizeDistribution::Uniform { max_diameter, .. } => *max_diameter,
            GrainSizeDistribution::Table(classes) => classes
                .iter()
                .filter(|c| c.1 > 0.0)
                .map(|c| c.0)
                .fold(0.0, f64::max),
        }
    }
}

/// Target area fraction of one mineral.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MineralTarget {
    /// Mineral index, chosen by the caller (e.g. into its table of mineral properties); the
    /// indices of one [`GrainParams`] must be distinct.
    pub mineral: usize,
    /// Target fraction of the domain area, in [0, 1]; the fractions sum to 1.
    pub area_fraction: f64,
    /// This mineral's own grain sizes. When any mineral has one, every mineral's disks are drawn
    /// separately (from [`GrainParams::sizes`] for those without) and keep their mineral.
    pub size: Option<GrainSizeDistribution>,
}

/// Parameters of [`GrainStructure::build`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GrainParams {
    /// Region to tile.
    pub domain: Domain,
    /// Grain sizes, for minerals without their own.
    pub sizes: GrainSizeDistribution,
    /// Mineral targets (at least one; fractions summing to 1).
    pub minerals: Vec<MineralTarget>,
    /// Seed of the random streams.
    pub seed: u64,
}

/// One grain: a convex polygon, the disk it grew from and its mineral.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Grain {
    /// Index of the grain in [`GrainStructure::grains`].
    pub id: usize,
    /// Power-diagram site: the centre of the grain disk (inside the polygon in practice).
    pub site: [f64; 2],
    /// Radius of the grain disk; the site's power weight is its square.
    pub disk_radius: f64,
    /// Counter-clockwise convex polygon, clipped to the domain.
    pub polygon: Vec<[f64; 2]>,
    /// Area of the polygon.
    pub area: f64,
    /// Mineral index (one of the [`MineralTarget::mineral`] values).
    pub mineral: usize,
    /// For each polygon edge `k` (from `polygon[k]` to `polygon[k + 1]`, cyclically): the grain on
    /// the other side, or `None` on the domain boundary.
    pub edge_neighbors: Vec<Option<usize>>,
}

/// An edge between two grains crossed by the centre line of an interface contact
/// ([`GrainStructure::crossed_edge`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CrossedEdge {
    /// Unit normal of the edge, pointing from `grains.0` to `grains.1` (along the walk from the
    /// first particle to the second).
    pub normal: [f64; 2],
    /// The grains on the two sides of the edge, in the order the walk crosses them.
    pub grains: (usize, usize),
    /// Where the centre line crosses it, as the fraction of the way from the first centre.
    pub t: f64,
}

/// Polygonal grains tiling a domain, with a bin grid for [`GrainStructure::locate`].
///
/// Serialized as its grains and domain only; deserializing checks them and rebuilds the grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "GrainStructureData")]
pub struct GrainStructure {
    /// The grains; `grains[i].id == i`.
    pub grains: Vec<Grain>,
    /// The tiled domain.
    pub domain: Domain,
    #[serde(skip)]
    grid: BinGrid,
    #[serde(skip)]
    w_max: f64,
}

/// Serialized form of a [`GrainStructure`].
#[derive(Deserialize)]
struct GrainStructureData {
    grains: Vec<Grain>,
    domain: Domain,
}

impl TryFrom<GrainStructureData> for GrainStructure {
    type Error = GrainError;
    fn try_from(d: GrainStructureData) -> Result<Self, GrainError> {
        GrainStructure::from_grains(d.grains, d.domain)
    }
}

/// Errors of the grain construction; each names the bad parameter and its allowed range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GrainError {
    /// Rectangle domain not finite or of zero or negative size.
    #[error(
        "domain: rectangle must have finite xmin < xmax and ymin < ymax, got \
         xmin = {xmin}, xmax = {xmax}, ymin = {ymin}, ymax = {ymax}"
    )]
    DegenerateRectangle {
        /// Given xmin.
        xmin: f64,
        /// Given ymin.
        ymin: f64,
        /// Given xmax.
        xmax: f64,
        /// Given ymax.
        ymax: f64,
    },
    /// Disk domain not finite or of non-positive radius.
    #[error(
        "domain: disk must have a finite centre and a finite radius > 0, got \
         cx = {cx}, cy = {cy}, radius = {radius}"
    )]
    InvalidDiskDomain {
        /// Given centre x.
        cx: f64,
        /// Given centre y.
        cy: f64,
        /// Given radius.
        radius: f64,
    },
    /// A diameter is not finite and positive.
    #[error("{parameter}: diameter must be finite and > 0 m, got {value}")]
    InvalidDiameter {
        /// Which parameter.
        parameter: String,
        /// Given value.
        value: f64,
    },
    /// `min_diameter > max_diameter`.
    #[error("{parameter}: min_diameter ({min} m) must not exceed max_diameter ({max} m)")]
    InvalidDiameterRange {
        /// Which distribution.
        parameter: String,
        /// Given minimum.
        min: f64,
        /// Given maximum.
        max: f64,
    },
    /// A size table without classes.
    #[error("{parameter}: size table must have at least one (diameter, area fraction) class")]
    EmptyTable {
        /// Which distribution.
        parameter: String,
    },
    /// A fraction outside [0, 1] or not finite.
    #[error("{parameter}: area fraction must be finite and in [0, 1], got {value}")]
    InvalidFraction {
        /// Which parameter.
        parameter: String,
        /// Given value.
        value: f64,
    },
    /// Fractions that do not sum to 1.
    #[error("{parameter} sum to {sum}, must sum to 1 within 1e-6")]
    FractionSum {
        /// Which set of fractions.
        parameter: String,
        /// Their sum.
        sum: f64,
    },
    /// No mineral targets.
    #[error("minerals: at least one mineral target is required (got none)")]
    NoMinerals,
    /// The same mineral index twice.
    #[error("minerals: mineral index {mineral} appears more than once; indices must be distinct")]
    DuplicateMineral {
        /// The repeated index.
        mineral: usize,
    },
    /// Grains larger than the domain.
    #[error(
        "{parameter}: largest grain diameter {diameter} m exceeds the domain's smallest \
         extent {extent} m; it must be at most that"
    )]
    GrainLargerThanDomain {
        /// Which distribution.
        parameter: String,
        /// Largest diameter.
        diameter: f64,
        /// Domain's smallest extent (shorter side or diameter).
        extent: f64,
    },
    /// Too many grains for the domain and sizes.
    #[error(
        "sizes: about {estimated} grains would be needed, more than the limit of {limit}; \
         use larger grains or a smaller domain"
    )]
    TooManyGrains {
        /// Estimated (or reached) count.
        estimated: usize,
        /// [`MAX_GRAINS`].
        limit: usize,
    },
    /// A grain list that is not a valid structure (from [`GrainStructure::from_grains`]).
    #[error("grains: {0}")]
    InvalidGrains(String),
}

/// Per-disk record during construction.
struct Disk {
    diameter: f64,
    /// Mineral drawn for (per-mineral sizes), else `None`.
    mineral: Option<usize>,
}

impl GrainParams {
    /// Checks every parameter (also done by [`GrainStructure::build`]).
    pub fn validate(&self) -> Result<(), GrainError> {
        self.domain.validate()?;
        self.sizes.validate("sizes")?;
        if self.minerals.is_empty() {
            return Err(GrainError::NoMinerals);
        }
        let mut seen: Vec<usize> = Vec::with_capacity(self.minerals.len());
        for (k, m) in self.minerals.iter().enumerate() {
            if seen.contains(&m.mineral) {
                return Err(GrainError::DuplicateMineral { mineral: m.mineral });
            }
            seen.push(m.mineral);
            if !(m.area_fraction.is_finite() && (0.0..=1.0).contains(&m.area_fraction)) {
                return Err(GrainError::InvalidFraction {
                    parameter: format!("minerals[{k}].area_fraction"),
                    value: m.area_fraction,
                });
            }
            if let Some(s) = &m.size {
                s.validate(&format!("minerals[{k}].size"))?;
            }
        }
        let sum: f64 = self.minerals.iter().map(|m| m.area_fraction).sum();
        if (sum - 1.0).abs() > FRACTION_SUM_TOLERANCE {
            return Err(GrainError::FractionSum {
                parameter: "minerals area fractions".to_string(),
                sum,
            });
        }
        let extent = self.domain.min_extent();
        let check_size = |dist: &GrainSizeDistribution, parameter: String| {
            let d = dist.max_diameter();
            if d > extent {
                return Err(GrainError::GrainLargerThanDomain {
                    parameter,
                    diameter: d,
                    extent,
                });
            }
            Ok(())
        };
        if self.per_mineral_sizes() {
            for (k, m) in self.minerals.iter().enumerate() {
                if m.area_fraction > 0.0 {
                    match &m.size {
                        Some(s) => check_size(s, format!("minerals[{k}].size"))?,
                        None => check_size(&self.sizes, "sizes".to_string())?,
                    }
                }
            }
        } else {
            check_size(&self.sizes, "sizes".to_string())?;
        }
        let estimated = self.estimated_grain_count();
        if estimated.is_nan() || estimated > MAX_GRAINS as f64 {
            return Err(GrainError::TooManyGrains {
                estimated: if estimated.is_finite() {
                    estimated as usize
                } else {
                    usize::MAX
                },
                limit: MAX_GRAINS,
            });
        }
        Ok(())
    }

    /// True when some mineral has its own size distribution.
    pub fn per_mineral_sizes(&self) -> bool {
        self.minerals.iter().any(|m| m.size.is_some())
    }

    /// Expected number of grains (for valid parameters).
    pub fn estimated_grain_count(&self) -> f64 {
        let fill = PACKING_FILL * self.domain.polygon_area();
        if self.per_mineral_sizes() {
            self.minerals
                .iter()
                .map(|m| {
                    let dist = m.size.as_ref().unwrap_or(&self.sizes);
                    m.area_fraction * fill / dist.mean_disk_area()
                })
                .sum()
        } else {
            fill / self.sizes.mean_disk_area()
        }
    }
}

impl GrainStructure {
    /// Builds the grain structure (see the module documentation for the four steps).
    pub fn build(params: &GrainParams) -> Result<GrainStructure, GrainError> {
        params.validate()?;
        let grains = if params.per_mineral_sizes() {
            // Power cells give small disks more of the voids than large ones, and the boundary
            // cuts large grains more, so polygon-area fractions drift from the disk-area ones.
            // Correct the disk-area shares by the target/achieved ratio and rebuild; keep the
            // best of the passes (the fractions also vary by realization, by about one grain).
            let targets: Vec<f64> = params.minerals.iter().map(|m| m.area_fraction).collect();
            let error = |grains: &[Grain]| {
                fractions_by_target(grains, &params.minerals)
                    .iter()
                    .zip(&targets)
                    .map(|(a, t)| (a - t).abs())
                    .fold(0.0, f64::max)
            };
            let mut shares = targets.clone();
            let mut grains = tessellate(params, &shares)?;
            let mut best = (error(&grains), grains.clone());
            for _ in 0..MINERAL_CORRECTION_PASSES {
                if best.0 <= MINERAL_FRACTION_GOAL {
                    break;
                }
                let achieved = fractions_by_target(&grains, &params.minerals);
                for ((s, &t), &a) in shares.iter_mut().zip(&targets).zip(&achieved) {
                    if t > 0.0 {
                        *s *= if a > 0.0 {
                            (t / a).clamp(0.5, 2.0)
                        } else {
                            2.0
                        };
                    }
                }
                let sum: f64 = shares.iter().sum();
                shares.iter_mut().for_each(|s| *s /= sum);
                grains = tessellate(params, &shares)?;
                let e = error(&grains);
                if e < best.0 {
                    best = (e, grains.clone());
                }
            }
            best.1
        } else {
            let mut grains = tessellate(params, &[1.0])?;
            let mut rng = seeded_stream(params.seed, STREAM_MINERALS);
            assign_minerals(&mut grains, &params.minerals, &mut rng);
            grains
        };
        GrainStructure::from_grains(grains, params.domain)
    }

    /// Structure from a list of grains (e.g. edited or deserialized ones): checks that ids are the
    /// indices, polygons have at least three finite vertices, sites and radii are finite and edge
    /// neighbours are valid ids, and builds the locate grid.
    pub fn from_grains(grains: Vec<Grain>, domain: Domain) -> Result<GrainStructure, GrainError> {
        domain.validate()?;
        if grains.is_empty() {
            return Err(GrainError::InvalidGrains(
                "at least one grain is required".into(),
            ));
        }
        let n = grains.len();
        for (i, g) in grains.iter().enumerate() {
            let bad = |what: &str| Err(GrainError::InvalidGrains(format!("grain {i}: {what}")));
            if g.id != i {
                return bad("id must equal its index");
            }
            if !(g.site[0].is_finite() && g.site[1].is_finite()) {
                return bad("site must be finite");
            }
            if !(g.disk_radius.is_finite() && g.disk_radius >= 0.0) {
                return bad("disk_radius must be finite and >= 0");
            }
            if g.polygon.len() < 3 || g.polygon.iter().flatten().any(|v| !v.is_finite()) {
                return bad("polygon must have at least 3 finite vertices");
            }
            if g.edge_neighbors.len() != g.polygon.len() {
                return bad("edge_neighbors must have one entry per polygon edge");
            }
            if g.edge_neighbors.iter().flatten().any(|&b| b >= n || b == i) {
                return bad("edge_neighbors must name other grains");
            }
        }
        let (lo, hi) = domain.bounds();
        let sites: Vec<[f64; 2]> = grains.iter().map(|g| g.site).collect();
        let grid = BinGrid::new(lo, hi, bin_size(lo, hi, n), &sites);
        let w_max = grains
            .iter()
            .map(|g| g.disk_radius * g.disk_radius)
            .fold(0.0, f64::max);
        Ok(GrainStructure {
            grains,
            domain,
            grid,
            w_max,
        })
    }

    /// Number of grains.
    pub fn len(&self) -> usize {
        self.grains.len()
    }

    /// True when there are no grains (never for a built structure).
    pub fn is_empty(&self) -> bool {
        self.grains.is_empty()
    }

    /// Power distance `|p - site|^2 - disk_radius^2` from `p` to grain `i` (infinity for a bad id).
    pub fn power_distance(&self, i: usize, p: [f64; 2]) -> f64 {
        match self.grains.get(i) {
            Some(g) => {
                (p[0] - g.site[0]).powi(2) + (p[1] - g.site[1]).powi(2)
                    - g.disk_radius * g.disk_radius
            }
            None => f64::INFINITY,
        }
    }

    /// Grain whose polygon contains p (for points inside the domain; for points slightly outside,
    /// the nearest grain by power distance). O(1) average via a grid.
    ///
    /// Exactly: the grain of smallest power distance to `p` (lowest id on ties), found by a ring
    /// search of the site grid with a proven stopping bound, so it is right for any finite point.
    /// A non-finite `p` gives grain 0.
    pub fn locate(&self, p: [f64; 2]) -> usize {
        if self.grains.is_empty() || !(p[0].is_finite() && p[1].is_finite()) {
            return 0;
        }
        let (cx, cy) = self.grid.cell_of(p);
        let mut best = f64::INFINITY;
        let mut best_i = 0usize;
        let mut k = 0;
        loop {
            self.grid.for_ring(cx, cy, k, |j| {
                let j = j as usize;
                let pw = self.power_distance(j, p);
                if pw < best || (pw == best && j < best_i) {
                    best = pw;
                    best_i = j;
                }
            });
            if self.grid.covers_all(cx, cy, k) {
                break;
            }
            let lb = self.grid.unseen_lower_bound(p, cx, cy, k);
            if lb * lb - self.w_max > best {
                break;
            }
            k += 1;
        }
        best_i
    }

    /// Unit normal of the boundary between grains a and b, oriented from a to b:
    /// unit(site_b - site_a).
    ///
    /// Returns `[0, 0]` for an id out of range or coincident sites.
    pub fn boundary_normal(&self, a: usize, b: usize) -> [f64; 2] {
        let (Some(ga), Some(gb)) = (self.grains.get(a), self.grains.get(b)) else {
            return [0.0, 0.0];
        };
        let d = [gb.site[0] - ga.site[0], gb.site[1] - ga.site[1]];
        let len = d[0].hypot(d[1]);
        if len > 0.0 && len.is_finite() {
            [d[0] / len, d[1] / len]
        } else {
            [0.0, 0.0]
        }
    }

    /// The grain edge that the centre line of an interface contact crosses: the segment from
    /// `xi` (a particle centre in grain `a`) to `xj` (one in grain `b`) is walked through the
    /// polygons it passes, and of the edges it crosses the one whose crossing lies nearest the
    /// contact point `xi + t_c (xj - xi)` wins (`t_c` in [0, 1]; docs/reference, grain
    /// structure: PFC gives an interface contact the orientation of the joint segment it
    /// crosses, the one nearest the contact point where several do).
    ///
    /// When `a` and `b` share an edge that the segment crosses, its normal is
    /// `unit(site_b - site_a)` exactly (a power-diagram edge is perpendicular to the line of its
    /// two sites); near a triple junction the segment may instead pass through a third grain, or
    /// `a` and `b` may share no edge at all, and then the site direction means nothing.
    ///
    /// Returns `None` when the walk does not reach `b` (a point outside the tiling, a degenerate
    /// segment), so that the caller can fall back to [`GrainStructure::boundary_normal`].
    pub fn crossed_edge(
        &self,
        a: usize,
        b: usize,
        xi: [f64; 2],
        xj: [f64; 2],
        t_c: f64,
    ) -> Option<CrossedEdge> {
        /// More crossings than any contact between neighbouring disks can make.
        const MAX_CROSSINGS: usize = 16;
        if a >= self.grains.len() || b >= self.grains.len() || a == b {
            return None;
        }
        let d = [xj[0] - xi[0], xj[1] - xi[1]];
        if !(d[0].is_finite() && d[1].is_finite()) || (d[0] == 0.0 && d[1] == 0.0) {
            return None;
        }
        let mut best: Option<CrossedEdge> = None;
        let mut g = a;
        for _ in 0..MAX_CROSSINGS {
            let poly = &self.grains[g].polygon;
            let m = poly.len();
            // Cyrus-Beck exit of the line xi + t d from the convex polygon g: the smallest t
            // among the edges the line leaves through (outward normal . d > 0).
            let mut exit: Option<(f64, usize, [f64; 2])> = None;
            for k in 0..m {
                let (p0, p1) = (poly[k], poly[(k + 1) % m]);
                let e = [p1[0] - p0[0], p1[1] - p0[1]];
                let len = e[0].hypot(e[1]);
                if len == 0.0 {
                    continue;
                }
                let n = [e[1] / len, -e[0] / len]; // outward for a counter-clockwise polygon
                let nd = n[0] * d[0] + n[1] * d[1];
                if nd <= 0.0 {
                    continue;
                }
                let t = (n[0] * (p0[0] - xi[0]) + n[1] * (p0[1] - xi[1])) / nd;
                if exit.is_none_or(|(te, _, _)| t < te) {
                    exit = Some((t, k, n));
                }
            }
            let (t, k, n) = exit?;
            if t >= 1.0 {
                // the segment ends in g
                return if g == b { best } else { None };
            }
            let next = self.grains[g].edge_neighbors[k]?;
            let crossing = CrossedEdge {
                normal: n,
                grains: (g, next),
                t,
            };
            if best.is_none_or(|c| (t - t_c).abs() < (c.t - t_c).abs()) {
                best = Some(crossing);
            }
            g = next;
        }
        None
    }

    /// Achieved area fraction per mineral index (by polygon area).
    ///
    /// Entry `m` is the area of grains of mineral `m` over the total grain area; minerals with an
    /// index `>= n_minerals` are left out.
    pub fn mineral_area_fractions(&self, n_minerals: usize) -> Vec<f64> {
        let mut out = vec![0.0; n_minerals];
        let total: f64 = self.grains.iter().map(|g| g.area).sum();
        if total > 0.0 {
            for g in &self.grains {
                if let Some(slot) = out.get_mut(g.mineral) {
                    *slot += g.area / total;
                }
            }
        }
        out
    }

    /// Equivalent-circle diameters sqrt(4A/pi) of the grains.
    pub fn equivalent_diameters(&self) -> Vec<f64> {
        self.grains
            .iter()
            .map(|g| (4.0 * g.area / std::f64::consts::PI).sqrt())
            .collect()
    }

    /// List of boundary edges (a, b, p0, p1) shared by two grains, for drawing.
    ///
    /// Each shared edge appears once, with `a < b`, as it lies in grain `a`'s polygon (so
    /// `p0 -> p1` runs counter-clockwise around `a`).
    pub fn boundary_edges(&self) -> Vec<(usize, usize, [f64; 2], [f64; 2])> {
        let mut out = Vec::new();
        for g in &self.grains {
            let m = g.polygon.len();
            for (k, nb) in g.edge_neighbors.iter().enumerate() {
                if let Some(b) = *nb {
                    if g.id < b {
                        out.push((g.id, b, g.polygon[k], g.polygon[(k + 1) % m]));
                    }
                }
            }
        }
        out
    }

    /// Ids of the grains sharing an edge with grain `a` (empty for a bad id), in edge order.
    pub fn neighbors(&self, a: usize) -> Vec<usize> {
        self.grains
            .get(a)
            .map(|g| g.edge_neighbors.iter().flatten().copied().collect())
            .unwrap_or_default()
    }

    /// True when `p` lies in grain `i`'s polygon, within `tol` (a length).
    pub fn polygon_contains(&self, i: usize, p: [f64; 2], tol: f64) -> bool {
        self.grains
            .get(i)
            .is_some_and(|g| convex_contains(&g.polygon, p, tol))
    }
}

/// Bin size giving about one point per bin.
fn bin_size(lo: [f64; 2], hi: [f64; 2], n: usize) -> f64 {
    ((hi[0] - lo[0]) * (hi[1] - lo[1]) / n.max(1) as f64).sqrt()
}

/// Random stream for the disk sizes.
const STREAM_SIZES: u64 = 1;
/// Random stream for the disk positions.
const STREAM_POSITIONS: u64 = 2;
/// Random stream for the mineral assignment.
const STREAM_MINERALS: u64 = 3;

fn seeded_stream(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// Polygon-area fraction of each target's mineral.
fn fractions_by_target(grains: &[Grain], targets: &[MineralTarget]) -> Vec<f64> {
    let total: f64 = grains.iter().map(|g| g.area).sum();
    targets
        .iter()
        .map(|t| {
            grains
                .iter()
                .filter(|g| g.mineral == t.mineral)
                .map(|g| g.area)
                .sum::<f64>()
                / total
        })
        .collect()
}

/// Steps 1 to 3: draws the disks (with per-mineral sizes, mineral `k` gets `shares[k]` of the disk
/// area; otherwise `shares` is unused), packs them and builds the cells. Without per-mineral
/// sizes every grain gets the first target's mineral (step 4 relabels them).
fn tessellate(params: &GrainParams, shares: &[f64]) -> Result<Vec<Grain>, GrainError> {
    let domain = params.domain;
    let mut rng_sizes = seeded_stream(params.seed, STREAM_SIZES);
    let mut rng_place = seeded_stream(params.seed, STREAM_POSITIONS);

    // 1. Sizes.
    let fill = PACKING_FILL * domain.polygon_area();
    let too_many = |count: usize| GrainError::TooManyGrains {
        estimated: count,
        limit: MAX_GRAINS,
    };
    let mut disks: Vec<Disk> = Vec::new();
    if params.per_mineral_sizes() {
        for (m, &share) in params.minerals.iter().zip(shares) {
            if share <= 0.0 {
                continue;
            }
            let sampler = Sampler::new(m.size.as_ref().unwrap_or(&params.sizes));
            let limit = MAX_GRAINS - disks.len();
            let d = draw_diameters(&sampler, fill * share, limit, &mut rng_sizes)
                .ok_or_else(|| too_many(MAX_GRAINS + 1))?;
            disks.extend(d.into_iter().map(|diameter| Disk {
                diameter,
                mineral: Some(m.mineral),
            }));
        }
        // Mix the minerals in the id order.
        shuffle(&mut rng_sizes, &mut disks);
    } else {
        let sampler = Sampler::new(&params.sizes);
        let d = draw_diameters(&sampler, fill, MAX_GRAINS, &mut rng_sizes)
            .ok_or_else(|| too_many(MAX_GRAINS + 1))?;
        disks.extend(d.into_iter().map(|diameter| Disk {
            diameter,
            mineral: None,
        }));
    }
    if disks.is_empty() {
        // Only possible if every fraction with its own sizes is zero: cannot happen for
        // fractions summing to 1, but keep a clear error rather than an empty structure.
        return Err(GrainError::InvalidGrains(
            "no grain disks were drawn".into(),
        ));
    }

    // 2. Packing.
    let d_min = disks
        .iter()
        .map(|d| d.diameter)
        .fold(f64::INFINITY, f64::min);
    let margin = 1e-6 * d_min;
    let region = match domain {
        Domain::Rectangle {
            xmin,
            ymin,
            xmax,
            ymax,
        } => {
            let mx = margin.min(0.25 * (xmax - xmin));
            let my = margin.min(0.25 * (ymax - ymin));
            Region::Rect {
                lo: [xmin + mx, ymin + my],
                hi: [xmax - mx, ymax - my],
            }
        }
        Domain::Disk { cx, cy, radius } => {
            let r_in = radius * (std::f64::consts::PI / DISK_DOMAIN_SIDES as f64).cos();
            Region::Disk {
                c: [cx, cy],
                r: (r_in - margin).max(0.5 * r_in),
            }
        }
    };
    let mut sites: Vec<[f64; 2]> = disks
        .iter()
        .map(|_| region.sample(&mut rng_place))
        .collect();
    let radii: Vec<f64> = disks.iter().map(|d| 0.5 * d.diameter).collect();
    relax(&mut sites, &radii, &region);
    free_covered_sites(&mut sites, &radii, &region);

    // 3. Power cells.
    let weights: Vec<f64> = radii.iter().map(|r| r * r).collect();
    let (lo, hi) = domain.bounds();
    let bin = bin_size(lo, hi, sites.len());
    let cell_grid = BinGrid::new(lo, hi, bin, &sites);
    let dpoly = domain.polygon();
    let (start, disk) = match domain {
        Domain::Rectangle { .. } => (dpoly.clone(), None),
        Domain::Disk { cx, cy, radius } => {
            let r = 1.01 * radius;
            let square = vec![
                [cx - r, cy - r],
                [cx + r, cy - r],
                [cx + r, cy + r],
                [cx - r, cy + r],
            ];
            let r_in = radius * (std::f64::consts::PI / DISK_DOMAIN_SIDES as f64).cos();
            (
                square,
                Some(power::DiskClip {
                    polygon: &dpoly[..],
                    centre: [cx, cy],
                    inradius: r_in,
                }),
            )
        }
    };
    let cells = power::power_cells(&power::PowerInput {
        sites: &sites,
        weights: &weights,
        grid: &cell_grid,
        start: &start,
        disk,
        eps: 1e-10 * d_min,
    });

    // Keep non-empty cells, ordered by locate-grid bin for locality; renumber.
    let mut keep: Vec<usize> = (0..cells.len())
        .filter(|&i| !cells[i].is_empty() && signed_area(&cells[i].v) > 0.0)
        .collect();
    let order_grid = BinGrid::new(lo, hi, bin_size(lo, hi, keep.len()), &[]);
    keep.sort_by_key(|&i| {
        let (cx, cy) = order_grid.cell_of(sites[i]);
        (cy, cx, i)
    });
    let mut new_id = vec![usize::MAX; cells.len()];
    for (n, &i) in keep.iter().enumerate() {
        new_id[i] = n;
    }
    let grains: Vec<Grain> = keep
        .iter()
        .enumerate()
        .map(|(n, &i)| {
            let c = &cells[i];
            Grain {
                id: n,
                site: sites[i],
                disk_radius: radii[i],
                polygon: c.v.clone(),
                area: signed_area(&c.v),
                mineral: disks[i].mineral.unwrap_or(params.minerals[0].mineral),
                edge_neighbors: c
                    .labels
                    .iter()
                    .map(|&l| {
                        if l == NONE {
                            None
                        } else {
                            // A neighbour with an empty cell cannot share an edge.
                            Some(new_id[l as usize]).filter(|&n| n != usize::MAX)
                        }
                    })
                    .collect(),
            }
        })
        .collect();

    Ok(grains)
}

/// Step 4 without per-mineral sizes: shuffled grains, each to the largest remaining deficit.
fn assign_minerals(grains: &mut [Grain], targets: &[MineralTarget], rng: &mut ChaCha8Rng) {
    let total: f64 = grains.iter().map(|g| g.area).sum();
    let mut deficit: Vec<f64> = targets.iter().map(|t| t.area_fraction * total).collect();
    let mut order: Vec<usize> = (0..grains.len()).collect();
    shuffle(rng, &mut order);
    for i in order {
        let mut best = 0;
        for (m, d) in deficit.iter().enumerate() {
            if *d > deficit[best] {
                best = m;
            }
        }
        grains[i].mineral = targets[best].mineral;
        deficit[best] -= grains[i].area;
    }
}

/// A grain-size series of the Alashan study (Section 5), named by its letter in job files
/// (`grains.preset`).
///
/// The study gives the mean diameters (A 1.0, B 1.2, C 2.0, D 2.8, E 4.0 mm), that the spread
/// widens from A to E (A most uniform), and the disk count of the smallest grain (A 3, B 3,
/// C 18, D 16, E 93 disks of about 0.058 mm^2, i.e. smallest grains of about 0.5, 0.5, 1.1, 1.1
/// and 2.6 mm). **Our reading** ([`GrainPreset::diameters`]): uniform diameters whose minimum
/// follows those smallest grains and whose width widens from A to E: A 0.6-1.4, B 0.7-1.7,
/// C 1.2-2.8, D 1.6-4.0, E 2.4-5.6 mm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(expecting = "one of \"A\", \"B\", \"C\", \"D\" or \"E\"")]
pub enum GrainPreset {
    /// Mean 1.0 mm: 0.6-1.4 mm.
    A,
    /// Mean 1.2 mm: 0.7-1.7 mm.
    B,
    /// Mean 2.0 mm: 1.2-2.8 mm.
    C,
    /// Mean 2.8 mm: 1.6-4.0 mm.
    D,
    /// Mean 4.0 mm: 2.4-5.6 mm.
    E,
}

impl GrainPreset {
    /// (min, max) grain diameter in m (the type's docs give the reading).
    pub fn diameters(self) -> (f64, f64) {
        match self {
            GrainPreset::A => (0.6e-3, 1.4e-3),
            GrainPreset::B => (0.7e-3, 1.7e-3),
            GrainPreset::C => (1.2e-3, 2.8e-3),
            GrainPreset::D => (1.6e-3, 4.0e-3),
            GrainPreset::E => (2.4e-3, 5.6e-3),
        }
    }

    /// The series' grain sizes: uniform in [`GrainPreset::diameters`].
    pub fn distribution(self) -> GrainSizeDistribution {
        let (min_diameter, max_diameter) = self.diameters();
        GrainSizeDistribution::Uniform {
            min_diameter,
            max_diameter,
        }
    }
}

/// The grain sizes of the series called `name`: its letter, case-insensitive, optionally
/// prefixed by "series" ("C", "series c", "series-C"); anything else gives `None`.
pub fn series_preset(name: &str) -> Option<GrainSizeDistribution> {
    let lower = name.trim().to_ascii_lowercase();
    let letter = match lower.strip_prefix("series") {
        Some(rest) => rest.trim_start_matches([' ', '_', '-']),
        None => lower.as_str(),
    };
    let series = match letter {
        "a" => GrainPreset::A,
        "b" => GrainPreset::B,
        "c" => GrainPreset::C,
        "d" => GrainPreset::D,
        "e" => GrainPreset::E,
        _ => return None,
    };
    Some(series.distribution())
}
