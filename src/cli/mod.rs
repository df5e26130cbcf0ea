//! The command-line interface: one binary, `shared-intent`, with subcommands in the manner
//! of `git` or `iox2`. Each subcommand lives in its own file with its clap arguments; this
//! module only dispatches.

pub mod actuate;
pub mod blend;
pub mod bridge;
pub mod eval;
pub mod field;
pub mod import_seds;
pub mod infer;
pub mod learn;
pub mod log;
pub mod model_check;
pub mod monitor;
pub mod pipeline_args;
pub mod plot;
pub mod publish;
pub mod record;
pub mod rollout;
pub mod ros2;
pub mod run;
pub mod scenario;
pub mod study;
pub mod study_adapt;
pub mod view;

use clap::{Parser, Subcommand};

/// Shared-control teleoperation: learn a user's approach behaviour, infer their goal, assist.
#[derive(Debug, Parser)]
#[command(name = "shared-intent", version, about, propagate_version = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Learn a stable behaviour model (SEDS) from demonstrations.
    Learn(learn::LearnArgs),
    /// Check a model against demonstrations: accuracy and stability figures.
    ModelCheck(model_check::ModelCheckArgs),
    /// Roll a model out from a start to a goal, as CSV.
    Rollout(rollout::RolloutArgs),
    /// Evaluate the model's vector field at given points, as CSV.
    Field(field::FieldArgs),
    /// Evaluate goal predictors offline on recorded trajectories.
    Eval(eval::EvalArgs),
    /// Generate one of the paper's scenarios (goals, trajectories, model).
    Scenario(scenario::ScenarioArgs),
    /// Publish hand poses (simulated user or CSV replay) and the goal set.
    Publish(publish::PublishArgs),
    /// Infer the user's goal from hand poses; publish intents with the planned motion.
    Infer(infer::InferArgs),
    /// Blend the user's command with the planned motion; publish commands.
    Blend(blend::BlendArgs),
    /// A simulated arm executing commands; records latency.
    Actuate(actuate::ActuateArgs),
    /// Run the whole pipeline (the main job).
    Run(run::RunArgs),
    /// Import a model learned by the SEDS MATLAB toolbox (its export for the C++ library).
    ImportSeds(import_seds::ImportSedsArgs),
    /// Pictures: a model's vector field, a run's latency percentiles (PNG).
    Plot(plot::PlotArgs),
    /// Record demonstrations from PREFIX/hand_pose, one per approach, as the CSV `learn` reads.
    Record(record::RecordArgs),
    /// Watch a running pipeline: goal probabilities, confidence, alpha, latency.
    Monitor(monitor::MonitorArgs),
    /// Closed-loop assistance study: simulated operator in the loop, every condition.
    Study(study::StudyArgs),
    /// The ROS 2 bridge: ROS hand poses and goals in; commands, intent, markers, diagnostics out.
    Ros2(ros2::Ros2Args),
    /// Record the pipeline's topics as ROS 2 messages in an MCAP file.
    Log(log::LogArgs),
    /// Serve a running pipeline live to the Foxglove app over its WebSocket protocol
    /// (feature `view`).
    View(view::ViewArgs),
    /// This host's end of a two-host pipeline over Zenoh (operator station or robot PC;
    /// feature `zenoh`).
    Bridge(bridge::BridgeArgs),
}

/// Runs the parsed command.
pub fn dispatch(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Learn(a) => learn::run(a),
        Command::ModelCheck(a) => model_check::run(a),
        Command::Rollout(a) => rollout::run(a),
        Command::Field(a) => field::run(a),
        Command::Eval(a) => eval::run(a),
        Command::Scenario(a) => scenario::run(a),
        Command::Publish(a) => publish::run(a),
        Command::Infer(a) => infer::run(a),
        Command::Blend(a) => blend::run(a),
        Command::Actuate(a) => actuate::run(a),
        Command::Run(a) => run::run(a),
        Command::ImportSeds(a) => import_seds::run(a),
        Command::Plot(a) => plot::run(a),
        Command::Record(a) => record::run(a),
        Command::Monitor(a) => monitor::run(a),
        Command::Study(a) => study::run(a),
        Command::Ros2(a) => ros2::run(a),
        Command::Log(a) => log::run(a),
        Command::View(a) => view::run(a),
        Command::Bridge(a) => bridge::run(a),
    }
}
