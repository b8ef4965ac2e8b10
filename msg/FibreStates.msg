# Per-fibre state after a step. Every array has one entry per fibre, in the
# muscle's fibre order (ModelInfo.fibre_group gives each fibre's group).

# stamp: simulation time of the step (ROS time, s + ns); frame_id: model frame.
std_msgs/Header header

# Current fibre length along its streamline (m).
float64[] length

# Fibre lengthening velocity (m/s; negative = shortening).
float64[] velocity

# Pennation angle against the insertion aponeurosis (rad).
float64[] pennation

# Excitation driving the fibre, dimensionless, in [0, 1].
float64[] excitation

# Activation after first-order activation dynamics, dimensionless, in [0, 1].
float64[] activation

# Active (contractile) force along the fibre (N).
float64[] active_force

# Passive (parallel elastic) force along the fibre (N).
float64[] passive_force
