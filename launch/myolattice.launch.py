"""Launch `myolattice node` on the bundled soleus (or a given model) with its params file.

    ros2 launch myolattice myolattice.launch.py namespace:=/leg/left model:=/path/to/model.yaml

Launch arguments:
  namespace    ROS namespace of the node (default: empty, i.e. /)
  model        model file (.yaml/.json); empty = the bundled soleus
  params_file  parameter file (default: share/myolattice/config/myolattice.params.yaml)
  demo         "true" to start with the built-in excitation pattern
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _node(context):
    model = LaunchConfiguration("model").perform(context)
    demo = LaunchConfiguration("demo").perform(context).lower() in ("1", "true", "yes")
    args = []
    if demo:
        args.append("--demo")
    return [
        Node(
            package="myolattice",
            executable="myolattice",
            name="myolattice",
            namespace=LaunchConfiguration("namespace"),
            arguments=args,
            parameters=[LaunchConfiguration("params_file"), {"model": model}],
            output="screen",
        )
    ]


def generate_launch_description():
    share = get_package_share_directory("myolattice")
    return LaunchDescription([
        DeclareLaunchArgument("namespace", default_value="", description="ROS namespace of the node"),
        DeclareLaunchArgument("model", default_value="", description="model file; empty = bundled soleus"),
        DeclareLaunchArgument("params_file", default_value=os.path.join(share, "config", "myolattice.params.yaml"),
                              description="ROS parameter file"),
        DeclareLaunchArgument("demo", default_value="false", description="built-in excitation pattern"),
        OpaqueFunction(function=_node),
    ])
