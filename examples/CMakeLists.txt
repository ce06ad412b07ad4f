# examples/: applications built on the embedding API (vilrt::vilrt). Each also builds on its own
# against an installed vilrt (cmake -S examples/robot_app -DCMAKE_PREFIX_PATH=<prefix>).
add_subdirectory(robot_app)
