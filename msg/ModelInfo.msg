# Metadata of the simulated muscle model, published once on a transient-local
# topic (`model_info`) so late joiners receive it; republished after a reset.

# stamp: time of publication (ROS time, s + ns); frame_id: model frame.
std_msgs/Header header

# Model name from the model file.
string name

# Model file format version.
string format_version

# Where the model came from: a file path, or "bundled:soleus".
string source

# Number of control points per parametric direction (n_u, n_v, n_w), dimensionless.
uint32[3] sizes

# B-spline degree per parametric direction (p_u, p_v, p_w), dimensionless.
uint32[3] degrees

# Clamped knot vectors per direction, parameter domain [0, 1], dimensionless.
float64[] knots_u
float64[] knots_v
float64[] knots_w

# Names of the excitation groups, in the order ActivationCommand.excitation uses.
string[] group_names

# Excitation group index (into group_names) of each fibre, in fibre order.
uint32[] fibre_group

# Aponeurosis faces of the solid ("U0", "U1", "V0", "V1", "W0", "W1").
string[] aponeuroses

# Rest volume V0 (m^3).
float64 rest_volume

# Muscle-tendon length at rest (m).
float64 rest_muscle_tendon_length

# Simulation time step (s).
float64 dt

# Publish rates of the high-rate state topics and of the RViz markers (Hz).
float64 state_rate
float64 marker_rate
