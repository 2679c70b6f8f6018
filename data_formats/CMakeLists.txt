# graincal::formats — files and nothing of physics.
file(GLOB_RECURSE FORMATS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER FORMATS_SOURCES EXCLUDE REGEX ".*/fuzz/.*")
add_library(graincal_formats STATIC ${FORMATS_SOURCES})
add_library(graincal::formats ALIAS graincal_formats)
target_include_directories(graincal_formats PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(graincal_formats
  PUBLIC nlohmann_json::nlohmann_json tomlplusplus::tomlplusplus hdf5::hdf5_cpp hdf5::hdf5 Eigen3::Eigen
  PRIVATE FastFloat::fast_float OpenSSL::Crypto)
