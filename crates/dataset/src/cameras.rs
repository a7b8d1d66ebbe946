//! Camera frames embedded in a trajectory file, for Foxglove and for people who read images
//! straight from the MCAP. A trajectory file is complete without them (its scene and every
//! frame pose are recorded, so images can be rendered at any time, see `dexfly-render`); a
//! file written with [`CameraStream`]s carries, per camera `<name>`:
//!
//! - `/camera/<name>/image`: `foxglove.CompressedImage`, one 8-bit RGB PNG per step
//!   (`format` = `png`, lossless);
//! - `/camera/<name>/depth`: `foxglove.RawImage`, `32FC1` (metres along the optical axis,
//!   little-endian float32, 0 where nothing was hit), one per step, when depth is given;
//! - `/camera/<name>/calibration`: `foxglove.CameraCalibration` (pinhole, no distortion), once;
//! - the camera's optical frame `camera_<name>` on `/tf`, once, relative to the frame the
//!   camera rides on (`world`, or a robot link for a wrist camera), so Foxglove can draw the
//!   camera frustum in the 3D scene and project the image.
//!
//! Images carry the log time of their step. The dexfly reader skips these channels.

use foxglove::messages::{
    CameraCalibration, CompressedImage, FrameTransform, FrameTransforms, Quaternion, RawImage,
    Vector3,
};

use dexfly_core::{Pose, TrajectoryMeta};

use crate::limits::MAX_NAME_BYTES;
use crate::{DatasetError, Result, WORLD_FRAME, scene};

/// One camera's images for every step of a trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraStream {
    /// Camera name (`front`, `top`, `wrist`, …): lowercase letters, digits and `_`.
    pub name: String,
    /// The frame the camera moves with: `world` or one of the trajectory's frame names.
    pub parent_frame: String,
    /// The camera's optical frame (OpenCV: x right, y down, z forward) in `parent_frame`.
    pub pose: Pose,
    pub width: u32,
    pub height: u32,
    /// Pinhole intrinsics in pixels.
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    /// One PNG (8-bit RGB, `width` × `height`) per step.
    pub rgb_png: Vec<Vec<u8>>,
    /// One depth image per step (metres, row-major, `width × height` values), or empty for no
    /// depth channel.
    pub depth: Vec<Vec<f32>>,
}

impl CameraStream {
    /// `camera_<name>`: the optical frame's id on `/tf` and in the image messages.
    pub fn frame_id(&self) -> String {
        format!("camera_{}", self.name)
    }

    pub fn image_topic(&self) -> String {
        image_topic(&self.name)
    }

    pub fn depth_topic(&self) -> String {
        format!("/camera/{}/depth", self.name)
    }

    pub fn calibration_topic(&self) -> String {
        format!("/camera/{}/calibration", self.name)
    }

    /// Checks the stream against the trajectory it is written with.
    pub(crate) fn check(&self, meta: &TrajectoryMeta, steps: usize) -> Result<()> {
        let bad = |reason: String| {
            Err(DatasetError::BadCamera {
                camera: self.name.clone(),
                reason,
            })
        };
        let name_ok = !self.name.is_empty()
            && self.name.len() <= MAX_NAME_BYTES
            && self
                .name
                .bytes()
                .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_');
        if !name_ok {
            return bad("the name must be 1-128 of a-z, 0-9, _".into());
        }
        if self.parent_frame != WORLD_FRAME && !meta.frame_names.contains(&self.parent_frame) {
            return bad(format!(
                "rides on frame `{}`, which the trajectory does not have",
                self.parent_frame
            ));
        }
        if self.width == 0 || self.height == 0 {
            return bad("zero image size".into());
        }
        let intr = [self.fx, self.fy, self.cx, self.cy];
        if !intr.iter().all(|v| v.is_finite()) || self.fx <= 0.0 || self.fy <= 0.0 {
            return bad("intrinsics must be finite with positive focal lengths".into());
        }
        if self.rgb_png.len() != steps {
            return bad(format!("{} images for {steps} steps", self.rgb_png.len()));
        }
        if !self.depth.is_empty() && self.depth.len() != steps {
            return bad(format!(
                "{} depth images for {steps} steps",
                self.depth.len()
            ));
        }
        let px = self.width as usize * self.height as usize;
        if let Some(i) = self.depth.iter().position(|d| d.len() != px) {
            return bad(format!(
                "depth image {i} is not {}×{}",
                self.width, self.height
            ));
        }
        Ok(())
    }

    pub(crate) fn calibration(&self, log_time_ns: u64) -> CameraCalibration {
        let (fx, fy, cx, cy) = (self.fx, self.fy, self.cx, self.cy);
        CameraCalibration {
            timestamp: Some(scene::timestamp(log_time_ns)),
            frame_id: self.frame_id(),
            width: self.width,
            height: self.height,
            distortion_model: "plumb_bob".into(),
            d: vec![0.0; 5],
            k: vec![fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
            r: vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            p: vec![fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
        }
    }

    pub(crate) fn image(&self, step: usize, log_time_ns: u64) -> CompressedImage {
        CompressedImage {
            timestamp: Some(scene::timestamp(log_time_ns)),
            frame_id: self.frame_id(),
            data: self.rgb_png[step].clone().into(),
            format: "png".into(),
        }
    }

    pub(crate) fn depth_image(&self, step: usize, log_time_ns: u64) -> Option<RawImage> {
        let d = self.depth.get(step)?;
        Some(RawImage {
            timestamp: Some(scene::timestamp(log_time_ns)),
            frame_id: self.frame_id(),
            width: self.width,
            height: self.height,
            encoding: "32FC1".into(),
            step: self.width * 4,
            data: d
                .iter()
                .flat_map(|v| v.to_le_bytes())
                .collect::<Vec<u8>>()
                .into(),
        })
    }
}

/// The image channel of camera `name`.
pub fn image_topic(name: &str) -> String {
    format!("/camera/{name}/image")
}

/// Every camera's optical frame relative to the frame it rides on, as one `/tf` message.
pub(crate) fn camera_transforms(cams: &[CameraStream], log_time_ns: u64) -> FrameTransforms {
    let ts = scene::timestamp(log_time_ns);
    FrameTransforms {
        transforms: cams
            .iter()
            .map(|c| {
                let [x, y, z, w] = c.pose.quat.map(f64::from);
                let [px, py, pz] = c.pose.pos.map(f64::from);
                FrameTransform {
                    timestamp: Some(ts),
                    parent_frame_id: c.parent_frame.clone(),
                    child_frame_id: c.frame_id(),
                    translation: Some(Vector3 {
                        x: px,
                        y: py,
                        z: pz,
                    }),
                    rotation: Some(Quaternion { x, y, z, w }),
                }
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{read_bytes, synthetic_trajectory, write_bytes_with_cameras};
    use dexfly_core::Task;

    fn stream(traj: &dexfly_core::Trajectory) -> CameraStream {
        CameraStream {
            name: "front".into(),
            parent_frame: WORLD_FRAME.into(),
            pose: Pose::IDENTITY,
            width: 2,
            height: 2,
            fx: 2.0,
            fy: 2.0,
            cx: 1.0,
            cy: 1.0,
            rgb_png: vec![vec![0x89, b'P', b'N', b'G']; traj.steps.len()],
            depth: vec![vec![0.5; 4]; traj.steps.len()],
        }
    }

    #[test]
    fn a_file_with_frames_reads_back_as_the_same_trajectory() {
        let traj = synthetic_trajectory(Task::Grasp, 5);
        let plain = write_bytes_with_cameras(&traj, &[]).unwrap();
        let with = write_bytes_with_cameras(&traj, &[stream(&traj)]).unwrap();
        assert!(with.len() > plain.len());
        assert_eq!(read_bytes(&with).unwrap(), read_bytes(&plain).unwrap());
    }

    #[test]
    fn streams_that_do_not_fit_the_trajectory_are_refused() {
        let traj = synthetic_trajectory(Task::Grasp, 5);
        type Edit = fn(&mut CameraStream);
        let cases: [(&str, Edit); 6] = [
            ("images for 5 steps", |s| {
                s.rgb_png.pop();
            }),
            ("depth images for 5 steps", |s| {
                s.depth.pop();
            }),
            ("is not 2×2", |s| s.depth[3].push(1.0)),
            ("does not have", |s| s.parent_frame = "nowhere".into()),
            ("a-z", |s| s.name = "Front/1".into()),
            ("positive focal", |s| s.fx = 0.0),
        ];
        for (needle, edit) in cases {
            let mut s = stream(&traj);
            edit(&mut s);
            let e = write_bytes_with_cameras(&traj, &[s])
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle), "{needle}: {e}");
        }
        let twice = [stream(&traj), stream(&traj)];
        let e = write_bytes_with_cameras(&traj, &twice)
            .unwrap_err()
            .to_string();
        assert!(e.contains("given twice"), "{e}");
    }
}
