vilrt_add_subdirs()

# Every test carries its folder's name as a ctest label (cli, plan, onnx, cpu, vulkan, ...), so a
# run can pick areas: ctest -L '^(cli|plan)$'. scripts/sanitize.sh chooses its CI subset this way.
get_property(_vilrt_test_dirs DIRECTORY PROPERTY SUBDIRECTORIES)
foreach(_dir ${_vilrt_test_dirs})
  get_filename_component(_area ${_dir} NAME)
  set_property(DIRECTORY ${_dir} APPEND PROPERTY LABELS ${_area})
endforeach()
