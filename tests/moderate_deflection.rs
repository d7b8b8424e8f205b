//! The moderate-deflection terms of the modal equations (src/response/moderate.rs, PHYSICS.md
//! §3.7 and §3.3 Option A), checked against their definitions:
//!
//! * A(x) against the slope integral it stands for, ∫_e^x (v′² + w′²) dξ by a 4000-interval
//!   midpoint rule (tolerance 1e-6 relative: the rule's error is O(h²) ≈ 1e-7 here);
//! * ΔU against the cubic term of the section energy ½ eᵀK_sec e with θ₁ = θ + φ inside the
//!   curvatures: (U(εp) − U_lin(εp))/ε³ → ΔU(p) as ε → 0, with an O(ε) error (tolerance 1e-4 at
//!   ε = 1e-6, and the error must fall tenfold from ε = 1e-5);
//! * the force as minus the gradient of ΔU (plus the axial load on u_fs), and its tangents, its
//!   pitch derivative and the full rotor force's tangent, against central differences
//!   (step 1e-6, tolerance 1e-6 of the largest entry);
//! * the Coriolis pair doing no work, ṗᵀF_Coriolis = 0 (to rounding);
//! * no axial locking: the static tip flap deflection of the baseline-A-like uniform blade of the
//!   §3.3 table (Ω = 1, flap load 0.08x², 12 elements), in the 3F, 2L, 2T, 1A basis, against the
//!   table's full-FE value 0.05502 × 0.9995 (its modal Option B row), within 0.1 %.
//!
//! Designs: the flap-positive coupled layup of examples/optimization_flap_positive.json (K45 ≠ 0,
//! so M_f, M_l and the torsion all couple) at random states of amplitude 0.05.

use nalgebra::{DMatrix, DVector, Matrix6};
use rotoropt::analysis::{flight_condition, modal_model_with_parts, Case, ModalParts};
use rotoropt::blade::{BladeModel, SectionProps};
use rotoropt::response::moderate::{ModeratePoint, PointInput, StructuralModel, Workspace};
use rotoropt::response::rotor::{row, ForceTangent, ModalModel, RotorSystem};
use rotoropt::spec::analysis::case_from_job;
use serde_json::{json, Value};

mod numeric;
use numeric::{analysis_job, rel_diff, Lcg};

fn coupled_case() -> Case {
    let mut v = analysis_job(include_str!("../examples/optimization_flap_positive.json"));
    v["settings"] = json!({"structure": "moderate_deflection"});
    let (_, case, _) = case_from_job(&v).unwrap();
    assert_eq!(case.settings.structure, StructuralModel::ModerateDeflection);
    case
}

fn model_of(case: &Case) -> (ModalModel, ModalParts) {
    let (model, _, parts) = modal_model_with_parts(&case.blade, &case.settings).unwrap();
    (model, parts)
}

fn section_stiffness(blade: &BladeModel, x: f64) -> Matrix6<f64> {
    blade
        .elements()
        .iter()
        .find(|e| x >= e.x0 && x <= e.x0 + e.length)
        .unwrap()
        .props
        .stiffness
}

#[test]
fn the_coupled_design_has_bending_torsion_coupling() {
    // Guards the premise of the other tests: the layup exercises K45.
    let case = coupled_case();
    let k = section_stiffness(&case.blade, 0.5);
    assert!(
        k[(3, 4)].abs() > 1e-3 * (k[(3, 3)] * k[(4, 4)]).sqrt(),
        "{k}"
    );
}

#[test]
fn foreshortening_matrix_is_the_slope_integral() {
    let case = coupled_case();
    let (model, parts) = model_of(&case);
    let blade = &case.blade;
    let mut rng = Lcg(7);
    let p = rng.vector(model.labels.len(), 0.05);
    let slope_sq = |x: f64| {
        let f = blade.field_matrix(&parts.basis, x) * &parts.phi * &p;
        f[row::V_X].powi(2) + f[row::W_X].powi(2)
    };
    let e = blade.root_offset();
    for pt in model.points.iter().step_by(3) {
        let a = &pt.moderate.as_ref().unwrap().foreshortening;
        let exact = (p.transpose() * a * &p)[0];
        let n = 4000;
        let h = (pt.x - e) / n as f64;
        let rule: f64 = (0..n).map(|i| slope_sq(e + (i as f64 + 0.5) * h) * h).sum();
        assert!(
            (exact - rule).abs() <= 1e-6 * rule.abs(),
            "x = {}: {exact} vs {rule}",
            pt.x
        );
    }
}

/// The point's inputs at the section pitch θ.
fn input<'a>(model: &'a ModalModel, k: usize, theta: f64) -> PointInput<'a, f64> {
    let pt = &model.points[k];
    PointInput {
        shapes: &pt.shapes,
        mass: pt.mass,
        weight: pt.weight,
        sin_cos: theta.sin_cos(),
    }
}

#[test]
fn bending_torsion_energy_is_the_cubic_term_of_the_section_energy() {
    let case = coupled_case();
    let (model, parts) = model_of(&case);
    let blade = &case.blade;
    let q_full = &parts.basis.recovery * &parts.phi;
    let mut rng = Lcg(11);
    let n = model.labels.len();
    let mut ws = Workspace::new(n);
    for k in [2, 9, 17] {
        let pt = &model.points[k];
        let md = pt.moderate.as_ref().unwrap();
        let kmat = section_stiffness(blade, pt.x);
        let e0 = blade.pitch_free_strains_of(&q_full, pt.x);
        let theta = 0.15;
        let p = rng.vector(n, 1.0);
        let energy_at = |eps: f64, twist_inside: bool| {
            let q = &p * eps;
            let y = &pt.shapes * &q;
            let mut e = &e0 * &q;
            let th = if twist_inside {
                theta + y[row::PHI]
            } else {
                theta
            };
            let (v2, w2) = (y[row::V_XX], y[row::W_XX]);
            e[4] += w2 * th.cos() - v2 * th.sin();
            e[5] += v2 * th.cos() + w2 * th.sin();
            0.5 * (e.transpose() * kmat * &e)[0]
        };
        let du = md.energy(&input(&model, k, theta), &p, &mut ws);
        let error = |eps: f64| {
            let cubic = (energy_at(eps, true) - energy_at(eps, false)) / eps.powi(3);
            (cubic - du).abs() / du.abs()
        };
        // The remainder is the fourth-order term, O(ε) relative: ten times smaller per decade.
        let (coarse, fine) = (error(1e-5), error(1e-6));
        assert!(
            fine < 1e-4,
            "point {k}: relative error {fine:e} at ε = 1e-6"
        );
        assert!(
            (5.0..20.0).contains(&(coarse / fine)),
            "point {k}: errors {coarse:e}, {fine:e} do not fall as O(ε)"
        );
    }
}

/// The point's force terms with p_x = c₀ + a·p + b·ṗ and v̇ = S_v ṗ.
struct PointForce<'a> {
    md: &'a ModeratePoint,
    input: PointInput<'a, f64>,
    px: (f64, DVector<f64>, DVector<f64>),
}

impl PointForce<'_> {
    fn v_dot(&self, pd: &DVector<f64>) -> f64 {
        self.input.shapes.row(row::V).transpose().dot(pd)
    }
    fn p_x(&self, p: &DVector<f64>, pd: &DVector<f64>) -> f64 {
        self.px.0 + self.px.1.dot(p) + self.px.2.dot(pd)
    }
    fn force(&self, p: &DVector<f64>, pd: &DVector<f64>) -> DVector<f64> {
        let mut f = DVector::zeros(p.len());
        let mut ws = Workspace::new(p.len());
        self.md.add_force(
            &mut f,
            &self.input,
            p,
            pd,
            self.v_dot(pd),
            self.p_x(p, pd),
            &mut ws,
        );
        f
    }
}

fn central_jacobian(
    f: impl Fn(&DVector<f64>) -> DVector<f64>,
    x: &DVector<f64>,
    h: f64,
) -> DMatrix<f64> {
    let n = x.len();
    let mut out = DMatrix::zeros(f(x).len(), n);
    for j in 0..n {
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[j] += h;
        xm[j] -= h;
        out.set_column(j, &((f(&xp) - f(&xm)) / (2.0 * h)));
    }
    out
}

#[test]
fn force_is_minus_the_energy_gradient_plus_the_axial_load() {
    let case = coupled_case();
    let (model, _) = model_of(&case);
    let n = model.labels.len();
    let mut rng = Lcg(13);
    let mut ws = Workspace::new(n);
    for k in [0, 8, 19] {
        let pt = &model.points[k];
        let md = pt.moderate.as_ref().unwrap();
        let inp = input(&model, k, -0.05);
        let p = rng.vector(n, 0.05);
        let zero = DVector::zeros(n);
        let mut f = DVector::zeros(n);
        md.add_force(&mut f, &inp, &p, &zero, 0.0, 0.0, &mut ws);
        let h = 1e-6;
        let mut expected = DVector::zeros(n);
        for j in 0..n {
            let (mut pp, mut pm) = (p.clone(), p.clone());
            pp[j] += h;
            pm[j] -= h;
            let grad = (md.energy(&inp, &pp, &mut ws) - md.energy(&inp, &pm, &mut ws)) / (2.0 * h);
            expected[j] = -pt.weight * grad;
        }
        let u_fs = -0.5 * (p.transpose() * &md.foreshortening * &p)[0];
        expected += pt.shapes.row(row::U).transpose() * (pt.mass * pt.weight * u_fs);
        let d = rel_diff(f.as_slice(), expected.as_slice());
        assert!(d < 1e-6, "point {k}: {d:e}");
    }
}

#[test]
fn point_tangents_match_central_differences() {
    let case = coupled_case();
    let (model, _) = model_of(&case);
    let n = model.labels.len();
    let mut rng = Lcg(17);
    for k in [1, 10, 18] {
        let pt = &model.points[k];
        let pf = PointForce {
            md: pt.moderate.as_ref().unwrap(),
            input: input(&model, k, 0.2),
            px: (0.003, rng.vector(n, 0.01), rng.vector(n, 0.01)),
        };
        let (p, pd) = (rng.vector(n, 0.05), rng.vector(n, 0.05));
        let (mut f, mut a, mut b) = (
            DVector::zeros(n),
            DMatrix::zeros(n, n),
            DMatrix::zeros(n, n),
        );
        let mut ws = Workspace::new(n);
        pf.md.add_force_and_tangent(
            &mut f,
            &mut a,
            &mut b,
            &pf.input,
            &p,
            &pd,
            pf.v_dot(&pd),
            pf.p_x(&p, &pd),
            &(&pf.px.1 * pt.weight),
            &(&pf.px.2 * pt.weight),
            &mut ws,
        );
        assert!(rel_diff(f.as_slice(), pf.force(&p, &pd).as_slice()) < 1e-15);
        let fd_p = central_jacobian(|q| pf.force(q, &pd), &p, 1e-6);
        let fd_pd = central_jacobian(|q| pf.force(&p, q), &pd, 1e-6);
        let (dp, dpd) = (
            rel_diff(a.as_slice(), fd_p.as_slice()),
            rel_diff(b.as_slice(), fd_pd.as_slice()),
        );
        assert!(
            dp < 1e-6 && dpd < 1e-6,
            "point {k}: ∂/∂p {dp:e}, ∂/∂ṗ {dpd:e}"
        );
    }
}

#[test]
fn coriolis_pair_does_no_work() {
    let case = coupled_case();
    let (model, _) = model_of(&case);
    let n = model.labels.len();
    let mut rng = Lcg(19);
    for k in [3, 12] {
        let pt = &model.points[k];
        let pf = PointForce {
            md: pt.moderate.as_ref().unwrap(),
            input: input(&model, k, 0.1),
            px: (0.0, DVector::zeros(n), DVector::zeros(n)),
        };
        let (p, pd) = (rng.vector(n, 0.05), rng.vector(n, 0.05));
        let coriolis = pf.force(&p, &pd) - pf.force(&p, &DVector::zeros(n));
        let power = pd.dot(&coriolis);
        let scale = pd.abs().dot(&coriolis.abs());
        assert!(scale > 0.0);
        assert!(
            power.abs() <= 1e-13 * scale,
            "point {k}: {power:e} of {scale:e}"
        );
    }
}

#[test]
fn trim_tangent_matches_differences_in_pitch_and_axial_load() {
    let case = coupled_case();
    let (model, _) = model_of(&case);
    let n = model.labels.len();
    let mut rng = Lcg(23);
    let (theta, h) = (0.12, 1e-6);
    for k in [4, 15] {
        let pt = &model.points[k];
        let md = pt.moderate.as_ref().unwrap();
        let p = rng.vector(n, 0.05);
        let zero = DVector::zeros(n);
        let force = |th: f64, px: f64| {
            let mut f = DVector::zeros(n);
            let mut ws = Workspace::new(n);
            md.add_force(&mut f, &input(&model, k, th), &p, &zero, 0.0, px, &mut ws);
            f
        };
        let fd_theta = (force(theta + h, 0.0) - force(theta - h, 0.0)) / (2.0 * h);
        let fd_px = (force(theta, h) - force(theta, -h)) / (2.0 * h);
        // Column 0: a unit pitch derivative; column 1: a unit axial-load derivative.
        let mut out = DMatrix::zeros(n, 6);
        let mut ws = Workspace::new(n);
        let dpx = [0.0, 1.0, 0.0, 0.0, 0.0, 0.0];
        md.add_trim_tangent(
            &mut out,
            &input(&model, k, theta),
            &p,
            &dpx,
            [1.0, 0.0, 0.0],
            &mut ws,
        );
        let d0 = rel_diff(out.column(0).as_slice(), fd_theta.as_slice());
        let d1 = rel_diff(out.column(1).as_slice(), fd_px.as_slice());
        assert!(d0 < 1e-6 && d1 < 1e-6, "point {k}: θ {d0:e}, p_x {d1:e}");
    }
}

#[test]
fn rotor_force_tangent_with_moderate_terms_matches_central_differences() {
    let case = coupled_case();
    let (model, _) = model_of(&case);
    let n = model.labels.len();
    let x = [0.16, 0.04, -0.09, 0.06, 0.0, 0.04];
    let flight = flight_condition(&case, &x);
    let system = RotorSystem::new(&model, &flight);
    let mut rng = Lcg(29);
    for k in 0..6 {
        let psi = 2.0 * std::f64::consts::PI * (k as f64 + 0.3) / 6.0;
        let (p, pd) = (rng.vector(n, 0.05), rng.vector(n, 0.05));
        let (f, a, b) = system.force_generic(psi, &p, &pd);
        let fv = system.force_value(psi, &p, &pd);
        assert!(rel_diff(f.as_slice(), fv.as_slice()) < 1e-13);
        let fd_p = central_jacobian(|q| system.force_value(psi, q, &pd), &p, 1e-6);
        let fd_pd = central_jacobian(|q| system.force_value(psi, &p, q), &pd, 1e-6);
        let (dp, dpd) = (
            rel_diff(a.as_slice(), fd_p.as_slice()),
            rel_diff(b.as_slice(), fd_pd.as_slice()),
        );
        assert!(
            dp < 1e-6 && dpd < 1e-6,
            "ψ = {psi}: ∂/∂p {dp:e}, ∂/∂ṗ {dpd:e}"
        );
    }
}

/// The baseline-A-like uniform blade of PHYSICS.md §3.3: the §11.5 baseline-A section constants
/// (EA, GA_η, GA_ζ, GJ, EI_f, EI_l) = (377.2, 50.67, 25.77, 3.808e-3, 8.289e-3, 2.307e-2),
/// m = 1, 12 elements, root at the axis.
fn baseline_a_like_blade() -> BladeModel {
    let k = Matrix6::from_diagonal(&nalgebra::Vector6::new(
        377.2, 50.67, 25.77, 3.808e-3, 8.289e-3, 2.307e-2,
    ));
    let props = SectionProps {
        stiffness: k,
        mass: 1.0,
        cg_offset: 0.0,
        km1: 0.0,
        km2: 0.024,
        twist_rate: 0.0,
    };
    BladeModel::uniform(12, 0.0, props).unwrap()
}

#[test]
fn static_tip_deflection_has_no_axial_locking() {
    let blade = baseline_a_like_blade();
    let settings = rotoropt::analysis::AnalysisSettings {
        structure: StructuralModel::ModerateDeflection,
        trim_modes: ["1F", "2F", "3F", "1L", "2L", "1T", "2T", "1A"]
            .iter()
            .map(|s| s.to_string())
            .collect(),
        ..Default::default()
    };
    let (model, parts) = model_of_blade(&blade, &settings);
    let n = model.labels.len();
    // Generalized flap load Q = Σ w S_wᵀ 0.08 x².
    let mut q = DVector::zeros(n);
    for pt in &model.points {
        q += pt.shapes.row(row::W).transpose() * (0.08 * pt.x * pt.x * pt.weight);
    }
    // Newton on K̄(0) p − F_md(p) = Q (static: ṗ = 0, no aerodynamics).
    let kbar = model.stiffness.value(0.0);
    let mut p = DVector::zeros(n);
    let mut ws = Workspace::new(n);
    let zero = DVector::zeros(n);
    for _ in 0..20 {
        let (mut f, mut a, mut b) = (
            DVector::zeros(n),
            DMatrix::zeros(n, n),
            DMatrix::zeros(n, n),
        );
        for (k, pt) in model.points.iter().enumerate() {
            pt.moderate.as_ref().unwrap().add_force_and_tangent(
                &mut f,
                &mut a,
                &mut b,
                &input(&model, k, pt.builtin_pitch),
                &p,
                &zero,
                0.0,
                0.0,
                &zero,
                &zero,
                &mut ws,
            );
        }
        let r = &kbar * &p - f - &q;
        let jac = &kbar - a;
        let dp = jac.lu().solve(&r).unwrap();
        p -= &dp;
        if dp.amax() < 1e-14 {
            break;
        }
    }
    let tip = blade.field_matrix(&parts.basis, 1.0) * &parts.phi * &p;
    let w_tip = tip[row::W];
    // §3.3 table: full FE (total-u form) 0.05502; the modal Option B row is 0.9995 of it.
    let reference = 0.05502 * 0.9995;
    assert!(
        (w_tip / reference - 1.0).abs() < 1e-3,
        "w_tip = {w_tip} against {reference}"
    );
}

fn model_of_blade(
    blade: &BladeModel,
    settings: &rotoropt::analysis::AnalysisSettings,
) -> (ModalModel, ModalParts) {
    let (model, _, parts) = modal_model_with_parts(blade, settings).unwrap();
    (model, parts)
}

#[test]
fn unknown_structure_is_rejected_with_its_path() {
    let mut doc: Value =
        serde_json::from_str(include_str!("../examples/analysis_paper.json")).unwrap();
    doc["settings"] = json!({"structure": "geometrically_exact"});
    let err = rotoropt::job::run(&doc, None, &mut rotoropt::job::NullObserver).unwrap_err();
    let text = format!("{err:?}");
    assert!(
        text.contains("settings") && text.contains("structure"),
        "{text}"
    );
}

#[test]
fn the_default_structure_is_moderate_deflection() {
    // The paper's analysis has the moderate-deflection terms (PHYSICS.md uncertainty register
    // item 9); the linear model is a switch.
    let (_, case, _) = case_from_job(
        &serde_json::from_str::<Value>(include_str!("../examples/analysis_paper.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(case.settings.structure, StructuralModel::ModerateDeflection);
    let (model, _) = model_of(&case);
    assert!(model.points.iter().all(|pt| pt.moderate.is_some()));
}

/// The span-summed tensors of `response::moderate_tensor` (the tangent-only force path of the
/// Floquet analysis) against the per-point tangents of `force_generic`, on a blade that
/// exercises every term: the coupled layup (K45, and K56 through the bending block), a built-in
/// twist of −8° (the angle addition folded into the tensors), both pitch signs and large and
/// small states. Reference: the per-point closed forms, themselves checked against central
/// differences above. The tensors are the same sums in another order: tolerance 1e-14 of the
/// largest entry (rounding of a few hundred products).
#[test]
fn span_summed_tensors_equal_the_per_point_tangents() {
    let mut v = analysis_job(include_str!("../examples/optimization_flap_positive.json"));
    v["settings"] = json!({"structure": "moderate_deflection"});
    v["rotor"]["twist_deg"] = json!(-8.0);
    let (_, case, _) = case_from_job(&v).unwrap();
    let (model, _) = model_of(&case);
    assert!(model.points.iter().any(|pt| pt.builtin_pitch.abs() > 0.05));
    assert!(model.moderate_tensors.is_some());
    let n = model.labels.len();
    let mut rng = Lcg(23);
    let mut worst = 0.0f64;
    for theta0 in [0.15, -0.1] {
        let x = [theta0, 0.04, -0.09, 0.06, 0.0, 0.04];
        let flight = flight_condition(&case, &x);
        let system = RotorSystem::new(&model, &flight);
        let mut out = ForceTangent::new(&system);
        for (k, psi) in [0.3, 1.9, 3.6, 5.2].into_iter().enumerate() {
            let amp = if k == 3 { 1e-6 } else { 0.05 };
            let (p, pd) = (rng.vector(n, amp), rng.vector(n, amp));
            let (_, a, b) = system.force_generic(psi, &p, &pd);
            system.force_tangent_into(psi, &p, &pd, &mut out);
            let scale = a.amax().max(b.amax());
            let d = (out.df_dp() - &a).amax().max((out.df_dpdot() - &b).amax()) / scale;
            assert!(d < 1e-14, "θ₀ = {theta0}, ψ = {psi}: {d:e}");
            worst = worst.max(d);
        }
    }
    eprintln!("span-summed tensors: worst relative difference {worst:e}");
}
