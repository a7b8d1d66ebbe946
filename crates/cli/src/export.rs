//! `dexfly export`: a dataset directory (augment output, or any folder of trajectory files) as a
//! LeRobot v3.0 dataset or a robomimic HDF5 file, with a progress bar on stderr.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args as ClapArgs;
use dexfly_export::{ExportOptions, Format};
use serde_json::json;

#[derive(Debug, ClapArgs)]
pub struct Args {
    /// Dataset directory: `dexfly augment` output, or any folder with .mcap trajectories (recursive).
    #[arg(long)]
    dataset: PathBuf,
    /// lerobot (LeRobot dataset format v3.0: parquet + JSON metadata) or hdf5 (robomimic:
    /// data/demo_N, mask/train, mask/valid; `robomimic` is another name for it).
    #[arg(long)]
    format: Format,
    /// Output: the LeRobot root, or for hdf5 a directory (gets dataset.hdf5) or a .hdf5 file.
    /// Must not exist yet (an empty directory is fine).
    #[arg(long)]
    out: PathBuf,
    /// Threads reading trajectory files (default: available parallelism).
    #[arg(long)]
    threads: Option<usize>,
    /// LeRobot: start a new data file past this size.
    #[arg(long, default_value_t = dexfly_export::lerobot::DEFAULT_DATA_FILE_SIZE_MB)]
    data_file_size_mb: usize,
    /// Render these cameras into the export (e.g. `front,wrist`; `dexfly render --help` and
    /// assets/cameras.json list them): LeRobot `observation.images.<camera>` (PNG image
    /// features), HDF5 `obs/<camera>_image` + `obs/<camera>_depth`. Default: state only.
    #[arg(long, value_delimiter = ',')]
    cameras: Vec<String>,
    /// Camera image width and height, pixels.
    #[arg(long, default_value_t = 224)]
    image_size: u32,
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> Result<()> {
    let format = args.format;
    if !(8..=1024).contains(&args.image_size) {
        bail!("--image-size {} outside 8..=1024", args.image_size);
    }
    let mut options = ExportOptions {
        data_file_size_mb: args.data_file_size_mb,
        cameras: args.cameras.clone(),
        image_size: args.image_size,
        ..ExportOptions::default()
    };
    if let Some(t) = args.threads {
        if t == 0 {
            bail!("--threads must be at least 1");
        }
        options.threads = t;
    }
    let files = dexfly_export::find_trajectories(&args.dataset)?;
    let bar = crate::bench::bar(files.len() as u64, "exporting episodes");
    let report = dexfly_export::export(&args.dataset, format, &args.out, &options, &|done, _| {
        bar.set_position(done as u64)
    })
    .with_context(|| format!("exporting {} as {format}", args.dataset.display()))?;
    bar.finish_and_clear();
    let figures = json!({
        "format": report.format,
        "task": report.task.as_str(),
        "dataset": args.dataset.display().to_string(),
        "out": report.out.display().to_string(),
        "episodes": report.episodes,
        "frames": report.frames,
        "wall_s": report.wall_s,
        "frames_per_s": report.frames_per_s,
        "cameras": args.cameras,
        "image_size": (!args.cameras.is_empty()).then_some(args.image_size),
    });
    crate::emit(args.json, &figures, || {
        format!(
            "exported {} episodes, {} frames ({}) in {:.2} s ({:.0} frames/s) -> {}",
            report.episodes,
            report.frames,
            report.format,
            report.wall_s,
            report.frames_per_s,
            report.out.display()
        )
    });
    Ok(())
}
