//! The renderer on the bundled seeds: environments look different, frames are deterministic for
//! any thread count, depth is metric, and bad requests are errors.

use std::path::PathBuf;

use dexfly_core::{Lighting, Look, Pose, Task, Texture, Trajectory};
use dexfly_render::{CameraCatalog, Frame, RenderOptions, Scene, render};

fn seed(task: Task) -> Trajectory {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/seeds")
        .join(format!("{}.mcap", task.as_str()));
    dexfly_dataset::read_trajectory(path).unwrap()
}

fn looks() -> Vec<Look> {
    let json: serde_json::Value =
        serde_json::from_str(include_str!("../../../assets/environments.json")).unwrap();
    json["environments"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| serde_json::from_value(e["look"].clone()).unwrap())
        .collect()
}

fn frame(
    traj: &Trajectory,
    step: usize,
    look: &Look,
    camera: &str,
    env: u32,
    opts: RenderOptions,
) -> Frame {
    let scene = Scene::new(&traj.meta.scene, &traj.meta.frame_names).unwrap();
    let cam = CameraCatalog::bundled()
        .camera(traj.meta.task, camera, dexfly_core::EnvId(env), 224)
        .unwrap();
    render(&scene, &traj.steps[step].frames, look, &cam, &opts).unwrap()
}

fn mean_abs_diff(a: &Frame, b: &Frame) -> f64 {
    let s: u64 = a
        .rgb
        .iter()
        .zip(&b.rgb)
        .map(|(x, y)| u64::from(x.abs_diff(*y)))
        .sum();
    s as f64 / a.rgb.len() as f64
}

#[test]
fn two_environments_give_clearly_different_images_of_the_same_state() {
    let traj = seed(Task::Grasp);
    let looks = looks();
    let a = frame(&traj, 0, &looks[0], "front", 0, RenderOptions::default());
    let b = frame(&traj, 0, &looks[6], "front", 0, RenderOptions::default());
    let d = mean_abs_diff(&a, &b);
    assert!(d > 20.0, "mean |Δ| per channel only {d:.1}");
    // The same look and camera jitter: identical.
    let a2 = frame(&traj, 0, &looks[0], "front", 0, RenderOptions::default());
    assert_eq!(a, a2);
}

#[test]
fn frames_are_identical_for_any_thread_count_and_antialiasing_is_deterministic() {
    let traj = seed(Task::Lift);
    let look = looks()[3];
    for aa in [1, 2] {
        let one = frame(
            &traj,
            10,
            &look,
            "top",
            3,
            RenderOptions {
                threads: 1,
                antialias: aa,
            },
        );
        for threads in [2, 3, 7] {
            let many = frame(
                &traj,
                10,
                &look,
                "top",
                3,
                RenderOptions {
                    threads,
                    antialias: aa,
                },
            );
            assert!(one == many, "aa {aa}: {threads} threads differ");
        }
    }
}

#[test]
fn frames_drawn_in_turn_on_one_thread_equal_fresh_ones() {
    // The renderer reuses texture look-ups of earlier images drawn on the same thread (a camera
    // that stays put sees the same table and background): a textured look (environment 1),
    // the fixed camera interleaved with a moving one and with supersampling, against each image
    // drawn alone on a fresh thread.
    let traj = seed(Task::Pour);
    let look = looks()[1];
    let runs = [("front", 1), ("wrist", 1), ("front", 2)];
    let opts = |aa| RenderOptions {
        threads: 1,
        antialias: aa,
    };
    let steps = [0, 1, 2, traj.steps.len() / 2, traj.steps.len() - 1];
    let mut warm = Vec::new();
    for &s in &steps {
        for &(cam, aa) in &runs {
            warm.push(frame(&traj, s, &look, cam, 1, opts(aa)));
        }
    }
    let mut k = 0;
    for &s in &steps {
        for &(cam, aa) in &runs {
            let traj = traj.clone();
            let fresh = std::thread::spawn(move || frame(&traj, s, &look, cam, 1, opts(aa)))
                .join()
                .unwrap();
            assert!(warm[k] == fresh, "step {s}, {cam}, aa {aa}");
            k += 1;
        }
    }
}

#[test]
fn the_scene_fills_the_image_and_depth_is_metric() {
    let traj = seed(Task::Grasp);
    let f = frame(&traj, 0, &looks()[0], "front", 0, RenderOptions::default());
    let hit = f.depth.iter().filter(|d| **d > 0.0).count();
    // The table and robot cover most of a front view, and the background shows above them.
    assert!(
        hit > f.depth.len() / 3 && hit < f.depth.len(),
        "{hit} of {} pixels hit",
        f.depth.len()
    );
    // The image centre looks at the table near (0.45, 0, 0.8): about 1.0 m from the camera.
    let centre = f.depth[(112 * 224 + 112) as usize];
    assert!((0.8..1.3).contains(&centre), "centre depth {centre}");
    assert!(f.depth.iter().all(|d| d.is_finite() && *d >= 0.0));
}

#[test]
fn the_camera_jitter_moves_the_image_a_little() {
    let traj = seed(Task::Grasp);
    let look = looks()[0];
    let a = frame(&traj, 0, &look, "front", 0, RenderOptions::default());
    let b = frame(&traj, 0, &look, "front", 1, RenderOptions::default());
    let d = mean_abs_diff(&a, &b);
    assert!(d > 0.2 && d < 20.0, "jitter changed the image by {d:.2}");
}

#[test]
fn bad_requests_are_errors() {
    let traj = seed(Task::Grasp);
    let cams = CameraCatalog::bundled();
    assert!(
        cams.camera(Task::Grasp, "top_secret", dexfly_core::EnvId(0), 224)
            .is_err()
    );
    assert!(
        cams.camera(Task::Grasp, "front", dexfly_core::EnvId(0), 0)
            .is_err()
    );
    let scene = Scene::new(&traj.meta.scene, &traj.meta.frame_names).unwrap();
    let cam = cams
        .camera(Task::Grasp, "front", dexfly_core::EnvId(0), 32)
        .unwrap();
    let look = Look {
        table_color: [0.5; 4],
        table_texture: Texture::Plain,
        background_color: [0.5; 4],
        background_texture: Texture::Plain,
        lighting: Lighting {
            direction: [0.0, 0.0, -1.0],
            intensity: 1.0,
            color: [1.0; 3],
        },
        ambient: 0.3,
    };
    let err = render(
        &scene,
        &[Pose::IDENTITY],
        &look,
        &cam,
        &RenderOptions::default(),
    )
    .unwrap_err();
    assert!(err.to_string().contains("frame poses"), "{err}");
    let opts = RenderOptions {
        threads: 1,
        antialias: 9,
    };
    assert!(render(&scene, &traj.steps[0].frames, &look, &cam, &opts).is_err());
}

#[test]
fn every_task_default_camera_sees_the_object() {
    for task in Task::ALL {
        let traj = seed(task);
        let look = looks()[0];
        let base = frame(
            &traj,
            0,
            &look,
            CameraCatalog::bundled().names(task)[0],
            0,
            RenderOptions::default(),
        );
        // Move the object far away: the image must change, so the object was in view.
        let mut moved = traj.clone();
        // The manipulated object's frame: `object`, or the cup in pour.
        let obj = moved
            .meta
            .frame_names
            .iter()
            .position(|n| n == "object" || n == "cup")
            .unwrap();
        moved.steps[0].frames[obj] = Pose::from_pos([0.0, 0.0, -10.0]);
        let gone = frame(
            &moved,
            0,
            &look,
            CameraCatalog::bundled().names(task)[0],
            0,
            RenderOptions::default(),
        );
        let changed = base
            .rgb
            .chunks(3)
            .zip(gone.rgb.chunks(3))
            .filter(|(a, b)| a != b)
            .count();
        // 50 pixels: about 7 × 7 at 224², the size of the handover object seen from the head.
        assert!(
            changed > 50,
            "{task:?}: the object covers only {changed} pixels"
        );
    }
}
