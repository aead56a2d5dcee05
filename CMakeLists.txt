cmake_minimum_required(VERSION 3.22)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/VERSION NIRTRACK_VERSION_FILE)
string(STRIP "${NIRTRACK_VERSION_FILE}" NIRTRACK_VERSION_FILE)
project(nirtrack VERSION ${NIRTRACK_VERSION_FILE} LANGUAGES CXX)

# ---------------------------------------------------------------- options
option(NIRTRACK_BUILD_TESTS "Build the test suite" ON)
option(NIRTRACK_BUILD_BENCH "Build the benchmarks" ON)
option(NIRTRACK_WERROR "Treat warnings as errors" OFF)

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
endif()

# Warnings for our own code (generated code gets its own, quieter flags).
add_library(nirtrack_warnings INTERFACE)
target_compile_options(nirtrack_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow=local
                       $<$<BOOL:${NIRTRACK_WERROR}>:-Werror>)

# ---------------------------------------------------------------- dependencies
find_package(Threads REQUIRED)
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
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
add_subdirectory(services)

if(NIRTRACK_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(NIRTRACK_BUILD_BENCH)
  add_subdirectory(bench)
endif()

install(FILES deploy/dds/profiles.xml DESTINATION ${CMAKE_INSTALL_DATADIR}/nirtrack/dds)
