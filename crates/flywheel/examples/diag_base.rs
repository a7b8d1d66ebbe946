//! `cargo run -p dexfly-flywheel --example diag_base -- DATASET BASE_MODEL [N_ACTION_STEPS]`:
//! diagnoses a base policy on its own demonstrations: (a) the live observation at t = 0 of the
//! demo's exact scenario vs the recorded one, (b) open-loop replay of the recorded actions,
//! (c) the policy's chunk on recorded observations vs the recorded actions, (d) closed-loop
//! rollouts in the demo's exact scenario.

use std::path::PathBuf;
use std::sync::Arc;

use dexfly_flywheel::{SimEnv, find_trajectories};
use dexfly_policy::{BasePolicy, ChunkExecutor, Environment};
use dexfly_sim::catalog::Catalog;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().skip(1).collect();
    dexfly_policy::set_torch_threads(1);
    let files = find_trajectories(&PathBuf::from(&a[0]))?;
    let base = BasePolicy::load(&PathBuf::from(&a[1]))?;
    let nas: usize = a.get(2).map_or(8, |s| s.parse().unwrap());
    let only: usize = a.get(3).map_or(usize::MAX, |s| s.parse().unwrap());
    let cat = Arc::new(Catalog::bundled()?);
    for (i, f) in files.iter().enumerate() {
        if only != usize::MAX && i % 4 != only {
            continue;
        }
        let traj = dexfly_dataset::read_trajectory(f)?;
        let sc = traj.meta.scenario.clone();
        let seed = traj.meta.sim_seed;
        let mut env = SimEnv::new(cat.clone(), vec![sc.clone()])?;
        if let Ok(tt) = std::env::var("SPREAD") {
            let tt: usize = tt.parse()?;
            let o = traj.steps[tt].obs.to_vec();
            let a7 = traj.steps[tt + 7].action.to_vec();
            let zs: Vec<String> = (0..8u64)
                .map(|s| {
                    let c = base.act(&o, s * 7919).unwrap();
                    format!("{:.3}/{:.3}/{:.2}", c[7][0], c[7][2], c[7][9])
                })
                .collect();
            println!(
                "{i:2} env {} pose {} rec {:.3}/{:.3}/{:.2} pred {zs:?}",
                sc.env_id.0, sc.pose_id.0, a7[0], a7[2], a7[9]
            );
            continue;
        }
        if std::env::var("DUMP").is_ok() {
            let o = traj.steps[0].obs.to_vec();
            let a7 = traj.steps[7].action.to_vec();
            let a0 = traj.steps[0].action.to_vec();
            let c = base.act(&o, 0)?;
            println!(
                "{i:2} env {} pose {} obj {:.3} {:.3} {:.3} | a0 {:.3} {:.3} {:.3} | a7 {:.3} {:.3} {:.3} | pred7 {:.3} {:.3} {:.3} | hand-start {:?}",
                sc.env_id.0,
                sc.pose_id.0,
                o[0],
                o[1],
                o[2],
                a0[0],
                a0[1],
                a0[2],
                a7[0],
                a7[1],
                a7[2],
                c[7][0],
                c[7][1],
                c[7][2],
                traj.steps.iter().position(|s| s.action.to_vec()[9] > 0.01)
            );
            continue;
        }
        if std::env::var("TRACE").is_ok() {
            trace(&base, &mut env, &traj, nas)?;
            return Ok(());
        }
        let o0 = env.reset(seed)?;
        let r0 = traj.steps[0].obs.to_vec();
        let d0 = o0
            .iter()
            .zip(&r0)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f32, f32::max);
        // (b) open-loop replay
        let mut ok = false;
        let mut maxdev = 0.0f32;
        for (t, s) in traj.steps.iter().enumerate() {
            let r = env.step(&s.action.to_vec())?;
            if let Some(n) = traj.steps.get(t + 1) {
                let d = r
                    .obs
                    .iter()
                    .zip(n.obs.to_vec())
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0f32, f32::max);
                maxdev = maxdev.max(d);
            }
            if r.done {
                ok = r.success;
                break;
            }
        }
        // (c) open-loop prediction error
        let (mut ep, mut eq, mut eh) = (0.0f32, 0.0f32, 0.0f32);
        let n = traj.steps.len();
        let mut cnt = 0;
        for t in (0..n).step_by(8) {
            let chunk = base.act(&traj.steps[t].obs.to_vec(), t as u64)?;
            for (k, c) in chunk.iter().enumerate() {
                let rec = traj.steps[(t + k).min(n - 1)].action.to_vec();
                for d in 0..3 {
                    ep = ep.max((c[d] - rec[d]).abs());
                }
                for d in 3..7 {
                    eq = eq.max((c[d] - rec[d]).abs());
                }
                for d in 7..13 {
                    eh = eh.max((c[d] - rec[d]).abs());
                }
            }
            cnt += 1;
        }
        // (d) closed loop in the exact scenario, 3 chunk seeds
        let mut cl = Vec::new();
        for rep in 0..3u64 {
            let mut obs = env.reset(seed)?;
            let mut ex = ChunkExecutor::new(nas, rep);
            let mut succ = false;
            let mut steps = 0;
            let mut first_dev = None;
            for t in 0..300 {
                let act = ex.next_action(&base, &obs)?;
                if first_dev.is_none() && t < n {
                    let rec = traj.steps[t].obs.to_vec();
                    let d = obs
                        .iter()
                        .zip(&rec)
                        .map(|(x, y)| (x - y).abs())
                        .fold(0.0f32, f32::max);
                    if d > 0.02 {
                        first_dev = Some(t);
                    }
                }
                let r = env.step(&act)?;
                obs = r.obs;
                steps = t + 1;
                if r.done {
                    succ = r.success;
                    break;
                }
            }
            cl.push(format!("{succ}/{steps}/dev@{first_dev:?}"));
        }
        println!(
            "{i:2} env {} pose {} len {n}: obs0 diff {d0:.2e}; replay ok {ok} maxdev {maxdev:.2e}; \
             pred err ({cnt} chunks) pos {ep:.4} quat {eq:.4} hand {eh:.4}; closed-loop {cl:?}",
            sc.env_id.0, sc.pose_id.0
        );
    }
    Ok(())
}

/// Per-step trace of one closed-loop episode against the demo (env var TRACE=file index).
#[allow(dead_code)]
pub fn trace(
    base: &BasePolicy,
    env: &mut SimEnv,
    traj: &dexfly_core::Trajectory,
    nas: usize,
) -> Result<(), Box<dyn std::error::Error>> {
    let seed = traj.meta.sim_seed;
    let mut obs = env.reset(seed)?;
    let mut ex = ChunkExecutor::new(nas, 0);
    let n = traj.steps.len();
    for t in 0..200 {
        let act = ex.next_action(base, &obs)?;
        let k = t.min(n - 1);
        let rec = traj.steps[k].action.to_vec();
        let ro = traj.steps[k].obs.to_vec();
        let p: f32 = (0..3)
            .map(|d| (act[d] - rec[d]).powi(2))
            .sum::<f32>()
            .sqrt();
        let ee: f32 = (0..3)
            .map(|d| (obs[51 + d] - ro[51 + d]).powi(2))
            .sum::<f32>()
            .sqrt();
        let ob: f32 = (0..3).map(|d| (obs[d] - ro[d]).powi(2)).sum::<f32>().sqrt();
        let hand: f32 = act[7..13].iter().sum::<f32>() / 6.0;
        let rhand: f32 = rec[7..13].iter().sum::<f32>() / 6.0;
        println!(
            "t {t:3} act-rec pos {p:.4} | ee-rec {ee:.4} | obj-rec {ob:.4} objz {:.3} rec {:.3} | hand {hand:.2} rec {rhand:.2} | act z {:.3} rec z {:.3}",
            obs[2], ro[2], act[2], rec[2]
        );
        let r = env.step(&act)?;
        obs = r.obs;
        if r.done {
            println!("done success {}", r.success);
            break;
        }
    }
    Ok(())
}
