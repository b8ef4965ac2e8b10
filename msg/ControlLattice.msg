# The deformed control lattice of the muscle's trivariate B-spline solid after a step.
#
# Point (i, j, k) is points[i + sizes[0] * (j + sizes[1] * k)]; u (index i) runs
# along the fibres, v (j) across fibres in a layer, w (k) across layers.

# stamp: simulation time of the step (ROS time, s + ns); frame_id: model frame.
std_msgs/Header header

# Number of control points per parametric direction (n_u, n_v, n_w), dimensionless.
uint32[3] sizes

# B-spline degree per parametric direction (p_u, p_v, p_w), dimensionless.
uint32[3] degrees

# Control point positions in the model frame (m); length sizes[0] * sizes[1] * sizes[2].
geometry_msgs/Point[] points
