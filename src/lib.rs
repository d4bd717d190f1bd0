//! flapwing: a workbench for flapping-wing design, an unsteady vortex-lattice method
//! with a free wake, exact gradients of its cycle means and a morphing optimizer.
//!
//! - [`case`] reads case files (and [`cases`] the shipped ones) into [`core::params::Params`];
//!   [`core`] is the physics: the time march, the sensitivities and the optimizer (it
//!   imports no GPU or UI crate).
//! - [`output`] writes what users open (files and figures); `gui` (the workbench
//!   window) and `view` (the scene, the wgpu renderer, headless PNG frames) come with
//!   the default feature `gui`. [`sweep`] expands a sweep file into points and reads a
//!   sweep folder back into one table. The subcommands live in the binary (`src/commands/`).
//! - The repository's `docs/` has the rest: `cli.md`, `case-file.md`, `workbench.md`,
//!   `sweeps.md`, `method.md`, `paper-results.md`, `performance.md` and `design.md`
//!   (the layers, the threading, the data flow and the error policy).

pub mod budget;
pub mod case;
pub mod cases;
pub mod core;
#[cfg(feature = "gui")]
pub mod gui;
pub mod output;
pub mod sweep;
#[cfg(feature = "gui")]
pub mod view;

/// The README's examples, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
