# nirtrack-igtl: the OpenIGTLink bridge (Debian libopenigtlink-dev).
find_package(OpenIGTLink QUIET PATHS /usr/lib/openigtlink)
if(NOT OpenIGTLink_FOUND)
  message(STATUS "OpenIGTLink (libopenigtlink-dev) not found: no nirtrack-igtl")
  return()
endif()
add_library(nirtrack_igtl_core STATIC igtl_messages.cpp igtl_server.cpp)
target_include_directories(nirtrack_igtl_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} SYSTEM PUBLIC ${OpenIGTLink_INCLUDE_DIRS})
target_link_directories(nirtrack_igtl_core PUBLIC ${OpenIGTLink_LIBRARY_DIRS})
target_link_libraries(nirtrack_igtl_core PUBLIC ${OpenIGTLink_LIBRARIES} nirtrack_msgs nirtrack_common Eigen3::Eigen pthread
                      PRIVATE nirtrack_warnings)
add_executable(nirtrack-igtl main.cpp)
target_link_libraries(nirtrack-igtl PRIVATE nirtrack_igtl_core nirtrack_dds nirtrack_warnings)
install(TARGETS nirtrack-igtl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
