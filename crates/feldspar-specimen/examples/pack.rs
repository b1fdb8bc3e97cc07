//! Pack a rectangle and print the report:
//! `cargo run --release -p feldspar-specimen --example pack -- RMIN_MM [local]`
//! (`local`: relax with local damping instead of FIRE).
use feldspar_specimen::genesis::*;
fn main() {
    let rmin: f64 = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(0.4)
        * 1e-3;
    let mut pp = PackingParams::new(0.04, 0.08, rmin);
    if std::env::args().nth(2).is_some_and(|a| a == "local") {
        pp.relaxation = PackingRelaxation::LocalDamping;
    }
    let t = std::time::Instant::now();
    let (e, rep) = pack_rectangle(&pp).unwrap();
    println!(
        "{rep:?}\ncontacts {} rebuilds {} dt {:.3e} time {:.2}s",
        e.contact_count(),
        e.rebuilds(),
        e.dt(),
        t.elapsed().as_secs_f64()
    );
}
