# nirtrack_igtl_bridge: OpenIGTLink messages and server of nirtrack-igtl
# (Debian libopenigtlink-dev).
find_package(OpenIGTLink QUIET PATHS /usr/lib/openigtlink)
if(NOT OpenIGTLink_FOUND)
  message(STATUS "OpenIGTLink (libopenigtlink-dev) not found: no nirtrack-igtl")
  return()
endif()
add_library(nirtrack_igtl_bridge STATIC src/igtl_messages.cpp src/igtl_server.cpp)
target_include_directories(nirtrack_igtl_bridge PUBLIC include SYSTEM PUBLIC ${OpenIGTLink_INCLUDE_DIRS})
target_link_directories(nirtrack_igtl_bridge PUBLIC ${OpenIGTLink_LIBRARY_DIRS})
target_link_libraries(nirtrack_igtl_bridge PUBLIC ${OpenIGTLink_LIBRARIES} nirtrack_msgs nirtrack_common Eigen3::Eigen pthread
                      PRIVATE nirtrack_warnings)
