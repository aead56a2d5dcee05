# The virtual bench. nirtrack_sim is the plain library (scene, motion, camera
# renderers; no DDS, no Aravis); nirtrack_sim_gige serves a camera over GigE
# Vision through Aravis (glib stays inside it).
add_library(nirtrack_sim STATIC
  src/bench_outputs.cpp
  src/nir_renderer.cpp
  src/noise.cpp
  src/plenoptic_renderer.cpp
  src/reference_messages.cpp
  src/scenario.cpp
  src/schedule.cpp
  src/realism.cpp
  src/sim_options.cpp
  src/scene.cpp
  src/texture.cpp)
target_include_directories(nirtrack_sim PUBLIC include)
# The renderers never read errno: without it GCC vectorises the sensor model's per-pixel sqrt.
set_source_files_properties(src/nir_renderer.cpp src/plenoptic_renderer.cpp PROPERTIES COMPILE_OPTIONS -fno-math-errno)
target_link_libraries(nirtrack_sim PUBLIC nirtrack_geometry nirtrack_common nirtrack_msgs PRIVATE nirtrack_calibration_io nirtrack_warnings)

find_package(PkgConfig REQUIRED)
pkg_check_modules(ARAVIS REQUIRED IMPORTED_TARGET aravis-0.8)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/genicam/nirtrack_bench_camera.xml NIRTRACK_GENICAM_XML)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS genicam/nirtrack_bench_camera.xml)
configure_file(genicam/genicam_xml.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/genicam_xml.cpp @ONLY)
add_library(nirtrack_sim_gige STATIC src/gige_camera_server.cpp ${CMAKE_CURRENT_BINARY_DIR}/genicam_xml.cpp)
target_include_directories(nirtrack_sim_gige PUBLIC include)
target_link_libraries(nirtrack_sim_gige PUBLIC nirtrack_common PRIVATE PkgConfig::ARAVIS nirtrack_warnings)
