//! The workbench window (feature `gui`): the eframe application ([`app`]), its panels
//! ([`ui`]) and the worker thread that runs the physics off the UI thread ([`worker`]).

pub mod app;
pub mod ui;
pub mod worker;
