# The graincal executable: main.cpp, one file per subcommand under commands/, and
# thin helpers (plots, progress) in the other folders under tools/.
file(GLOB_RECURSE GRAINCAL_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(graincal ${GRAINCAL_TOOL_SOURCES})
target_include_directories(graincal PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(graincal PRIVATE graincal::dem graincal::lib graincal::formats CLI11::CLI11)
set_target_properties(graincal PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
