//! flapwing: a workbench for flapping-wing design, an unsteady vortex-lattice method
//! with a free wake, exact gradients of its cycle means and a morphing optimizer.
//!
//! - [`case`] reads case files (and [`cases`] the shipped ones) into [`core::params::Params`];
//!   [`core`] is the physics: the time march, the sensitivities and the optimizer (it
//!   imports no GPU or UI crate).
//! - [`output`], [`plot`] and [`study`] write what users open; [`app`], [`worker`],
//!   [`ui`], [`scene`], [`render`] and [`headless`] are the workbench window and its
//!   headless PNG frames.
//! - The repository's `docs/` has the rest: `cli.md`, `case-file.md`, `workbench.md`,
//!   `method.md`, `paper-results.md`, `performance.md` and `design.md` (the layers,
//!   the threading, the data flow and the error policy).

pub mod app;
pub mod case;
pub mod cases;
pub mod core;
pub mod headless;
pub mod output;
pub mod plot;
pub mod render;
pub mod scene;
pub mod study;
pub mod ui;
pub mod worker;

/// The README's examples, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
