cmake_minimum_required(VERSION 3.22)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/VERSION NIRTRACK_VERSION_FILE)
string(STRIP "${NIRTRACK_VERSION_FILE}" NIRTRACK_VERSION_FILE)
project(nirtrack VERSION ${NIRTRACK_VERSION_FILE} LANGUAGES C CXX)  # C: PCL's VTK config looks for MPI C

# ---------------------------------------------------------------- options
option(NIRTRACK_BUILD_TESTS "Build the test suite" ON)
option(NIRTRACK_BUILD_BENCH "Build the benchmarks" ON)
option(NIRTRACK_WERROR "Treat warnings as errors" OFF)
option(NIRTRACK_FUZZ "Build the libFuzzer targets (clang; tools/fuzz_mcap.sh)" OFF)
set(NIRTRACK_CUDA "AUTO" CACHE STRING "CUDA backend of nirtrack-depth: AUTO (when nvcc is found), ON (required), OFF")
set_property(CACHE NIRTRACK_CUDA PROPERTY STRINGS AUTO ON OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
  set(CMAKE_CUDA_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

# Warnings for our own code (generated code gets its own, quieter flags).
add_library(nirtrack_warnings INTERFACE)
target_compile_options(nirtrack_warnings INTERFACE -Wall -Wextra -Wpedantic $<$<CXX_COMPILER_ID:GNU>:-Wshadow=local>
                       $<$<BOOL:${NIRTRACK_WERROR}>:-Werror>)

# ---------------------------------------------------------------- CUDA (optional)
# The depth service's CUDA backend; the CPU backend is always built. nvcc is
# looked for on PATH and in /usr/local/cuda. Architectures: Ampere and
# Hopper by default (-DCMAKE_CUDA_ARCHITECTURES=... to change).
set(NIRTRACK_HAVE_CUDA OFF)
if(NOT NIRTRACK_CUDA STREQUAL "OFF")
  if(NOT DEFINED CMAKE_CUDA_COMPILER AND NOT DEFINED ENV{CUDACXX} AND EXISTS /usr/local/cuda/bin/nvcc)
    set(CMAKE_CUDA_COMPILER /usr/local/cuda/bin/nvcc)
  endif()
  include(CheckLanguage)
  check_language(CUDA)
  if(CMAKE_CUDA_COMPILER)
    if(NOT DEFINED CMAKE_CUDA_ARCHITECTURES)
      set(CMAKE_CUDA_ARCHITECTURES 80 90)
    endif()
    enable_language(CUDA)
    find_package(CUDAToolkit REQUIRED)
    set(NIRTRACK_HAVE_CUDA ON)
  elseif(NIRTRACK_CUDA STREQUAL "ON")
    message(FATAL_ERROR "NIRTRACK_CUDA=ON but no CUDA compiler was found")
  endif()
endif()
message(STATUS "nirtrack: CUDA backend ${NIRTRACK_HAVE_CUDA}")

# ---------------------------------------------------------------- dependencies
find_package(Threads REQUIRED)
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
# Debian's interpreter where there is one: Debian's Python packages (python3-matplotlib, for the
# plots) are installed for it, not for another python3 earlier on PATH.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter)
find_program(FASTDDSGEN fastddsgen REQUIRED)

# ---------------------------------------------------------------- version
execute_process(COMMAND git rev-parse --short HEAD WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                OUTPUT_VARIABLE NIRTRACK_GIT_REVISION OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET)
if(NOT NIRTRACK_GIT_REVISION)
  set(NIRTRACK_GIT_REVISION "unknown")
endif()

include(GNUInstallDirs)

add_subdirectory(idl)
add_subdirectory(common)
add_subdirectory(libs)
add_subdirectory(services)
add_subdirectory(examples)

if(NIRTRACK_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(NIRTRACK_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(NIRTRACK_FUZZ AND NOT NIRTRACK_BUILD_TESTS)
  add_subdirectory(tests/fuzz)
endif()

install(FILES deploy/dds/profiles.xml DESTINATION ${CMAKE_INSTALL_DATADIR}/nirtrack/dds)
