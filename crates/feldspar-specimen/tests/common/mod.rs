//! What the specimen tests share.

use feldspar_core::{BondMaterial, LinearMaterial};
use feldspar_specimen::specimen::MineralSpec;

/// A mineral of Young's modulus `emod` (linear and bond) with the test specimens' other
/// micro-parameters, taking `fraction` of the area.
pub fn mineral(name: &str, fraction: f64, emod: f64) -> MineralSpec {
    MineralSpec {
        name: name.into(),
        linear: LinearMaterial {
            emod,
            kratio: 1.5,
            fric: 0.8,
            density: 2650.0,
        },
        bond: BondMaterial {
            pb_emod: emod,
            pb_kratio: 1.5,
            pb_ten: 50e6,
            pb_coh: 100e6,
            pb_fa: 45.0,
            pb_rmul: 1.0,
            pb_mcf: 0.2,
        },
        fraction,
        grain_diameters: None,
    }
}
