//! What a job is estimated to cost before it runs: CPU seconds on one core and the size of its
//! result. The service refuses, at submit, a job whose estimate exceeds its configured limits
//! (`--max-job-cpu-seconds`, `--max-result-bytes`; docs/service.md), so that one document cannot
//! occupy a worker for hours or fill the database.
//!
//! The model follows where the work goes in each stage and is calibrated on measured runs
//! (docs/service.md, "Cost estimate"). It is an estimate, meant to be right within a small
//! factor and on the high side, not a prediction of the wall time:
//!
//! ```text
//! modes      (1 + fan speeds) · c_eig · N_r³                 N_r ≈ 7 n_el + 4 reduced DOFs
//! analysis   modal model + trim + Floquet (+ sensitivities)
//!            trim    ∝ N_t · n_gauss · n_el · n_span · m_trim
//!            Floquet ∝ N_step · (n_el · n_span · m_stab² + (2 m_stab)³)
//! sweep      points · the costlier of the first and last point
//! optimization (cycles + 1) · (analysis + gradient) + the final analysis
//! ```

use serde::Serialize;

/// Estimated CPU time and result size of one job.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct JobCost {
    /// Estimated CPU seconds on one core of a machine like the CI's.
    pub cpu_seconds: f64,
    /// Estimated size of the result JSON, bytes.
    pub result_bytes: f64,
    /// Iteration records the job stores (sweep points, optimizer cycles).
    pub iterations: usize,
}

impl JobCost {
    /// The cost of `n` repetitions of this job, each stored as one iteration (a sweep).
    pub fn repeated(self, n: usize) -> JobCost {
        let n_f = n as f64;
        JobCost {
            cpu_seconds: self.cpu_seconds * n_f,
            // Each point is stored in the result and once more as its iteration record.
            result_bytes: (self.result_bytes + POINT_OVERHEAD_BYTES) * n_f,
            iterations: n,
        }
    }

    /// The costlier of two estimates, field by field.
    pub fn max(self, other: JobCost) -> JobCost {
        JobCost {
            cpu_seconds: self.cpu_seconds.max(other.cpu_seconds),
            result_bytes: self.result_bytes.max(other.result_bytes),
            iterations: self.iterations.max(other.iterations),
        }
    }
}

/// Bytes a sweep adds per point beside the point's own result (value, variable, keys).
const POINT_OVERHEAD_BYTES: f64 = 120.0;

/// Seconds per (reduced DOF)³ of one dense symmetric-definite eigenproblem with its vectors
/// (a 200-element modes job with its 13-speed fan plot: 21.8 s of CPU).
const EIGEN_S_PER_DOF3: f64 = 6.0e-10;
/// Fixed seconds of any job (parsing, section constants, result JSON).
const BASE_S: f64 = 2.0e-4;
/// Seconds per (time element · Gauss point · span station · trim mode) of a cold trim, times
/// (1 + n_el / [`TRIM_ELEMENTS_SCALE`]) for the modal projections that grow with the mesh.
/// Calibrated on the paper's case (12 · 8 · 20 · 8 → ≈ 20 ms) and on 200 elements × 32 time
/// elements (≈ 6.8 s).
const TRIM_S_PER_UNIT: f64 = 1.25e-6;
const TRIM_ELEMENTS_SCALE: f64 = 85.0;
/// Seconds per (Floquet step · (span station · m² + (2m)³)): the paper's 360 steps, 20
/// stations and 7 modes take ≈ 8 ms.
const FLOQUET_S_PER_UNIT: f64 = 6.0e-9;
/// An exact gradient with the Floquet part costs ≈ 3.4 analyses (docs/sensitivity.md).
const SENSITIVITY_FACTOR: f64 = 3.5;

/// The sizes that drive the cost of a `modes` job.
#[derive(Debug, Clone, Copy)]
pub struct ModesSize {
    pub n_elements: usize,
    pub n_modes: usize,
    pub shape_stations: usize,
    pub fan_speeds: usize,
}

/// Reduced DOFs of a blade of `n` elements (11 per node and element plus 8, less the root
/// clamp and the condensed shear DOFs).
fn reduced_dofs(n_elements: usize) -> f64 {
    7.0 * n_elements as f64 + 4.0
}

fn eigen_seconds(n_elements: usize) -> f64 {
    EIGEN_S_PER_DOF3 * reduced_dofs(n_elements).powi(3)
}

/// Cost of a `modes` job.
pub fn modes(s: ModesSize) -> JobCost {
    let per_mode = 180.0 + 4.0 * s.shape_stations as f64 * 24.0 + s.fan_speeds as f64 * 24.0;
    JobCost {
        cpu_seconds: BASE_S + (1 + s.fan_speeds) as f64 * eigen_seconds(s.n_elements),
        result_bytes: 600.0 + s.n_modes as f64 * per_mode + s.shape_stations as f64 * 24.0,
        iterations: 0,
    }
}

/// The sizes that drive the cost of one forward-flight analysis.
#[derive(Debug, Clone, Copy)]
pub struct AnalysisSize {
    pub n_elements: usize,
    pub time_elements: usize,
    pub gauss_points: usize,
    pub span_points_per_element: usize,
    pub trim_modes: usize,
    pub stability_modes: usize,
    pub floquet_steps: usize,
    pub azimuth_samples: usize,
    /// Design variables the sensitivities are taken with respect to (0 = none asked).
    pub sensitivity_variables: usize,
}

impl AnalysisSize {
    /// CPU seconds of one analysis without sensitivities.
    pub fn analysis_seconds(&self) -> f64 {
        let stations = (self.n_elements * self.span_points_per_element) as f64;
        let m = self.stability_modes as f64;
        let trim = TRIM_S_PER_UNIT
            * (self.time_elements * self.gauss_points) as f64
            * stations
            * self.trim_modes as f64
            * (1.0 + self.n_elements as f64 / TRIM_ELEMENTS_SCALE)
            * (self.azimuth_samples as f64 / 64.0).max(1.0);
        let floquet =
            FLOQUET_S_PER_UNIT * self.floquet_steps as f64 * (stations * m * m + (2.0 * m).powi(3));
        BASE_S + eigen_seconds(self.n_elements) + trim + floquet
    }
}

/// Cost of an `analysis` job.
pub fn analysis(s: AnalysisSize) -> JobCost {
    let a = s.analysis_seconds();
    let sens = if s.sensitivity_variables > 0 {
        SENSITIVITY_FACTOR * a * s.sensitivity_variables as f64 / 3.0
    } else {
        0.0
    };
    let modes = (s.trim_modes + s.stability_modes) as f64;
    JobCost {
        cpu_seconds: a + sens,
        result_bytes: 2500.0
            + modes * 260.0
            + s.sensitivity_variables as f64 * (400.0 + modes * 120.0),
        iterations: 0,
    }
}

/// The sizes that drive the cost of an `optimization` job.
#[derive(Debug, Clone, Copy)]
pub struct OptimizationSize {
    pub analysis: AnalysisSize,
    pub max_cycles: usize,
    pub design_variables: usize,
    pub constraints: usize,
    /// Gradients by central differences of complete analyses (2n per cycle) instead of exact.
    pub finite_difference: bool,
    /// Independent starts (each a complete optimization).
    pub starts: usize,
}

/// Cost of an `optimization` job.
pub fn optimization(s: OptimizationSize) -> JobCost {
    let a = s.analysis.analysis_seconds();
    let n = s.design_variables as f64;
    let gradient = if s.finite_difference {
        2.0 * n * a
    } else {
        SENSITIVITY_FACTOR * a * n / 3.0
    };
    // A cycle is one analysis with its gradient, plus the line search's extra analyses.
    let per_cycle = 1.5 * a + gradient;
    let cycles = (s.max_cycles + 1) * s.starts.max(1);
    let record = 900.0 + (s.constraints as f64 + 1.0) * (60.0 + 30.0 * n) + 80.0 * n;
    let final_analysis = analysis(s.analysis);
    JobCost {
        cpu_seconds: cycles as f64 * per_cycle + final_analysis.cpu_seconds,
        result_bytes: cycles as f64 * record + final_analysis.result_bytes,
        iterations: cycles,
    }
}

/// Cost of a `section` job (the section constants, with or without their derivatives).
pub fn section(design_variables: usize, derivatives: bool) -> JobCost {
    let n = if derivatives {
        design_variables as f64
    } else {
        0.0
    };
    JobCost {
        cpu_seconds: BASE_S * (1.0 + n),
        result_bytes: 1800.0 + n * 1400.0,
        iterations: 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> AnalysisSize {
        AnalysisSize {
            n_elements: 5,
            time_elements: 12,
            gauss_points: 8,
            span_points_per_element: 4,
            trim_modes: 8,
            stability_modes: 7,
            floquet_steps: 360,
            azimuth_samples: 64,
            sensitivity_variables: 0,
        }
    }

    /// The calibration runs of docs/service.md ("Cost estimate"; release build, CPU seconds
    /// of `rotoropt run`): the estimate is within a factor of two of each.
    #[test]
    fn estimates_follow_the_calibration_runs() {
        let within_2x = |est: f64, measured: f64| (measured / 2.0..measured * 2.0).contains(&est);
        for (n_el, n_t, measured) in [
            (5, 12, 0.02),
            (20, 12, 0.13),
            (50, 32, 0.63),
            (100, 32, 2.04),
            (200, 32, 8.43),
        ] {
            let a = AnalysisSize {
                n_elements: n_el,
                time_elements: n_t,
                ..paper()
            }
            .analysis_seconds();
            assert!(
                within_2x(a, measured),
                "{n_el} x {n_t}: {a} s against {measured}"
            );
        }
        for (n_el, measured) in [(50, 0.58), (200, 21.75)] {
            let m = modes(ModesSize {
                n_elements: n_el,
                n_modes: 8,
                shape_stations: 21,
                fan_speeds: 13,
            });
            assert!(within_2x(m.cpu_seconds, measured), "{m:?}");
            if n_el == 50 {
                assert!(within_2x(m.result_bytes, 18_392.0), "{m:?}");
            }
        }
        let o = optimization(OptimizationSize {
            analysis: paper(),
            max_cycles: 11,
            design_variables: 3,
            constraints: 7,
            finite_difference: false,
            starts: 1,
        });
        assert!(within_2x(o.result_bytes, 28_972.0), "{o:?}");
    }

    #[test]
    fn sweeps_scale_with_their_points() {
        let m = modes(ModesSize {
            n_elements: 5,
            n_modes: 8,
            shape_stations: 21,
            fan_speeds: 13,
        });
        let s = m.repeated(10_000);
        assert_eq!(s.iterations, 10_000);
        assert!(s.result_bytes > 10_000.0 * m.result_bytes);
        assert!((s.cpu_seconds - 10_000.0 * m.cpu_seconds).abs() < 1e-9 * s.cpu_seconds);
    }

    #[test]
    fn finite_differences_cost_more_than_exact_gradients() {
        let o = |fd| {
            optimization(OptimizationSize {
                analysis: paper(),
                max_cycles: 15,
                design_variables: 3,
                constraints: 7,
                finite_difference: fd,
                starts: 1,
            })
        };
        assert!(o(true).cpu_seconds > o(false).cpu_seconds);
        assert_eq!(o(false).iterations, 16);
    }
}
