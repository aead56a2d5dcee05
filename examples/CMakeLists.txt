# Examples for teams integrating nirtrack: they use only the IDL-generated
# types (nirtrack_msgs: fastddsgen on idl/*.idl) and Fast DDS, none of
# nirtrack's own libraries (docs/robot-integration.md).
add_executable(nirtrack-robot-client robot_client/main.cpp)
target_link_libraries(nirtrack-robot-client PRIVATE nirtrack_msgs)
target_compile_definitions(nirtrack-robot-client PRIVATE NIRTRACK_EXAMPLE_VERSION="${PROJECT_VERSION}")
