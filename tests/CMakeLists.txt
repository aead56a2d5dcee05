# Test tree mirrors the source tree. Labels: unit (plain data, in-process),
# integration (real separate processes over DDS), slow (> 30 s).
find_package(GTest REQUIRED)
include(GoogleTest)

# nirtrack_add_test(NAME SOURCES... LIBS...): one unit-test executable of
# GoogleTest cases, linked with exactly the libraries it names.
function(nirtrack_add_test name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "SOURCES;LIBS")
  if(NOT arg_SOURCES OR NOT arg_LIBS)
    message(FATAL_ERROR "nirtrack_add_test(${name}): give SOURCES and LIBS")
  endif()
  add_executable(${name} ${arg_SOURCES})
  target_link_libraries(${name} PRIVATE GTest::gtest_main nirtrack_warnings ${arg_LIBS})
  target_compile_definitions(${name} PRIVATE NIRTRACK_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  gtest_discover_tests(${name} PROPERTIES LABELS unit TIMEOUT 60)
endfunction()

nirtrack_add_test(common_test SOURCES common/config_test.cpp common/cli_test.cpp common/result_test.cpp common/camera_pixel_formats_test.cpp
                  LIBS nirtrack_common)
nirtrack_add_test(geometry_test SOURCES geometry/pinhole_camera_test.cpp geometry/plenoptic_geometry_test.cpp
                  geometry/rigid_fit_test.cpp
                  LIBS nirtrack_geometry)
nirtrack_add_test(sim_test SOURCES sim/nir_renderer_test.cpp sim/realism_test.cpp sim/scene_test.cpp sim/schedule_test.cpp
                  LIBS nirtrack_sim nirtrack_sim_gige)
nirtrack_add_test(capture_test SOURCES capture/capture_core_test.cpp
                  LIBS nirtrack_capture)
nirtrack_add_test(dds_test SOURCES dds/topics_test.cpp dds/message_json_test.cpp dds/endpoint_test.cpp dds/image_view_test.cpp
                  dds/status_reporter_test.cpp
                  LIBS nirtrack_dds)
nirtrack_add_test(tool_test SOURCES tool/tool_definition_test.cpp
                  LIBS nirtrack_tool)
nirtrack_add_test(tracking_test SOURCES track/blob_detector_test.cpp track/motion_imm_test.cpp track/assignment_test.cpp
                  track/tracker2d_test.cpp track/background_model_test.cpp track/fusion3d_test.cpp
                  track/depth_index_test.cpp track/free_layout_test.cpp track/tool_fit_test.cpp track/reidentify_test.cpp track/pipeline_test.cpp
                  LIBS nirtrack_track)
nirtrack_add_test(calibration_io_test SOURCES calibration/calibration_files_test.cpp calibration/raytrix_calibration_test.cpp
                  LIBS nirtrack_calibration_io)
nirtrack_add_test(depth_test SOURCES depth/virtual_depth_test.cpp
                  LIBS nirtrack_depth nirtrack_sim)
nirtrack_add_test(depth_engine_test SOURCES depth/depth_engine_test.cpp
                  LIBS nirtrack_depth_engine nirtrack_sim)
nirtrack_add_test(depth_pipeline_test SOURCES depth/depth_pipeline_test.cpp
                  LIBS nirtrack_depth_pipeline nirtrack_sim)
# The real Raytrix R42 sample: read from the shared data folder,
# never copied into the project; without it these tests are not registered.
set(NIRTRACK_RAYTRIX_SAMPLE "${CMAKE_SOURCE_DIR}/../shared/data/raytrix-r42-sample" CACHE PATH
    "folder with the Raytrix R42 sample (sc2_klein.png, sc2_klein.xml)")
if(EXISTS "${NIRTRACK_RAYTRIX_SAMPLE}/sc2_klein.xml" AND EXISTS "${NIRTRACK_RAYTRIX_SAMPLE}/sc2_klein.png")
  nirtrack_add_test(raytrix_sample_test SOURCES depth/raytrix_sample_test.cpp
                    LIBS nirtrack_depth_engine nirtrack_depth_files)
  target_compile_definitions(raytrix_sample_test PRIVATE NIRTRACK_RAYTRIX_SAMPLE="${NIRTRACK_RAYTRIX_SAMPLE}")
  set(NIRTRACK_HAVE_RAYTRIX_SAMPLE ON)
else()
  message(STATUS "Raytrix sample not found at ${NIRTRACK_RAYTRIX_SAMPLE}: raytrix_sample_test and depth_raytrix not registered")
endif()
nirtrack_add_test(calibrate_test SOURCES calibrate/calibrate_test.cpp calibrate/board_workflow_test.cpp calibrate/hand_eye_test.cpp
                  LIBS nirtrack_calibrate nirtrack_geometry)
nirtrack_add_test(record_test SOURCES record/record_test.cpp
                  LIBS nirtrack_record nirtrack_dds)
nirtrack_add_test(fuzz_corpus_test SOURCES fuzz/fuzz_corpus_test.cpp fuzz/fuzz_mcap.cpp
                  LIBS nirtrack_record nirtrack_dds)
target_include_directories(fuzz_corpus_test PRIVATE fuzz)
add_subdirectory(fuzz)
nirtrack_add_test(eval_test SOURCES eval/eval_test.cpp
                  LIBS nirtrack_eval)
nirtrack_add_test(registered_test SOURCES eval/registered_test.cpp
                  LIBS nirtrack_eval)
nirtrack_add_test(probe_test SOURCES probe/probe_traffic_test.cpp
                  LIBS nirtrack_probe)
nirtrack_add_test(launch_test SOURCES launch/launch_test.cpp
                  LIBS nirtrack_launch)
nirtrack_add_test(console_test SOURCES console/console_test.cpp
                  LIBS nirtrack_console)

# Integration tests: shell scripts that start real processes.
set(bin_env "NIRTRACK_BIN=${CMAKE_BINARY_DIR}/services"
            "FASTRTPS_DEFAULT_PROFILES_FILE=${CMAKE_SOURCE_DIR}/deploy/dds/profiles.xml")
function(nirtrack_script_test name domain labels)
  add_test(NAME ${name} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/${name}.sh)
  set_tests_properties(${name} PROPERTIES LABELS "${labels}" TIMEOUT 120
                       ENVIRONMENT "${bin_env};NIRTRACK_TEST_DOMAIN=${domain}")
endfunction()
nirtrack_script_test(cli_help 10 integration)
nirtrack_script_test(two_process_exchange 11 integration)
nirtrack_script_test(late_joiner_state 12 integration)
nirtrack_script_test(qos_mismatch 13 integration)
nirtrack_script_test(status_flags_dead 14 integration)
nirtrack_script_test(cli_tools 15 integration)
add_test(NAME two_process_udp COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/two_process_exchange.sh)
set_tests_properties(two_process_udp PROPERTIES LABELS integration TIMEOUT 120
                     ENVIRONMENT "${bin_env};NIRTRACK_TEST_DOMAIN=16;PARTICIPANT_PROFILE=nirtrack.participant.udp")
nirtrack_script_test(bench_gige 17 integration)
set_tests_properties(bench_gige PROPERTIES SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
nirtrack_script_test(ground_truth_isolation 18 integration)
set_tests_properties(ground_truth_isolation PROPERTIES SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
nirtrack_script_test(bench_direct 19 integration)
# It asserts the bench's publication rates; the realistic renders need the CPU.
set_tests_properties(bench_direct PROPERTIES RUN_SERIAL TRUE)
nirtrack_script_test(bench_scenarios 20 integration)
nirtrack_script_test(capture_stream 21 integration)
set_tests_properties(capture_stream PROPERTIES SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
nirtrack_script_test(capture_faults 22 integration)
set_tests_properties(capture_faults PROPERTIES SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
nirtrack_script_test(capture_defaults 49 integration)
set_tests_properties(capture_defaults PROPERTIES SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
nirtrack_script_test(capture_auto_exposure 23 integration)
set_tests_properties(capture_auto_exposure PROPERTIES SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)

nirtrack_script_test(track_bench 24 integration)
set_tests_properties(track_bench PROPERTIES SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
# The GigE tests above run serially: real-time camera streams over loopback; beside the depth
# and calibration runs on 2 cores their cameras stalled (track_bench and capture_faults each
# failed once in fresh-clone runs, 2026-12-13).

nirtrack_script_test(depth_pipeline 25 integration)
nirtrack_script_test(depth_export 26 integration)
if(NIRTRACK_HAVE_RAYTRIX_SAMPLE)
  nirtrack_script_test(depth_raytrix 48 integration)  # not 40-46: the DDS unit tests
  set_property(TEST depth_raytrix APPEND PROPERTY ENVIRONMENT "NIRTRACK_RAYTRIX_SAMPLE=${NIRTRACK_RAYTRIX_SAMPLE}")
endif()
nirtrack_script_test(calibrate_board 27 "integration;slow")
set_tests_properties(calibrate_board PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)  # CPU-bound bench runs: alone, so their views are not starved
nirtrack_script_test(calibrate_robot 28 "integration;slow")
set_tests_properties(calibrate_robot PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)

# Recorder and replayer, checked with Foxglove's @mcap/core (npm, tests/js; SKIP without it).
# Serial: they stream ~100 MB/s through DDS and the disk beside the bench.
nirtrack_script_test(record_interop 29 integration)
nirtrack_script_test(record_crash 30 integration)
nirtrack_script_test(record_replay 31 integration)  # and domain 32 for the replayed tracker
set_tests_properties(record_interop record_crash record_replay PROPERTIES SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
nirtrack_script_test(eval_recording 33 integration)
set_tests_properties(eval_recording PROPERTIES RUN_SERIAL TRUE)
# Every tracked C/C++ file is formatted (tools/format.sh; clang-format and .clang-format).
add_test(NAME format_check COMMAND bash ${CMAKE_SOURCE_DIR}/tools/format.sh)
set_tests_properties(format_check PROPERTIES LABELS unit TIMEOUT 120)
# Config keys and the fields they set share their names.
add_test(NAME option_names COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/option_names_test.py)
set_tests_properties(option_names PROPERTIES LABELS unit TIMEOUT 60)
# docs/configuration.md is what the services' --print-config says (tools/config_doc.py).
add_test(NAME config_doc COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/tools/config_doc.py
         ${CMAKE_BINARY_DIR}/services --check ${CMAKE_SOURCE_DIR}/docs/configuration.md)
set_tests_properties(config_doc PROPERTIES LABELS unit TIMEOUT 120)
# Every relative link of the Markdown names a file and a heading that exist.
add_test(NAME doc_links COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/tools/check_doc_links.py ${CMAKE_SOURCE_DIR})
set_tests_properties(doc_links PROPERTIES LABELS unit TIMEOUT 60)
# tools/results_tables.py (docs/results/) on synthetic evaluations.
add_test(NAME results_tables COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/results_tables_test.py)
set_tests_properties(results_tables PROPERTIES LABELS unit TIMEOUT 60)
# tools/results_seeds.py (docs/results/seeds.md) on synthetic runs.
add_test(NAME results_seeds COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/results_seeds_test.py)
set_tests_properties(results_seeds PROPERTIES LABELS unit TIMEOUT 60)
# tools/live_markers.py (the demo's live view) on synthetic marker samples.
add_test(NAME live_markers COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/live_markers_test.py)
set_tests_properties(live_markers PROPERTIES LABELS unit TIMEOUT 60)
# tools/plot_run.py (matplotlib) on a synthetic registered-error series.
add_test(NAME plot_run COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/plot_run_test.py)
set_tests_properties(plot_run PROPERTIES LABELS unit TIMEOUT 60)
# tools/compare_truth.py's pairing by the nearest stamp, on synthetic files.
add_test(NAME compare_truth COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/compare_truth_test.py)
set_tests_properties(compare_truth PROPERTIES LABELS unit TIMEOUT 60)
nirtrack_script_test(robot_client 34 integration)

# The OpenIGTLink bridge, checked with OpenIGTLink's own client library.
if(TARGET nirtrack_igtl_bridge)
  add_executable(igtl_client igtl/igtl_client.cpp)
  target_link_libraries(igtl_client PRIVATE nirtrack_igtl_bridge)
  nirtrack_add_test(igtl_server_test SOURCES igtl/igtl_server_test.cpp
                    LIBS nirtrack_igtl_bridge)
  nirtrack_script_test(igtl_bridge 36 integration)
  set_tests_properties(igtl_bridge PROPERTIES RUN_SERIAL TRUE)  # a fixed TCP port
endif()

# Marker identities through an instrument crossing on cardiac motion (tools.reidentify).
nirtrack_script_test(identity_occlusion 56 integration)
nirtrack_script_test(identity_occlusion_free 57 integration)
# Free markers under a shaft on the realistic bench (glints, the depth camera's own view of the
# shaft); its render and the tracker fill the 2 cores, and frames dropped beside another test
# could swap identities by themselves.
nirtrack_script_test(identity_shaft_realistic 60 integration)
set_tests_properties(identity_shaft_realistic PROPERTIES RUN_SERIAL TRUE)
# Free markers on breathing tissue: z at the NIR rate from their learned layout (free.pose_z).
nirtrack_script_test(free_marker_breathing 58 integration)
# The registered error of the whole pipeline (nirtrack-depth, a stored nirtrack-calibrate
# calibration) against 1.5 x docs/performance.md's figures; about 2 minutes.
nirtrack_script_test(accuracy_regression 59 "integration;slow")
set_tests_properties(accuracy_regression PROPERTIES RUN_SERIAL TRUE TIMEOUT 300)
# Deployment: `nirtrack launch` supervising the whole bench; every service killed and restarted.
nirtrack_script_test(hot_swap 38 integration)
set_tests_properties(hot_swap PROPERTIES RUN_SERIAL TRUE)
# No dying or hung reader (recorder, console, IGTL bridge, robot client) may stall the markers.
nirtrack_script_test(reader_death 53 "integration;slow")
set_tests_properties(reader_death PROPERTIES TIMEOUT 400 RUN_SERIAL TRUE)
# The shipped one-host deployment as a lab runs it: DDS Security, the calibration from nirtrack-calibrate serve.
nirtrack_script_test(deployment_bench 55 integration)
set_tests_properties(deployment_bench PROPERTIES RUN_SERIAL TRUE)  # the bench's camera addresses, the console's port
# DDS Security: authentication and access control (deploy/security/make-security.sh).
nirtrack_script_test(dds_security 47 integration)
nirtrack_script_test(systemd_units 10 integration)  # no DDS
set_tests_properties(systemd_units PROPERTIES SKIP_RETURN_CODE 77)
# The shipped two-host deployment in two network namespaces ("OR host", "GPU host"): DDS Security,
# unicast discovery, the calibration served; root only (SKIP otherwise).
nirtrack_script_test(multi_host 39 integration)
set_tests_properties(multi_host PROPERTIES RUN_SERIAL TRUE SKIP_RETURN_CODE 77)

# The web operator console in headless Chromium (Debian chromium + playwright-core from npm; SKIP without them).
nirtrack_script_test(console_e2e 37 integration)
set_tests_properties(console_e2e PROPERTIES SKIP_RETURN_CODE 77)

# Cross-vendor interop: a Cyclone DDS (C) subscriber, its types generated by
# Cyclone's idlc from the same idl/*.idl, receives the tracker's markers.
find_package(CycloneDDS QUIET)
find_program(CYCLONE_IDLC idlc)
if(CycloneDDS_FOUND AND CYCLONE_IDLC)
  set(cy_dir ${CMAKE_CURRENT_BINARY_DIR}/cyclone)
  file(MAKE_DIRECTORY ${cy_dir})
  add_custom_command(
    OUTPUT ${cy_dir}/common.c ${cy_dir}/common.h ${cy_dir}/tracking.c ${cy_dir}/tracking.h
    COMMAND ${CYCLONE_IDLC} -x final -I ${CMAKE_SOURCE_DIR}/idl -o ${cy_dir} ${CMAKE_SOURCE_DIR}/idl/common.idl
    COMMAND ${CYCLONE_IDLC} -x final -I ${CMAKE_SOURCE_DIR}/idl -o ${cy_dir} ${CMAKE_SOURCE_DIR}/idl/tracking.idl
    DEPENDS ${CMAKE_SOURCE_DIR}/idl/common.idl ${CMAKE_SOURCE_DIR}/idl/tracking.idl
    COMMENT "Cyclone idlc: common.idl, tracking.idl"
    VERBATIM)
  add_executable(cyclone_markers interop/cyclone_markers.c ${cy_dir}/common.c ${cy_dir}/tracking.c)
  target_include_directories(cyclone_markers PRIVATE ${cy_dir})
  target_link_libraries(cyclone_markers PRIVATE CycloneDDS::ddsc)
  target_compile_options(cyclone_markers PRIVATE -w)
  nirtrack_script_test(cyclone_interop 35 integration)
  set_tests_properties(cyclone_interop PROPERTIES SKIP_RETURN_CODE 77)
else()
  message(STATUS "Cyclone DDS (cyclonedds-dev, cyclonedds-tools) not found: no cyclone_interop test")
endif()

# Aravis client used by the bench integration tests.
find_package(PkgConfig REQUIRED)
pkg_check_modules(ARAVIS_CLIENT REQUIRED IMPORTED_TARGET aravis-0.8)
add_executable(aravis_grab integration/aravis_grab.cpp)
target_link_libraries(aravis_grab PRIVATE PkgConfig::ARAVIS_CLIENT)
