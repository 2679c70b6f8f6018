# The graincal executable: one file per subcommand under commands/.
file(GLOB GRAINCAL_COMMANDS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/commands/*.cpp)
add_executable(graincal main.cpp ${GRAINCAL_COMMANDS})
target_include_directories(graincal PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(graincal PRIVATE graincal::dem graincal::lib graincal::formats CLI11::CLI11)
set_target_properties(graincal PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
