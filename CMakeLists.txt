cmake_minimum_required(VERSION 3.25)
project(rgmt VERSION 0.1.0 LANGUAGES C CXX)

# Release with warnings by default; executables land in build/bin.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# -march=native is off by default: binaries must run on every node of a heterogeneous
# cluster. Turn it on for a machine-local build (see docs/performance.md).
option(RGMT_NATIVE "Tune for this machine's CPU (-march=native)" OFF)
option(RGMT_BUILD_TESTS "Build the tests and benchmarks" ON)

# Sanitizers and fuzzing (docs/fuzzing.md). RGMT_SANITIZE builds every target (the whole
# suite) with ASan + UBSan; RGMT_FUZZ (clang only) also links tests/fuzz with libFuzzer and
# adds its smoke tests. Both are off in the default build.
option(RGMT_SANITIZE "Build every target with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(RGMT_FUZZ "Build the fuzz targets with libFuzzer (clang; implies RGMT_SANITIZE)" OFF)
set(RGMT_FUZZ_SMOKE_SECONDS 5 CACHE STRING "How long each fuzz smoke test fuzzes (RGMT_FUZZ)")
if(RGMT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "RGMT_FUZZ needs clang: CC=clang-14 CXX=clang++-14 cmake -DRGMT_FUZZ=ON ...")
  endif()
  set(RGMT_SANITIZE ON)
  add_compile_options(-fsanitize=fuzzer-no-link)
  add_compile_definitions(FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION)
endif()
if(RGMT_SANITIZE)
  add_compile_definitions(RGMT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

add_compile_options(-Wall -Wextra -Wno-unused-parameter)
if(RGMT_NATIVE)
  add_compile_options(-march=native)
else()
  # AVX2 + FMA is what every x86-64 server of the last decade has (x86-64-v3).
  add_compile_options(-march=x86-64-v3)
endif()
if(RGMT_SANITIZE)
  add_compile_options(-O1)  # after the build type's flags: the sanitizers' usual level
elseif(CMAKE_BUILD_TYPE STREQUAL "Release")
  add_compile_options(-O3)
endif()

find_package(Threads REQUIRED)
find_package(Protobuf REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(mujoco REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_package(OpenMP)
# oneDNN (libdnnl-dev): the network's packed products, JIT-dispatched to the CPU it runs on.
# Found by hand: Debian's dnnl-config.cmake also demands the OpenCL headers of its GPU runtime.
find_path(RGMT_DNNL_INCLUDE_DIR oneapi/dnnl/dnnl.h)
find_library(RGMT_DNNL_LIBRARY dnnl)
if(NOT RGMT_DNNL_INCLUDE_DIR OR NOT RGMT_DNNL_LIBRARY)
  message(FATAL_ERROR "oneDNN not found: install libdnnl-dev (deploy/install-deps.sh)")
endif()
add_library(DNNL::dnnl UNKNOWN IMPORTED)
set_target_properties(DNNL::dnnl PROPERTIES IMPORTED_LOCATION "${RGMT_DNNL_LIBRARY}"
                                            INTERFACE_INCLUDE_DIRECTORIES "${RGMT_DNNL_INCLUDE_DIR}")
# The learner's data-parallel ranks (learner/learner_ranks.h): Open MPI from Debian
# (libopenmpi-dev). Without it rgmt-learner runs one rank and says so when asked for more.
option(RGMT_WITH_MPI "Build the learner's MPI ranks when MPI is found" ON)
if(RGMT_WITH_MPI)
  find_package(MPI COMPONENTS CXX)
endif()

# The source tree root is the include root: #include "common/util/status.h".
include_directories(${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR})

# Absolute path of the shipped assets, baked in for running from the build tree; the
# installed tool looks beside its own prefix (see common/util/paths.cc).
set(RGMT_SOURCE_ASSETS_DIR "${CMAKE_SOURCE_DIR}/common/assets")
set(RGMT_INSTALL_ASSETS_DIR "${CMAKE_INSTALL_PREFIX}/share/rgmt/assets")

add_subdirectory(proto)
add_subdirectory(common)
add_subdirectory(actor)
add_subdirectory(learner)
add_subdirectory(coordinator)
add_subdirectory(deploy)

if(RGMT_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

# The sanitizers' defaults (suppressions of third-party findings) in every executable of a
# sanitizer build, as an object of its own: an archive member would be linked only where a
# symbol of it is referenced, and no library has to carry them.
function(rgmt_collect_executables dir out)
  get_property(targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
  set(found "")
  foreach(t ${targets})
    get_target_property(type ${t} TYPE)
    if(type STREQUAL "EXECUTABLE")
      list(APPEND found ${t})
    endif()
  endforeach()
  get_property(subdirs DIRECTORY ${dir} PROPERTY SUBDIRECTORIES)
  foreach(sub ${subdirs})
    rgmt_collect_executables(${sub} sub_found)
    list(APPEND found ${sub_found})
  endforeach()
  set(${out} ${found} PARENT_SCOPE)
endfunction()
if(RGMT_SANITIZE)
  add_library(rgmt_sanitizer_defaults OBJECT tests/testing/sanitizer_defaults.cc)
  rgmt_collect_executables(${CMAKE_SOURCE_DIR} rgmt_executables)
  foreach(exe ${rgmt_executables})
    target_sources(${exe} PRIVATE $<TARGET_OBJECTS:rgmt_sanitizer_defaults>)
  endforeach()
endif()

install(DIRECTORY common/assets/ DESTINATION share/rgmt/assets)
install(DIRECTORY deploy/configs/ DESTINATION share/rgmt/configs)
