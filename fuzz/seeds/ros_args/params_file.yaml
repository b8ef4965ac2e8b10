/**:
  ros__parameters:
    frame_id: world
    state_rate: 100.0
    shm:
      enable: false
myolattice:
  ros__parameters:
    marker_rate: 5.0
/leg:
  myolattice:
    ros__parameters:
      input_timeout: 0.25
/leg/*:
  ros__parameters:
    demo_max: 0.5
