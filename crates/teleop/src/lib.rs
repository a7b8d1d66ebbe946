//! Teleoperated seeds (issue 21): hand-tracking recordings checked at the edge ([`recording`],
//! [`vuer`] for Open-TeleVision's logs), the WebXR conventions they follow ([`webxr`]), human
//! hands retargeted onto the robot hand ([`mod@retarget`]) and whole recordings turned into robot
//! commands at the control rate ([`map`]). `dexfly-sim` runs those commands into a seed; the
//! server checks uploads with this crate without linking the simulator.

pub mod human;
pub mod live;
pub mod map;
pub mod recording;
pub mod retarget;
pub mod vuer;
pub mod webxr;

pub use map::{RetargetStats, Retargeted, retarget};
pub use recording::{Recording, RecordingError};
pub use retarget::{RetargetConfig, Retargeter};
