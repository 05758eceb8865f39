//! The control scheme (MODEL.md §5): model functions and, in later work, the state filter,
//! I&I observer, command-filtered backstepping and the I&I / CEA estimators.
//!
//! The controller reads only measured signals ([`regressors::Measured`]); the plant's hidden
//! states (eta, theta) never reach it except through an explicit truth channel for logging.

pub mod config;
pub mod controller;
pub mod filters;
pub mod layout;
pub mod regressors;
