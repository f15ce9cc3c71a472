//! Scalars (with forward-mode derivatives), small 3D types, and the dense linear algebra used
//! in the hot loops of the dynamics.

mod banded;
mod csc;
mod dense;
mod dual;
mod quat;
mod real;
mod vec3;

pub use banded::{Band, solve_band_plus_low_rank};
pub use csc::csc_from_dense;
pub use dense::{DenseMat, cholesky_in_place, cholesky_solve_in_place, dot};
pub use dual::{Dual, LANES};
pub use quat::{
    Quat, quat_angle, quat_conj, quat_exp, quat_from_rpy, quat_integrate, quat_log, quat_mul, quat_normalize,
    quat_to_rot, rot_from_rpy,
};
pub use real::Real;
pub use vec3::{M3, Pose, V3};
