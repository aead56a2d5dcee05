# nirtrack-console: the web operator console (docs/console.md).
set(web_files ${CMAKE_CURRENT_SOURCE_DIR}/web/index.html ${CMAKE_CURRENT_SOURCE_DIR}/web/console.js
              ${CMAKE_CURRENT_SOURCE_DIR}/web/console.css)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp
  COMMAND ${CMAKE_COMMAND} -DWEB_DIR=${CMAKE_CURRENT_SOURCE_DIR}/web -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_web.cmake
  DEPENDS ${web_files} ${CMAKE_CURRENT_SOURCE_DIR}/embed_web.cmake
  COMMENT "Embedding the console's web page")
# The HTTP layer (cpp-httplib) and the console's state and API: no sockets in http/console_api, no DDS here.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)  # Debian's libcpp-httplib-dev
add_library(nirtrack_console_core STATIC http.cpp http_server.cpp console_api.cpp frame_encoder.cpp
            ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp)
target_include_directories(nirtrack_console_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(nirtrack_console_core PUBLIC nirtrack_msgs nirtrack_common nlohmann_json::nlohmann_json
                      PRIVATE PkgConfig::HTTPLIB opencv_core opencv_imgproc opencv_imgcodecs nirtrack_warnings)
add_executable(nirtrack-console main.cpp)
target_link_libraries(nirtrack-console PRIVATE nirtrack_console_core nirtrack_dds nirtrack_warnings)
install(TARGETS nirtrack-console RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
