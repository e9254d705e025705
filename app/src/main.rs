//! The `foldsformer` command line: a thin layer over the library crates.

/// Prints one line to standard output; a closed pipe (`| head`) ends the
/// program quietly instead of panicking.
macro_rules! say {
    ($($arg:tt)*) => {
        crate::write_line(format_args!($($arg)*))?
    };
}

mod act_cmd;
mod average_cmd;
mod bench_cmd;
mod capture_sim;
mod compare_cmd;
mod datagen_cmd;
mod demo_cmd;
mod eval_cmd;
mod inspect_cmd;
mod plot_cmd;
mod progress;
mod recipe_cmd;
mod recording;
mod replay_cmd;
mod run_cmd;
mod serve_cmd;
mod sim_cmd;
mod train_cmd;

use clap::{Parser, Subcommand};

/// mimalloc, not glibc's malloc: a training step allocates a fresh buffer
/// per tensor op, and glibc unmaps large freed ones and faults them back
/// in (docs/BENCHMARKS.md#against-pytorch).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// How long freed memory is kept for reuse before it goes back to the
/// system, in ms (mimalloc's default is 1,000). Longer than a training
/// step (4 to 6 s on the paper preset here), so that each step reuses the
/// last one's buffers instead of faulting in fresh zeroed pages; idle
/// memory still goes back. `MIMALLOC_PURGE_DELAY` in the environment
/// overrides it.
const KEEP_FREED_MEMORY_MS: i64 = 10_000;

/// Foldsformer workbench: cloth simulation, demonstrations, training and evaluation.
#[derive(Debug, Parser)]
#[command(name = "foldsformer", version, about)]
pub(crate) struct Args {
    #[command(subcommand)]
    pub(crate) command: Command,
}

#[derive(Debug, Subcommand)]
pub(crate) enum Command {
    /// The main job: a trained Foldsformer folds a cloth, prompted by the task's demonstration.
    Run(run_cmd::RunArgs),
    /// The cloth simulator on its own.
    Sim {
        #[command(subcommand)]
        command: sim_cmd::SimCommand,
    },
    /// General demonstrations.
    Demo {
        #[command(subcommand)]
        command: demo_cmd::DemoCommand,
    },
    /// The evaluation protocol of the paper, on our simulator.
    Eval(eval_cmd::EvalArgs),
    /// Evaluation reports side by side: by rotation, and paired over the same configurations.
    Compare(compare_cmd::CompareArgs),
    /// Speed of the network on this machine.
    Bench {
        #[command(subcommand)]
        command: bench_cmd::BenchCommand,
    },
    /// One decision on a real depth capture: where to grasp and where to put it down (docs/ROBOT.md).
    Act(act_cmd::ActArgs),
    /// The policy as an HTTP server for a robot's loop: captures in, picks and places out (docs/ROBOT.md#serve).
    Serve(serve_cmd::ServeArgs),
    /// Prints an MCAP archive's channels, message counts and configuration.
    Inspect(inspect_cmd::InspectArgs),
    /// Streams episode archives (.mcap) to Rerun.
    Replay(replay_cmd::ReplayArgs),
    /// PNG plots: training loss, error per configuration.
    Plot {
        #[command(subcommand)]
        command: plot_cmd::PlotCommand,
    },
    /// The workbench window: author demonstrations, step a policy, see its heatmaps and errors.
    Gui {
        /// Folder of the demonstrations (the shipped ones and the ones saved).
        #[arg(long, default_value = "demos")]
        demos: std::path::PathBuf,
        /// The checkpoint loaded by default.
        #[arg(long, default_value = "demos/model")]
        model: std::path::PathBuf,
        /// An evaluation to open in the Evaluation view: the folder of `eval --archive DIR`; twice for
        /// A/B (two runs of the same configurations).
        #[arg(long)]
        eval: Vec<std::path::PathBuf>,
        /// The report of each `--eval` in order, where it is not DIR/report.json or the one report in DIR.
        #[arg(long, requires = "eval")]
        report: Vec<std::path::PathBuf>,
        /// An archive of `foldsformer act` to open in the Capture view: the capture, the network's
        /// view of it, the heatmaps and the chosen action.
        #[arg(long)]
        capture: Option<std::path::PathBuf>,
        /// Writes a picture of the window to this PNG once the files are loaded, then exits (headless
        /// under xvfb-run: pictures of an evaluation for CI's logs).
        #[arg(long)]
        screenshot: Option<std::path::PathBuf>,
    },
    /// Trains Foldsformer on dataset folders.
    Train(train_cmd::TrainArgs),
    /// Averages the weights of checkpoints of one network (a model soup), into a new run folder.
    Average(average_cmd::AverageArgs),
    /// Training data: random and expert trajectories.
    Datagen {
        #[command(subcommand)]
        command: datagen_cmd::DatagenCommand,
    },
    /// A model's whole lineage from one data file: data, training stages, seeds, averages, the
    /// choice on held-out configurations and the final evaluation (docs/TRAINING.md#recipes).
    Recipe {
        #[command(subcommand)]
        command: recipe_cmd::RecipeCommand,
    },
}

/// Writes a line to standard output.
fn write_line(line: std::fmt::Arguments<'_>) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    out.write_fmt(line).and_then(|()| out.write_all(b"\n")).map_err(anyhow::Error::from)
}

fn is_broken_pipe(err: &anyhow::Error) -> bool {
    err.chain().any(|e| e.downcast_ref::<std::io::Error>().is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe))
}

/// Runs one command (`main`, and the stages of `recipe run`).
pub(crate) fn execute(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Run(args) => run_cmd::run(args),
        Command::Sim { command } => sim_cmd::run(command),
        Command::Demo { command } => demo_cmd::run(command),
        Command::Eval(args) => eval_cmd::run(args),
        Command::Compare(args) => compare_cmd::run(args),
        Command::Datagen { command } => datagen_cmd::run(command),
        Command::Bench { command } => bench_cmd::run(command),
        Command::Train(args) => train_cmd::run(args),
        Command::Average(args) => average_cmd::run(args),
        Command::Act(args) => act_cmd::run(args),
        Command::Serve(args) => serve_cmd::run(args),
        Command::Inspect(args) => inspect_cmd::run(args),
        Command::Replay(args) => replay_cmd::run(args),
        Command::Gui { demos, model, eval, report, capture, screenshot } => {
            if report.len() > eval.len() {
                anyhow::bail!(
                    "--report: {} reports for {} --eval folders; give one --eval for each",
                    report.len(),
                    eval.len()
                );
            }
            let runs: Vec<foldsformer_gui::browser::RunPaths> = eval
                .into_iter()
                .enumerate()
                .map(|(k, dir)| foldsformer_gui::browser::RunPaths { dir, report: report.get(k).cloned() })
                .collect();
            let paths = foldsformer_gui::app::Paths { demos, model, ..Default::default() };
            foldsformer_gui::app::run_native_with(paths, &runs, capture, screenshot).map_err(anyhow::Error::msg)
        }
        Command::Plot { command } => plot_cmd::run(command),
        Command::Recipe { command } => recipe_cmd::run(command),
    }
}

fn main() {
    if std::env::var_os("MIMALLOC_PURGE_DELAY").is_none() {
        mimalloc::set_purge_delay_ms(KEEP_FREED_MEMORY_MS);
    }
    let args = Args::parse();
    match execute(args.command) {
        Err(err) if is_broken_pipe(&err) => {}
        Err(err) => {
            eprintln!("error: {err:#}");
            std::process::exit(1);
        }
        Ok(()) => {}
    }
}
