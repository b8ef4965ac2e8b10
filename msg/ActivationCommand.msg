# Excitation command for one simulated muscle (reliable, keep-last 10 topic `activation`).
#
# Two forms are accepted:
# - group_names empty: excitation holds one value per excitation group, in the
#   order the node lists in ModelInfo.group_names, or exactly one value that is
#   applied to every group;
# - group_names set: one name per excitation value (same length); groups that
#   are not named keep their previous excitation.
# Values must be finite and in [0, 1]; out-of-range values are clamped and
# counted, non-finite values reject the whole message (see docs/ros-interface.md).

# stamp: time the command was issued (ROS time, s + ns); frame_id: unused.
std_msgs/Header header

# Names of the excitation groups the values refer to (ModelInfo.group_names); may be empty.
string[] group_names

# Neural excitation per group, dimensionless, in [0, 1] (0 = none, 1 = maximal).
float64[] excitation
