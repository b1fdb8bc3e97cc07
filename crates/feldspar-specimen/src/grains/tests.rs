//! Tests of the grain structure.

use super::packing::unit_f64;
use super::*;

const MM: f64 = 1e-3;

/// Alashan granite: alkali feldspar 0.50, quartz 0.25, plagioclase 0.15, biotite 0.10.
fn alashan() -> Vec<MineralTarget> {
    [0.50, 0.25, 0.15, 0.10]
        .iter()
        .enumerate()
        .map(|(mineral, &area_fraction)| MineralTarget {
            mineral,
            area_fraction,
            size: None,
        })
        .collect()
}

/// The UCS specimen: 40 mm wide, 80 mm high.
fn ucs_rect() -> Domain {
    Domain::Rectangle {
        xmin: 0.0,
        ymin: 0.0,
        xmax: 40.0 * MM,
        ymax: 80.0 * MM,
    }
}

/// The Brazilian disk: 40 mm in diameter, off the origin to exercise local coordinates.
fn brazil_disk() -> Domain {
    Domain::Disk {
        cx: 0.1,
        cy: -0.05,
        radius: 20.0 * MM,
    }
}

fn params(domain: Domain, series: &str, seed: u64) -> GrainParams {
    GrainParams {
        domain,
        sizes: series_preset(series).unwrap(),
        minerals: alashan(),
        seed,
    }
}

fn build(domain: Domain, series: &str, seed: u64) -> GrainStructure {
    GrainStructure::build(&params(domain, series, seed)).unwrap()
}

fn power(g: &Grain, p: [f64; 2]) -> f64 {
    (p[0] - g.site[0]).powi(2) + (p[1] - g.site[1]).powi(2) - g.disk_radius.powi(2)
}

/// Brute-force power-nearest grain (lowest id on ties).
fn brute_locate(s: &GrainStructure, p: [f64; 2]) -> usize {
    let mut best = (f64::INFINITY, 0);
    for g in &s.grains {
        let pw = power(g, p);
        if pw < best.0 {
            best = (pw, g.id);
        }
    }
    best.1
}

/// Random point in the bounding box enlarged by `grow` on every side.
fn random_point(s: &GrainStructure, rng: &mut ChaCha8Rng, grow: f64) -> [f64; 2] {
    let (lo, hi) = s.domain.bounds();
    [
        lo[0] - grow + (hi[0] - lo[0] + 2.0 * grow) * unit_f64(rng),
        lo[1] - grow + (hi[1] - lo[1] + 2.0 * grow) * unit_f64(rng),
    ]
}

fn check_tiling(s: &GrainStructure, rel_tol: f64) {
    let total: f64 = s.grains.iter().map(|g| g.area).sum();
    let expected = s.domain.polygon_area();
    assert!(
        ((total - expected) / expected).abs() < rel_tol,
        "area sum {total} vs domain {expected}"
    );
    for g in &s.grains {
        assert!((g.area - signed_area(&g.polygon)).abs() <= 1e-12 * g.area);
    }
}

fn check_convex_ccw(s: &GrainStructure) {
    let d = s
        .grains
        .iter()
        .map(|g| g.disk_radius)
        .fold(f64::INFINITY, f64::min);
    for g in &s.grains {
        let v = &g.polygon;
        assert!(v.len() >= 3);
        assert!(g.area > 0.0, "grain {} not counter-clockwise", g.id);
        let m = v.len();
        for k in 0..m {
            let e0 = geometry::sub(v[(k + 1) % m], v[k]);
            let e1 = geometry::sub(v[(k + 2) % m], v[(k + 1) % m]);
            assert!(
                geometry::cross(e0, e1) >= -1e-12 * d * d,
                "grain {} not convex at vertex {}",
                g.id,
                k + 1
            );
        }
    }
}

fn check_edges(s: &GrainStructure) {
    let edges = s.boundary_edges();
    assert!(!edges.is_empty());
    let scale = s.grains[0].disk_radius;
    // Vertices are world coordinates: their rounding grows with the distance from the origin.
    let (lo, hi) = s.domain.bounds();
    let coord = lo.iter().chain(&hi).fold(0.0_f64, |m, v| m.max(v.abs()));
    let len_tol = 1e-12 * scale + 1e-14 * coord;
    for &(a, b, p0, p1) in &edges {
        assert!(a < b);
        let (ga, gb) = (&s.grains[a], &s.grains[b]);
        for p in [p0, p1] {
            let diff = power(ga, p) - power(gb, p);
            assert!(
                diff.abs() < 1e-9 * scale * scale,
                "edge {a}-{b}: endpoint off the power line by {diff}"
            );
        }
        let n = s.boundary_normal(a, b);
        assert!((geometry::norm(n) - 1.0).abs() < 1e-12);
        let e = geometry::sub(p1, p0);
        let len = geometry::norm(e);
        assert!(geometry::dot(e, n).abs() < len_tol);
        if len > 1e-5 * scale.max(coord) {
            assert!(geometry::dot(e, n).abs() / len < 1e-9);
        }
        // Orientation: from a to b.
        let ab = geometry::sub(gb.site, ga.site);
        assert!(geometry::dot(ab, n) > 0.0);
    }
    // Every shared edge is seen from both sides.
    for g in &s.grains {
        for b in s.neighbors(g.id) {
            assert!(
                s.neighbors(b).contains(&g.id),
                "{} lists {b} but not back",
                g.id
            );
        }
    }
    // Boundary edges (no neighbour) lie on the domain polygon.
    let dpoly = s.domain.polygon();
    for g in &s.grains {
        let m = g.polygon.len();
        for (k, nb) in g.edge_neighbors.iter().enumerate() {
            if nb.is_none() {
                for p in [g.polygon[k], g.polygon[(k + 1) % m]] {
                    assert!(convex_contains(&dpoly, p, 1e-12));
                    let on_edge = (0..dpoly.len()).any(|j| {
                        let a = dpoly[j];
                        let b = dpoly[(j + 1) % dpoly.len()];
                        let e = geometry::sub(b, a);
                        geometry::cross(e, geometry::sub(p, a)).abs() < len_tol * geometry::norm(e)
                    });
                    assert!(on_edge, "grain {} boundary vertex off the domain", g.id);
                }
            }
        }
    }
}

#[test]
fn rectangle_is_tiled_by_convex_ccw_cells() {
    let s = build(ucs_rect(), "E", 1);
    assert!(s.len() > 100, "{} grains", s.len());
    check_tiling(&s, 1e-9);
    check_convex_ccw(&s);
    check_edges(&s);
    for (i, g) in s.grains.iter().enumerate() {
        assert_eq!(g.id, i);
        assert!(s.domain.contains(g.site));
    }
}

#[test]
fn disk_is_tiled_by_convex_ccw_cells() {
    let s = build(brazil_disk(), "E", 2);
    assert!(s.len() > 50, "{} grains", s.len());
    check_tiling(&s, 1e-9);
    let total: f64 = s.grains.iter().map(|g| g.area).sum();
    // The 256-gon loses (2 pi^2 / 3) / 256^2 ~ 1e-4 of the disk's area.
    assert!((total / s.domain.area() - 1.0).abs() < 2e-4);
    check_convex_ccw(&s);
    check_edges(&s);
}

#[test]
fn locate_finds_each_site() {
    for s in [build(ucs_rect(), "E", 3), build(brazil_disk(), "C", 3)] {
        for g in &s.grains {
            assert_eq!(s.locate(g.site), g.id);
            assert!(s.polygon_contains(g.id, g.site, 0.0));
        }
    }
}

#[test]
fn locate_matches_brute_force_and_polygons() {
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    for s in [build(ucs_rect(), "D", 4), build(brazil_disk(), "D", 4)] {
        let tol = 1e-12;
        for _ in 0..3000 {
            // Inside, and up to 2 mm outside the bounding box.
            let p = random_point(&s, &mut rng, 2.0 * MM);
            let i = s.locate(p);
            let j = brute_locate(&s, p);
            assert!(
                i == j || (power(&s.grains[i], p) - power(&s.grains[j], p)).abs() < 1e-18,
                "locate {i} vs brute force {j} at {p:?}"
            );
            if s.domain.contains(p) && convex_contains(&s.domain.polygon(), p, 0.0) {
                assert!(s.polygon_contains(i, p, tol), "{p:?} not in grain {i}");
            }
        }
        // Far away points still get the power-nearest grain.
        for p in [[10.0, 10.0], [-3.0, 0.01], [0.02, -1e3]] {
            assert_eq!(s.locate(p), brute_locate(&s, p));
        }
        // Bad input does not panic.
        let _ = s.locate([f64::NAN, 0.0]);
        let _ = s.locate([f64::INFINITY, f64::NEG_INFINITY]);
    }
}

#[test]
fn alashan_fractions_in_rectangle_and_disk() {
    let targets = [0.50, 0.25, 0.15, 0.10];
    for (domain, series) in [(ucs_rect(), "E"), (brazil_disk(), "E")] {
        for seed in 0..3 {
            let s = build(domain, series, seed);
            let f = s.mineral_area_fractions(4);
            for (m, (&a, &t)) in f.iter().zip(&targets).enumerate() {
                assert!((a - t).abs() < 0.02, "mineral {m}: {a} vs {t} ({domain:?})");
            }
            assert!((f.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
    }
    // Uniform [3, 5] mm as well.
    let mut p = params(ucs_rect(), "E", 5);
    p.sizes = GrainSizeDistribution::Uniform {
        min_diameter: 3.0 * MM,
        max_diameter: 5.0 * MM,
    };
    let s = GrainStructure::build(&p).unwrap();
    for (a, t) in s.mineral_area_fractions(4).iter().zip(&targets) {
        assert!((a - t).abs() < 0.02);
    }
}

#[test]
fn equivalent_diameters_follow_the_requested_mean() {
    for (domain, series, mean_mm) in [
        (ucs_rect(), "E", 4.0),
        (ucs_rect(), "C", 2.0),
        (brazil_disk(), "D", 2.8),
    ] {
        let s = build(domain, series, 6);
        let d = s.equivalent_diameters();
        assert_eq!(d.len(), s.len());
        let mean = d.iter().sum::<f64>() / d.len() as f64;
        let want = mean_mm * MM;
        assert!(
            (mean / want - 1.0).abs() < 0.15,
            "series {series}: mean {mean} vs {want}"
        );
        // The disks themselves follow the distribution.
        let dist = series_preset(series).unwrap();
        for g in &s.grains {
            let dd = 2.0 * g.disk_radius;
            assert!(dd >= dist.min_diameter() && dd <= dist.max_diameter());
        }
    }
}

#[test]
fn same_seed_same_structure_other_seed_other_structure() {
    let a = build(ucs_rect(), "E", 7);
    let b = build(ucs_rect(), "E", 7);
    assert_eq!(a, b);
    let c = build(ucs_rect(), "E", 8);
    assert_ne!(a.grains, c.grains);
    // Bit-identical on one thread and on three.
    for threads in [1, 3] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let t = pool.install(|| build(ucs_rect(), "E", 7));
        assert_eq!(a, t, "{threads} threads");
    }
    // Changing only the fractions keeps the geometry.
    let mut p = params(ucs_rect(), "E", 7);
    p.minerals[0].area_fraction = 0.4;
    p.minerals[1].area_fraction = 0.35;
    let d = GrainStructure::build(&p).unwrap();
    assert_eq!(a.len(), d.len());
    for (x, y) in a.grains.iter().zip(&d.grains) {
        assert_eq!(x.polygon, y.polygon);
    }
}

#[test]
fn structure_round_trips_through_serde() {
    let s = build(brazil_disk(), "E", 9);
    let bytes = bincode::serialize(&s).unwrap();
    let t: GrainStructure = bincode::deserialize(&bytes).unwrap();
    assert_eq!(s, t);
    let p = params(ucs_rect(), "A", 1);
    let q: GrainParams = bincode::deserialize(&bincode::serialize(&p).unwrap()).unwrap();
    assert_eq!(p, q);
    // A corrupt grain list is an error, not a panic.
    let mut grains = s.grains.clone();
    grains[0].edge_neighbors[0] = Some(grains.len());
    assert!(GrainStructure::from_grains(grains, s.domain).is_err());
    assert!(GrainStructure::from_grains(Vec::new(), s.domain).is_err());
}

#[test]
fn bad_parameters_are_errors() {
    let good = params(ucs_rect(), "E", 1);
    assert!(good.validate().is_ok());
    let uniform = |a: f64, b: f64| GrainSizeDistribution::Uniform {
        min_diameter: a,
        max_diameter: b,
    };
    let mut cases: Vec<(GrainParams, &str)> = Vec::new();
    let mut with = |f: &dyn Fn(&mut GrainParams), needle: &'static str| {
        let mut p = good.clone();
        f(&mut p);
        cases.push((p, needle));
    };
    with(
        &|p| {
            p.domain = Domain::Rectangle {
                xmin: 0.0,
                ymin: 0.0,
                xmax: 0.0,
                ymax: 1.0,
            }
        },
        "xmin < xmax",
    );
    with(
        &|p| {
            p.domain = Domain::Rectangle {
                xmin: 0.0,
                ymin: f64::NAN,
                xmax: 1.0,
                ymax: 1.0,
            }
        },
        "domain",
    );
    with(
        &|p| {
            p.domain = Domain::Disk {
                cx: 0.0,
                cy: 0.0,
                radius: -1.0,
            }
        },
        "radius > 0",
    );
    with(&|p| p.sizes = uniform(0.0, 1e-3), "sizes.min_diameter");
    with(&|p| p.sizes = uniform(2e-3, 1e-3), "must not exceed");
    with(
        &|p| p.sizes = uniform(1e-3, f64::INFINITY),
        "sizes.max_diameter",
    );
    with(
        &|p| p.sizes = GrainSizeDistribution::Table(vec![]),
        "at least one",
    );
    with(
        &|p| p.sizes = GrainSizeDistribution::Table(vec![(1e-3, 0.5), (2e-3, 0.4)]),
        "sum to 0.9",
    );
    with(
        &|p| p.sizes = GrainSizeDistribution::Table(vec![(1e-3, 1.5), (2e-3, -0.5)]),
        "sizes[0].area_fraction",
    );
    with(
        &|p| p.sizes = GrainSizeDistribution::Table(vec![(-1e-3, 1.0)]),
        "sizes[0].diameter",
    );
    with(&|p| p.minerals.clear(), "at least one mineral");
    with(&|p| p.minerals[1].area_fraction = -0.25, "minerals[1]");
    with(&|p| p.minerals[1].area_fraction = 0.3, "sum to");
    with(&|p| p.minerals[2].mineral = 0, "more than once");
    with(
        &|p| p.minerals[3].size = Some(uniform(3e-3, 1e-3)),
        "minerals[3].size",
    );
    with(&|p| p.sizes = uniform(10e-3, 50e-3), "smallest extent");
    with(&|p| p.sizes = uniform(1e-6, 2e-6), "limit of 2000000");
    for (p, needle) in cases {
        let err = GrainStructure::build(&p).expect_err(needle);
        let msg = err.to_string();
        assert!(msg.contains(needle), "message {msg:?} lacks {needle:?}");
    }
}

#[test]
fn fine_grains_series_a() {
    let t = std::time::Instant::now();
    let s = build(ucs_rect(), "A", 10);
    let elapsed = t.elapsed();
    assert!(s.len() > 3000, "{} grains", s.len());
    check_tiling(&s, 1e-9);
    check_convex_ccw(&s);
    let f = s.mineral_area_fractions(4);
    for (a, t) in f.iter().zip([0.50, 0.25, 0.15, 0.10]) {
        assert!((a - t).abs() < 0.005);
    }
    let mean = s.equivalent_diameters().iter().sum::<f64>() / s.len() as f64;
    assert!((mean / MM - 1.0).abs() < 0.15, "mean {mean}");
    for g in &s.grains {
        assert_eq!(s.locate(g.site), g.id);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for _ in 0..2000 {
        let p = random_point(&s, &mut rng, 0.0);
        assert_eq!(s.locate(p), brute_locate(&s, p));
    }
    // Generous bound: the build takes a small fraction of this.
    assert!(elapsed.as_secs_f64() < 10.0, "{elapsed:?}");
}

#[test]
fn per_mineral_sizes_keep_minerals_and_sizes() {
    // Alashan grain sizes: quartz 0.8-4 mm, alkali feldspar 4-9 mm, plagioclase 2-8 mm; biotite
    // takes the common sizes.
    let ranges = [(4.0, 9.0), (0.8, 4.0), (2.0, 8.0)];
    for seed in [12, 13] {
        let mut p = params(ucs_rect(), "C", seed);
        for (m, (a, b)) in ranges.iter().enumerate() {
            p.minerals[m].size = Some(GrainSizeDistribution::Uniform {
                min_diameter: a * MM,
                max_diameter: b * MM,
            });
        }
        let s = GrainStructure::build(&p).unwrap();
        check_tiling(&s, 1e-9);
        check_convex_ccw(&s);
        for g in &s.grains {
            let (a, b) = ranges.get(g.mineral).copied().unwrap_or((1.2, 2.8));
            let d = 2.0 * g.disk_radius / MM;
            assert!(
                d >= a - 1e-9 && d <= b + 1e-9,
                "mineral {} d {d}",
                g.mineral
            );
        }
        // The disk-area shares are corrected so that the polygon areas meet the targets.
        for (a, t) in s
            .mineral_area_fractions(4)
            .iter()
            .zip([0.50, 0.25, 0.15, 0.10])
        {
            assert!((a - t).abs() < 0.03, "seed {seed}: {a} vs {t}");
        }
    }
}

#[test]
fn table_distribution_draws_its_classes() {
    let table = GrainSizeDistribution::Table(vec![(2.0 * MM, 0.5), (4.0 * MM, 0.5)]);
    // By number, 2 mm grains are four times as frequent as 4 mm ones.
    let probs = table.class_number_probabilities();
    assert!((probs[0] - 0.8).abs() < 1e-12);
    assert!((table.mean_diameter() - 2.4 * MM).abs() < 1e-15);
    let mut p = params(ucs_rect(), "E", 13);
    p.sizes = table;
    let s = GrainStructure::build(&p).unwrap();
    check_tiling(&s, 1e-9);
    let mut area = [0.0; 2];
    for g in &s.grains {
        let d = 2.0 * g.disk_radius;
        assert!(d == 2.0 * MM || d == 4.0 * MM);
        area[usize::from(d == 4.0 * MM)] += geometry::signed_area(&g.polygon);
    }
    let f = area[0] / (area[0] + area[1]);
    assert!((f - 0.5).abs() < 0.1, "{f}");
}

#[test]
fn packing_is_nearly_overlap_free() {
    let s = build(ucs_rect(), "E", 14);
    let mut worst: f64 = 0.0;
    for a in &s.grains {
        for b in &s.grains[a.id + 1..] {
            let d = geometry::norm(geometry::sub(a.site, b.site));
            let overlap = a.disk_radius + b.disk_radius - d;
            worst = worst.max(overlap / a.disk_radius.min(b.disk_radius));
        }
    }
    assert!(worst < 0.05, "largest relative overlap {worst}");
}

#[test]
fn series_presets() {
    let means = [("A", 1.0), ("B", 1.2), ("C", 2.0), ("D", 2.8), ("E", 4.0)];
    let mut spread = 0.0;
    for (name, mean) in means {
        let d = series_preset(name).unwrap();
        assert!((d.mean_diameter() / MM - mean).abs() < 1e-12);
        let s = d.max_diameter() - d.min_diameter();
        assert!(s > spread, "spread must grow from A to E");
        spread = s;
        assert_eq!(series_preset(&name.to_lowercase()), Some(d.clone()));
        assert_eq!(series_preset(&format!("series {name}")), Some(d));
    }
    assert_eq!(series_preset("F"), None);
    assert_eq!(series_preset(""), None);
    assert_eq!(series_preset("series"), None);
}

#[test]
fn degenerate_inputs_do_not_panic() {
    let s = build(ucs_rect(), "E", 15);
    assert_eq!(s.boundary_normal(0, 0), [0.0, 0.0]);
    assert_eq!(s.boundary_normal(0, s.len()), [0.0, 0.0]);
    assert!(s.neighbors(s.len()).is_empty());
    assert_eq!(s.mineral_area_fractions(0), Vec::<f64>::new());
    assert_eq!(s.mineral_area_fractions(2).len(), 2);
    // One grain as large as the domain's short side still works.
    let p = GrainParams {
        domain: Domain::Rectangle {
            xmin: 0.0,
            ymin: 0.0,
            xmax: 1.0,
            ymax: 1.0,
        },
        sizes: GrainSizeDistribution::Uniform {
            min_diameter: 1.0,
            max_diameter: 1.0,
        },
        minerals: alashan(),
        seed: 0,
    };
    let s = GrainStructure::build(&p).unwrap();
    assert_eq!(s.len(), 1);
    check_tiling(&s, 1e-12);
    assert_eq!(s.locate([0.5, 0.5]), 0);
    assert!(s.boundary_edges().is_empty());
}

/// A larger structure (about 90,000 grains); slow in debug builds, run with `--ignored`.
#[test]
#[ignore = "slow: about 90,000 grains"]
fn large_structure() {
    let big = Domain::Rectangle {
        xmin: 0.0,
        ymin: 0.0,
        xmax: 0.3,
        ymax: 0.3,
    };
    let t = std::time::Instant::now();
    let s = build(big, "A", 1);
    eprintln!("{} grains in {:?}", s.len(), t.elapsed());
    check_tiling(&s, 1e-9);
    check_convex_ccw(&s);
    let mut rng = ChaCha8Rng::seed_from_u64(16);
    for _ in 0..2000 {
        let p = random_point(&s, &mut rng, 0.0);
        assert_eq!(s.locate(p), brute_locate(&s, p));
    }
}

#[test]
fn wide_size_range_keeps_every_site_in_its_cell() {
    // Sizes from 0.3 to 3 mm: the relaxation alone left, for this seed, a small disk pinned
    // against the top wall with its centre inside a large disk.
    let mut p = params(ucs_rect(), "E", 51);
    p.sizes = GrainSizeDistribution::Uniform {
        min_diameter: 0.3 * MM,
        max_diameter: 3.0 * MM,
    };
    let s = GrainStructure::build(&p).unwrap();
    check_tiling(&s, 1e-9);
    check_convex_ccw(&s);
    check_edges(&s);
    for g in &s.grains {
        assert_eq!(s.locate(g.site), g.id);
        for h in &s.grains {
            if h.disk_radius > g.disk_radius {
                let d2 = geometry::dist2(g.site, h.site);
                assert!(d2 > h.disk_radius.powi(2) - g.disk_radius.powi(2));
            }
        }
    }
}

#[test]
fn far_from_origin_and_small_domains_work() {
    // A 10 x 50 mm strip two metres from the origin, with a two-class table.
    let p = GrainParams {
        domain: Domain::Rectangle {
            xmin: -1.0,
            ymin: 2.0,
            xmax: -0.99,
            ymax: 2.05,
        },
        sizes: GrainSizeDistribution::Table(vec![(0.5 * MM, 0.3), (3.0 * MM, 0.7)]),
        minerals: alashan(),
        seed: 2,
    };
    let s = GrainStructure::build(&p).unwrap();
    check_tiling(&s, 1e-9);
    check_convex_ccw(&s);
    check_edges(&s);
    for g in &s.grains {
        assert_eq!(s.locate(g.site), g.id);
    }
}

/// Three vertical strips a | c | b: a segment from a to b passes through c, so the edge it
/// crosses nearest the contact point is a|c or c|b, never an "a-b boundary" (they share none).
#[test]
fn crossed_edge_through_a_third_grain() {
    let strip = |id: usize, x0: f64, x1: f64, left: Option<usize>, right: Option<usize>| Grain {
        id,
        // sites off the strips' axes so that the site direction a -> b is oblique
        site: [0.5 * (x0 + x1), 0.2 + 0.3 * id as f64],
        disk_radius: 0.0,
        polygon: vec![[x0, 0.0], [x1, 0.0], [x1, 1.0], [x0, 1.0]],
        area: x1 - x0,
        mineral: 0,
        // edges: bottom, right, top, left
        edge_neighbors: vec![None, right, None, left],
    };
    let s = GrainStructure::from_grains(
        vec![
            strip(0, 0.0, 1.0, None, Some(2)),
            strip(1, 1.1, 2.0, Some(2), None),
            strip(2, 1.0, 1.1, Some(0), Some(1)),
        ],
        Domain::Rectangle {
            xmin: 0.0,
            ymin: 0.0,
            xmax: 2.0,
            ymax: 1.0,
        },
    )
    .unwrap();
    let (p, q) = ([0.9, 0.5], [1.2, 0.5]);
    // crossings at t = 1/3 (a|c) and t = 2/3 (c|b)
    let near_first = s.crossed_edge(0, 1, p, q, 0.4).unwrap();
    assert_eq!(near_first.grains, (0, 2));
    assert!((near_first.t - 1.0 / 3.0).abs() < 1e-12);
    assert_eq!(near_first.normal, [1.0, 0.0]);
    let near_second = s.crossed_edge(0, 1, p, q, 0.6).unwrap();
    assert_eq!(near_second.grains, (2, 1));
    assert!((near_second.t - 2.0 / 3.0).abs() < 1e-12);
    // the walk goes the other way too, with the normal along it
    let back = s.crossed_edge(1, 0, q, p, 0.4).unwrap();
    assert_eq!(back.grains, (1, 2));
    assert_eq!(back.normal, [-1.0, 0.0]);
    // the site direction is oblique: the old rule was off by atan(0.3 / 1.05)
    let old = s.boundary_normal(0, 1);
    assert!(old[1] > 0.2);
    // a segment ending in the wrong grain, or a degenerate one, is refused
    assert_eq!(s.crossed_edge(0, 2, p, q, 0.5), None);
    assert_eq!(s.crossed_edge(0, 1, p, p, 0.5), None);
    assert_eq!(s.crossed_edge(0, 0, p, q, 0.5), None);
    assert_eq!(s.crossed_edge(0, 7, p, q, 0.5), None);
}

/// On a real structure, for short random segments between two grains: the edge returned lies
/// on the power line of its two grains at the crossing, its normal is theirs, and no transition
/// between grains along the segment (found by fine sampling) is nearer the contact point.
#[test]
fn crossed_edge_agrees_with_sampling() {
    let s = build(ucs_rect(), "A", 3);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let len = 0.25 * MM; // about the distance between two disk centres at the study's resolution
    let (mut tested, mut through_third) = (0, 0);
    for _ in 0..20_000 {
        let p = random_point(&s, &mut rng, -len);
        let ang = std::f64::consts::TAU * unit_f64(&mut rng);
        let q = [p[0] + len * ang.cos(), p[1] + len * ang.sin()];
        let (a, b) = (s.locate(p), s.locate(q));
        if a == b || !s.domain.contains(q) {
            continue;
        }
        let t_c = 0.3 + 0.4 * unit_f64(&mut rng);
        let c = s.crossed_edge(a, b, p, q, t_c).expect("walk reaches b");
        tested += 1;
        let x = [p[0] + c.t * (q[0] - p[0]), p[1] + c.t * (q[1] - p[1])];
        let (g0, g1) = (&s.grains[c.grains.0], &s.grains[c.grains.1]);
        let scale = g0.disk_radius.max(g1.disk_radius);
        assert!((power(g0, x) - power(g1, x)).abs() < 1e-9 * scale * scale);
        let n = s.boundary_normal(c.grains.0, c.grains.1);
        assert!((c.normal[0] - n[0]).abs() < 1e-9 && (c.normal[1] - n[1]).abs() < 1e-9);
        if c.grains != (a, b) {
            through_third += 1;
        }
        // sampled transitions
        let steps = 2000;
        let mut prev = a;
        for k in 1..=steps {
            let t = k as f64 / steps as f64;
            let g = s.locate([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]);
            if g != prev {
                assert!(
                    (t - t_c).abs() >= (c.t - t_c).abs() - 2.0 / steps as f64,
                    "a transition at t = {t} is nearer t_c = {t_c} than {c:?}"
                );
                prev = g;
            }
        }
    }
    assert!(tested > 200, "only {tested} segments crossed a boundary");
    assert!(through_third > 0, "no segment passed through a third grain");
}
