//! Independent references for what the optimizer minimizes (issue #26): the blade root loads of
//! force summation (PHYSICS.md §6.1), the rotating → fixed transformation (§6.2–6.3) and J of the
//! paper's Eq. (3) (§6.4). The other checks of these quantities compare two methods of the
//! project with each other (FET against harmonic balance, coupled against nested trim), so an
//! error shared by all methods would pass them; every test here names a reference outside the
//! code under test and its tolerance.
//!
//! | test | reference | tolerance |
//! |---|---|---|
//! | [`t6_2_rigid_hover_root_loads_match_closed_forms`] | T6.2: rigid (undeformed), uniform, untwisted blade in hover at λ = 0, so φ_in = 0 and α = θ₀ exactly: F_x = m(1 − e²)/2 (the ½ of T6.2 at the paper's e = 0), F_z = (γ/6)θ₀∫x²/β, M_y = −(γ/6)θ₀∫x³/β (β = √(1 − M_tip²x²), integrals in closed form), F_y = −(γ/6a)C_d(θ₀)(1 − e³)/3, M_z = −(γ/6a)C_d(θ₀)(1 − e⁴)/4, M_x = −½mΔk² sin2θ₀(1 − e) (propeller moment), moments about the hub; rotating loads constant; F_Z^H = N_b F_z, M_Z^H = N_b M_z, zero in-plane hub forces, hub roll/pitch moments and N_b/rev loads. Cases: paper blade (e = 0), e = 0.1, incompressible, 8 span points | 1e-13 relative, except F_z and M_y with Prandtl–Glauert at the default 4 Gauss points per element: 1e-9 (measured 1e-10, the quadrature error of an integrand with branch points at x = ±1.72; 3e-15 with 8 points); zeros to 1e-13 of the largest load |
//! | [`t6_2_elastic_hover_through_the_pipeline`] | T6.2 through the pipeline's FET, force summation and hub sum (paper elastic blade, default settings, hover at fixed controls): rotating loads constant, the same hub identities; F_x = ½ | constancy 1e-10, hub identities 1e-12; F_x to 1 % (the closed form leaves out the elastic stretch, the foreshortening and the inward tilt −w′L of the lift by the flap slope, each ~1e-3; measured −4.2e-3) |
//! | [`t6_3_force_summation_matches_curvature_moment_of_the_static_blade`] | T6.3: root flap and lag moments by force summation against the section moments K_sec·e of the same deflected blade at the root (EI·κ with the shear strains and root conditions of the FE solution at that pitch, rotated into frame R), static hover at θ₀ = 8°, default moderate-deflection structure, complete modal basis, 10 and 20 elements | the curvature moment of Hermite elements at a clamp misses the fixed-end moment of the load over the root element, ≈ T(e)h²/(12 EI) relative (the centrifugal T w″ dominates): the difference must lie within 0.3–3 × that estimate (measured 0.7–1.3 ×), fall by more than 3 × when h halves, and its h²-extrapolation must vanish to 2e-3 (measured 5e-5 flap, 1e-3 lag); force summation moves by less than 1e-3 between the meshes |
//! | [`t6_3_force_summation_converges_faster_in_modes`] | T6.3: force summation and EI·κ with the paper's 8-mode basis against the complete basis (paper mesh) | force summation within 0.5 % (measured 5e-4 flap, 2e-4 lag) and at least 5 × closer than EI·κ (measured 9e-3, 1e-1) |
//! | [`t6_1_fixed_frame_hub_loads_from_direct_blade_sum`] | hub loads of N_b = 3, 4, 5 blades by a direct time-domain sum written here (blade k at ψ_k = ψ + 2πk/N_b, loads evaluated from the analytic series, rotated with e_x = cosψ_k X + sinψ_k Y, e_y = −sinψ_k X + cosψ_k Y, §0.1) and by the §6.3 formulas from the rotating (N_b − 1, N_b, N_b + 1)/rev and 0, 1/rev harmonics, against `fixed_frame_history` and `hub_harmonics` on synthetic root-load histories (random harmonics 0 … 2N_b + 2) | 1e-12 of the largest hub load (pure algebra; measured ≤ 1e-14) |
//! | [`j_of_eq3_and_hub_harmonics_of_the_paper_case`] | J = √(F_X4² + F_Y4² + F_Z4²) + √(M_X4² + M_Y4² + M_Z4²) (Eq. (3)) recomputed from the components reported by `job::run` on examples/analysis_paper.json; the amplitudes from the reported cos/sin parts; the 4/rev hub components from the trimmed blade's root loads by the §6.3 formulas | 1e-12 relative |

use nalgebra::{DMatrix, DVector};
use rotoropt::analysis::{evaluate, flight_condition, modal_model_with_parts, Case};
use rotoropt::blade::BladeModel;
use rotoropt::loads::force_summation::root_loads;
use rotoropt::loads::hub::{fixed_frame_history, hub_harmonics, RootLoads};
use rotoropt::response::rotor::RotorSystem;
use rotoropt::spec::analysis::case_from_job;
use serde_json::{json, Value};
use std::f64::consts::PI;

mod numeric;
use numeric::Lcg;

/// The paper's analysis document with `space_elements` elements and the given structural model.
fn paper_job(space_elements: usize, structure: &str) -> Value {
    let mut v: Value =
        serde_json::from_str(include_str!("../examples/analysis_paper.json")).unwrap();
    v["discretization"]["space_elements"] = json!(space_elements);
    v["settings"] = json!({ "structure": structure });
    v
}

/// The paper's rotor and blade in hover (μ = 0).
fn hover_case(space_elements: usize, structure: &str) -> Case {
    let (_, mut case, _) = case_from_job(&paper_job(space_elements, structure)).unwrap();
    case.vehicle.advance_ratio = 0.0;
    case
}

/// Trim unknowns (θ₀, θ_1c, θ_1s, α_s, φ_s, λ) of a hover condition at collective θ₀ and inflow λ.
fn hover_controls(theta0: f64, lambda: f64) -> [f64; 6] {
    [theta0, 0.0, 0.0, 0.0, 0.0, lambda]
}

/// Largest |entry| of a list of root loads (forces and moments).
fn load_scale(l: &RootLoads) -> f64 {
    l.force
        .iter()
        .chain(&l.moment)
        .fold(0.0f64, |m, v| m.max(v.abs()))
}

// ---------------------------------------------------------------------------------------------
// T6.2: hover static root loads
// ---------------------------------------------------------------------------------------------

/// ∫_e^1 x²/√(1 − k²x²) dx and ∫_e^1 x³/√(1 − k²x²) dx (closed forms; k = 0 gives the
/// incompressible (1 − e³)/3 and (1 − e⁴)/4).
fn compressible_moments(k: f64, e: f64) -> (f64, f64) {
    if k == 0.0 {
        return ((1.0 - e.powi(3)) / 3.0, (1.0 - e.powi(4)) / 4.0);
    }
    let i2 =
        |x: f64| ((k * x).asin() / k.powi(3) - x * (1.0 - k * k * x * x).sqrt() / (k * k)) / 2.0;
    let i3 = |x: f64| -(1.0 - k * k * x * x).sqrt() * (k * k * x * x + 2.0) / (3.0 * k.powi(4));
    (i2(1.0) - i2(e), i3(1.0) - i3(e))
}

/// The closed-form hover loads of a rigid, uniform, untwisted blade at λ = 0 (module docs), as
/// RootLoads about the hub centre.
fn rigid_hover_closed_form(case: &Case, theta0: f64) -> RootLoads {
    let e = case.blade.root_offset();
    let p = &case.blade.elements()[0].props;
    let af = &case.airfoil;
    let gamma = case.aero.lock_number;
    let a = af.cl_alpha;
    let k = if af.compressibility { af.tip_mach } else { 0.0 };
    let (i2, i3) = compressible_moments(k, e);
    let cd = af.cd0 + af.cd1 * theta0.abs() + af.cd2 * theta0 * theta0;
    let q = gamma / (6.0 * a);
    let dk2 = p.km2 * p.km2 - p.km1 * p.km1;
    RootLoads {
        force: [
            p.mass * (1.0 - e * e) / 2.0,
            -q * cd * (1.0 - e.powi(3)) / 3.0,
            q * a * theta0 * i2,
        ],
        moment: [
            -0.5 * p.mass * dk2 * (2.0 * theta0).sin() * (1.0 - e),
            -q * a * theta0 * i3,
            -q * cd * (1.0 - e.powi(4)) / 4.0,
        ],
    }
}

/// Root loads of the undeformed blade (p = ṗ = p̈ = 0) at `n` azimuths.
fn rigid_root_loads(case: &Case, theta0: f64, n: usize) -> Vec<RootLoads> {
    let (model, _, _) = modal_model_with_parts(&case.blade, &case.settings).unwrap();
    let flight = flight_condition(case, &hover_controls(theta0, 0.0));
    let system = RotorSystem::new(&model, &flight);
    let zero = DVector::zeros(model.labels.len());
    (0..n)
        .map(|j| {
            let psi = 2.0 * PI * j as f64 / n as f64;
            root_loads(&system, psi, &zero, &zero, &zero, case.blade.root_offset())
        })
        .collect()
}

/// Check the hover hub identities of T6.2 on a rotor's root-load history (constant loads):
/// F_Z^H = N_b F_z, M_Z^H = N_b M_z, zero in-plane forces, roll/pitch moments and N_b/rev loads.
/// Returns the largest relative deviation.
fn hover_hub_identities(loads: &[RootLoads], n_blades: usize) -> f64 {
    let hub = hub_harmonics(loads, n_blades).unwrap();
    let mean = |c: usize, moment: bool| {
        loads
            .iter()
            .map(|l| if moment { l.moment[c] } else { l.force[c] })
            .sum::<f64>()
            / loads.len() as f64
    };
    let scale = loads.iter().map(load_scale).fold(0.0, f64::max) * n_blades as f64;
    let nb = n_blades as f64;
    let s = hub.steady.to_array();
    let mut worst = 0.0f64;
    // Thrust and torque: N_b times the blade's (relative to themselves).
    worst = worst.max((s[2] - nb * mean(2, false)).abs() / (nb * mean(2, false)).abs().max(1e-300));
    worst = worst.max((s[5] - nb * mean(2, true)).abs() / (nb * mean(2, true)).abs().max(1e-300));
    // Zero in-plane forces, roll/pitch moments and every N_b/rev component (absolute floor
    // scaled to the largest hub load).
    for v in [s[0], s[1], s[3], s[4]]
        .into_iter()
        .chain(hub.amplitude.to_array())
    {
        worst = worst.max(v.abs() / scale);
    }
    worst
}

#[test]
fn t6_2_rigid_hover_root_loads_match_closed_forms() {
    let n_psi = 64;
    let paper = hover_case(5, "moderate_deflection");
    // A blade with a root offset e = 0.1 (same sections) exercises the transfer of the root
    // moments to the hub centre and the (1 − e²)/2 of the centrifugal force.
    let mut offset = paper.clone();
    offset.blade = BladeModel::uniform(5, 0.1, paper.blade.elements()[0].props.clone()).unwrap();
    // Incompressible too (β = 1), so both branches of the closed form are used.
    let mut incompressible = paper.clone();
    incompressible.airfoil.compressibility = false;
    // More span points: the quadrature error of the Prandtl–Glauert integrands vanishes too.
    let mut fine = paper.clone();
    fine.settings.span_points_per_element = 8;
    for (name, case) in [
        ("paper (e = 0)", &paper),
        ("e = 0.1", &offset),
        ("incompressible", &incompressible),
        ("8 span points per element", &fine),
    ] {
        for theta_deg in [0.0, 6.0, 12.0] {
            let theta0 = f64::to_radians(theta_deg);
            let loads = rigid_root_loads(case, theta0, n_psi);
            let expect = rigid_hover_closed_form(case, theta0);
            let scale = load_scale(&expect);
            // The rotating loads of the rigid hovering blade are constant.
            let spread = loads
                .iter()
                .flat_map(|l| {
                    l.force
                        .iter()
                        .chain(&l.moment)
                        .zip(loads[0].force.iter().chain(&loads[0].moment))
                        .map(|(a, b)| (a - b).abs())
                })
                .fold(0.0, f64::max);
            assert!(
                spread <= 1e-13 * scale,
                "{name} θ₀ = {theta_deg}°: spread {spread:e}"
            );
            let got = loads[0];
            let names = ["F_x", "F_y", "F_z", "M_x", "M_y", "M_z"];
            let pairs = got
                .force
                .iter()
                .chain(&got.moment)
                .zip(expect.force.iter().chain(&expect.moment));
            for (label, (g, x)) in names.iter().zip(pairs) {
                // Components that vanish (F_z, M_x, M_y at θ₀ = 0): absolute floor.
                let err = if x.abs() > 1e-12 * scale {
                    (g - x).abs() / x.abs()
                } else {
                    (g - x).abs() / scale
                };
                // 4-point Gauss on 5 elements: exact for the polynomial integrands; the
                // Prandtl–Glauert ones (F_z, M_y) are analytic with branch points at
                // x = ±1/M_tip = ±1.72, for which the Gauss error bound is ~1e-10.
                let tol = if case.airfoil.compressibility
                    && case.settings.span_points_per_element < 8
                    && matches!(*label, "F_z" | "M_y")
                {
                    1e-9
                } else {
                    1e-13
                };
                eprintln!("T6.2 rigid {name} θ₀ = {theta_deg}°: {label} = {g:.15e} (closed form {x:.15e}, rel {err:.1e})");
                assert!(err < tol, "{name} θ₀ = {theta_deg}°: {label} {g} vs {x}");
            }
            if case.blade.root_offset() == 0.0 {
                // "F_x equals the centrifugal force ∫ m x dx = ½" (T6.2, e = 0, m = 1).
                assert!((got.force[0] - 0.5).abs() < 1e-12, "F_x = {}", got.force[0]);
            }
            let worst = hover_hub_identities(&loads, case.n_blades);
            eprintln!("T6.2 rigid {name} θ₀ = {theta_deg}°: hub identities within {worst:.1e}");
            assert!(
                worst < 1e-13,
                "{name} θ₀ = {theta_deg}°: hub identities {worst:e}"
            );
        }
    }
}

#[test]
fn t6_2_elastic_hover_through_the_pipeline() {
    // The paper's elastic blade at the default settings (moderate deflection, 8 modes, N_t = 16),
    // hovering at fixed controls: θ₀ = 8°, λ = 0.05 (close to √(C_T/2) at C_T = 0.007).
    let case = hover_case(5, "moderate_deflection");
    let (model, _, _) = modal_model_with_parts(&case.blade, &case.settings).unwrap();
    let x = hover_controls(8f64.to_radians(), 0.05);
    let n_xi = 4 * case.settings.fet.time_elements * model.labels.len();
    let ev = evaluate(&case, &model, &x, &DVector::zeros(n_xi)).unwrap();
    let loads = &ev.root_loads;
    let scale = loads.iter().map(load_scale).fold(0.0, f64::max);
    // Hover is axisymmetric: the periodic response is the static one, the rotating loads constant.
    let spread = loads
        .iter()
        .flat_map(|l| {
            l.force
                .iter()
                .chain(&l.moment)
                .zip(loads[0].force.iter().chain(&loads[0].moment))
                .map(|(a, b)| (a - b).abs())
        })
        .fold(0.0, f64::max);
    eprintln!(
        "T6.2 elastic hover: spread of the rotating loads {:.1e} of the largest",
        spread / scale
    );
    assert!(spread < 1e-10 * scale, "rotating loads vary: {spread:e}");
    let worst = hover_hub_identities(loads, case.n_blades);
    eprintln!("T6.2 elastic hover: hub identities within {worst:.1e}");
    assert!(worst < 1e-12, "hub identities {worst:e}");
    // F_x = ½ (e = 0, m = 1) up to what the closed form leaves out: the elastic stretch u_e ~
    // T/EA ~ 1e-3, the foreshortening u_fs = −½∫w′² ~ −1e-3 (both times m, over the span) and
    // the inward tilt of the lift by the flap slope, p_x ≈ −w′ L: ∫ w′ L ~ 0.05·0.023 ~ 1e-3.
    // Tolerance 1 %.
    let fx = loads[0].force[0];
    eprintln!(
        "T6.2 elastic hover: F_x = {fx:.6} (closed form 0.5, rel {:.2e})",
        fx / 0.5 - 1.0
    );
    assert!((fx / 0.5 - 1.0).abs() < 1e-2, "F_x = {fx}");
}

// ---------------------------------------------------------------------------------------------
// T6.3: force summation against EI·κ
// ---------------------------------------------------------------------------------------------

/// Root moments (M_x, M_y, M_z in frame R, about the root) of the static hover solution by force
/// summation and by the section moments K_sec·e at the root: ([fs], [curvature]).
struct RootMoments {
    force_summation: [f64; 3],
    curvature: [f64; 3],
}

/// The static hover solution of `case` with the modes `labels` (all computed modes if `None`):
/// F(p, ṗ = 0) = 0 by Newton on the modal force, then both root moments.
fn static_hover_moments(case: &Case, theta0: f64, lambda: f64, all_modes: bool) -> RootMoments {
    let mut case = case.clone();
    if all_modes {
        let n_rows = case.blade.assemble(0.0, 1.0).unwrap().k.nrows();
        case.settings.modes_computed = n_rows;
        let (_, modes, _) = modal_model_with_parts(&case.blade, &case.settings).unwrap();
        case.settings.trim_modes = modes.labels.clone();
    }
    let (model, _, parts) = modal_model_with_parts(&case.blade, &case.settings).unwrap();
    let n = model.labels.len();
    let flight = flight_condition(&case, &hover_controls(theta0, lambda));
    let system = RotorSystem::new(&model, &flight);
    let zero = DVector::zeros(n);
    let mut p = DVector::zeros(n);
    let mut converged = false;
    for _ in 0..40 {
        let (f, df_dp, _) = system.force_generic(0.0, &p, &zero);
        if f.amax() < 1e-15 {
            converged = true;
            break;
        }
        p -= df_dp.lu().solve(&f).expect("static tangent is regular");
    }
    assert!(converged, "static hover solution did not converge");
    // p̈ = M̄⁻¹F = 0 at the static solution.
    let f = system.force_value(0.0, &p, &zero);
    let pdd = system.mass_matrix().clone().lu().solve(&f).unwrap();
    let e = case.blade.root_offset();
    let rl = root_loads(&system, 0.0, &p, &zero, &pdd, e);
    // About the root: M_root = M_hub − e e_x × F.
    let fs = [
        rl.moment[0],
        rl.moment[1] + e * rl.force[2],
        rl.moment[2] - e * rl.force[1],
    ];
    // The deflected blade's strains at the root, e(θ) = E₀q + [0,0,0,0, w″c − v″s, v″c + w″s]
    // (§3.2), with q = R(θ)Φp: the recovery of the condensed shear strains and the root slaves
    // (§3.5) at the pitch of this solution, the same as the stiffness K̄(θ) = Φᵀ K_red(θ) Φ of
    // the modal equations. (The span shapes of the modal model carry the recovery at the basis
    // pitch; the displacements are the same to 1e-7, but the root curvature of the shear-flexible
    // element depends on the recovered shear and would show a spurious ~1.6 % lag offset at 8°.)
    let theta = theta0 + case.blade.builtin_pitch_at(e);
    let assembled = case.blade.assemble(theta0, 1.0).unwrap();
    assert_eq!(assembled.masters, parts.basis.masters);
    let q_full: DMatrix<f64> = &assembled.recovery * &parts.phi;
    let mut strain = case.blade.pitch_free_strains_of(&q_full, e) * &p;
    let fields = case.blade.field_of(&q_full, e) * &p;
    let (vxx, wxx) = (fields[4], fields[7]);
    let (s, c) = theta.sin_cos();
    strain[4] += wxx * c - vxx * s;
    strain[5] += vxx * c + wxx * s;
    let resultants = case.blade.elements()[0].props.stiffness * strain;
    let (mx, mf, ml) = (resultants[3], resultants[4], resultants[5]);
    // The moment the outboard blade applies to the root is EI·κ as a vector: with κ = (φ′, −w″,
    // v″) in frame R and the section axes η = (0, c, s), ζ = (0, −s, c), e5 = −κ·η and e6 = κ·ζ,
    // so M = M_x e_x − M_f η + M_l ζ.
    let curvature = [mx, -mf * c - ml * s, -mf * s + ml * c];
    RootMoments {
        force_summation: fs,
        curvature,
    }
}

#[test]
fn t6_3_force_summation_matches_curvature_moment_of_the_static_blade() {
    // Static hover of the paper's blade at θ₀ = 8°, λ = 0.05, with the default moderate-deflection
    // structure (its second-order terms are the ones force summation takes from the deformed
    // positions, §6.1), the complete modal basis (the FE static solution), on 10 and 20 equal
    // elements.
    let (theta0, lambda) = (8f64.to_radians(), 0.05);
    let mut rel_by_mesh = Vec::new();
    let mut fs_by_mesh = Vec::new();
    for n_el in [10usize, 20] {
        let case = hover_case(n_el, "moderate_deflection");
        let props = &case.blade.elements()[0].props;
        let h = case.blade.elements()[0].length;
        let tension = props.mass * (1.0 - case.blade.root_offset().powi(2)) / 2.0; // T(e)
        let m = static_hover_moments(&case, theta0, lambda, true);
        let rel = [1, 2].map(|k| (m.force_summation[k] - m.curvature[k]) / m.force_summation[k]);
        // The FE curvature at a clamp misses the fixed-end moment of the distributed load over the
        // root element (Hermite cubics: h²/12 times the load); here the load is dominated by the
        // centrifugal T w″, so relative to EI w″ the curvature moment is low by T h²/(12 EI).
        let estimate = [(4, 4), (5, 5)].map(|ij| tension * h * h / (12.0 * props.stiffness[ij]));
        eprintln!(
            "T6.3 {n_el} elements: flap M_y FS {:.6e} EIκ {:.6e} (rel {:.2e}, estimate {:.2e}); \
             lag M_z FS {:.6e} EIκ {:.6e} (rel {:.2e}, estimate {:.2e}); torque FS {:.3e}, GJφ′ {:.3e}",
            m.force_summation[1],
            m.curvature[1],
            rel[0],
            estimate[0],
            m.force_summation[2],
            m.curvature[2],
            rel[1],
            estimate[1],
            m.force_summation[0],
            m.curvature[0],
        );
        for (k, name) in ["flap", "lag"].iter().enumerate() {
            let ratio = rel[k] / estimate[k];
            assert!(
                (0.3..3.0).contains(&ratio),
                "{n_el} elements, {name}: FS − EIκ = {:.3e} of FS, estimate {:.3e}",
                rel[k],
                estimate[k]
            );
        }
        rel_by_mesh.push(rel);
        fs_by_mesh.push(m.force_summation);
    }
    for (k, name) in ["flap", "lag"].iter().enumerate() {
        let (coarse, fine) = (rel_by_mesh[0][k], rel_by_mesh[1][k]);
        // Halving h divides the curvature error by about 4 ...
        assert!(
            fine.abs() * 3.0 < coarse.abs(),
            "{name}: FS − EIκ does not fall like h² ({coarse:e} → {fine:e})"
        );
        // ... and the h²-extrapolated curvature moment is the force-summation moment.
        let extrapolated = (4.0 * fine - coarse) / 3.0;
        eprintln!("T6.3 {name}: h²-extrapolated FS − EIκ = {extrapolated:.2e} of FS");
        assert!(
            extrapolated.abs() < 2e-3,
            "{name}: extrapolated difference {extrapolated:e}"
        );
        // Force summation itself hardly depends on the mesh.
        let (a, b) = (fs_by_mesh[0][k + 1], fs_by_mesh[1][k + 1]);
        assert!(
            ((a - b) / b).abs() < 1e-3,
            "{name}: FS {a} (10 el) vs {b} (20 el)"
        );
    }
}

#[test]
fn t6_3_force_summation_converges_faster_in_modes() {
    // Paper mesh (5 elements) and the paper's 8-mode basis against the complete modal basis (the
    // FE static solution), both methods on the same solutions.
    let case = hover_case(5, "moderate_deflection");
    let (theta0, lambda) = (8f64.to_radians(), 0.05);
    let few = static_hover_moments(&case, theta0, lambda, false);
    let all = static_hover_moments(&case, theta0, lambda, true);
    for (k, name) in [(1, "flap M_y"), (2, "lag M_z")] {
        let fs_err =
            ((few.force_summation[k] - all.force_summation[k]) / all.force_summation[k]).abs();
        let ek_err = ((few.curvature[k] - all.curvature[k]) / all.curvature[k]).abs();
        eprintln!(
            "T6.3 modes: {name}: 8 modes vs all: force summation {fs_err:.2e}, EIκ {ek_err:.2e}"
        );
        assert!(
            fs_err < 5e-3,
            "{name}: force summation with 8 modes off by {fs_err:e}"
        );
        assert!(
            fs_err * 5.0 < ek_err,
            "{name}: force summation {fs_err:e} vs EIκ {ek_err:e}"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// T6.1: rotating → fixed frame against a direct sum over the blades
// ---------------------------------------------------------------------------------------------

/// Harmonic content (cos, sin) for h = 0..coeffs.len() of one rotating component.
fn series(coeffs: &[(f64, f64)], psi: f64) -> f64 {
    coeffs
        .iter()
        .enumerate()
        .map(|(h, (a, b))| a * (h as f64 * psi).cos() + b * (h as f64 * psi).sin())
        .sum()
}

/// Fourier coefficients (cos, sin) of harmonic h of equally spaced samples over one period,
/// f ≈ a₀ + Σ (a_h cos hψ + b_h sin hψ) (written here, independent of `hub::harmonic`).
fn dft(samples: &[f64], h: usize) -> (f64, f64) {
    let n = samples.len() as f64;
    let (mut a, mut b) = (0.0, 0.0);
    for (j, f) in samples.iter().enumerate() {
        let arg = h as f64 * 2.0 * PI * j as f64 / n;
        a += f * arg.cos();
        b += f * arg.sin();
    }
    if h == 0 {
        (a / n, 0.0)
    } else {
        (2.0 * a / n, 2.0 * b / n)
    }
}

/// §6.3: the fixed-frame steady and N_b/rev parts (cos, sin) of the six hub components from the
/// rotating harmonics c[comp][h] = (cos, sin) of F_x, F_y, F_z, M_x, M_y, M_z.
fn hub_from_rotating_harmonics(c: &[Vec<(f64, f64)>; 6], nb: usize) -> ([f64; 6], [(f64, f64); 6]) {
    let half = nb as f64 / 2.0;
    let n = nb as f64;
    let (lo, hi) = (nb - 1, nb + 1);
    let mut steady = [0.0; 6];
    let mut at_nb = [(0.0, 0.0); 6];
    for (base, offset) in [(0usize, 0usize), (3, 3)] {
        let (x, y, z) = (&c[base], &c[base + 1], &c[base + 2]);
        // Σ_m f cosψ_m |_N = (N/2)[(f_{N−1,c} + f_{N+1,c}) cos + (f_{N−1,s} + f_{N+1,s}) sin]
        // Σ_m f sinψ_m |_N = (N/2)[(f_{N+1,s} − f_{N−1,s}) cos + (f_{N−1,c} − f_{N+1,c}) sin]
        let cos_sum =
            |f: &Vec<(f64, f64)>| (half * (f[lo].0 + f[hi].0), half * (f[lo].1 + f[hi].1));
        let sin_sum =
            |f: &Vec<(f64, f64)>| (half * (f[hi].1 - f[lo].1), half * (f[lo].0 - f[hi].0));
        let (xc, yc) = (cos_sum(x), cos_sum(y));
        let (xs, ys) = (sin_sum(x), sin_sum(y));
        // X = Σ (f_x cosψ_m − f_y sinψ_m), Y = Σ (f_x sinψ_m + f_y cosψ_m), Z = Σ f_z.
        at_nb[offset] = (xc.0 - ys.0, xc.1 - ys.1);
        at_nb[offset + 1] = (xs.0 + yc.0, xs.1 + yc.1);
        at_nb[offset + 2] = (n * z[nb].0, n * z[nb].1);
        steady[offset] = half * (x[1].0 - y[1].1);
        steady[offset + 1] = half * (x[1].1 + y[1].0);
        steady[offset + 2] = n * z[0].0;
    }
    (steady, at_nb)
}

/// The hub loads by direct summation over the blades at azimuth ψ: blade k at ψ_k = ψ + 2πk/N_b
/// carries the reference blade's loads at ψ_k, rotated from its frame R into H (§0.1).
fn direct_blade_sum(c: &[Vec<(f64, f64)>; 6], nb: usize, psi: f64) -> [f64; 6] {
    let mut hub = [0.0; 6];
    for k in 0..nb {
        let psi_k = psi + 2.0 * PI * k as f64 / nb as f64;
        let (s, co) = psi_k.sin_cos();
        let ex = [co, s, 0.0];
        let ey = [-s, co, 0.0];
        let ez = [0.0, 0.0, 1.0];
        for base in [0, 3] {
            let l = [0, 1, 2].map(|i| series(&c[base + i], psi_k));
            for (axis, h) in hub[base..base + 3].iter_mut().enumerate() {
                *h += l[0] * ex[axis] + l[1] * ey[axis] + l[2] * ez[axis];
            }
        }
    }
    hub
}

#[test]
fn t6_1_fixed_frame_hub_loads_from_direct_blade_sum() {
    let mut rng = Lcg(26);
    for nb in [3usize, 4, 5] {
        // Rotating content 0 … 2N_b + 2 /rev in every component.
        let n_harm = 2 * nb + 3;
        let c: [Vec<(f64, f64)>; 6] =
            std::array::from_fn(|_| (0..n_harm).map(|_| (rng.next(), rng.next())).collect());
        for n_psi in [60usize, 120].into_iter().chain((nb == 4).then_some(64)) {
            let psis: Vec<f64> = (0..n_psi)
                .map(|j| 2.0 * PI * j as f64 / n_psi as f64)
                .collect();
            let blade: Vec<RootLoads> = psis
                .iter()
                .map(|&psi| RootLoads {
                    force: [0, 1, 2].map(|i| series(&c[i], psi)),
                    moment: [3, 4, 5].map(|i| series(&c[i], psi)),
                })
                .collect();
            let direct: Vec<[f64; 6]> = psis.iter().map(|&p| direct_blade_sum(&c, nb, p)).collect();
            let scale = direct
                .iter()
                .flat_map(|h| h.iter())
                .fold(0.0f64, |m, v| m.max(v.abs()));
            // The time histories.
            let hist = fixed_frame_history(&blade, nb).unwrap();
            let hist_err = hist
                .iter()
                .zip(&direct)
                .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs()))
                .fold(0.0, f64::max);
            // Only 0, N_b, 2N_b, … survive in the direct sum (T6.1).
            let mut leak = 0.0f64;
            for comp in 0..6 {
                let s: Vec<f64> = direct.iter().map(|h| h[comp]).collect();
                for h in (1..=2 * nb + 3).filter(|h| h % nb != 0) {
                    let (a, b) = dft(&s, h);
                    leak = leak.max(a.abs()).max(b.abs());
                }
            }
            // Steady and N_b/rev parts: project's hub_harmonics, DFT of the direct sum, §6.3.
            let hub = hub_harmonics(&blade, nb).unwrap();
            let (steady_f, nb_f) = hub_from_rotating_harmonics(&c, nb);
            let mut harm_err = 0.0f64;
            for comp in 0..6 {
                let s: Vec<f64> = direct.iter().map(|h| h[comp]).collect();
                let (s0, _) = dft(&s, 0);
                let (a, b) = dft(&s, nb);
                let (pa, pb) = (hub.cos.to_array()[comp], hub.sin.to_array()[comp]);
                let amp = hub.amplitude.to_array()[comp];
                for d in [
                    s0 - steady_f[comp],
                    hub.steady.to_array()[comp] - steady_f[comp],
                    a - nb_f[comp].0,
                    b - nb_f[comp].1,
                    pa - nb_f[comp].0,
                    pb - nb_f[comp].1,
                    amp - nb_f[comp].0.hypot(nb_f[comp].1),
                ] {
                    harm_err = harm_err.max(d.abs());
                }
            }
            eprintln!(
                "T6.1 N_b = {nb}, N_ψ = {n_psi}: history {:.1e}, leakage {:.1e}, harmonics {:.1e} (of the largest hub load {scale:.2})",
                hist_err / scale,
                leak / scale,
                harm_err / scale
            );
            assert!(hist_err < 1e-12 * scale, "N_b = {nb}: history {hist_err:e}");
            assert!(leak < 1e-12 * scale, "N_b = {nb}: leakage {leak:e}");
            assert!(
                harm_err < 1e-12 * scale,
                "N_b = {nb}: harmonics {harm_err:e}"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// J of Eq. (3) on the paper case
// ---------------------------------------------------------------------------------------------

fn num(v: &Value, p: &str) -> f64 {
    v.pointer(p)
        .and_then(Value::as_f64)
        .unwrap_or_else(|| panic!("missing {p}"))
}

#[test]
fn j_of_eq3_and_hub_harmonics_of_the_paper_case() {
    let doc: Value = serde_json::from_str(include_str!("../examples/analysis_paper.json")).unwrap();
    let r = rotoropt::job::run(&doc, None, &mut rotoropt::job::NullObserver).unwrap();
    let keys = ["Fx", "Fy", "Fz", "Mx", "My", "Mz"];
    let amp: Vec<f64> = keys
        .iter()
        .map(|k| num(&r, &format!("/hub_loads_4p/{k}")))
        .collect();
    let cos: Vec<f64> = keys
        .iter()
        .map(|k| num(&r, &format!("/hub_loads_4p_components/cos/{k}")))
        .collect();
    let sin: Vec<f64> = keys
        .iter()
        .map(|k| num(&r, &format!("/hub_loads_4p_components/sin/{k}")))
        .collect();
    // Eq. (3): J = |F4| + |M4| of the nondimensional 4/rev amplitudes (yaw moment included).
    let force = (amp[0] * amp[0] + amp[1] * amp[1] + amp[2] * amp[2]).sqrt();
    let moment = (amp[3] * amp[3] + amp[4] * amp[4] + amp[5] * amp[5]).sqrt();
    let j = num(&r, "/objective");
    eprintln!(
        "Eq. (3): J = {j:.15e}, recomputed {:.15e} (|F4| {force:.6e}, |M4| {moment:.6e})",
        force + moment
    );
    assert!(
        ((force + moment) - j).abs() <= 1e-12 * j,
        "J {j} vs {}",
        force + moment
    );
    for (k, name) in keys.iter().enumerate() {
        let a = cos[k].hypot(sin[k]);
        assert!(
            (a - amp[k]).abs() <= 1e-12 * amp[k],
            "{name}: amplitude {} vs {a}",
            amp[k]
        );
    }

    // The 4/rev hub components from the trimmed blade's rotating root loads by the §6.3
    // formulas (rotating 3, 4, 5/rev; DFT written here), against the reported ones.
    let (_, case, _) = case_from_job(&doc).unwrap();
    let (model, _, _) = modal_model_with_parts(&case.blade, &case.settings).unwrap();
    let trimmed = rotoropt::analysis::trimmed_response(&case, &model).unwrap();
    let nb = case.n_blades;
    let c: [Vec<(f64, f64)>; 6] = std::array::from_fn(|comp| {
        let s: Vec<f64> = trimmed
            .root_loads
            .iter()
            .map(|l| {
                if comp < 3 {
                    l.force[comp]
                } else {
                    l.moment[comp - 3]
                }
            })
            .collect();
        (0..=nb + 1).map(|h| dft(&s, h)).collect()
    });
    let (_, at_nb) = hub_from_rotating_harmonics(&c, nb);
    let scale = amp.iter().fold(0.0f64, |m, v| m.max(*v));
    let mut worst = 0.0f64;
    for (k, name) in keys.iter().enumerate() {
        let (a, b) = at_nb[k];
        eprintln!(
            "§6.3 {name}: cos {a:.6e} (reported {:.6e}), sin {b:.6e} (reported {:.6e})",
            cos[k], sin[k]
        );
        worst = worst.max((a - cos[k]).abs()).max((b - sin[k]).abs());
    }
    let j_63 = (0..3)
        .map(|k| at_nb[k].0.powi(2) + at_nb[k].1.powi(2))
        .sum::<f64>()
        .sqrt()
        + (3..6)
            .map(|k| at_nb[k].0.powi(2) + at_nb[k].1.powi(2))
            .sum::<f64>()
            .sqrt();
    eprintln!(
        "§6.3 route: components within {:.1e} of the largest amplitude; J {j_63:.15e}",
        worst / scale
    );
    assert!(worst <= 1e-12 * scale, "§6.3 components off by {worst:e}");
    assert!((j_63 - j).abs() <= 1e-12 * j, "J by §6.3 {j_63} vs {j}");
}
