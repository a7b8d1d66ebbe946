//! Record a task's scripted seed and write it as MCAP: the same library calls as
//! `dexfly seed --task <task> --out <file>` (sim seed 0), without building the CLI (no libtorch).
//! Then read the file back and replay it, as `dexfly replay <file>` does.
//! `cargo run -p dexfly-augment --example seed_file -- pour assets/seeds/pour.mcap`
use dexfly_core::Task;
use dexfly_sim::catalog::Catalog;
use dexfly_sim::world::SimConfig;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let (Some(task), Some(out)) = (args.get(1), args.get(2)) else {
        return Err("usage: seed_file <task> <out.mcap>".into());
    };
    let task: Task = task.parse()?;
    let cat = Catalog::bundled()?;
    let traj = dexfly_sim::seed::record_seed(&cat, task, 0, SimConfig::default())?;
    if !traj.meta.success {
        return Err(
            format!("the scripted {task} seed failed in simulation; nothing written").into(),
        );
    }
    let w = dexfly_dataset::write_trajectory(out, &traj)?;
    println!(
        "recorded {task} seed: {} steps, success, {} bytes, sha256 {} -> {out}",
        traj.steps.len(),
        w.size_bytes,
        w.sha256
    );
    let back = dexfly_dataset::read_trajectory(out)?;
    let r = dexfly_sim::episode::replay(&cat, &back, SimConfig::default())?;
    println!(
        "replayed {out}: success {}, {} of {} recorded steps",
        r.success,
        r.steps,
        back.steps.len()
    );
    Ok(())
}
