//! The trimmed response does not depend on how many threads evaluate it. The FET residual
//! evaluates its quadrature-point forces, and the hub loads their azimuth samples, on rayon's
//! pool (`RAYON_NUM_THREADS`); each value is computed by the same operations whichever thread
//! does it and the sums are taken in a fixed order afterwards, so the coupled trim must follow
//! the same path to the same bits. The same holds for the Floquet sensitivities, whose stage
//! matrices and their design derivatives are evaluated in parallel chunks. Reference: the same
//! analysis in a one-thread pool; required agreement: exact.

use rotoropt::analysis::{modal_model_with_parts, trimmed_response};
use rotoropt::sensitivity::analysis_sensitivities;
use rotoropt::spec::analysis::case_from_job;

mod numeric;

#[test]
fn trimmed_response_does_not_depend_on_the_thread_count() {
    let job = numeric::analysis_job(include_str!("../examples/optimization_uncoupled.json"));
    let (_, case, _) = case_from_job(&job).unwrap();
    let (model, _, _) = modal_model_with_parts(&case.blade, &case.settings).unwrap();
    let run =
        |threads: usize| numeric::in_pool(threads, || trimmed_response(&case, &model).unwrap());
    let one = run(1);
    for threads in [2, 3] {
        let other = run(threads);
        assert_eq!(
            other.trim_unknowns(),
            one.trim_unknowns(),
            "{threads} threads"
        );
        assert_eq!(other.response.xi(), one.response.xi(), "{threads} threads");
        assert_eq!(
            other.hub.amplitude.to_array(),
            one.hub.amplitude.to_array(),
            "{threads} threads"
        );
        assert_eq!(other.objective, one.objective, "{threads} threads");
    }
}

#[test]
fn floquet_sensitivities_do_not_depend_on_the_thread_count() {
    let job = numeric::analysis_job(include_str!("../examples/optimization_uncoupled.json"));
    let (spec, case, nd) = case_from_job(&job).unwrap();
    let derivs = spec
        .blade
        .stiffness_derivatives(&nd, case.blade.n_elements())
        .unwrap();
    let (model, modes, parts) = modal_model_with_parts(&case.blade, &case.settings).unwrap();
    let trimmed = trimmed_response(&case, &model).unwrap();
    let run = |threads: usize| {
        numeric::in_pool(threads, || {
            analysis_sensitivities(&case, &model, &modes, &parts, &trimmed, &derivs, true)
                .unwrap()
                .stability
                .unwrap()
                .sensitivities
        })
    };
    let one = run(1);
    assert!(!one.is_empty());
    assert_eq!(run(2), one);
}
