# nirtrack-igtl: the marker and tool topics to OpenIGTLink clients (nirtrack_igtl_bridge).
if(NOT TARGET nirtrack_igtl_bridge)
  return()
endif()
add_executable(nirtrack-igtl main.cpp)
target_link_libraries(nirtrack-igtl PRIVATE nirtrack_igtl_bridge nirtrack_dds nirtrack_warnings)
install(TARGETS nirtrack-igtl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
