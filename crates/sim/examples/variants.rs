//! Development probe: the scripted seed of every task under other solver settings, on the seed
//! object and on the task's other objects, with success and physics steps/s.
//! `cargo run -p dexfly-sim --example variants -- [substeps] [physics_hz] [objects]` (defaults
//! 2, 240, 6: the simulator's settings).
use dexfly_core::{EnvId, PoseId, Task};
use dexfly_sim::catalog::Catalog;
use dexfly_sim::episode::{EpisodeLimits, run_episode};
use dexfly_sim::seed::script_for;
use dexfly_sim::world::{SimConfig, SimWorld};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let substeps: usize = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(2);
    let hz: f32 = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(240.0);
    let n_obj: usize = args.get(3).map(|s| s.parse()).transpose()?.unwrap_or(6);
    let cat = Catalog::bundled()?;
    let cfg = SimConfig {
        substeps,
        physics_hz: hz,
        ..SimConfig::default()
    };
    for task in Task::ALL {
        let mut ok = 0;
        let mut n = 0;
        let mut phys = 0u64;
        let mut secs = 0.0;
        let objs: Vec<_> = cat.objects_for(task).into_iter().take(n_obj).collect();
        let mut line = String::new();
        for (k, o) in objs.iter().enumerate() {
            let sc =
                dexfly_sim::tasks::scenario(&cat, task, &o.id, EnvId(k as u32 % 12), PoseId(0))?;
            let mut w = SimWorld::new(&cat, &sc, 0, cfg)?;
            let mut s = script_for(&w);
            let t0 = std::time::Instant::now();
            let ep = run_episode(&mut w, &mut s, EpisodeLimits::for_task(task))?;
            secs += t0.elapsed().as_secs_f64();
            phys += ep.physics_steps;
            n += 1;
            ok += ep.success as usize;
            line.push(if ep.success { '+' } else { '.' });
        }
        println!(
            "{:<9} substeps {substeps} hz {hz}: {ok}/{n} [{line}] {:.0} physics steps/s, {:.2} s",
            task.as_str(),
            phys as f64 / secs,
            secs
        );
    }
    Ok(())
}
