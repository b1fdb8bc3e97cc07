//! The critical time step from the largest eigenvalue (`stability.rs`): closed forms for two
//! disks, and the step at which the engine itself goes unstable, with and without local
//! damping.

mod common;

use common::*;
use feldspar_core::stability::LANCZOS_MARGIN;
use feldspar_core::*;

const R: f64 = 1e-3;

/// Two equal free disks, touching along x, joined by a parallel bond: the stiffness splits
/// into a normal spring on x (lambda = 2 k_n / m), a shear spring on the contact point's
/// tangential motion (y_1, y_2 and both rotations, lever R: lambda = k_s (2/m + 2 R^2 / I) =
/// 6 k_s / m for I = m R^2 / 2) and a bending spring on theta_2 - theta_1 (lambda = 2 k_b / I),
/// three orthogonal modes. The estimate is the largest, times the margin.
#[test]
fn two_bonded_disks_match_the_closed_form() {
    for (kratio, rmul) in [(1.0, 1.0), (3.0, 1.0), (1.0, 0.3), (1.5, 2.0)] {
        let mut e = Engine::new(Settings::default());
        let m = e.add_material(material(1e9, 1.5, 0.0));
        e.add_particle([0.0, 0.0], R, m);
        e.add_particle([2.0 * R, 0.0], R, m);
        e.add_bond(0, 1, &unbreakable_bond(2e9, kratio, rmul));
        e.prepare().unwrap();
        let c = e.bond_coeffs(0);
        let (mass, inertia) = (e.particles().mass[0], e.particles().inertia[0]);
        let kn = c.kn + c.kbn_a;
        let ks = c.ks + c.kbs_a;
        let want = [
            2.0 * kn / mass,
            ks * (2.0 / mass + 2.0 * R * R / inertia),
            2.0 * c.kbn_i / inertia,
        ]
        .into_iter()
        .fold(0.0, f64::max);
        let got = e.max_frequency_squared() / LANCZOS_MARGIN;
        assert_close(
            &format!("lambda_max, kratio {kratio}, rmul {rmul}"),
            got,
            want,
            1e-9,
            0.0,
        );
    }
}

/// A disk pressed on a fixed wall: normal spring k_n on its centre (lambda = k_n / m) and shear
/// spring k_s on its contact point (lambda = k_s (1/m + R^2 / I) = 3 k_s / m).
#[test]
fn disk_on_a_wall_matches_the_closed_form() {
    for kratio in [1.0, 0.2] {
        let mut e = Engine::new(Settings::default());
        let m = e.add_material(material(1e9, 1.0, 0.0));
        e.add_particle([0.0, 0.9999 * R], R, m);
        e.add_wall(Wall {
            kratio,
            ..Wall::new([-2.0 * R, 0.0], [2.0 * R, 0.0], 1e9)
        });
        e.prepare().unwrap();
        assert_eq!(e.wall_contacts().len(), 1);
        let c = e.wall_contacts()[0];
        let mass = e.particles().mass[0];
        let want = (c.kn / mass).max(3.0 * c.ks / mass);
        // the contact point sits at R + g/2 from the centre, g = -1e-4 R
        let got = e.max_frequency_squared() / LANCZOS_MARGIN;
        assert_close(
            &format!("lambda_max, kratio {kratio}"),
            got,
            want,
            2e-4,
            0.0,
        );
    }
}

/// A bonded assembly (36 jittered disks, about 80 unbreakable parallel bonds, a fifth of its
/// pairs smooth joints with tilted joint normals; linear springs negligible, so that the
/// system is linear) with small random velocities, stepped at a fixed dt = f dt_crit.
/// Returns whether it blew up (a non-finite state, or kinetic energy up 1000x) within 3000
/// steps. dt_crit is the engine's stable step for `damping_velocity` (over the safety factor).
fn blows_up(damping: f64, damping_velocity: DampingVelocity, f: f64) -> bool {
    blows_up_with(damping, damping_velocity, f, JointKinematics::ContactPoint)
}

/// [`blows_up`] with the smooth joints' kinematics `kinematics`.
fn blows_up_with(
    damping: f64,
    damping_velocity: DampingVelocity,
    f: f64,
    kinematics: JointKinematics,
) -> bool {
    let mut e = Engine::new(Settings {
        damping,
        damping_velocity,
        timestep_method: TimestepMethod::Eigenvalue,
        ..Default::default()
    });
    let m = e.add_material(material(1e3, 1.0, 0.0));
    for (x, r) in random_assembly(5, 6, 6, R, 0.1, 0.02) {
        e.add_particle(x, r, m);
    }
    let bm = unbreakable_bond(1.5e9, 2.0, 1.0);
    let jm = JointMaterial {
        kinematics,
        ..unbreakable_joint(2e12, 1e12)
    };
    for (k, (i, j)) in near_pairs(&e, 0.1 * R).into_iter().enumerate() {
        if k % 5 == 2 {
            let d = [
                e.particles().x[j][0] - e.particles().x[i][0],
                e.particles().x[j][1] - e.particles().x[i][1],
            ];
            e.add_joint(i, j, rotate(0.4, d), &jm, 0.0);
        } else {
            e.add_bond(i, j, &bm);
        }
    }
    assert!(e.bonds().len() > 60 && e.joints().len() > 15);
    e.prepare().unwrap();
    let lambda = e.max_frequency_squared() / LANCZOS_MARGIN;
    let stiffening = match damping_velocity {
        DampingVelocity::HalfStep => 1.0 + damping,
        DampingVelocity::Predicted => 1.0,
    };
    let crit = 2.0 / (stiffening * lambda).sqrt();
    assert_close("dt", e.dt(), 0.8 * crit / LANCZOS_MARGIN.sqrt(), 1e-12, 0.0);
    e.set_settings(feldspar_core::Settings {
        fixed_dt: Some(f * crit),
        ..*e.settings()
    });
    e.invalidate();
    random_velocities(&mut e, 4, 1e-3);
    e.prepare().unwrap();
    let k0 = e.kinetic_energy();
    for _ in 0..3000 {
        let k = if e.step().is_ok() {
            e.kinetic_energy()
        } else {
            f64::NAN
        };
        if k.is_nan() || k >= 1e3 * k0 {
            return true;
        }
    }
    false
}

/// The engine goes unstable just above the computed limit and not just below it: without
/// damping at 2 / omega_max, with local damping 0.7 at 2 / sqrt(1.7 lambda_max), since the
/// highest mode then sees the force times 1 + alpha (module docs of `stability.rs`).
#[test]
fn blow_up_threshold() {
    for damping in [0.0, 0.7] {
        let half = DampingVelocity::HalfStep;
        assert!(
            !blows_up(damping, half, 0.98),
            "stable at 0.98 x limit, damping {damping}"
        );
        assert!(
            blows_up(damping, half, 1.02),
            "unstable at 1.02 x limit, damping {damping}"
        );
    }
}

/// With the damping's sign from the predicted velocity the stable step is the undamped
/// 2 / omega_max, damped or not: at 0.98 of it the assembly stays bounded with alpha = 0.7,
/// where the half-step form (whose limit is 1.30x shorter) blows up; without damping it is
/// the undamped scheme and goes unstable just above.
#[test]
fn predicted_damping_keeps_the_undamped_limit() {
    let (half, predicted) = (DampingVelocity::HalfStep, DampingVelocity::Predicted);
    assert!(!blows_up(0.7, predicted, 0.98), "predicted, 0.98 x 2/omega");
    let longer = 0.98 * 1.7f64.sqrt();
    assert!(blows_up(0.7, half, longer), "half step at 0.98 x 2/omega");
    assert!(!blows_up(0.0, predicted, 0.98));
    assert!(blows_up(0.0, predicted, 1.02));
}

/// Smooth joints that see only the centres' translation (`JointKinematics::Centres`) have no
/// lever arms in the linearised stiffness, and the limit computed without them is the engine's
/// own: stable at 0.98x, unstable at 1.02x, undamped and with alpha = 0.7.
#[test]
fn blow_up_threshold_with_centres_joints() {
    let centres = JointKinematics::Centres;
    for damping in [0.0, 0.7] {
        let half = DampingVelocity::HalfStep;
        assert!(
            !blows_up_with(damping, half, 0.98, centres),
            "0.98, damping {damping}"
        );
        assert!(
            blows_up_with(damping, half, 1.02, centres),
            "1.02, damping {damping}"
        );
    }
}
