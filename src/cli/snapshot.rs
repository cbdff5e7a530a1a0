//! `cellagg snapshot CHECKPOINT...`: pictures (and optionally per-cluster
//! tables) of the states saved in checkpoints, at a scale chosen from the
//! lattice side or given with `--scale`.

use super::UsageError;
use cellagg::io::checkpoint::Checkpoint;
use cellagg::io::records::{write_cluster_table, write_state_snapshot};
use cellagg::io::snapshot::Scale;
use cellagg::observe::census::census;
use clap::Args;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `cellagg snapshot`.
#[derive(Args, Debug)]
pub struct SnapshotArgs {
    /// Checkpoints written by `run` or `resume`.
    #[arg(required = true, value_name = "CHECKPOINT")]
    pub checkpoints: Vec<PathBuf>,
    /// Folder for the pictures (default: each checkpoint's folder).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Also write the per-cluster table `clusters-<t>.csv`.
    #[arg(long)]
    pub clusters: bool,
    /// Pixels per lattice site, N * L at most 16384 [default: the largest N
    /// in 1..=4 with N * L <= 4096; a lattice wider than 4096 sites is
    /// downsampled, each pixel a block of ceil(L / 4096) sites drawn in the
    /// colour of its first occupied site]
    #[arg(long, value_name = "N")]
    pub scale: Option<u32>,
}

/// Writes `snapshot-<t>.png` (t the checkpoint's time in sweeps) for every
/// checkpoint.
pub fn run(args: SnapshotArgs) -> anyhow::Result<ExitCode> {
    for path in &args.checkpoints {
        let ckpt = Checkpoint::read(path)
            .map_err(|e| UsageError(format!("cannot read {}: {e}", path.display())))?;
        let sim = ckpt
            .restore()
            .map_err(|e| UsageError(format!("cannot restore {}: {e}", path.display())))?;
        let l = sim.state.lattice.side();
        let scale = match args.scale {
            None => Scale::fit(l),
            Some(n) => Scale::pixels_per_site(l, n)
                .map_err(|e| UsageError(format!("--scale {n} for {}: {e}", path.display())))?,
        };
        let dir = match (&args.out, path.parent()) {
            (Some(out), _) => out.clone(),
            (None, Some(p)) if !p.as_os_str().is_empty() => p.to_path_buf(),
            (None, _) => PathBuf::from("."),
        };
        std::fs::create_dir_all(&dir)?;
        // A checkpoint of an interrupted run may lie between sweeps.
        let label = ckpt.time().to_string();
        let png = dir.join(format!("snapshot-{label}.png"));
        write_state_snapshot(&png, &sim.state, scale, &format!("t = {label} sweeps"))?;
        let _ = writeln!(std::io::stdout().lock(), "{}", png.display());
        if args.clusters {
            let csv = dir.join(format!("clusters-{label}.csv"));
            write_cluster_table(&csv, &census(&sim.state))?;
            let _ = writeln!(std::io::stdout().lock(), "{}", csv.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}
