//! `cargo run -p dexfly-flywheel --example fit_base -- DATASET OUT STEPS MASK`: trains the
//! `paper()` base on DATASET for STEPS steps; MASK = `vel` ignores the velocity dimensions of the
//! observation (object and joint velocities) by giving them an infinite normalizer scale.

use std::path::PathBuf;

use dexfly_core::Layout;
use dexfly_flywheel::{find_trajectories, load_demonstrations};
use dexfly_policy::{BaseConfig, BaseDataset, BasePolicy};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().skip(1).collect();
    dexfly_policy::set_torch_threads(1);
    let files = find_trajectories(&PathBuf::from(&a[0]))?;
    let demos = load_demonstrations(&files, None)?;
    let data = BaseDataset::from_episodes(demos.episodes)?;
    let mut cfg = BaseConfig::paper();
    cfg.steps = a[2].parse()?;
    let mut norm = data.fit_normalizers()?;
    if a[3] == "vel" {
        let l = Layout::of(demos.task);
        let names = l.obs_names();
        for (i, n) in names.iter().enumerate() {
            let v = n.ends_with(".vel")
                || [".vx", ".vy", ".vz", ".wx", ".wy", ".wz"]
                    .iter()
                    .any(|s| n.ends_with(s));
            if v {
                norm.obs.center[i] = 0.0;
                norm.obs.scale[i] = 1e9;
            }
        }
    }
    let mut p = BasePolicy::new(data.obs_dim(), data.action_dim(), norm, &cfg)?;
    let r = p.train(&data, &cfg, &mut |pr| {
        if pr.step % 1000 == 0 {
            eprintln!("step {} loss {:.4}", pr.step, pr.loss);
        }
    })?;
    p.save(&PathBuf::from(&a[1]))?;
    println!("final loss {} in {:.0}s", r.final_loss, r.seconds);
    Ok(())
}
