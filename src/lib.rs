//! flapwing: a workbench for flapping-wing design.
//!
//! The pipeline: a TOML case file ([`case`]) resolves into [`core::params::Params`];
//! [`core::solver::Simulation`] marches the unsteady vortex-lattice method step by step
//! (morph, move, shed, solve, loads, roll up); [`output`] writes what users open
//! (JSON summary, CSV history, VTK PolyData for ParaView).
//!
//! Threading: a simulation is single-owner state; the Biot–Savart sums inside one
//! step run on rayon's pool (split over target points). The window ([`app`]) owns
//! the UI thread, the wgpu device and egui; a named solver thread ([`worker`]) owns
//! the simulation, advances it one step at a time and publishes immutable snapshots
//! ([`scene::Frame`]s, loads) into a latest-wins slot, waking the UI; failures travel
//! on a separate channel. The panels ([`ui`]) are functions of state that return
//! actions; [`render`] draws a scene into a texture for the window and for
//! [`headless`] PNG frames alike.

pub mod app;
pub mod case;
pub mod core;
pub mod headless;
pub mod output;
pub mod plot;
pub mod render;
pub mod scene;
pub mod study;
pub mod ui;
pub mod worker;
