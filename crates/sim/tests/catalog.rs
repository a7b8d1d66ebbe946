//! The bundled catalogs: they load, hold what the paper's setup needs, order objects and poses
//! for the curriculum, and every object rests still on every environment's table.

use std::collections::BTreeSet;
use std::time::Instant;

use dexfly_core::{ObjectId, Pose, PoseId, Task};
use dexfly_sim::catalog::{Catalog, Category, EnvironmentSpec, ObjectSpec};
use dexfly_sim::custom::{RestCheck, rest_check};

fn catalog() -> Catalog {
    Catalog::bundled().expect("bundled catalog")
}

fn id(s: &str) -> ObjectId {
    ObjectId::parse(s).unwrap()
}

#[test]
fn loads_from_the_assets_folder_like_the_bundled_copy() {
    let dir = format!(
        "{}/../../assets",
        std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR")
    );
    let loaded = Catalog::load(dir).unwrap();
    let bundled = catalog();
    assert_eq!(loaded.objects(), bundled.objects());
    assert_eq!(loaded.environments(), bundled.environments());
    for task in Task::ALL {
        assert_eq!(loaded.pose_set(task), bundled.pose_set(task));
    }
    let err = Catalog::load("/nonexistent").unwrap_err().to_string();
    assert!(
        err.contains("cannot read") && err.contains("objects.json"),
        "{err}"
    );
}

#[test]
fn holds_the_papers_objects_and_environments() {
    let c = catalog();
    assert!(c.objects().len() >= 80, "{} objects", c.objects().len());
    assert!(c.categories().len() >= 8, "{:?}", c.categories());
    assert_eq!(c.categories(), Category::ALL.to_vec());
    assert_eq!(c.environments().len(), 12);
    for name in [
        "tennis_ball",
        "bowling_ball",
        "coke_can",
        "eggplant",
        "water_bottle",
        "cube",
        "box",
    ] {
        c.object(&id(name)).unwrap_or_else(|e| panic!("{e}"));
    }
    assert_eq!(c.seed_object(Task::Grasp).id, id("cube"));
    assert_eq!(c.seed_object(Task::Pour).id, id("cup"));
    assert_eq!(c.seed_object(Task::Lift).id, id("box"));
    assert_eq!(c.seed_bowl().id, id("bowl"));
    assert!(c.pour_targets().len() >= 2);
    for task in Task::ALL {
        // Enough objects for the paper's largest T_O(i) sets.
        assert!(
            c.objects_for(task).len() >= 12,
            "{task}: {}",
            c.objects_for(task).len()
        );
    }
}

#[test]
fn sizes_and_masses_suit_the_hands() {
    let c = catalog();
    for task in [Task::Grasp, Task::Handover] {
        for o in c.objects_for(task) {
            // The bowling ball is in the set to be failed on (paper, Table "varying shape").
            if o.id.as_str() == "bowling_ball" {
                continue;
            }
            let w = o.grip_width_m();
            assert!((0.03..=0.10).contains(&w), "{}: grip width {w} m", o.id);
            assert!(o.mass_kg() <= 1.5, "{}: {} kg", o.id, o.mass_kg());
        }
    }
    for o in c.objects_for(Task::Pour) {
        let cup = o.geometry.container().expect("pour sources are cups");
        assert!(
            (0.035..=0.045).contains(&cup.radius) && (0.08..=0.12).contains(&cup.height),
            "{}",
            o.id
        );
    }
    for o in c.objects_for(Task::Lift) {
        assert!(
            (0.18..=0.42).contains(&o.size_m),
            "{}: {} m",
            o.id,
            o.size_m
        );
    }
    // The paper's mass study: the 30×20×15 cm box at 0.1, 1, 10 and 50 kg.
    for (name, kg) in [
        ("box_0p1kg", 0.1),
        ("box", 1.0),
        ("box_10kg", 10.0),
        ("box_50kg", 50.0),
    ] {
        let o = c.object(&id(name)).unwrap();
        assert_eq!(o.geometry.extents(), [0.3, 0.2, 0.15], "{name}");
        assert!(
            (o.mass_kg() - kg).abs() < 1e-3 * kg,
            "{name}: {}",
            o.mass_kg()
        );
    }
}

#[test]
fn similarity_puts_the_seed_category_first_and_is_deterministic() {
    let c = catalog();
    for task in Task::ALL {
        let seed = c.seed_object(task);
        let order = c.objects_by_similarity(task, &seed.id).unwrap();
        assert_eq!(order.len(), c.objects_for(task).len());
        assert_eq!(
            order[0].id, seed.id,
            "{task}: the seed is most similar to itself"
        );
        let same = order
            .iter()
            .take_while(|o| o.category == seed.category)
            .count();
        assert!(
            order[same..].iter().all(|o| o.category != seed.category),
            "{task}: category not contiguous"
        );
        let sizes: Vec<f32> = order[..same]
            .iter()
            .map(|o| (o.size_m / seed.size_m).ln().abs())
            .collect();
        assert!(
            sizes.windows(2).all(|w| w[0] <= w[1]),
            "{task}: same category not by size"
        );
        let again: Vec<&ObjectId> = c
            .objects_by_similarity(task, &seed.id)
            .unwrap()
            .iter()
            .map(|o| &o.id)
            .collect();
        assert_eq!(again, order.iter().map(|o| &o.id).collect::<Vec<_>>());
    }
    // From a tennis ball the grasp curriculum meets every other ball first, however big; then
    // round things of similar size before boxes of similar size.
    let order = c
        .objects_by_similarity(Task::Grasp, &id("tennis_ball"))
        .unwrap();
    let pos = |name: &str| order.iter().position(|o| o.id.as_str() == name).unwrap();
    assert!(pos("baseball") < pos("bowling_ball"));
    assert!(pos("bowling_ball") < pos("kiwi"), "same category first");
    assert!(pos("kiwi") < pos("cube") && pos("soup_can") < pos("wooden_block"));
    assert!(
        c.objects_by_similarity(Task::Grasp, &id("no_such_thing"))
            .is_err()
    );
}

#[test]
fn pose_sets_run_near_to_far_from_the_seed_pose() {
    let c = catalog();
    for task in Task::ALL {
        let set = c.pose_set(task);
        let min = if task.robot().arms().len() == 1 {
            20
        } else {
            12
        };
        assert!(set.len() >= min, "{task}: {} poses", set.len());
        assert_eq!(
            (set[0].id, set[0].dx, set[0].dy, set[0].dyaw),
            (PoseId(0), 0.0, 0.0, 0.0)
        );
        let ids: BTreeSet<_> = set.iter().map(|p| p.id).collect();
        assert_eq!(ids.len(), set.len(), "{task}: duplicate ids");
        assert!(
            set.iter()
                .enumerate()
                .all(|(i, p)| p.id == PoseId(i as u32))
        );
        assert!(
            set.windows(2).all(|w| w[0].distance() <= w[1].distance()),
            "{task}: not near → far"
        );
        assert!(
            set.iter().all(|p| p.dx.hypot(p.dy) <= 0.15 + 1e-6),
            "{task}: beyond reach"
        );
        let last = set.last().unwrap();
        assert_eq!(c.pose(task, last.id).unwrap(), *last);
        assert!(c.pose(task, PoseId(set.len() as u32)).is_err());
        // Pose 0 leaves the seed placement unchanged.
        let base = Pose {
            pos: [0.5, 0.0, 0.8],
            quat: [0.0, 0.0, 0.3826834, 0.9238795],
        };
        let (dt, da) = set[0].apply(&base).distance(&base);
        assert!(dt < 1e-6 && da < 1e-3);
    }
}

/// The drop test uploaded objects get (`dexfly_sim::custom::rest_check`): the catalog's own
/// objects must pass it on every table.
fn settle(spec: &ObjectSpec, env: &EnvironmentSpec) -> RestCheck {
    rest_check(spec, env).unwrap()
}

#[test]
fn every_object_rests_still_on_every_table() {
    let c = catalog();
    let started = Instant::now();
    let pairs: Vec<(&ObjectSpec, &EnvironmentSpec)> = c
        .environments()
        .iter()
        .flat_map(|e| c.objects().iter().map(move |o| (o, e)))
        .collect();
    assert_eq!(pairs.len(), c.objects().len() * c.environments().len());
    // One fresh world per (object, env) pair, split over two threads for the two cores.
    let settled: Vec<RestCheck> = std::thread::scope(|s| {
        let workers: Vec<_> = pairs
            .chunks(pairs.len().div_ceil(2))
            .map(|chunk| {
                s.spawn(move || chunk.iter().map(|(o, e)| settle(o, e)).collect::<Vec<_>>())
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().unwrap())
            .collect()
    });
    let mut failures = Vec::new();
    let mut worst = [0.0f32; 4];
    for ((o, e), s) in pairs.iter().zip(&settled) {
        let values = [s.horizontal_m, s.vertical_m, s.angle_deg, s.speed_m_s];
        for (w, v) in worst.iter_mut().zip(values) {
            *w = w.max(v);
        }
        if !s.rests {
            failures.push(format!(
                "{} in env {}: moved {:.4} m sideways, {:.4} m vertically, turned {:.2}°, \
                 speed {:.4} m/s",
                o.id, e.id.0, s.horizontal_m, s.vertical_m, s.angle_deg, s.speed_m_s
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} unstable:\n{}",
        failures.len(),
        failures.join("\n")
    );
    eprintln!(
        "{} (object, env) pairs settled in {:.2} s; worst: {:.2} mm sideways, {:.2} mm \
         vertically, {:.3}°, {:.4} m/s",
        pairs.len(),
        started.elapsed().as_secs_f32(),
        worst[0] * 1e3,
        worst[1] * 1e3,
        worst[2],
        worst[3]
    );
}
