//! Base-policy throughput and latency at the default sizes, plus the SAC update cost:
//! `cargo run --release -p dexfly-policy --example bench`. The CLI's `dexfly bench policy` calls
//! the same functions.

use dexfly_policy::{BaseConfig, BasePolicy, Normalizers, ResidualConfig, ResidualTrainer};

fn main() -> Result<(), dexfly_policy::Error> {
    // Parameter counts at the real tasks' sizes (dexfly_core::Layout): single-arm grasp/lift
    // (obs 58, action 13), pour (71, 13), dual-arm lift/handover (103, 26).
    for (name, o, a) in [
        ("single-arm", 58, 13),
        ("pour", 71, 13),
        ("dual-arm", 103, 26),
    ] {
        let n = || Normalizers::identity(o, a);
        let base = BasePolicy::new(o, a, n(), &BaseConfig::paper())?.param_count();
        let gpu = BasePolicy::new(o, a, n(), &BaseConfig::paper_gpu())?.param_count();
        let sac = ResidualTrainer::new(o, a, n(), &ResidualConfig::paper(), None)?;
        println!(
            "params {name} (obs {o}, action {a}): base paper {base}, base paper_gpu {gpu}, residual actor {}, actor+critics {}",
            sac.policy().param_count(),
            sac.param_count()
        );
    }
    // Two torch threads by default; DEXFLY_TORCH_THREADS overrides (1 on a busy machine).
    let threads = std::env::var("DEXFLY_TORCH_THREADS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2);
    dexfly_policy::set_torch_threads(threads);
    let (steps_per_s, infer_ms) = dexfly_policy::bench_figures()?;
    let single = dexfly_policy::residual::bench_residual_update_ms(58, 13)?;
    let dual = dexfly_policy::residual::bench_residual_update_ms(103, 26)?;
    println!(
        "base policy (paper preset, obs 100, action 24, batch 256): {steps_per_s:.1} train steps/s"
    );
    println!("base policy 16-step DDIM chunk, batch 1: {infer_ms:.2} ms");
    let (batched, alone) = dexfly_policy::bench_batched_inference_ms(32)?;
    println!(
        "base policy 16-step DDIM chunks for 32 observations: {batched:.2} ms in one call, {alone:.2} ms one call each ({:.1}x)",
        alone / batched
    );
    println!(
        "SAC update (paper preset, batch 1024): {single:.1} ms single-arm, {dual:.1} ms dual-arm"
    );
    println!(
        "{{\"base_train_steps_per_s\": {steps_per_s:.2}, \"base_infer_s\": {:.6}, \"base_infer_32_rows_s\": {:.6}, \"base_infer_32_alone_s\": {:.6}, \"sac_update_s_single_arm\": {:.6}, \"sac_update_s_dual_arm\": {:.6}}}",
        infer_ms / 1e3,
        batched / 1e3,
        alone / 1e3,
        single / 1e3,
        dual / 1e3
    );
    Ok(())
}
