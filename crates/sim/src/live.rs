//! A live teleoperation session's simulator side: the operator's input samples
//! ([`dexfly_teleop::live::ArmInput`]) become palm targets and hand commands, the world steps one
//! control period per call, and a recording ("take") keeps the steps exactly as applied, the
//! operator's input stream and the subtask markers. Real-time pacing, sockets and storage are
//! the worker's; this is deterministic given the input sequence (a test replays a take).

use dexfly_core::{Action, ArmAction, ArmId, Pose, Scenario, Source, Step, Trajectory};
use dexfly_teleop::RetargetConfig;
use dexfly_teleop::live::{ArmInput, Hello, InputSource, MAX_SPEED_M_S, MAX_TURN_RAD_S, State};
use dexfly_teleop::map::{HandStream, subtasks_from_marks};
use dexfly_teleop::recording::{Convention, HandPose};
use nalgebra::{UnitQuaternion, Vector3};
use serde_json::json;

use crate::catalog::Catalog;
use crate::episode::{Episode, Provenance, to_trajectory};
use crate::robot::{arm_mounts, palm_reach_m, shoulder};
use crate::world::{SimConfig, SimWorld, from_rpose};
use crate::{Error, Result};

/// The topic of the operator's input stream in a live seed's MCAP.
pub const INPUT_TOPIC: &str = "/teleop/input";

/// Hand actuator targets for a closure 0..1: the fingers follow it, the thumb's yaw goes to the
/// opposition the scripted seeds use.
pub fn hand_for_closure(c: f32) -> [f32; 6] {
    let c = c.clamp(0.0, 1.0);
    [0.6 * c, c, c, c, c, c]
}

#[derive(Debug, Default)]
struct Take {
    steps: Vec<Step>,
    inputs: Vec<(f32, serde_json::Value)>,
    marks: Vec<(ArmId, String, u32)>,
    physics_steps: u64,
}

/// One operator's session in one scenario.
#[derive(Debug)]
pub struct LiveSession {
    catalog: Catalog,
    pub scenario: Scenario,
    sim_seed: u64,
    sim: SimConfig,
    world: SimWorld,
    arms: Vec<ArmId>,
    start: Vec<Pose>,
    targets: Vec<(Pose, [f32; 6])>,
    shoulders: Vec<Vector3<f32>>,
    reach: f32,
    input: Option<(u64, InputSource, Vec<ArmInput>)>,
    /// WebXR hands → palm targets and hand commands (anchored again at every reset).
    hands: HandStream,
    take: Option<Take>,
    held: bool,
    success: bool,
    current: Vec<Option<String>>,
}

fn seven(p: &Pose) -> [f32; 7] {
    p.to_array()
}

impl LiveSession {
    pub fn new(
        catalog: Catalog,
        scenario: Scenario,
        sim_seed: u64,
        sim: SimConfig,
    ) -> Result<LiveSession> {
        let world = SimWorld::new(&catalog, &scenario, sim_seed, sim)?;
        let robot = scenario.task.robot();
        let arms = robot.arms().to_vec();
        let start: Vec<Pose> = (0..arms.len())
            .map(|a| from_rpose(&world.palm_pose(a)))
            .collect();
        let mounts = arm_mounts(robot);
        let shoulders = arms
            .iter()
            .map(|arm| {
                mounts
                    .iter()
                    .find(|(a, _)| a == arm)
                    .map_or(Vector3::zeros(), |(_, m)| {
                        let s = shoulder(m);
                        Vector3::new(s.x, s.y, s.z)
                    })
            })
            .collect();
        let starts: Vec<_> = arms
            .iter()
            .zip(&start)
            .map(|(a, p)| (*a, p.to_isometry()))
            .collect();
        let hands = HandStream::new(&starts, Convention::Webxr, None, &RetargetConfig::default());
        Ok(LiveSession {
            hands,
            catalog,
            scenario,
            sim_seed,
            sim,
            targets: start.iter().map(|p| (*p, [0.0; 6])).collect(),
            current: vec![None; arms.len()],
            world,
            arms,
            start,
            shoulders,
            // A little inside the span, so the IK is never asked for a stretched-out arm.
            reach: 0.95 * palm_reach_m(),
            input: None,
            take: None,
            held: false,
            success: false,
        })
    }

    pub fn arms(&self) -> &[ArmId] {
        &self.arms
    }

    /// The take stopped stepping (solved, or at the horizon): save or discard it.
    pub fn held(&self) -> bool {
        self.held
    }

    pub fn recording(&self) -> bool {
        self.take.is_some()
    }

    /// Control steps the recording has (0 when not recording).
    pub fn recorded_steps(&self) -> u32 {
        self.take.as_ref().map_or(0, |t| t.steps.len() as u32)
    }

    /// The world back at the scenario's start; a take in progress is dropped.
    pub fn reset(&mut self) -> Result<()> {
        self.world = SimWorld::new(&self.catalog, &self.scenario, self.sim_seed, self.sim)?;
        self.targets = self.start.iter().map(|p| (*p, [0.0; 6])).collect();
        self.take = None;
        self.held = false;
        self.success = false;
        self.current = vec![None; self.arms.len()];
        self.hands.restart();
        Ok(())
    }

    /// Reset and start recording from the scenario's start.
    pub fn record(&mut self) -> Result<()> {
        self.reset()?;
        self.take = Some(Take::default());
        Ok(())
    }

    /// The input the next steps apply (until another arrives). Refused when it names another
    /// number of arms than the robot has.
    pub fn set_input(&mut self, seq: u64, source: InputSource, arms: Vec<ArmInput>) -> Result<()> {
        if arms.len() != self.arms.len() {
            return Err(Error::BadAction(format!(
                "an input for {} arms; the {} robot has {}",
                arms.len(),
                self.scenario.task.robot().as_str(),
                self.arms.len()
            )));
        }
        self.input = Some((seq, source, arms));
        Ok(())
    }

    /// A subtask begins now for `arm` (every arm when `None`); only a recording keeps it.
    pub fn marker(&mut self, name: &str, arm: Option<ArmId>) {
        let step = self.recorded_steps();
        for (a, id) in self.arms.iter().enumerate() {
            if arm.is_some_and(|x| x != *id) {
                continue;
            }
            self.current[a] = Some(name.to_string());
            if let Some(t) = self.take.as_mut() {
                t.marks.push((*id, name.to_string(), step));
            }
        }
    }

    fn advance_targets(&mut self) {
        let dt = self.world.control_dt();
        let Some((_, _, inputs)) = self.input.clone() else {
            return;
        };
        let hands: Vec<Option<HandPose>> = inputs.iter().map(ArmInput::hand_pose).collect();
        let mapped = if hands.iter().any(Option::is_some) {
            self.hands.step(&hands)
        } else {
            Vec::new()
        };
        for (a, input) in inputs.iter().enumerate() {
            let (pose, hand) = &mut self.targets[a];
            match input {
                ArmInput::Rate { vel, ang, closure } => {
                    let mut v = Vector3::from(*vel);
                    if v.norm() > MAX_SPEED_M_S {
                        v *= MAX_SPEED_M_S / v.norm();
                    }
                    let mut w = Vector3::from(*ang);
                    if w.norm() > MAX_TURN_RAD_S {
                        w *= MAX_TURN_RAD_S / w.norm();
                    }
                    let iso = pose.to_isometry();
                    let rot = UnitQuaternion::from_scaled_axis(w * dt) * iso.rotation;
                    let pos = iso.translation.vector + v * dt;
                    *pose = Pose::from_isometry(&nalgebra::Isometry3::from_parts(pos.into(), rot));
                    *hand = hand_for_closure(*closure);
                }
                ArmInput::Target { pos, quat, hand: h } => {
                    *pose = Pose {
                        pos: *pos,
                        quat: *quat,
                    }
                    .normalized();
                    *hand = h.map(|x| x.clamp(0.0, 1.0));
                }
                ArmInput::Hand { .. } => {
                    if let Some(Some((palm, solve))) = mapped.get(a) {
                        *pose = Pose::from_isometry(palm).normalized();
                        *hand = solve.command;
                    }
                }
            }
            // Keep the target within the arm's span around its shoulder.
            let s = self.shoulders[a];
            let d = pose.position() - s;
            if d.norm() > self.reach {
                let p = s + d * (self.reach / d.norm());
                pose.pos = [p.x, p.y, p.z];
            }
        }
    }

    /// One control period with the current input, unless the take is held (solved or at the
    /// horizon: the operator saves or discards). Returns whether the world stepped.
    pub fn step(&mut self) -> Result<bool> {
        if self.held {
            return Ok(false);
        }
        self.advance_targets();
        let action = Action {
            arms: self
                .targets
                .iter()
                .map(|(p, h)| ArmAction {
                    ee_target: crate::seed::quantize(*p),
                    hand: *h,
                })
                .collect(),
        };
        // What a step records, read before it; practice steps record nothing.
        let before = self
            .take
            .is_some()
            .then(|| (self.world.observe(), self.world.time(), self.world.frames()));
        let (reward, ok) = self.world.step(&action)?;
        self.success = ok;
        let per = self.world.cfg.physics_per_control() as u64;
        let horizon = self.scenario.task.max_steps();
        if let (Some(take), Some((obs, t, frames))) = (self.take.as_mut(), before) {
            let k = take.steps.len();
            let (seq, source, arms) = match &self.input {
                Some((seq, source, arms)) => (*seq, Some(*source), arms.clone()),
                None => (0, None, Vec::new()),
            };
            take.inputs.push((
                t,
                json!({ "step": k, "seq": seq, "source": source, "arms": arms }),
            ));
            take.steps.push(Step {
                t,
                obs,
                action,
                reward,
                success: ok,
                frames,
            });
            take.physics_steps += per;
            if ok || take.steps.len() as u32 >= horizon {
                self.held = true;
            }
        }
        Ok(true)
    }

    /// The last input's sequence number.
    pub fn ack(&self) -> u64 {
        self.input.as_ref().map_or(0, |i| i.0)
    }

    pub fn state(&self) -> State {
        State {
            step: self.world.steps,
            ack: self.ack(),
            recording: self.recording(),
            success: self.success,
            held: self.held,
            poses: self.world.frames().iter().map(seven).collect(),
            targets: self.targets.iter().map(|(p, _)| seven(p)).collect(),
            subtasks: self.current.clone(),
        }
    }

    pub fn hello(&self, session: i64, idle_s: u32) -> Hello {
        let sc = &self.scenario;
        Hello {
            session,
            task: sc.task.as_str().into(),
            robot: sc.task.robot().as_str().into(),
            arms: self.arms.iter().map(|a| a.as_str().to_string()).collect(),
            object_id: sc.object_id.to_string(),
            env_id: sc.env_id.0,
            pose_id: sc.pose_id.0,
            control_hz: self.sim.control_hz,
            horizon: sc.task.max_steps(),
            idle_s,
            frames: self.world.frame_names(),
            shapes: serde_json::to_value(self.world.scene()).unwrap_or_default(),
            start_palms: self.start.iter().map(seven).collect(),
            state: self.state(),
        }
    }

    /// The take as a seed trajectory (source `teleop`, the markers as subtasks) and the
    /// operator's input stream (episode time, message: see [`input_schema`]); `None` when
    /// nothing was recorded.
    pub fn finish(
        &mut self,
        config_hash: String,
    ) -> Option<(Trajectory, Vec<(f32, serde_json::Value)>)> {
        let take = self.take.take()?;
        if take.steps.is_empty() {
            return None;
        }
        let n = take.steps.len() as u32;
        let subtasks = subtasks_from_marks(&self.arms, &take.marks, n);
        let success = take.steps.last().is_some_and(|s| s.success);
        let episode = Episode {
            steps: take.steps,
            success,
            // A take is judged by its replay, which states its own reason.
            failure: None,
            physics_steps: take.physics_steps,
        };
        let prov = Provenance {
            source: Source::Teleop,
            iteration: 0,
            config_hash,
            sim_seed: self.sim_seed,
            subtasks,
            parent: None,
        };
        Some((to_trajectory(&self.world, episode, prov), take.inputs))
    }
}

/// The schema name of [`INPUT_TOPIC`]'s messages.
pub const INPUT_SCHEMA_NAME: &str = "dexfly.TeleopInput";

/// The JSON Schema of `/teleop/input` messages: per control step, the input sample applied.
pub fn input_schema() -> serde_json::Value {
    json!({
        "type": "object",
        "description": "The operator's input sample applied at one control step of a live teleop session",
        "properties": {
            "step": {"type": "integer"},
            "seq": {"type": "integer", "description": "the browser's input sequence number (0: none yet)"},
            "source": {"type": ["string", "null"], "enum": ["keyboard", "gamepad", "webxr", "script", null]},
            "arms": {"type": "array", "items": {"type": "object", "properties": {
                "mode": {"enum": ["rate", "target"]},
                "vel": {"type": "array"}, "ang": {"type": "array"}, "closure": {"type": "number"},
                "pos": {"type": "array"}, "quat": {"type": "array"}, "hand": {"type": "array"}
            }}}
        },
        "required": ["step", "seq", "arms"]
    })
}
