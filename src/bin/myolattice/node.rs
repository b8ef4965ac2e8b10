//! `myolattice node`: the ROS 2 node (see `myolattice::ros` and docs/ros-interface.md).
use clap::Args;
use std::path::PathBuf;

/// Arguments of `myolattice node`.
///
/// Everything from `--ros-args` on is ROS's: `-r from:=to` (incl. `__ns`, `__node`),
/// `-p name:=value`, `--params-file FILE`; end the section with `--`.
#[derive(Debug, Args)]
#[command(
    after_help = "ROS arguments: --ros-args [-r from:=to]... [-p name:=value]... [--params-file FILE]... [--]\n\
Environment: ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST or ROS_LOCALHOST_ONLY=1 (loopback only), RUST_LOG."
)]
pub struct NodeArgs {
    /// Model file (.yaml/.json); default: the bundled soleus.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Mechanics config file (YAML); default: built-in defaults.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Muscles file (YAML) listing several muscles for this node (docs/kinematics.md);
    /// replaces --model/--config.
    #[arg(long, value_name = "FILE")]
    muscles: Option<PathBuf>,
    /// Drive the muscle with the built-in excitation pattern while no command is fresh.
    #[arg(long)]
    demo: bool,
    /// Stop after this many seconds (for tests and benchmarks).
    #[arg(long, value_name = "SECONDS")]
    duration: Option<f64>,
    /// Use a synthetic stand-in muscle instead of the mechanics (plumbing tests only).
    #[arg(long, hide = true)]
    synthetic: bool,
    /// Print the ROS message definitions (rosbag2 `ros2msg` schema form) as JSON and exit.
    #[arg(long)]
    print_interfaces: bool,
    /// `--ros-args ...` (ROS arguments; parsed by the node itself).
    #[arg(trailing_var_arg = true, allow_hyphen_values = true, hide = true)]
    ros: Vec<String>,
}

/// Runs `myolattice node`.
pub fn run(args: NodeArgs) -> anyhow::Result<()> {
    if args.print_interfaces {
        let mut out = serde_json::Map::new();
        for def in myolattice::interfaces::all_message_defs() {
            out.insert(
                def.type_name.to_string(),
                serde_json::json!({
                    "dds_type_name": def.dds_type_name(),
                    "definition": def.definition,
                    "schema": def.schema_text(),
                }),
            );
        }
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    // Parse --ros-args from the raw command line: clap only collects them.
    let raw: Vec<String> = std::env::args().skip(1).collect();
    let (_, ros_args) = myolattice::ros::args::RosArgs::split(raw)?;
    if !args.ros.is_empty() && args.ros.first().map(String::as_str) != Some("--ros-args") {
        anyhow::bail!(
            "unexpected argument '{}' (ROS arguments start with --ros-args)",
            args.ros[0]
        );
    }
    let opts = myolattice::ros::NodeRunOptions {
        backend: myolattice::ros::BackendSpec {
            model: args.model,
            config: args.config,
            synthetic: args.synthetic,
        },
        muscles: args.muscles,
        demo: args.demo,
        ros_args,
        duration: args.duration,
    };
    myolattice::ros::run(opts)?;
    Ok(())
}
