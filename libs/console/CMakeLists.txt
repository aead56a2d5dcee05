# nirtrack_console: the web operator console's HTTP layer (cpp-httplib), its
# state and API, the live-view encoder and the embedded page (web/); no DDS.
set(web_files ${CMAKE_CURRENT_SOURCE_DIR}/web/index.html ${CMAKE_CURRENT_SOURCE_DIR}/web/console.js
              ${CMAKE_CURRENT_SOURCE_DIR}/web/console.css)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp
  COMMAND ${CMAKE_COMMAND} -DWEB_DIR=${CMAKE_CURRENT_SOURCE_DIR}/web -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_web.cmake
  DEPENDS ${web_files} ${CMAKE_CURRENT_SOURCE_DIR}/embed_web.cmake
  COMMENT "Embedding the console's web page")
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)  # Debian's libcpp-httplib-dev
add_library(nirtrack_console STATIC src/http.cpp src/http_server.cpp src/console_api.cpp src/frame_encoder.cpp
            ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp)
target_include_directories(nirtrack_console PUBLIC include SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(nirtrack_console PUBLIC nirtrack_msgs nirtrack_common nlohmann_json::nlohmann_json
                      PRIVATE PkgConfig::HTTPLIB opencv_core opencv_imgproc opencv_imgcodecs nirtrack_warnings)
