//! Teleoperated seeds: a hand-tracking recording (`dexfly-teleop`) retargeted onto the robot and
//! run in the simulator as a seed demonstration, in the scenario it was recorded for; and the
//! synthetic recordings tests make from a task's scripted seed (a human hand posed along the
//! script's palm path and hand closures, at a headset's rate).

use dexfly_core::{ArmId, Scenario, Source, Trajectory};
use dexfly_teleop::human::HumanHand;
use dexfly_teleop::recording::{Convention, Frame, Marker, Recording};
use dexfly_teleop::webxr::{webxr_to_world, wrist_to_palm};
use dexfly_teleop::{RetargetConfig, RetargetStats};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};

use crate::catalog::Catalog;
use crate::episode::{
    ActionReplay, Controller, EpisodeLimits, Provenance, run_episode, to_trajectory,
};
use crate::robot::{arm_mounts, palm_reach_m, shoulder};
use crate::world::{SimConfig, SimWorld, from_rpose};
use crate::{Error, Result, seed};

/// A seed made from a recording, with what the retargeting reported.
#[derive(Debug, Clone)]
pub struct TeleopSeed {
    pub trajectory: Trajectory,
    pub stats: RetargetStats,
}

/// The provenance string of a teleoperated seed: the recording's SHA-256 and the retargeting
/// constants, so the seed says how it was made.
pub fn config_hash(recording_sha256: &str, cfg: &RetargetConfig) -> String {
    let short = recording_sha256.get(..16).unwrap_or(recording_sha256);
    format!(
        "teleop-hand-tracking-v1 recording={short} retarget={}",
        serde_json::to_string(cfg).expect("a config always serializes")
    )
}

/// Retarget `rec` onto the robot of `scenario`'s task and run it there from the episode's start
/// (stopping at success, as a scripted seed does). Refused with [`Error::Recording`] when a hand
/// the task needs is not tracked, and [`Error::OutOfReach`] when a palm target lies beyond what
/// the arm spans.
pub fn seed_from_recording(
    catalog: &Catalog,
    scenario: &Scenario,
    rec: &Recording,
    cfg: &RetargetConfig,
    sim_seed: u64,
    sim: SimConfig,
    config_hash: String,
) -> Result<TeleopSeed> {
    let robot = scenario.task.robot();
    rec.require_hands(robot.arms())?;
    let mut world = SimWorld::new(catalog, scenario, sim_seed, sim)?;
    let starts: Vec<(ArmId, Isometry3<f32>)> = robot
        .arms()
        .iter()
        .enumerate()
        .map(|(a, arm)| (*arm, from_rpose(&world.palm_pose(a)).to_isometry()))
        .collect();
    let out = dexfly_teleop::retarget(rec, &starts, sim.control_hz, cfg);
    let reach = palm_reach_m();
    for (arm, mount) in arm_mounts(robot) {
        let a = robot.arms().iter().position(|x| *x == arm).unwrap_or(0);
        let s = shoulder(&mount);
        for (k, act) in out.actions.iter().enumerate() {
            let p = act.arms[a].ee_target.position();
            let d = (p - nalgebra::Vector3::new(s.x, s.y, s.z)).norm();
            if d > reach {
                return Err(Error::OutOfReach {
                    arm: arm.as_str(),
                    t: k as f32 / sim.control_hz,
                    distance_m: d,
                    reach_m: reach,
                });
            }
        }
    }
    let limits = EpisodeLimits {
        max_steps: scenario.task.max_steps().min(out.actions.len() as u32),
        ..EpisodeLimits::for_task(scenario.task)
    };
    let mut ctl = ActionReplay {
        actions: out.actions,
    };
    let ep = run_episode(&mut world, &mut ctl, limits)?;
    let prov = Provenance {
        source: Source::Teleop,
        iteration: 0,
        config_hash,
        sim_seed,
        subtasks: out.subtasks,
        parent: None,
    };
    Ok(TeleopSeed {
        trajectory: to_trajectory(&world, ep, prov),
        stats: out.stats,
    })
}

/// A hand-tracking recording of the task's scripted seed in `scenario`: at `hz`, each arm's
/// palm path turned into a WebXR wrist (an operator standing 1 m from the table, the hands at
/// chest height) with a human hand posed by the script's hand commands, and the script's
/// subtasks as markers. What a person imitating the script with a headset would send, minus
/// their noise.
pub fn scripted_recording(
    catalog: &Catalog,
    scenario: &Scenario,
    sim_seed: u64,
    sim: SimConfig,
    hz: f64,
) -> Result<Recording> {
    let world = SimWorld::new(catalog, scenario, sim_seed, sim)?;
    let mut script = seed::script_for(&world);
    let subtasks = script.subtasks(&world);
    let obs = world.observe();
    let actions: Vec<_> = (0..script.total_steps())
        .map_while(|k| script.act(&obs, k))
        .collect();
    let control_hz = f64::from(sim.control_hz);
    let from_world = UnitQuaternion::from_rotation_matrix(&webxr_to_world()).inverse();
    let operator = Translation3::new(0.0, 1.1, 1.0);
    let wp_inv = wrist_to_palm().inverse();
    let arms = scenario.task.robot().arms();
    let hand = HumanHand::adult();
    let duration = (actions.len().saturating_sub(1)) as f64 / control_hz;
    let n = (duration * hz).floor() as usize + 1;
    let frames = (0..n)
        .map(|i| {
            let t = i as f64 / hz;
            let s = t * control_hz;
            let k = (s.floor() as usize).min(actions.len() - 1);
            let k1 = (k + 1).min(actions.len() - 1);
            let u = (s - k as f64) as f32;
            let mut frame = Frame {
                t,
                right: None,
                left: None,
            };
            for (a, arm) in arms.iter().enumerate() {
                let (x, y) = (&actions[k].arms[a], &actions[k1].arms[a]);
                let palm = x.ee_target.interpolate(&y.ee_target, u).to_isometry();
                let intent = std::array::from_fn(|h| x.hand[h] + (y.hand[h] - x.hand[h]) * u);
                // World palm → WebXR wrist: undo the palm offset, then the axes.
                let w = palm * wp_inv;
                let wrist = operator
                    * Isometry3::from_parts(
                        Translation3::from(from_world * w.translation.vector),
                        from_world * w.rotation,
                    );
                let pose = hand.pose(wrist, &intent, *arm);
                match arm {
                    ArmId::Right => frame.right = Some(pose),
                    ArmId::Left => frame.left = Some(pose),
                }
            }
            frame
        })
        .collect();
    let markers = subtasks
        .iter()
        .map(|s| Marker {
            t: f64::from(s.start) / control_hz,
            arm: s.arm,
            name: s.name.clone(),
        })
        .collect();
    Ok(Recording {
        convention: Convention::Webxr,
        origin: None,
        device: Some("synthetic (the scripted seed)".into()),
        frames,
        markers,
    })
}
