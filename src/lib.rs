//! # rotoropt
//!
//! Aeroelastic optimization of a composite, soft in-plane, hingeless helicopter rotor after
//! Ganguli & Chopra (J. Aircraft 32(6), 1995), offered as a job service.
//!
//! The pipeline (DESIGN.md §1; PHYSICS.md §0.6) is a chain of pure, synchronous functions:
//!
//! ply angles θ → [`section`] (CLT walls → thin-walled box beam, 6×6 stiffness and dK/dθ)
//! → [`blade`] (19-DOF rotating shear-flexible beam elements, modes, fan plot)
//! → [`aero`] (quasi-steady strip theory, Glauert/Drees inflow)
//! → [`response`] (normal-mode reduction, finite element in time)
//! → [`trim`] (coupled propulsive trim) → [`loads`] (force summation, 4/rev hub loads, J)
//! → [`stability`] (Floquet transition matrix, modal damping)
//! → [`sensitivity`] (exact derivatives by the chain rule) → [`optimize`] (feasible directions
//! with move limits).
//!
//! [`spec`] holds the job document types and [`job`] runs a job through the pipeline, reporting
//! through an observer. Only [`service`] (and the binary) touch tokio, sqlx and axum.

pub mod aero;
pub mod analysis;
pub mod blade;
pub mod cancel;
pub mod job;
pub mod json;
pub mod linalg;
pub mod loads;
pub mod optimization;
pub mod optimize;
pub mod parallel;
pub mod response;
pub mod scalar;
pub mod section;
pub mod sensitivity;
pub mod service;
pub mod spec;
pub mod stability;
pub mod trim;
pub mod units;
