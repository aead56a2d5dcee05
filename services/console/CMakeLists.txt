# nirtrack-console: the web operator console (docs/console.md) over nirtrack_console.
add_executable(nirtrack-console main.cpp)
target_link_libraries(nirtrack-console PRIVATE nirtrack_console nirtrack_dds nirtrack_warnings)
install(TARGETS nirtrack-console RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
