//! T2.5 (PHYSICS §2.6): validation against published cross-section results for the
//! Chandra–Stemple–Chopra CUS box-beam specimen.
//!
//! Source: VABS results of Yu, Hodges & Ho (2012) "Variational asymptotic beam sectional
//! analysis – an updated version" [YU2012], as reproduced in the PreVABS documentation, example
//! "Box-beam", Table 10 (https://pages.github.rcac.purdue.edu/wenbinyugroup/prevabs_doc/example_box.html,
//! stored copy read 2025). Inputs given there: width 0.953 in, height 0.530 in, wall thickness
//! 0.030 in = six plies of 0.005 in, all walls at one fibre angle (15° magnitude, −15° in the
//! PreVABS sense), E1 = 20.59 Msi, E2 = 1.42 Msi, G12 = 0.87 Msi, ν12 = 0.30. The dimensions are
//! read as outer dimensions (the CSC90 specimen is 0.953 × 0.537 in outside; the 0.530 in of
//! [YU2012] is taken as given).
//!
//! Published (VABS, Timoshenko 6×6, "Reference [YU2012]" column of the PreVABS example
//! `share/examples/ex_box/README.md`, repository wenbinyugroup/prevabs): S11 = 1.437e6 lb,
//! S14 = 1.074e5 lb·in, S25 = −5.201e4 lb·in, S36 = −5.635e4 lb·in, S22 = 9.027e4 lb,
//! S33 = 3.943e4 lb, S44 = 1.679e4 lb·in², S55 = 6.621e4 lb·in², S66 = 1.725e5 lb·in².
//! For a CUS box S12 = S13 = S24 = S34 = 0, so S11, S14 and S44 are also the shear-condensed
//! (classical) values, and are compared with the hybrid model's condensed K_cl, ±5 % (PHYSICS
//! §2.6). Bending is compared only in condensed form (§2.6): the published classical values
//! follow from the published 6×6 in closed form, EI_cl = S55 − S25²/S22 = 3.624e4 lb·in² (flap)
//! and S66 − S36²/S33 = 9.197e4 lb·in² (lag). |S25| and |S36| are compared with ±15 %; their
//! signs depend on axis and ply-angle conventions (§0.4), so only magnitudes are compared.

use rotoropt::section::{evaluate, SectionOptions, SparSpec};
use serde_json::json;

const IN: f64 = 0.0254;
const LBF: f64 = 4.448_221_615_260_5;
const MSI: f64 = 6.894_757_293_168e9;

fn yu2012_box() -> SparSpec {
    rotoropt::spec::from_value(&json!({
        "box": {"outer_width": 0.953 * IN, "outer_height": 0.530 * IN},
        "material": {"e1": 20.59 * MSI, "e2": 1.42 * MSI, "g12": 0.87 * MSI, "nu12": 0.30,
                     "density": 1528.0},
        "ply_thickness": 0.005 * IN,
        "walls": {"top": "[15]_6", "bottom": "[15]_6", "left": "[15]_6", "right": "[15]_6"},
    }))
    .unwrap()
}

fn within(model: f64, published: f64, tol: f64, what: &str) {
    let e = (model - published) / published;
    eprintln!(
        "{what}: model {model:.5e}, published {published:.5e}, error {:+.2} %",
        100.0 * e
    );
    assert!(
        e.abs() <= tol,
        "{what}: {:+.2} % outside ±{} %",
        100.0 * e,
        100.0 * tol
    );
}

#[test]
fn t2_5_cus_box_against_vabs_yu2012() {
    let res = evaluate(&yu2012_box(), &SectionOptions::default()).unwrap();
    let k = res.stiffness;
    let kcl = res.condensed_classical();
    within(kcl[(0, 0)], 1.437e6 * LBF, 0.05, "EA (condensed)");
    within(
        kcl[(0, 1)].abs(),
        1.074e5 * LBF * IN,
        0.05,
        "|K14| (condensed)",
    );
    within(kcl[(1, 1)], 1.679e4 * LBF * IN * IN, 0.05, "GJ (condensed)");
    let (s22, s33, s25, s36, s55, s66) = (9.027e4, 3.943e4, 5.201e4, 5.635e4, 6.621e4, 1.725e5);
    within(
        kcl[(2, 2)],
        (s55 - s25 * s25 / s22) * LBF * IN * IN,
        0.05,
        "EI_flap (condensed)",
    );
    within(
        kcl[(3, 3)],
        (s66 - s36 * s36 / s33) * LBF * IN * IN,
        0.05,
        "EI_lag (condensed)",
    );
    within(k[(1, 4)].abs(), 5.201e4 * LBF * IN, 0.15, "|K25|");
    within(k[(2, 5)].abs(), 5.635e4 * LBF * IN, 0.15, "|K36|");
    // Transverse shear: PHYSICS §2.6 expects this model's GA to be 10–40 % high; report it and
    // check only that it is high and within that band's upper edge.
    for (v, p, what) in [
        (k[(1, 1)], 9.026e4 * LBF, "GA_eta"),
        (k[(2, 2)], 3.941e4 * LBF, "GA_zeta"),
    ] {
        let e = v / p - 1.0;
        eprintln!(
            "{what}: model {v:.4e}, published {p:.4e}, {:+.1} %",
            100.0 * e
        );
        assert!((0.0..=0.40).contains(&e), "{what} {:+.1} %", 100.0 * e);
    }
}
