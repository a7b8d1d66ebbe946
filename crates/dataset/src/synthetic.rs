//! Deterministic synthetic trajectories with the real layout of a task (every obs and action
//! dimension, frames, every shape kind in the scene): input for tests, fixtures and benchmarks
//! that must not depend on the simulator.

use dexfly_core::layout::{ARM_JOINTS, HAND_ACTUATORS, HAND_JOINTS};
use dexfly_core::{
    Action, ArmAction, ArmProprio, EnvId, FORMAT_VERSION, Layout, ObjectId, ObjectState,
    Observation, Pose, PoseId, Scenario, SceneObject, SegmentFrame, Shape, Source, Step, Subtask,
    Task, Trajectory, TrajectoryMeta,
};

use crate::WORLD_FRAME;

const CONTROL_HZ: f32 = 20.0;

/// Rotation by `angle` about z: a unit quaternion for any angle.
fn yaw(angle: f32) -> [f32; 4] {
    [0.0, 0.0, (angle / 2.0).sin(), (angle / 2.0).cos()]
}

fn pose(pos: [f32; 3], angle: f32) -> Pose {
    Pose {
        pos,
        quat: yaw(angle),
    }
}

fn hull_points(radius: f32, height: f32) -> Vec<[f32; 3]> {
    // A hexagonal prism, slightly wider at the top: a bowl-like convex hull.
    let mut pts = Vec::new();
    for k in 0..6 {
        let a = k as f32 * std::f32::consts::TAU / 6.0;
        pts.push([radius * 0.7 * a.cos(), radius * 0.7 * a.sin(), 0.0]);
        pts.push([radius * a.cos(), radius * a.sin(), height]);
    }
    pts
}

fn object_shapes(task: Task) -> Vec<(&'static str, Shape, [f32; 4])> {
    match task {
        Task::Grasp => vec![(
            "object",
            Shape::ConvexHull {
                points: hull_points(0.04, 0.12),
            },
            [0.9, 0.6, 0.1, 1.0],
        )],
        Task::Pour => vec![
            (
                "cup",
                Shape::Cylinder {
                    radius: 0.035,
                    half_height: 0.05,
                },
                [0.2, 0.5, 0.9, 1.0],
            ),
            (
                "bowl",
                Shape::ConvexHull {
                    points: hull_points(0.08, 0.05),
                },
                [0.8, 0.8, 0.8, 1.0],
            ),
        ],
        Task::Lift => vec![(
            "object",
            Shape::Cuboid {
                half_extents: [0.15, 0.1, 0.075],
            },
            [0.6, 0.4, 0.2, 1.0],
        )],
        Task::Handover => {
            vec![(
                "object",
                Shape::Sphere { radius: 0.04 },
                [0.9, 0.2, 0.2, 1.0],
            )]
        }
    }
}

/// A `steps`-step (at least 1) successful trajectory of `task`, identical on every call.
pub fn synthetic_trajectory(task: Task, steps: u32) -> Trajectory {
    let steps = steps.max(1);
    let layout = Layout::of(task);
    let robot = task.robot();

    let mut frame_names = Vec::new();
    let mut scene = vec![SceneObject {
        name: "table".into(),
        frame: WORLD_FRAME.into(),
        local: Pose::from_pos([0.5, 0.0, -0.02]),
        shape: Shape::Cuboid {
            half_extents: [0.6, 0.8, 0.02],
        },
        color: [0.55, 0.4, 0.3, 1.0],
    }];
    for arm in robot.arms() {
        for k in 0..ARM_JOINTS {
            let name = format!("{arm}_link{k}");
            scene.push(SceneObject {
                name: format!("{name}_geom"),
                frame: name.clone(),
                local: Pose::IDENTITY,
                shape: Shape::Capsule {
                    radius: 0.05,
                    half_height: 0.08,
                },
                color: [0.9, 0.9, 0.9, 1.0],
            });
            frame_names.push(name);
        }
        let palm = format!("{arm}_palm");
        scene.push(SceneObject {
            name: format!("{palm}_geom"),
            frame: palm.clone(),
            local: Pose::from_pos([0.0, 0.0, 0.02]),
            shape: Shape::Cuboid {
                half_extents: [0.045, 0.01, 0.05],
            },
            color: [0.2, 0.2, 0.2, 1.0],
        });
        frame_names.push(palm);
    }
    for (name, shape, color) in object_shapes(task) {
        scene.push(SceneObject {
            name: format!("{name}_geom"),
            frame: name.into(),
            local: Pose::IDENTITY,
            shape,
            color,
        });
        frame_names.push(name.into());
    }

    let object_pose = pose([0.55, -0.1, 0.06], 0.3);
    let n = steps as usize;
    let third = steps / 3;
    let subtasks = [
        ("approach", 0, third, SegmentFrame::Object),
        ("grasp", third, 2 * third, SegmentFrame::Object),
        ("lift", 2 * third, steps, SegmentFrame::World),
    ]
    .into_iter()
    .map(|(name, start, end, frame)| Subtask {
        arm: robot.arms()[0],
        name: name.into(),
        start,
        end,
        frame,
    })
    .collect();
    let meta = TrajectoryMeta {
        format_version: FORMAT_VERSION,
        task,
        robot,
        scenario: Scenario {
            task,
            object_id: ObjectId::parse(match task {
                Task::Pour => "blue_cup",
                Task::Lift => "cardboard_box",
                _ => "mustard_bottle",
            })
            .expect("literal ids are valid"),
            env_id: EnvId(3),
            pose_id: PoseId(7),
            object_pose,
            target_pose: (task == Task::Pour).then(|| pose([0.4, 0.2, 0.03], 0.0)),
        },
        source: Source::Augmented,
        iteration: 1,
        config_hash: "5f3a9c0d1e2b4a68".into(),
        sim_seed: 42,
        success: true,
        length: steps,
        control_hz: CONTROL_HZ,
        physics_hz: 240.0,
        subtasks,
        parent: Some("a1b2c3d4".into()),
        generator: concat!("dexfly-dataset/", env!("CARGO_PKG_VERSION"), " synthetic").into(),
        frame_names: frame_names.clone(),
        scene,
        object_source: None,
    };

    let steps_vec = (0..n)
        .map(|i| {
            let s = i as f32 / n as f32;
            let wave = |phase: f32| (s * std::f32::consts::TAU + phase).sin();
            let objects = (0..layout.num_objects)
                .map(|k| ObjectState {
                    pose: pose(
                        [
                            0.55 - 0.1 * k as f32,
                            -0.1 + 0.05 * wave(k as f32),
                            0.06 + 0.2 * s,
                        ],
                        0.3 + s,
                    ),
                    lin_vel: [0.01 * wave(1.0), 0.0, 0.2 / n as f32],
                    ang_vel: [0.0, 0.0, 0.05 * wave(2.0)],
                })
                .collect();
            let arms = (0..layout.arms.len())
                .map(|a| {
                    let q = |j: usize| 0.5 * wave(j as f32 * 0.37 + a as f32);
                    ArmProprio {
                        joint_pos: (0..ARM_JOINTS + HAND_JOINTS).map(q).collect(),
                        joint_vel: (0..ARM_JOINTS + HAND_JOINTS)
                            .map(|j| 0.1 * q(j + 3))
                            .collect(),
                        ee: pose(
                            [0.4 + 0.1 * s, 0.2 - 0.4 * a as f32, 0.3 + 0.05 * wave(0.5)],
                            s,
                        ),
                    }
                })
                .collect();
            let action = Action {
                arms: (0..layout.arms.len())
                    .map(|a| ArmAction {
                        ee_target: pose([0.41 + 0.1 * s, 0.2 - 0.4 * a as f32, 0.3], s + 0.01),
                        hand: std::array::from_fn::<f32, HAND_ACTUATORS, _>(|h| {
                            (0.5 + 0.5 * wave(h as f32)).clamp(0.0, 1.0)
                        }),
                    })
                    .collect(),
            };
            let frames = (0..frame_names.len())
                .map(|f| {
                    pose(
                        [0.1 * f as f32, 0.02 * wave(f as f32), 0.5 + 0.01 * f as f32],
                        s + f as f32 * 0.1,
                    )
                })
                .collect();
            Step {
                t: i as f32 / CONTROL_HZ,
                obs: Observation { objects, arms },
                action,
                reward: s - 0.5,
                success: (i + 1) * 10 > n * 9,
                frames,
            }
        })
        .collect();
    Trajectory {
        meta,
        steps: steps_vec,
    }
}
