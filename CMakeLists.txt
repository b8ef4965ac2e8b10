# ament_cmake package `myolattice`: generates the interface types in msg/ and srv/
# and installs the node executable so that `ros2 run myolattice myolattice` starts it.
#
# The node is a Rust binary (cargo). CMake does not compile Rust by default; it
# installs a binary built beforehand with `cargo build --release` at the repo root:
#   -DMYOLATTICE_BINARY=<path>   binary to install (default: <repo>/target/release/myolattice)
#   -DMYOLATTICE_CARGO_BUILD=ON  run `cargo build --release --bin myolattice` at build time
#                                (default OFF: a release build takes minutes; the test suite
#                                 builds the binary once and colcon only installs it)
# If the binary is missing and cargo building is off, only the interfaces are built
# and a warning says so.
#
# Installed: lib/myolattice/myolattice-bin (the binary) and lib/myolattice/myolattice,
# a two-line wrapper that runs `myolattice-bin node "$@"` (ros2 run and launch files
# pass only --ros-args, while the CLI needs the `node` subcommand).
cmake_minimum_required(VERSION 3.16)
project(myolattice C CXX)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ActivationCommand.msg"
  "msg/ControlLattice.msg"
  "msg/FibreStates.msg"
  "msg/MuscleState.msg"
  "msg/ModelInfo.msg"
  "srv/Reset.srv"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs
)

option(MYOLATTICE_CARGO_BUILD "Build the node binary with cargo during the CMake build" OFF)
set(MYOLATTICE_BINARY "${CMAKE_CURRENT_SOURCE_DIR}/target/release/myolattice"
    CACHE FILEPATH "Prebuilt myolattice binary to install as the node executable")

if(MYOLATTICE_CARGO_BUILD)
  find_program(CARGO cargo REQUIRED)
  set(_cargo_target "${CMAKE_CURRENT_BINARY_DIR}/cargo-target")
  set(MYOLATTICE_BINARY "${_cargo_target}/release/myolattice")
  add_custom_target(myolattice_cargo ALL
    COMMAND ${CARGO} build --release --bin myolattice --manifest-path "${CMAKE_CURRENT_SOURCE_DIR}/Cargo.toml"
            --target-dir "${_cargo_target}"
    WORKING_DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}"
    COMMENT "cargo build --release --bin myolattice"
    USES_TERMINAL)
endif()

if(MYOLATTICE_CARGO_BUILD OR EXISTS "${MYOLATTICE_BINARY}")
  install(PROGRAMS "${MYOLATTICE_BINARY}" DESTINATION lib/${PROJECT_NAME} RENAME myolattice-bin)
  file(WRITE "${CMAKE_CURRENT_BINARY_DIR}/myolattice-wrapper"
    "#!/bin/sh\n# ros2 run / launch entry point: the node subcommand of the myolattice CLI.\nexec \"$(dirname \"$0\")/myolattice-bin\" node \"$@\"\n")
  install(PROGRAMS "${CMAKE_CURRENT_BINARY_DIR}/myolattice-wrapper"
    DESTINATION lib/${PROJECT_NAME} RENAME myolattice)
else()
  message(WARNING "myolattice: ${MYOLATTICE_BINARY} not found; installing interfaces only. "
                  "Run `cargo build --release` first or pass -DMYOLATTICE_CARGO_BUILD=ON.")
endif()

install(DIRECTORY config DESTINATION share/${PROJECT_NAME} OPTIONAL)
install(DIRECTORY launch DESTINATION share/${PROJECT_NAME} OPTIONAL)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
