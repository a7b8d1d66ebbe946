//! Development probe for pour robustness: run the scripted pour in many scenarios (environments ×
//! poses × sim seeds) and print, per run, whether it succeeded, when, how far the cup slipped in
//! the hand, and where the balls ended.
//! `cargo run -p dexfly-sim --example pour_probe -- [envs] [poses] [seeds] [object]`
//!
//! Environment knobs: `PROBE_TRACE` prints the slip, hand joints and contacts step by step (and
//! which links touch what at the end of the grasp); `PROBE_SCRIPT` replaces the seed's script by
//! the same pour with its numbers from `GAP GX GZ THUMB THUMB_P CLOSE_STEPS HOLD LIFT LIFT_STEPS
//! CARRY_X CARRY_Y CARRY_DZ MOVE_STEPS TILT TILT_STEPS POUR_HOLD`; `FT FS FD TF` override the
//! finger gains and `CUP_FRICTION CUP_MASS` the seed cup.
use dexfly_core::{EnvId, ObjectId, PoseId, Task};
use dexfly_sim::catalog::Catalog;
use dexfly_sim::episode::Controller;
use dexfly_sim::robot::pose_error;
use dexfly_sim::seed::{Keyframe, Script, script_for};
use dexfly_sim::world::{SimConfig, SimWorld};
use rapier3d::math::{Pose as RPose, Rotation, Vector};

fn env_f(name: &str, d: f32) -> f32 {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(d)
}

/// The pour script with its knobs from environment variables (defaults: the seed's), when
/// `PROBE_SCRIPT` is set.
fn custom_script(w: &SimWorld) -> Script {
    use dexfly_core::SegmentFrame::{Object, Target, World};
    let spec = w.objects[0].spec.as_ref().unwrap();
    let (lo, hi) = spec.geometry.aabb();
    let half_y = 0.5 * (hi[1] - lo[1]);
    let cz = 0.5 * (hi[2] + lo[2]) + env_f("GZ", 0.0);
    let x = Vector::X;
    let z = Vector::Y;
    let r = Rotation::from_mat3(&rapier3d::math::Matrix::from_cols(x, z.cross(x), z));
    let back = half_y + 0.012 + env_f("GAP", 0.004);
    let gx = env_f("GX", -0.01);
    let bowl_rim = w.objects[1].spec.as_ref().unwrap().geometry.extents()[2];
    let carry = cz + bowl_rim + env_f("CARRY_DZ", 0.05);
    let closed = [
        env_f("THUMB", 0.6),
        env_f("THUMB_P", 1.0),
        1.0,
        1.0,
        1.0,
        1.0,
    ];
    let open = [0.0; 6];
    let st = |n: &str, d: f32| env_f(n, d) as u32;
    let k = |name, frame, t: [f32; 3], rot, hand, steps| Keyframe {
        name,
        frame,
        pose: RPose::from_parts(Vector::new(t[0], t[1], t[2]), rot),
        hand,
        steps,
        pivot: [0.0; 3],
    };
    let tilt = Rotation::from_axis_angle(Vector::Y, env_f("TILT", 120.0).to_radians());
    let mut kfs = vec![
        k("approach", Object, [gx, -back - 0.08, cz], r, open, 30),
        k("approach", Object, [gx, -back, cz], r, open, 20),
        k(
            "grasp",
            Object,
            [gx, -back, cz],
            r,
            closed,
            st("CLOSE_STEPS", 24.0),
        ),
    ];
    if st("HOLD", 0.0) > 0 {
        kfs.push(k(
            "grasp",
            Object,
            [gx, -back, cz],
            r,
            closed,
            st("HOLD", 0.0),
        ));
    }
    kfs.push(k(
        "lift",
        World,
        [0.0, 0.0, env_f("LIFT", 0.10)],
        Rotation::IDENTITY,
        closed,
        st("LIFT_STEPS", 20.0),
    ));
    kfs.push(k(
        "move",
        Target,
        [
            env_f("CARRY_X", -0.07),
            -back + env_f("CARRY_Y", 0.0),
            carry,
        ],
        r,
        closed,
        st("MOVE_STEPS", 30.0),
    ));
    kfs.push(Keyframe {
        pivot: [0.0, 0.0, back],
        ..k(
            "pour",
            World,
            [0.0; 3],
            tilt,
            closed,
            st("TILT_STEPS", 30.0),
        )
    });
    kfs.push(k(
        "pour",
        World,
        [0.0; 3],
        Rotation::IDENTITY,
        closed,
        st("POUR_HOLD", 40.0),
    ));
    Script::new(w, vec![kfs])
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let num = |i: usize, d: u32| args.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let (envs, poses, seeds) = (num(1, 12), num(2, 1), num(3, 1));
    let mut objects: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../assets/objects.json"
    ))?)?;
    for o in objects["objects"].as_array_mut().unwrap() {
        if o["id"] == "cup" {
            if let Ok(f) = std::env::var("CUP_FRICTION") {
                o["friction"] = f.parse::<f64>()?.into();
            }
            if let Ok(m) = std::env::var("CUP_MASS") {
                o["mass_kg"] = m.parse::<f64>()?.into();
            }
        }
    }
    let cat = Catalog::from_json(
        &objects.to_string(),
        &std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../assets/environments.json"
        ))?,
        &std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../assets/poses.json"
        ))?,
    )?;
    let mut cfg = SimConfig::default();
    let g = &mut cfg.gains;
    g.finger_max_torque = env_f("FT", g.finger_max_torque);
    g.finger_stiffness = env_f("FS", g.finger_stiffness);
    g.finger_damping = env_f("FD", g.finger_damping);
    g.thumb_factor = env_f("TF", g.thumb_factor);
    let obj = match args.get(4).filter(|s| !s.is_empty()) {
        Some(o) => ObjectId::parse(o)?,
        None => cat.seed_object(Task::Pour).id.clone(),
    };
    let trace = std::env::var("PROBE_TRACE").is_ok();
    let t0 = std::time::Instant::now();
    let (mut n, mut ok_n) = (0, 0);
    for e in 0..envs {
        for p in 0..poses {
            for s in 0..seeds {
                let sc = dexfly_sim::tasks::scenario(&cat, Task::Pour, &obj, EnvId(e), PoseId(p))?;
                let mut w = SimWorld::new(&cat, &sc, u64::from(s), cfg)?;
                let mut script = if std::env::var("PROBE_SCRIPT").is_ok() {
                    custom_script(&w)
                } else {
                    script_for(&w)
                };
                let subs = script.subtasks(&w);
                let grasp_end = subs.iter().find(|x| x.name == "grasp").map_or(0, |x| x.end);
                let mut first_ok = None;
                let mut rel0 = None;
                let mut slip = (0.0f32, 0.0f32);
                let mut k = 0;
                while let Some(a) = script.act(&w.observe(), k) {
                    let (_, ok) = w.step(&a)?;
                    if ok && first_ok.is_none() {
                        first_ok = Some(k);
                    }
                    let rel = w.palm_pose(0).inverse() * w.object_pose(0);
                    if trace && k + 1 == grasp_end {
                        let rig = &w.rigs[0];
                        for (bi, b) in rig.bodies.iter().enumerate().skip(7) {
                            for c in w.pw.bodies[*b].colliders() {
                                for pair in w.pw.narrow_phase.contact_pairs_with(*c) {
                                    if !pair.has_any_active_contact() {
                                        continue;
                                    }
                                    let other = if pair.collider1 == *c {
                                        pair.collider2
                                    } else {
                                        pair.collider1
                                    };
                                    let what = if w.objects[0].colliders.contains(&other) {
                                        "cup".to_string()
                                    } else if w.objects[1].colliders.contains(&other) {
                                        "bowl".to_string()
                                    } else if other == w.table {
                                        "table".to_string()
                                    } else {
                                        format!("{other:?}")
                                    };
                                    println!(
                                        "  step {k} link {} touches {what}",
                                        rig.frame_names[bi]
                                    );
                                }
                            }
                        }
                    }
                    if k + 1 == grasp_end {
                        rel0 = Some(rel);
                    }
                    if let Some(r0) = rel0 {
                        let (dp, da) = pose_error(&r0, &rel);
                        slip = (slip.0.max(dp), slip.1.max(da));
                        if trace && (k % 5 == 0 || k < grasp_end + 12) {
                            let up = w.object_pose(0).rotation * rapier3d::math::Vector::Z;
                            let name = subs
                                .iter()
                                .find(|x| x.start <= k && k < x.end)
                                .map_or("-", |x| x.name.as_str());
                            let d = rel.translation - r0.translation;
                            let q = w.arm_joint_positions(0);
                            println!(
                                "  step {k:3} {name:8} d palm ({:.1},{:.1},{:.1}) cm hand {:?}",
                                d.x * 100.0,
                                d.y * 100.0,
                                d.z * 100.0,
                                q[7..]
                                    .iter()
                                    .map(|v| (v * 100.0).round() / 100.0)
                                    .collect::<Vec<_>>()
                            );
                            println!(
                                "  step {k:3} {name:8} slip {:.1} cm {:4.1} deg contacts {} cup tilt {:3.0} deg",
                                dp * 100.0,
                                da.to_degrees(),
                                w.hand_contacts(0, 0),
                                up.z.clamp(-1.0, 1.0).acos().to_degrees()
                            );
                        }
                    }
                    k += 1;
                }
                let bowl = w.object_pose(1).translation;
                let balls: Vec<String> = w
                    .balls
                    .iter()
                    .map(|b| {
                        let bp = w.pw.bodies[b.body].translation();
                        let dh = ((bp.x - bowl.x).powi(2) + (bp.y - bowl.y).powi(2)).sqrt();
                        format!("{:.0}/{:.0}", dh * 100.0, (bp.z - w.table_z) * 100.0)
                    })
                    .collect();
                let cup = w.object_pose(0).translation;
                n += 1;
                ok_n += usize::from(first_ok.is_some());
                println!(
                    "env {e:2} pose {p:2} seed {s} ok {:5} at {:>4} slip {:.1} cm {:4.1} deg cup z {:.2} balls dh/z cm {}",
                    first_ok.is_some(),
                    first_ok.map_or("-".into(), |k| k.to_string()),
                    slip.0 * 100.0,
                    slip.1.to_degrees(),
                    cup.z - w.table_z,
                    balls.join(" ")
                );
            }
        }
    }
    println!("{ok_n}/{n} succeeded, {:.1} s", t0.elapsed().as_secs_f64());
    Ok(())
}
