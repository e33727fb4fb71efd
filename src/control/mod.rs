//! Tracking controllers designed on the reduced model (MODEL.md §4, §6, §7), the torque map
//! they share, and the [`Controller`] trait through which the built-in laws and a user's own
//! are run alike.

pub mod dfl;
pub mod gains;
pub mod law;
pub mod lyapunov;
pub mod torque_map;

pub use dfl::{Dfl, DflParams};
pub use gains::{DflGains, LyapunovGains};
pub use law::{params_from_table, Controller, ControllerLanes, LaneSetup, MAX_COUNTERS};
pub use lyapunov::Lyapunov;
pub use torque_map::TorqueMap;
