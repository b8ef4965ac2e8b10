# ROS 2 parameters of `myolattice node` on the bundled soleus.
# Use: myolattice node --ros-args --params-file config/myolattice.params.yaml
#  or: ros2 run myolattice myolattice --ros-args --params-file $(ros2 pkg prefix myolattice)/share/myolattice/config/myolattice.params.yaml
# `/**` applies to the node under any name and namespace (rcl wildcard syntax).
/**:
  ros__parameters:
    frame_id: soleus          # frame of every stamped message
    state_rate: 1000.0        # Hz: muscle_state, tendon_force (capped at 1/dt)
    fibre_rate: 100.0         # Hz: fibre_states
    lattice_rate: 100.0       # Hz: control_lattice
    marker_rate: 10.0         # Hz: markers for RViz (0 disables)
    diagnostics_rate: 1.0     # Hz: /diagnostics
    input_timeout: 0.5        # s without an activation command before input is stale
    stale_decay_time: 0.05    # s: time constant of the decay to 0 when stale
    kinematics_timeout: 0.5   # s without a valid joint state / length before kinematics are stale (held)
    kinematics_max_extrapolation: 0.02  # s: longest extrapolation with the joint velocities
    max_consecutive_faults: 20  # failed steps in a row, or within 1 s, each reset to rest, before a clean stop
    warn_interval: 1.0        # s between two warnings of one kind
    marker_color: activation  # activation | pennation
    marker_max_fibres: 64
    marker_samples: 16
    demo: false               # built-in excitation pattern when no command is fresh
    demo_period: 4.0          # s
    demo_max: 0.8             # peak demo excitation, [0, 1]
    max_catchup_steps: 50     # steps per loop pass when behind real time
    shm.enable: true          # iceoryx2 shared memory, every step (start-up only)
    shm.max_subscribers: 8    # start-up only
    reset_service_mapping: enhanced   # enhanced (Fast DDS) | cyclone | basic (start-up only)
    use_sim_time: false       # follow rosgraph_msgs/Clock on /clock
