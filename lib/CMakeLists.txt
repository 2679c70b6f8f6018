# graincal::lib — physics and statistics; reads data_formats types, never files.
file(GLOB_RECURSE LIB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(graincal_lib STATIC ${LIB_SOURCES})
add_library(graincal::lib ALIAS graincal_lib)
target_include_directories(graincal_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(graincal_lib
  PUBLIC graincal::formats Ceres::ceres Eigen3::Eigen GSL::gsl NLopt::nlopt
  PRIVATE OpenMP::OpenMP_CXX)
