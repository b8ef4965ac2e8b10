# ROS 2 parameters of `myolattice node` on the bundled soleus: every parameter the node
# declares, with its default and its allowed range (docs/ros-interface.md, README).
# Use: myolattice node --ros-args --params-file config/myolattice.params.yaml
#  or: ros2 run myolattice myolattice --ros-args --params-file $(ros2 pkg prefix myolattice)/share/myolattice/config/myolattice.params.yaml
# `/**` applies to the node under any name and namespace (rcl wildcard syntax).
# Ranges: [a, b] closed, (a, b] excludes a; a value outside is refused, at start-up and at run time.
/**:
  ros__parameters:
    frame_id: soleus          # 1–256 bytes: frame of every stamped message
    state_rate: 1000.0        # (0, 10000] Hz: muscle_state, tendon_force (at most 1/dt)
    fibre_rate: 100.0         # (0, 10000] Hz: fibre_states
    lattice_rate: 100.0       # (0, 10000] Hz: control_lattice
    marker_rate: 10.0         # [0, 100] Hz: markers for RViz (0 disables)
    diagnostics_rate: 1.0     # (0, 100] Hz: /diagnostics
    input_timeout: 0.5        # [0, 3600] s without an activation command before input is stale (0: never)
    stale_decay_time: 0.05    # [0, 60] s: time constant of the decay to 0 when stale
    kinematics_timeout: 0.5   # [0, 3600] s without a valid joint state / length before kinematics are stale (held)
    kinematics_max_extrapolation: 0.02  # [0, 0.5] s: longest extrapolation with the joint velocities
    # Plausible kinematics (issue 14): inputs outside are rejected and counted (kinematics_out_of_range)
    kinematics.min_length_ratio: 0.5     # [0.05, 1] shortest accepted muscle–tendon length, × rest length
    kinematics.max_length_ratio: 1.5     # [1, 20] longest accepted muscle–tendon length, × rest length
    kinematics.max_joint_velocity: 50.0  # (0, 1000] rad/s: fastest accepted joint velocity
    kinematics.min_angle: -3.141592653589793  # [-100, 100] rad, < max_angle: validity range of the moment-arm polynomials
    kinematics.max_angle: 3.141592653589793   # [-100, 100] rad
    kinematics.max_length_rate: 2.5      # (0, 100] m/s: fastest accepted lengthening velocity
    max_consecutive_faults: 20  # [1, 100000] failed steps in a row, or within 1 s, each reset to rest, before a clean stop
    warn_interval: 1.0        # [0.01, 3600] s between two warnings of one kind
    marker_color: activation  # activation | pennation
    marker_max_fibres: 64     # [1, 512] fibres drawn
    marker_samples: 16        # [2, 64] points per fibre line strip
    demo: false               # built-in excitation pattern when no command is fresh
    demo_period: 4.0          # [0.1, 3600] s
    demo_max: 0.8             # [0, 1] peak demo excitation
    max_catchup_steps: 50     # [1, 1000] steps per loop pass when behind real time
    # Start-up only: a run-time set is refused with the reason.
    realtime_priority: 0      # [0, 99] SCHED_FIFO priority of the step loop; 0: normal scheduling
    shm.enable: true          # iceoryx2 shared memory, every step
    shm.max_subscribers: 8    # [1, 64] shared-memory consumers
    shm.prefix: ""            # ≤ 64 bytes: iceoryx2 file prefix (empty: iceoryx2's default)
    shm.root_path: ""         # ≤ 4096 bytes: iceoryx2 root folder (empty: iceoryx2's default)
    reset_service_mapping: enhanced   # enhanced (Fast DDS) | cyclone | basic
    # model: ""               # ≤ 4096 bytes: model file when --model is not given (empty: the bundled soleus)
    parameters_read_only: false  # true: refuse every remote set_parameters
    name_collision: warn      # warn | refuse: another node with this node's name on the graph at start-up
    use_sim_time: false       # follow rosgraph_msgs/Clock on /clock; switches both ways at run time
