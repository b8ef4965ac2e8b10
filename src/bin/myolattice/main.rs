//! The `myolattice` command-line tool.

use clap::{Parser, Subcommand};

mod csv_row;
mod curves;
mod fit;
mod kernel;
mod limits;
mod make;
mod measure;
mod node;
mod osim;
mod simulate;
mod validate;

/// Volumetric B-spline muscle models: fit, measure, simulate, and run as a ROS 2 node.
#[derive(Debug, Parser)]
#[command(name = "myolattice", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    #[command(flatten)]
    limits: limits::LimitArgs,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Evaluate the solid and its Jacobian at (u,v,w) rows of a CSV file.
    Eval(kernel::EvalArgs),
    /// Print the volume of a model in m³.
    Volume(kernel::VolumeArgs),
    /// Export the control lattice and a sampled solid as VTK files for ParaView.
    Export(kernel::ExportArgs),
    /// Fit a B-spline solid to a digitized fibre set.
    Fit(fit::FitArgs),
    /// Generate a parametric muscle (spec YAML): digitized fibres and the fitted models.
    Make(make::MakeArgs),
    /// Measure fibre lengths and pennation angles of a model.
    Measure(measure::MeasureArgs),
    /// Simulate a contraction and write CSV outputs and plots.
    Simulate(simulate::SimulateArgs),
    /// Write the Hill-type curves in use as CSV and PNG.
    Curves(curves::CurvesArgs),
    /// Turn raw EMG (CSV) into envelope and excitation (CSV), as `simulate --emg` does.
    Emg(simulate::EmgArgs),
    /// Run the ROS 2 node.
    Node(node::NodeArgs),
    /// Validate the mechanics against the OpenSim 4.6 equivalent and in-vivo data (table + plots).
    Validate(validate::ValidateArgs),
    /// Read an OpenSim model's muscle: architecture, path and moment arms (--info prints them).
    ImportOsim(osim::ImportOsimArgs),
}

fn main() -> std::process::ExitCode {
    // RustDDS logs an ERROR for every NACK_FRAG it truncates to 256 fragments (a large
    // sample, e.g. a flood of oversized messages): benign, and tens of thousands of lines per
    // flood. Off unless RUST_LOG names that module itself.
    env_logger::Builder::new()
        .filter_module("rustdds::structure::sequence_number", log::LevelFilter::Off)
        .parse_env(env_logger::Env::default().default_filter_or(
            "info,rustdds=warn,rustdds::network::udp_sender=error,ros2_client=warn",
        ))
        .init();
    let cli = Cli::parse();
    limits::set(cli.limits.clone());
    let result = match cli.command {
        Command::Eval(a) => kernel::run_eval(a),
        Command::Volume(a) => kernel::run_volume(a),
        Command::Export(a) => kernel::run_export(a),
        Command::Fit(a) => fit::run(a),
        Command::Make(a) => make::run(a),
        Command::Measure(a) => measure::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Curves(a) => curves::run(a),
        Command::Emg(a) => simulate::run_emg(a),
        Command::Node(a) => node::run(a),
        Command::Validate(a) => validate::run(a),
        Command::ImportOsim(a) => osim::run(a),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
