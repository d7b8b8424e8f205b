//! Fan plot (PHYSICS.md §3.6): ω/Ω_ref against Ω/Ω_ref, rotation stiffness scaled by
//! (Ω/Ω_ref)², elastic stiffness fixed (units m₀Ω_ref²R⁴). Branches are tracked between successive
//! speeds with the mass-weighted modal assurance criterion
//! `MAC_ij = (φ_iᵀ M φ_j)² / ((φ_iᵀ M φ_i)(φ_jᵀ M φ_j))`, so a branch keeps its identity when coupled
//! modes cross or swap character; labels come from the speed closest to Ω/Ω_ref = 1.

use super::error::BladeError;
use super::model::BladeModel;
use super::modes::{energy_fractions, generalized_eigen, label_modes};
use nalgebra::DMatrix;

/// Fan-plot request.
#[derive(Debug, Clone, PartialEq)]
pub struct FanSettings {
    /// Speeds Ω/Ω_ref, ascending (default 0, 0.1, …, 1.2).
    pub omega_ratios: Vec<f64>,
    /// Branches tracked (lowest modes at the first speed).
    pub n_modes: usize,
    /// Collective pitch (rad) added to the built-in twist (a diagnostic when ≠ 0, §3.6).
    pub pitch: f64,
}

impl Default for FanSettings {
    fn default() -> Self {
        Self {
            omega_ratios: (0..=12).map(|i| i as f64 / 10.0).collect(),
            n_modes: 6,
            pitch: 0.0,
        }
    }
}

/// One tracked mode.
#[derive(Debug, Clone, PartialEq)]
pub struct FanBranch {
    pub label: String,
    /// ω/Ω_ref at each speed.
    pub frequencies: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct FanPlot {
    pub omega_ratios: Vec<f64>,
    pub branches: Vec<FanBranch>,
    /// Smallest MAC used to continue any branch between two speeds (tracking quality; near 1
    /// means unambiguous).
    pub min_mac: f64,
}

fn mac(m: &DMatrix<f64>, a: &DMatrix<f64>, i: usize, b: &DMatrix<f64>, j: usize) -> f64 {
    let ai = a.column(i);
    let bj = b.column(j);
    let ab = (m * bj).dot(&ai);
    let aa = (m * ai).dot(&ai);
    let bb = (m * bj).dot(&bj);
    ab * ab / (aa * bb)
}

impl BladeModel {
    /// Fan plot over `settings.omega_ratios` with MAC tracking.
    pub fn fan_plot(&self, settings: &FanSettings) -> Result<FanPlot, BladeError> {
        let r = &settings.omega_ratios;
        if r.is_empty() || r.len() > 1000 {
            return Err(BladeError::invalid("omega_ratios", "give 1 to 1000 speeds"));
        }
        if r.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err(BladeError::invalid(
                "omega_ratios",
                "speeds must be non-negative",
            ));
        }
        let nb = settings.n_modes;
        let mut branches: Vec<Vec<f64>> = vec![Vec::with_capacity(r.len()); nb];
        let mut prev: Option<DMatrix<f64>> = None;
        let mut labels = vec![String::new(); nb];
        let mut best_dist = f64::INFINITY;
        let mut min_mac = 1.0f64;
        for &w in r {
            let a = self.assemble(settings.pitch, w)?;
            let n = a.k.nrows();
            if nb < 1 || nb > n {
                return Err(BladeError::invalid(
                    "n_modes",
                    format!("must be between 1 and {n}"),
                ));
            }
            let nc = (nb + 3).min(n);
            let (lam, phi) = generalized_eigen(&a.k, &a.m, nc)?;
            if let Some(i) = lam.iter().take(nc).position(|&l| l <= 0.0) {
                return Err(BladeError::NonPositiveEigenvalue {
                    index: i,
                    omega_squared: lam[i],
                });
            }
            let cand = phi.columns(0, nc).into_owned();
            // assignment[b] = candidate index continuing branch b
            let assignment: Vec<usize> = match &prev {
                None => (0..nb).collect(),
                Some(p) => {
                    let mut pairs = Vec::with_capacity(nb * nc);
                    for b in 0..nb {
                        for c in 0..nc {
                            pairs.push((mac(&a.m, p, b, &cand, c), b, c));
                        }
                    }
                    pairs.sort_by(|x, y| y.0.total_cmp(&x.0));
                    let mut asg = vec![usize::MAX; nb];
                    let mut used = vec![false; nc];
                    for (m, b, c) in pairs {
                        if asg[b] == usize::MAX && !used[c] {
                            asg[b] = c;
                            used[c] = true;
                            min_mac = min_mac.min(m);
                        }
                    }
                    asg
                }
            };
            let mut next = DMatrix::zeros(n, nb);
            for (b, &c) in assignment.iter().enumerate() {
                branches[b].push(lam[c].sqrt());
                next.set_column(b, &cand.column(c));
            }
            if (w - 1.0).abs() < best_dist {
                best_dist = (w - 1.0).abs();
                let full = &a.recovery * &cand;
                let energy: Vec<[f64; 4]> = (0..nc)
                    .map(|c| energy_fractions(&a.element_mass, full.column(c)))
                    .collect();
                let cl = label_modes(&energy);
                for (b, &c) in assignment.iter().enumerate() {
                    labels[b] = cl[c].clone();
                }
            }
            prev = Some(next);
        }
        Ok(FanPlot {
            omega_ratios: r.clone(),
            branches: labels
                .into_iter()
                .zip(branches)
                .map(|(label, frequencies)| FanBranch { label, frequencies })
                .collect(),
            min_mac,
        })
    }
}
