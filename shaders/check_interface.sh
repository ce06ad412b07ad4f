#!/bin/sh
# ctest shader_interface_names: fails when a shader or a Vulkan encoder uses a literal
# specialization-constant id or parameter-block slot instead of a name from
# shaders/include/vilrt/shaders/interface.def. Comments may still speak of ids and slots by number.
#   shaders/check_interface.sh REPOSITORY_ROOT
set -eu
root=${1:?usage: check_interface.sh REPOSITORY_ROOT}
cd "$root"
# constant_id = 3, local_size_x_id = 10, PI(16), PF(0), pi[23]
glsl='_id *= *[0-9]|\bP[IF]\( *[0-9]+ *\)|\bp[if]\[ *[0-9]+ *\]'
# set_spec(14, ...), params.f[0][0], P.i[16][0], params.i[2 * slot]
cpp='set_spec\( *[0-9]|\bparams\.[if]\[ *[0-9]|\bP\.[if]\[ *[0-9]'
bad=$(
  for f in shaders/*.comp shaders/*.glsl; do
    sed 's://.*$::' "$f" | grep -nE "$glsl" | sed "s|^|$f:|" || true
  done
  # workgroup / invocation ids through common.glsl's GROUP_ID / GLOBAL_ID (tiled grids add an offset)
  for f in shaders/*.comp; do
    sed 's://.*$::' "$f" | grep -nE 'gl_WorkGroupID|gl_GlobalInvocationID' | sed "s|^|$f:|" || true
  done
  for f in runtime/vulkan/src/kernels_*.cpp runtime/vulkan/src/dispatch.cpp runtime/vulkan/src/node_runner.cpp \
           runtime/vulkan/src/weight_pack.cpp runtime/vulkan/include/vilrt/vulkan/dispatch.h; do
    sed 's://.*$::' "$f" | grep -nE "$cpp" | sed "s|^|$f:|" || true
  done
)
if [ -n "$bad" ]; then
  echo "literal spec-constant ids or parameter slots (use the names in shaders/include/vilrt/shaders/interface.def), or raw gl_WorkGroupID / gl_GlobalInvocationID (use GROUP_ID / GLOBAL_ID):"
  echo "$bad"
  exit 1
fi
echo "shader interface: no literal spec-constant ids or parameter slots in the shaders and the Vulkan encoders"
