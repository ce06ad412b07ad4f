# Cross toolchain for the lean runtime on aarch64 (Jetson Orin's CPU: Cortex-A78AE) with Debian 12's
# g++-aarch64-linux-gnu and arm64 libraries from Debian multiarch (dpkg --add-architecture arm64).
#   cmake -S . -B build-aarch64 -G Ninja -DCMAKE_TOOLCHAIN_FILE=cmake/aarch64-linux-gnu.cmake \
#         -DVILRT_RUNTIME_ONLY=ON [-DVILRT_AARCH64_SYSROOT=DIR]
# Libraries are taken from the arm64 multiarch directories (/usr/lib/aarch64-linux-gnu), never the
# host's; VILRT_AARCH64_SYSROOT is an optional extra prefix holding arm64 packages unpacked with
# dpkg -x (scripts/setup.sh --target aarch64 uses it for OpenCV when the arm64 -dev packages cannot be
# installed beside the host's). Programs (flatc, glslangValidator) are the host's. Tests run under
# qemu-aarch64 through CMAKE_CROSSCOMPILING_EMULATOR.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)

set(VILRT_AARCH64_SYSROOT "$ENV{VILRT_AARCH64_SYSROOT}" CACHE PATH "Extra prefix with arm64 packages unpacked (dpkg -x)")
set(CMAKE_FIND_ROOT_PATH / ${VILRT_AARCH64_SYSROOT})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
set(CMAKE_IGNORE_PATH /usr/lib/x86_64-linux-gnu /lib/x86_64-linux-gnu /usr/lib/x86_64-linux-gnu/cmake)

set(_vilrt_libdirs "")
if(VILRT_AARCH64_SYSROOT)
  # Besides the multiarch directories: usr/lib (armadillo, HDF4, OGDI install there) and the
  # directories of libblas.so.3 / liblapack.so.3, which on an installed system update-alternatives
  # links into the multiarch directory (dpkg -x runs no maintainer scripts).
  set(_r ${VILRT_AARCH64_SYSROOT})
  set(_vilrt_libdirs "${_r}/usr/lib/aarch64-linux-gnu:${_r}/lib/aarch64-linux-gnu:${_r}/usr/lib")
  string(APPEND _vilrt_libdirs ":${_r}/usr/lib/aarch64-linux-gnu/blas:${_r}/usr/lib/aarch64-linux-gnu/lapack")
  set(CMAKE_EXE_LINKER_FLAGS_INIT "-Wl,-rpath-link,${_vilrt_libdirs}")
  set(CMAKE_SHARED_LINKER_FLAGS_INIT "-Wl,-rpath-link,${_vilrt_libdirs}")
endif()

# qemu-aarch64 runs the test executables. The arm64 loader must come from the same glibc build as
# the libc.so.6 it loads. It reads the host's /etc/ld.so.cache, which lists the multiarch
# directories, so with libc6:arm64 installed (every :arm64 -dev package pulls it in) libc.so.6 is
# /lib/aarch64-linux-gnu's and the loader must be that package's too: -L /, the binaries'
# /lib/ld-linux-aarch64.so.1 as it is. The cross toolchain's loader (/usr/aarch64-linux-gnu/lib,
# libc6-arm64-cross) is another Debian build of glibc: with it, the first pthread_create walked the
# stack-cache list at the wrong offset of the loader's private _rtld_global and never returned
# (every test with a second thread hung). Without libc6:arm64, the cross prefix's loader and libc.
find_program(VILRT_QEMU_AARCH64 qemu-aarch64)
if(VILRT_QEMU_AARCH64)
  if(EXISTS /lib/ld-linux-aarch64.so.1)  # the interpreter the binaries name, from libc6:arm64
    set(CMAKE_CROSSCOMPILING_EMULATOR ${VILRT_QEMU_AARCH64} -L /)
  else()
    set(CMAKE_CROSSCOMPILING_EMULATOR ${VILRT_QEMU_AARCH64} -L /usr/aarch64-linux-gnu)
    if(_vilrt_libdirs)
      set(_vilrt_libdirs "/usr/aarch64-linux-gnu/lib:${_vilrt_libdirs}")
    else()
      set(_vilrt_libdirs /usr/aarch64-linux-gnu/lib)
    endif()
  endif()
  if(_vilrt_libdirs)
    list(APPEND CMAKE_CROSSCOMPILING_EMULATOR -E LD_LIBRARY_PATH=${_vilrt_libdirs})
  endif()
endif()
