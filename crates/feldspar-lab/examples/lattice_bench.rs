//! Feldspar side of scripts/bench-vs-yade.sh: a triangular lattice of equal disks (radius
//! 0.1 mm, rows horizontal), every neighbour pair parallel-bonded with unbreakable bonds, no
//! walls, small random initial velocities, local damping 0.7. Prints one JSON line.
//! `cargo run --release -p feldspar-lab --example lattice_bench -- PARTICLES STEPS`
use feldspar_core::{BondMaterial, LinearMaterial, Settings};
use rand::{Rng, SeedableRng};

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let n: usize = a.first().map(|s| s.parse().unwrap()).unwrap_or(10_000);
    let steps: u64 = a.get(1).map(|s| s.parse().unwrap()).unwrap_or(500);
    let r = 1e-4;
    let cols = ((n as f64) * 2.0 / 3f64.sqrt()).sqrt() as usize;
    let rows = (n / cols).max(1);
    let w = 2.0 * r * cols as f64 + r;
    let h = 3f64.sqrt() * r * (rows - 1) as f64 + 2.0 * r;
    let mat = LinearMaterial {
        emod: 60e9,
        kratio: 1.0,
        fric: 0.5,
        density: 2650.0,
    };
    let mut e = feldspar_specimen::specimen::lattice(
        w,
        h,
        r,
        mat,
        Settings {
            skin: 0.1 * r,
            ..Default::default()
        },
    );
    let bm = BondMaterial {
        pb_emod: 60e9,
        pb_kratio: 1.0,
        pb_ten: f64::INFINITY,
        pb_coh: f64::INFINITY,
        pb_fa: 0.0,
        pb_rmul: 1.0,
        pb_mcf: 1.0,
    };
    let pairs: Vec<(usize, usize)> = e
        .linear()
        .iter()
        .filter(|c| e.gap(c.i as usize, c.j as usize) <= 1e-9 * r)
        .map(|c| (c.i as usize, c.j as usize))
        .collect();
    e.clear_contacts();
    for (i, j) in pairs {
        e.add_bond(i, j, &bm);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    for v in e.motion_mut().v.iter_mut() {
        *v = [rng.gen_range(-1e-3..1e-3), rng.gen_range(-1e-3..1e-3)];
    }
    e.prepare().unwrap();
    e.cycle(50).unwrap();
    let contacts = e.contact_count();
    let t = std::time::Instant::now();
    e.cycle(steps).unwrap();
    let secs = t.elapsed().as_secs_f64();
    let mem = e.memory_use();
    eprintln!("memory: {mem:?}");
    println!(
        "{{\"code\": \"feldspar\", \"particles\": {}, \"contacts\": {}, \"bonds\": {}, \"steps\": {steps}, \"seconds\": {secs}, \"contact_steps_per_second\": {}, \"threads\": {}}}",
        e.particles().len(), contacts, e.bonds().len(), contacts as f64 * steps as f64 / secs, rayon::current_num_threads()
    );
}
