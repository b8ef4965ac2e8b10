# Whole-muscle state after a step.

# stamp: simulation time of the step (ROS time, s + ns); frame_id: model frame.
std_msgs/Header header

# Completed simulation steps since the last reset, dimensionless.
uint64 step

# Simulation time since the last reset (s).
float64 time

# Net force the muscle exerts on its insertion, in the model frame (N).
geometry_msgs/Vector3 force

# Tendon force: magnitude of force (N, >= 0).
float64 tendon_force

# Muscle-tendon length: origin-to-insertion distance of the boundary condition (m).
float64 muscle_tendon_length

# Current volume V(q) of the solid (m^3).
float64 volume

# Rest volume V0 (m^3).
float64 rest_volume

# Relative volume error (V - V0) / V0, dimensionless.
float64 volume_error

# Mean excitation over all fibres, dimensionless, in [0, 1].
float64 mean_excitation

# Mean activation over all fibres, dimensionless, in [0, 1].
float64 mean_activation

# Kinetic energy of the control points (J).
float64 kinetic_energy

# Potential energy: elastic + volume penalty + gravity (J).
float64 potential_energy
