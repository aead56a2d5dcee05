# nirtrack-sim: the virtual bench. sim_core is the plain library (scene,
# motion, camera renderers; no DDS, no Aravis); the main serves the cameras
# over GigE Vision and the references over DDS.
add_library(nirtrack_sim_core STATIC
  bench_outputs.cpp
  nir_renderer.cpp
  noise.cpp
  plenoptic_renderer.cpp
  scenario.cpp
  scene.cpp
  texture.cpp)
target_include_directories(nirtrack_sim_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(nirtrack_sim_core PUBLIC nirtrack_geometry nirtrack_common nirtrack_msgs PRIVATE nirtrack_calibration_io nirtrack_warnings)

# GigE Vision serving through Aravis (glib stays inside this library).
find_package(PkgConfig REQUIRED)
pkg_check_modules(ARAVIS REQUIRED IMPORTED_TARGET aravis-0.8)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/genicam/nirtrack_bench_camera.xml NIRTRACK_GENICAM_XML)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS genicam/nirtrack_bench_camera.xml)
configure_file(genicam/genicam_xml.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/genicam_xml.cpp @ONLY)
add_library(nirtrack_sim_gige STATIC gige_camera_server.cpp ${CMAKE_CURRENT_BINARY_DIR}/genicam_xml.cpp)
target_include_directories(nirtrack_sim_gige PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(nirtrack_sim_gige PUBLIC nirtrack_common PRIVATE PkgConfig::ARAVIS nirtrack_warnings)

add_executable(nirtrack-sim main.cpp)
target_link_libraries(nirtrack-sim PRIVATE nirtrack_sim_core nirtrack_sim_gige nirtrack_calibration_io nirtrack_image_io nirtrack_dds nirtrack_warnings)
install(TARGETS nirtrack-sim)
