//! Conventional colours for mineral maps and crack plots (RGB, 8 bit).
//!
//! Minerals follow the usual look of a granite thin section in a GBM
//! figure; the four crack types follow Potyondy's grain-based-model
//! convention (intragrain tensile red, intragrain shear blue, intergrain
//! tensile magenta, intergrain shear black).

/// Alkali feldspar (K-feldspar, orthoclase/microcline): brown.
pub const ALKALI_FELDSPAR: [u8; 3] = [168, 104, 62];
/// Quartz: light grey.
pub const QUARTZ: [u8; 3] = [208, 208, 208];
/// Plagioclase: pale cream.
pub const PLAGIOCLASE: [u8; 3] = [246, 236, 200];
/// Biotite: dark grey.
pub const BIOTITE: [u8; 3] = [72, 72, 72];
/// Hornblende: dark green.
pub const HORNBLENDE: [u8; 3] = [46, 100, 62];
/// Muscovite: pale gold.
pub const MUSCOVITE: [u8; 3] = [222, 204, 130];
/// Calcite: pale blue.
pub const CALCITE: [u8; 3] = [168, 200, 232];

/// Intragrain (bond inside a grain) tensile crack: red.
pub const INTRAGRAIN_TENSILE: [u8; 3] = [220, 20, 20];
/// Intragrain shear crack: blue.
pub const INTRAGRAIN_SHEAR: [u8; 3] = [20, 60, 230];
/// Intergrain (grain-boundary contact) tensile crack: magenta.
pub const INTERGRAIN_TENSILE: [u8; 3] = [220, 0, 220];
/// Intergrain shear crack: black.
pub const INTERGRAIN_SHEAR: [u8; 3] = [0, 0, 0];

/// Grain-boundary lines in mineral maps: near black.
pub const GRAIN_BOUNDARY: [u8; 3] = [35, 35, 35];

/// The four crack types with their conventional names, in a fixed order
/// (intragrain tensile, intragrain shear, intergrain tensile, intergrain shear),
/// ready to extend a [`MineralMap`](super::MineralMap) legend.
pub const CRACK_TYPES: [(&str, [u8; 3]); 4] = [
    ("intragrain tensile", INTRAGRAIN_TENSILE),
    ("intragrain shear", INTRAGRAIN_SHEAR),
    ("intergrain tensile", INTERGRAIN_TENSILE),
    ("intergrain shear", INTERGRAIN_SHEAR),
];

/// The seven minerals with their names and colours.
pub const MINERALS: [(&str, [u8; 3]); 7] = [
    ("alkali feldspar", ALKALI_FELDSPAR),
    ("quartz", QUARTZ),
    ("plagioclase", PLAGIOCLASE),
    ("biotite", BIOTITE),
    ("hornblende", HORNBLENDE),
    ("muscovite", MUSCOVITE),
    ("calcite", CALCITE),
];
