//! Pack a rectangle and print the report: `cargo run --release -p feldspar-specimen --example pack -- RMIN_MM`
use feldspar_specimen::genesis::*;
fn main() {
    let rmin: f64 = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(0.4)
        * 1e-3;
    let pp = PackingParams {
        width: 0.04,
        height: 0.08,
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
        damping: 0.5,
        radii: RadiusDistribution::Uniform,
    };
    let t = std::time::Instant::now();
    let (e, rep) = pack_rectangle(&pp).unwrap();
    println!(
        "{rep:?}\ncontacts {} rebuilds {} dt {:.3e} time {:.2}s",
        e.contact_count(),
        e.rebuilds,
        e.dt,
        t.elapsed().as_secs_f64()
    );
}
