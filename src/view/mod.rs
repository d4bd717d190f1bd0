//! What the window and the headless frames draw (feature `gui`): the scene built from
//! a simulation ([`scene`]), the wgpu renderer ([`render`]) and headless PNG frames
//! ([`headless`], `flapwing render`) with their colour legend ([`legend`]).

pub mod headless;
pub mod legend;
pub mod render;
pub mod scene;
