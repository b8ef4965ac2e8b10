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
    return_large_blocks_to_the_system();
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
        backend: myolattice::ros::backend::BackendSpec {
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

/// glibc malloc: blocks of 1 MiB and more are mapped and unmapped on their own, and a free
/// top of the heap over 4 MiB is given back (issue 14, point 3: memory returns to its baseline
/// after a flood). glibc's default raises both thresholds to the largest block freed so far
/// (up to 32 MiB), so after one 10 MB message (a `set_parameters` with a 10 MB string, a
/// large sample reassembled by RustDDS) blocks of that size stay in the heap: RSS stayed at
/// 49 MB after such a request, 21 MB before it. The node's own step allocates nothing, and
/// its largest messages are far below 1 MiB, so the fixed thresholds cost nothing in steady state.
fn return_large_blocks_to_the_system() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes allocator tunables; it is called before any other thread
    // of this process (DDS, iceoryx2) exists.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 1 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 4 << 20);
    }
}
