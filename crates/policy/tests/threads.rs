//! The base trains to the same weights on one libtorch thread and on two, so the flywheel may
//! give its training stage every core (`TorchThreads`) without changing any result. Its own test
//! binary: the thread count is process-wide.

use dexfly_policy::{BaseConfig, BaseDataset, BasePolicy, Episode, TorchThreads};

type Result<T> = std::result::Result<T, Box<dyn std::error::Error>>;

/// Episodes shaped like grasp's (observation 58, action 13), deterministic and varied enough
/// that every weight gets a gradient.
fn episodes() -> Vec<Episode> {
    (0..6)
        .map(|e| Episode {
            obs: (0..60)
                .map(|t| {
                    (0..58)
                        .map(|k| ((e * 7 + t * 3 + k) as f32 * 0.37).sin())
                        .collect()
                })
                .collect(),
            actions: (0..60)
                .map(|t| {
                    (0..13)
                        .map(|k| ((e * 5 + t + k * 11) as f32 * 0.21).cos())
                        .collect()
                })
                .collect(),
        })
        .collect()
}

fn weights_after_training(threads: usize, dir: &std::path::Path) -> Result<Vec<u8>> {
    let _t = TorchThreads::scoped(threads);
    assert_eq!(tch::get_num_threads(), threads as i32);
    let cfg = BaseConfig {
        steps: 30,
        warmup_steps: 5,
        ..BaseConfig::paper()
    };
    let data = BaseDataset::from_episodes(episodes())?;
    let (p, _) = BasePolicy::fit(&data, &cfg, &mut |_| {})?;
    p.save(dir)?;
    Ok(std::fs::read(dir.join("model.safetensors"))?)
}

#[test]
fn base_weights_do_not_depend_on_the_torch_thread_count() -> Result<()> {
    dexfly_policy::set_torch_threads(1);
    let tmp = tempfile::tempdir()?;
    let one = weights_after_training(1, &tmp.path().join("one"))?;
    assert_eq!(
        tch::get_num_threads(),
        1,
        "the scope gives the threads back"
    );
    let two = weights_after_training(2, &tmp.path().join("two"))?;
    assert_eq!(tch::get_num_threads(), 1);
    assert!(!one.is_empty());
    assert!(one == two, "weights differ between 1 and 2 torch threads");
    Ok(())
}
