//! Development probe: run a task's scripted seed and print how it goes, step by step.
//! `cargo run --release -p dexfly-sim --example probe -- grasp [object]`
use dexfly_core::{EnvId, ObjectId, PoseId, Task};
use dexfly_sim::catalog::Catalog;
use dexfly_sim::episode::Controller;
use dexfly_sim::seed::script_for;
use dexfly_sim::world::{SimConfig, SimWorld};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let task: Task = args
        .get(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(Task::Grasp);
    let cat = Catalog::bundled()?;
    let obj = match args.get(2).filter(|s| !s.is_empty()) {
        Some(o) => ObjectId::parse(o)?,
        None => cat.seed_object(task).id.clone(),
    };
    let every: u32 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(5);
    let sc = dexfly_sim::tasks::scenario(&cat, task, &obj, EnvId(0), PoseId(0))?;
    let mut w = SimWorld::new(&cat, &sc, 0, SimConfig::default())?;
    let mut s = script_for(&w);
    let t0 = std::time::Instant::now();
    let mut k = 0;
    while let Some(a) = s.act(&w.observe(), k) {
        let (r, ok) = w.step(&a)?;
        if k % every == 0 || ok {
            let o = w.object_pose(0).translation;
            let errs: Vec<String> = (0..w.rigs.len())
                .map(|i| {
                    let p = w.palm_pose(i);
                    let t = &a.arms[i].ee_target;
                    let dp = ((p.translation.x - t.pos[0]).powi(2)
                        + (p.translation.y - t.pos[1]).powi(2)
                        + (p.translation.z - t.pos[2]).powi(2))
                    .sqrt();
                    format!("palm{i} err {:.3} contacts {}", dp, w.hand_contacts(i, 0))
                })
                .collect();
            println!(
                "step {k:3} obj ({:.3},{:.3},{:.3}) dz {:.3} r {r:.2} ok {ok} | {}",
                o.x,
                o.y,
                o.z,
                o.z - w.state.z_start,
                errs.join(" | ")
            );
        }
        if std::env::var("PROBE_HAND").is_ok() && k % every == 0 {
            let q = w.arm_joint_positions(0);
            let o = w.object_pose(0);
            let tips: Vec<String> = w
                .fingertips(0)
                .iter()
                .map(|t| {
                    let l = o.inverse_transform_point(*t);
                    format!("({:.3},{:.3},{:.3})", l.x, l.y, l.z)
                })
                .collect();
            let palm = o.inverse_transform_point(w.palm_pose(0).translation);
            println!(
                "    arm {:?}\n    hand {:?}\n    tips(obj frame) {} palm {:.3},{:.3},{:.3}",
                &q[..7]
                    .iter()
                    .map(|v| (v * 100.0).round() / 100.0)
                    .collect::<Vec<_>>(),
                &q[7..]
                    .iter()
                    .map(|v| (v * 100.0).round() / 100.0)
                    .collect::<Vec<_>>(),
                tips.join(" "),
                palm.x,
                palm.y,
                palm.z
            );
        }
        if ok {
            break;
        }
        k += 1;
    }
    println!("wall {:.2}s for {} steps", t0.elapsed().as_secs_f64(), k);
    Ok(())
}
