//! Helpers shared by the numerical tests: a deterministic random source, the relative
//! difference the tangent checks compare with, and a study document as an analysis job.
#![allow(dead_code)]

use nalgebra::DVector;

/// Deterministic uniform numbers in [−1, 1) (64-bit LCG, high bits).
pub struct Lcg(pub u64);

impl Lcg {
    pub fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    /// n numbers of amplitude `amp`.
    pub fn vector(&mut self, n: usize, amp: f64) -> DVector<f64> {
        DVector::from_fn(n, |_, _| amp * self.next())
    }
}

/// max |a − b| / max |b| over the entries (0 if both vanish); panics on non-finite entries.
pub fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let diff = a
        .iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(diff.is_finite() && scale.is_finite(), "non-finite entries");
    if diff == 0.0 {
        0.0
    } else {
        diff / scale
    }
}

/// An `optimization` study document (e.g. `include_str!("../examples/optimization_uncoupled.json")`)
/// as the `analysis` job of its starting design: kind changed, the optimizer's members removed.
pub fn analysis_job(study: &str) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(study).expect("study JSON parses");
    let o = v.as_object_mut().expect("study is a JSON object");
    for k in ["design_variables", "constraints", "optimizer"] {
        o.remove(k);
    }
    o.insert("kind".into(), serde_json::json!("analysis"));
    v
}

/// `f()` run in a rayon pool of `threads` threads (the parallel evaluations of an analysis use
/// the current pool), for the thread-count independence checks.
pub fn in_pool<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a rayon pool")
        .install(f)
}
