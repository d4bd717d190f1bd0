//! The physics core: the unsteady vortex-lattice method with a free wake.
//!
//! It imports no GPU or UI crate (a CI grep enforces it), so it can be used as a
//! library by someone who never opens the window. f64 throughout (generic over
//! [`real::Real`] so the same code runs carrying derivatives: [`sensitivity`]); SI
//! units, radians.
//!
//! Pipeline of one step: [`modes`] (morph) → [`kinematics`] (move) → [`lattice`]
//! (rings, collocation points) → [`wake`] (shed) → [`solver`] (Eq 4, using
//! [`biot_savart`]) → [`loads`] → [`wake`] (roll up).

/// `Default` for a struct generic over the scalar without demanding `T: Default`
/// (which `#[derive(Default)]` would, and dual numbers lack): every field is a `Vec`,
/// a count or a struct made by this macro.
macro_rules! default_without_bound {
    ($ty:ident { $($field:ident),* $(,)? }) => {
        impl<T> Default for $ty<T> {
            fn default() -> Self {
                Self { $($field: Default::default()),* }
            }
        }
    };
}

pub mod biot_savart;
pub mod estimate;
pub mod geometry;
pub mod kinematics;
pub mod lattice;
pub mod loads;
pub mod lu;
pub mod modes;
pub mod optimize;
pub mod params;
pub mod real;
pub mod richardson;
pub mod sanity;
pub mod schedule;
pub mod sensitivity;
pub mod solver;
pub mod vec3;
pub mod wake;
