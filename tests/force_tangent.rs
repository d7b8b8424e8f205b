//! The hand-chained exact tangents of the strip loads and of the rotor force against the
//! forward-mode dual reference.
//!
//! Reference: `section_loads` evaluated in `DualVec<_, Const<11>>` over the eleven local
//! variables (section level), and `RotorSystem::force_generic_dual_reference` (the original
//! eleven-component dual path of the modal force, system level). Tolerance: every entry of F,
//! ∂F/∂p, ∂F/∂ṗ (and of the section gradients) within 1e-12 of the reference, relative to the
//! largest reference entry of that vector or matrix; for T = Dual64 the same holds separately
//! for the value and the ε parts (the directional derivatives of the tangents the Floquet
//! sensitivities rely on).
//!
//! States: the paper's case (examples/optimization_uncoupled.json, 8 modes, 20 span points, the
//! linear structure whose terms the reference covers) at
//! μ = 0.3, 0.4, 0.5 with random p, ṗ of ±0.05 at 48 azimuths plus the azimuths where a span
//! point has U_T ≈ 0 (ψ = asin(−x/μ), reverse flow inboard around ψ = 270°), and the airfoil
//! and strip options toggled (noncirculatory, reverse flow, radial drag, compressibility). The
//! section-level test adds every lift law, d₁ ≠ 0, C_m0 ≠ 0, an AC offset, the frozen
//! Prandtl–Glauert factor (M ≥ 0.95) and U_T within 1e-9 of zero.

use nalgebra::{Const, DVector};
use num_dual::{Dual64, DualNum, DualVec};
use rotoropt::aero::airfoil::{AirfoilSettings, LiftLaw};
use rotoropt::aero::strip::{section_loads, AeroConstants, FlightState, SectionKinematics};
use rotoropt::aero::strip_tangent::{local, section_loads_tangent};
use rotoropt::analysis::{flight_condition, modal_model_with_parts, Case};
use rotoropt::response::rotor::{ForceTangent, ModalModel, RotorSystem};
use rotoropt::scalar::Scalar;
use rotoropt::sensitivity::ModalTangent;
use rotoropt::spec::analysis::case_from_job;
use serde_json::{json, Value};

const TOL: f64 = 1e-12;

mod numeric;
use numeric::{analysis_job, rel_diff, Lcg};

fn job() -> Value {
    let mut v = analysis_job(include_str!("../examples/optimization_uncoupled.json"));
    let o = v.as_object_mut().unwrap();
    // The dual reference is the linear model's (the moderate-deflection terms are checked
    // against central differences in tests/moderate_deflection.rs).
    o.insert("settings".into(), json!({"structure": "linear"}));
    v
}

fn paper_model() -> (Case, ModalModel) {
    let (_, case, _) = case_from_job(&job()).unwrap();
    let (model, _, _) = modal_model_with_parts(&case.blade, &case.settings).unwrap();
    (case, model)
}

/// Airfoil/strip option sets: (noncirculatory, reverse_flow, radial_drag, compressibility).
const OPTIONS: [(bool, bool, bool, bool); 5] = [
    (true, true, false, true),
    (false, true, false, true),
    (true, false, false, true),
    (true, true, true, true),
    (false, false, true, false),
];

fn configure(case: &Case, mu: f64, opt: (bool, bool, bool, bool)) -> Case {
    let mut c = case.clone();
    c.vehicle.advance_ratio = mu;
    c.airfoil.noncirculatory = opt.0;
    c.airfoil.reverse_flow = opt.1;
    c.aero.radial_drag = opt.2;
    c.airfoil.compressibility = opt.3;
    c
}

/// Trim-like unknowns (θ₀, θ_1c, θ_1s, α_s, φ_s, λ) for the flight condition.
fn unknowns(mu: f64) -> [f64; 6] {
    [0.16, 0.04, -0.09, 0.06, 0.0, 0.02 + 0.06 * mu]
}

/// Azimuths: a uniform grid plus those where some span point has U_T = x + μ sinψ ≈ 0.
fn azimuths(model: &ModalModel, mu: f64) -> Vec<f64> {
    let mut psis: Vec<f64> = (0..48)
        .map(|k| 2.0 * std::f64::consts::PI * (k as f64 + 0.37) / 48.0)
        .collect();
    for pt in &model.points {
        if pt.x < mu {
            let s = (-pt.x / mu).asin();
            psis.push(std::f64::consts::PI - s);
            psis.push(2.0 * std::f64::consts::PI + s);
        }
    }
    psis
}

fn random_state(rng: &mut Lcg, n: usize, amp: f64) -> (DVector<f64>, DVector<f64>) {
    (
        DVector::from_fn(n, |_, _| amp * rng.next()),
        DVector::from_fn(n, |_, _| amp * rng.next()),
    )
}

fn values<T: Scalar>(m: &[T]) -> Vec<f64> {
    m.iter().map(|v| v.value()).collect()
}

fn slopes<T: Scalar>(m: &[T]) -> Vec<f64> {
    m.iter().map(|v| v.slope()).collect()
}

/// Worst relative difference of (F, ∂F/∂p, ∂F/∂ṗ) against the reference, value and ε parts.
fn compare<T: Scalar>(
    system: &RotorSystem<'_, T>,
    psi: f64,
    p: &DVector<T>,
    pd: &DVector<T>,
) -> f64 {
    let (f, a, b) = system.force_generic(psi, p, pd);
    let (fr, ar, br) = system.force_generic_dual_reference(psi, p, pd);
    let pairs: [(&[T], &[T]); 3] = [
        (f.as_slice(), fr.as_slice()),
        (a.as_slice(), ar.as_slice()),
        (b.as_slice(), br.as_slice()),
    ];
    let mut worst = 0.0f64;
    for (x, y) in pairs {
        worst = worst.max(rel_diff(&values(x), &values(y)));
        worst = worst.max(rel_diff(&slopes(x), &slopes(y)));
    }
    worst
}

#[test]
fn force_tangent_matches_dual_reference_f64() {
    let (case, model) = paper_model();
    let n = model.labels.len();
    let mut rng = Lcg(0x5eed_f0ce);
    let mut worst = 0.0f64;
    let mut count = 0;
    for mu in [0.3, 0.4, 0.5] {
        for opt in OPTIONS {
            let c = configure(&case, mu, opt);
            let flight = flight_condition(&c, &unknowns(mu));
            let system = RotorSystem::new(&model, &flight);
            for (k, psi) in azimuths(&model, mu).into_iter().enumerate() {
                // Every fourth state is tiny, so that U_T ≈ 0 at the U_T = 0 azimuths.
                let amp = if k % 4 == 3 { 1e-7 } else { 0.05 };
                let (p, pd) = random_state(&mut rng, n, amp);
                let d = compare(&system, psi, &p, &pd);
                assert!(
                    d <= TOL,
                    "μ = {mu}, options {opt:?}, ψ = {psi}: relative difference {d:e}"
                );
                worst = worst.max(d);
                count += 1;
            }
        }
    }
    eprintln!("f64: {count} states, worst relative difference {worst:e}");
}

#[test]
fn force_tangent_matches_dual_reference_dual64() {
    // Nested duals: ε along a random direction of the state, the controls and the inflow, so
    // the ε parts of ∂F/∂p, ∂F/∂ṗ are directional derivatives of the tangents.
    let (case, model) = paper_model();
    let n = model.labels.len();
    let lifted: ModalModel<Dual64> = ModalTangent::lift(&model, None);
    let mut rng = Lcg(0xd0a1_0064);
    let mut worst = 0.0f64;
    for mu in [0.3, 0.5] {
        for opt in [OPTIONS[0], OPTIONS[3], OPTIONS[4]] {
            let c = configure(&case, mu, opt);
            let x: Vec<Dual64> = unknowns(mu)
                .iter()
                .map(|&v| Dual64::new(v, 0.1 * rng.next()))
                .collect();
            let flight = flight_condition(&c, &x);
            let system = RotorSystem::new(&lifted, &flight);
            for psi in azimuths(&model, mu).into_iter().step_by(3) {
                let (p0, pd0) = random_state(&mut rng, n, 0.05);
                let (p1, pd1) = random_state(&mut rng, n, 0.05);
                let p = p0.zip_map(&p1, Dual64::new);
                let pd = pd0.zip_map(&pd1, Dual64::new);
                let d = compare(&system, psi, &p, &pd);
                assert!(
                    d <= TOL,
                    "μ = {mu}, options {opt:?}, ψ = {psi}: relative difference {d:e}"
                );
                worst = worst.max(d);
            }
        }
    }
    eprintln!("Dual64: worst relative difference {worst:e}");
}

/// Largest |a − b| over the entries, in value and ε parts (0 when bitwise-equal up to the sign
/// of zero).
fn max_abs_diff<T: Scalar>(a: &[T], b: &[T]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).fold(0.0f64, |m, (x, y)| {
        m.max((x.value() - y.value()).abs())
            .max((x.slope() - y.slope()).abs())
    })
}

/// Largest |entry| over the value and ε parts.
fn max_abs<T: Scalar>(a: &[T]) -> f64 {
    a.iter()
        .fold(0.0f64, |m, x| m.max(x.value().abs()).max(x.slope().abs()))
}

/// `force_tangent_into` (the stability path: tangents only, into reused buffers) against the
/// tangents of `force_generic` over the states of the tests above, one workspace reused across
/// all of them, relative to the largest entry. With the linear structure the operations are
/// the same in the same order, so the difference is exactly zero; the moderate-deflection
/// terms come from the span-summed tensors of `response::moderate_tensor`, the same sums in
/// another order.
fn tangent_only_difference<T: Scalar>(
    system: &RotorSystem<'_, T>,
    out: &mut ForceTangent<T>,
    psi: f64,
    p: &DVector<T>,
    pd: &DVector<T>,
) -> f64 {
    let (_, a, b) = system.force_generic(psi, p, pd);
    system.force_tangent_into(psi, p, pd, out);
    let (dp, dpd) = (out.df_dp().clone_owned(), out.df_dpdot().clone_owned());
    let scale = max_abs(a.as_slice()).max(max_abs(b.as_slice()));
    max_abs_diff(dp.as_slice(), a.as_slice()).max(max_abs_diff(dpd.as_slice(), b.as_slice()))
        / scale
}

#[test]
fn tangent_only_force_equals_force_generic() {
    tangent_only_force_equals_force_generic_for("linear");
}

#[test]
fn tangent_only_force_equals_force_generic_moderate_deflection() {
    tangent_only_force_equals_force_generic_for("moderate_deflection");
}

fn tangent_only_force_equals_force_generic_for(structure: &str) {
    let mut doc = job();
    doc["settings"]["structure"] = json!(structure);
    let (_, case, _) = case_from_job(&doc).unwrap();
    let (model, _, _) = modal_model_with_parts(&case.blade, &case.settings).unwrap();
    assert_eq!(
        model.points.iter().any(|pt| pt.moderate.is_some()),
        structure == "moderate_deflection"
    );
    let n = model.labels.len();
    let lifted: ModalModel<Dual64> = ModalTangent::lift(&model, None);
    // Bitwise for the linear structure; for the moderate-deflection terms rounding of sums
    // reordered over 20 points and 8 modes, a few units of the last place of the largest entry.
    let tol = if structure == "linear" { 0.0 } else { 1e-14 };
    let mut worst = 0.0f64;
    let mut rng = Lcg(0x7a46_e417);
    let mut count = 0;
    for mu in [0.3, 0.5] {
        for opt in OPTIONS {
            let c = configure(&case, mu, opt);
            let flight = flight_condition(&c, &unknowns(mu));
            let system = RotorSystem::new(&model, &flight);
            let mut out = ForceTangent::new(&system);
            let x: Vec<Dual64> = unknowns(mu)
                .iter()
                .map(|&v| Dual64::new(v, 0.1 * rng.next()))
                .collect();
            let flight_d = flight_condition(&c, &x);
            let system_d = RotorSystem::new(&lifted, &flight_d);
            let mut out_d = ForceTangent::new(&system_d);
            for (k, psi) in azimuths(&model, mu).into_iter().enumerate() {
                let amp = if k % 4 == 3 { 1e-7 } else { 0.05 };
                let (p, pd) = random_state(&mut rng, n, amp);
                let d = tangent_only_difference(&system, &mut out, psi, &p, &pd);
                assert!(d <= tol, "f64, μ = {mu}, {opt:?}, ψ = {psi}: {d:e}");
                worst = worst.max(d);
                if k % 3 == 0 {
                    let (p1, pd1) = random_state(&mut rng, n, 0.05);
                    let p = p.zip_map(&p1, Dual64::new);
                    let pd = pd.zip_map(&pd1, Dual64::new);
                    let d = tangent_only_difference(&system_d, &mut out_d, psi, &p, &pd);
                    assert!(d <= tol, "Dual64, μ = {mu}, {opt:?}, ψ = {psi}: {d:e}");
                    worst = worst.max(d);
                }
                count += 1;
            }
        }
    }
    eprintln!(
        "tangent-only force ({structure}): {count} states, worst relative difference to \
         force_generic {worst:e}"
    );
}

type Local<T> = DualVec<T, Const<11>>;

/// Random local variables (displacements, slopes and rates of size `amp`) around pitch θ.
fn random_kinematics(rng: &mut Lcg, theta: f64, amp: f64) -> [f64; 11] {
    let mut z = [0.0; 11];
    for v in z.iter_mut() {
        *v = amp * rng.next();
    }
    z[local::THETA] = theta + 0.05 * rng.next();
    z[local::THETA_DOT] = 0.1 * rng.next();
    z
}

fn kinematics<U: DualNum<Primitive = f64> + Copy>(
    x: f64,
    z: &[f64; 11],
    var: impl Fn(f64, usize) -> U,
) -> SectionKinematics<U> {
    SectionKinematics {
        x: U::from(x),
        u: var(z[local::U], local::U),
        v: var(z[local::V], local::V),
        v_prime: var(z[local::V_X], local::V_X),
        w: var(z[local::W], local::W),
        w_prime: var(z[local::W_X], local::W_X),
        theta: var(z[local::THETA], local::THETA),
        u_dot: var(z[local::U_DOT], local::U_DOT),
        v_dot: var(z[local::V_DOT], local::V_DOT),
        w_dot: var(z[local::W_DOT], local::W_DOT),
        w_dot_prime: var(z[local::W_X_DOT], local::W_X_DOT),
        theta_dot: var(z[local::THETA_DOT], local::THETA_DOT),
        theta_ddot_known: U::from(0.07),
    }
}

fn section_worst(
    x: f64,
    z: &[f64; 11],
    flight: &FlightState<f64>,
    airfoil: &AirfoilSettings,
    consts: &AeroConstants,
) -> f64 {
    let kin = kinematics(x, z, |v, _| v);
    let t = section_loads_tangent(&kin, flight, airfoil, consts);
    let kd = kinematics(x, z, |v, k| Local::<f64>::from_re(v).derivative(k));
    let fd = FlightState {
        mu: Local::from_re(flight.mu),
        lambda: Local::from_re(flight.lambda),
        dlambda_dpsi: Local::from_re(flight.dlambda_dpsi),
        psi: Local::from_re(flight.psi),
    };
    let r = section_loads(&kd, &fd, airfoil, consts).as_array();
    let mut worst = rel_diff(&t.loads.as_array(), &[r[0].re, r[1].re, r[2].re, r[3].re]);
    for (ro, to) in r.iter().zip(&t.grad) {
        let g = ro.eps.unwrap_generic(Const::<11>, nalgebra::U1);
        let reference: Vec<f64> = (0..11).map(|k| g[k]).collect();
        worst = worst.max(rel_diff(to, &reference));
    }
    worst
}

#[test]
fn section_tangent_matches_dual_reference() {
    let mut rng = Lcg(0x5ec7_1011);
    let laws = [LiftLaw::Blended, LiftLaw::Linear, LiftLaw::FlatPlate];
    let mut worst = 0.0f64;
    let mut count = 0;
    for (li, law) in laws.into_iter().enumerate() {
        for opt in OPTIONS {
            let airfoil = AirfoilSettings {
                lift_law: law,
                noncirculatory: opt.0,
                reverse_flow: opt.1,
                compressibility: opt.3,
                cd1: if li == 1 { 0.03 } else { 0.0 },
                cm0: if li == 2 { -0.01 } else { 0.0 },
                // High tip Mach on some sets: M = M_tip U ≥ 0.95 freezes β at the tip.
                tip_mach: if li == 0 { 0.58 } else { 0.75 },
                ..Default::default()
            };
            let consts = AeroConstants {
                radial_drag: opt.2,
                ac_offset: if li == 2 { 0.004 } else { 0.0 },
                ..AeroConstants::new(6.34, 0.0802)
            };
            for mu in [0.3, 0.4, 0.5] {
                for k in 0..60 {
                    let psi = 2.0 * std::f64::consts::PI * (k as f64 + 0.21) / 60.0;
                    let x = 0.15 + 0.85 * (0.5 + 0.5 * rng.next());
                    let flight = FlightState {
                        mu,
                        lambda: 0.03 + 0.02 * rng.next(),
                        dlambda_dpsi: 0.01 * rng.next(),
                        psi,
                    };
                    // Large pitch on some states: α past the lift-law break and ±π/2.
                    let theta = if k % 5 == 0 { 1.2 * rng.next() } else { 0.15 };
                    let z = random_kinematics(&mut rng, theta, 0.05);
                    let d = section_worst(x, &z, &flight, &airfoil, &consts);
                    assert!(d <= TOL, "{law:?} {opt:?} μ = {mu} ψ = {psi}: {d:e}");
                    worst = worst.max(d);
                    count += 1;
                }
                // U_T within 1e-9 of 0 on both sides (x = −μ sinψ at ψ = 3π/2 − 0.3, with
                // the elastic terms zero except a tiny lead-lag rate).
                for eps in [1e-9, -1e-9, 1e-5, -1e-5] {
                    let psi = 1.5 * std::f64::consts::PI - 0.3;
                    let x = -mu * psi.sin();
                    let flight = FlightState {
                        mu,
                        lambda: 0.04,
                        dlambda_dpsi: 0.0,
                        psi,
                    };
                    let mut z = [0.0; 11];
                    z[local::THETA] = 0.15;
                    z[local::THETA_DOT] = 0.05;
                    z[local::V_DOT] = eps;
                    let d = section_worst(x, &z, &flight, &airfoil, &consts);
                    assert!(d <= TOL, "{law:?} {opt:?} μ = {mu} U_T ≈ {eps}: {d:e}");
                    worst = worst.max(d);
                    count += 1;
                }
            }
        }
    }
    eprintln!("section: {count} states, worst relative difference {worst:e}");
}

#[test]
fn section_tangent_nested_dual_matches_reference() {
    // T = Dual64 at the section: ε along a random direction of every input, compared with
    // section_loads in DualVec<Dual64, 11> (value and ε parts of the loads and gradients).
    let mut rng = Lcg(0xabcdef);
    let airfoil = AirfoilSettings::default();
    let consts = AeroConstants {
        radial_drag: true,
        ..AeroConstants::new(6.34, 0.0802)
    };
    let mut worst = 0.0f64;
    for k in 0..200 {
        let mu = 0.3 + 0.2 * (0.5 + 0.5 * rng.next());
        let psi = 2.0 * std::f64::consts::PI * k as f64 / 200.0;
        let x = 0.15 + 0.85 * (0.5 + 0.5 * rng.next());
        let theta = if k % 5 == 0 { 1.2 * rng.next() } else { 0.15 };
        let z = random_kinematics(&mut rng, theta, 0.05);
        let dz: Vec<f64> = (0..11).map(|_| 0.1 * rng.next()).collect();
        let flight = FlightState {
            mu: Dual64::from(mu),
            lambda: Dual64::new(0.03, 0.01 * rng.next()),
            dlambda_dpsi: Dual64::new(0.005, 0.001 * rng.next()),
            psi: Dual64::from(psi),
        };
        let kin = kinematics(x, &z, |v, k| Dual64::new(v, dz[k]));
        let t = section_loads_tangent(&kin, &flight, &airfoil, &consts);
        let kd = kinematics(x, &z, |v, k| {
            Local::<Dual64>::from_re(Dual64::new(v, dz[k])).derivative(k)
        });
        let fd = FlightState {
            mu: Local::from_re(flight.mu),
            lambda: Local::from_re(flight.lambda),
            dlambda_dpsi: Local::from_re(flight.dlambda_dpsi),
            psi: Local::from_re(flight.psi),
        };
        let r = section_loads(&kd, &fd, &airfoil, &consts).as_array();
        let lv = t.loads.as_array();
        let rv: Vec<Dual64> = r.iter().map(|v| v.re).collect();
        worst = worst.max(rel_diff(&values(&lv), &values(&rv)));
        worst = worst.max(rel_diff(&slopes(&lv), &slopes(&rv)));
        for (ro, to) in r.iter().zip(&t.grad) {
            let g = ro.eps.unwrap_generic(Const::<11>, nalgebra::U1);
            let reference: Vec<Dual64> = (0..11).map(|k| g[k]).collect();
            worst = worst.max(rel_diff(&values(to), &values(&reference)));
            worst = worst.max(rel_diff(&slopes(to), &slopes(&reference)));
        }
    }
    assert!(worst <= TOL, "nested section tangent: {worst:e}");
    eprintln!("section Dual64: worst relative difference {worst:e}");
}

/// `force_value` (the FET residual's path: reused field buffers, sinψ and cosψ once per
/// azimuth) against the force of `force_value_with_aero` (the hub loads' path, which keeps every
/// point's field values): the same operations on the same values, so F is identical to the bit,
/// for both structural models, over the states of the tests above.
#[test]
fn force_value_equals_the_sampled_force() {
    for structure in ["linear", "moderate_deflection"] {
        let mut doc = job();
        doc["settings"]["structure"] = json!(structure);
        let (_, case, _) = case_from_job(&doc).unwrap();
        let (model, _, _) = modal_model_with_parts(&case.blade, &case.settings).unwrap();
        let n = model.labels.len();
        let mut rng = Lcg(0x51f1_0e37);
        let mut count = 0;
        for mu in [0.3, 0.5] {
            for opt in OPTIONS {
                let c = configure(&case, mu, opt);
                let flight = flight_condition(&c, &unknowns(mu));
                let system = RotorSystem::new(&model, &flight);
                for psi in azimuths(&model, mu) {
                    let (p, pd) = random_state(&mut rng, n, 0.05);
                    let f = system.force_value(psi, &p, &pd);
                    let (f_sampled, _) = system.force_value_with_aero(psi, &p, &pd);
                    assert_eq!(f, f_sampled, "{structure}, μ = {mu}, {opt:?}, ψ = {psi}");
                    count += 1;
                }
            }
        }
        eprintln!("force_value ({structure}): {count} states, bitwise equal to the sampled force");
    }
}
