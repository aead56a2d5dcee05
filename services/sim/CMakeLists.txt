# nirtrack-sim: the virtual bench. sim_core is the plain library (scene,
# motion, camera renderers; no DDS, no Aravis); the main serves the cameras
# over GigE Vision and the references over DDS.
add_library(nirtrack_sim_core STATIC
  nir_renderer.cpp
  noise.cpp
  plenoptic_renderer.cpp
  scenario.cpp
  scene.cpp
  texture.cpp)
target_include_directories(nirtrack_sim_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(nirtrack_sim_core PUBLIC nirtrack_geometry nirtrack_common PRIVATE nirtrack_warnings)
