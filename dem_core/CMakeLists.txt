# graincal::dem — the engine; calls lib/laws kernels with double.
file(GLOB_RECURSE DEM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(graincal_dem STATIC ${DEM_SOURCES})
add_library(graincal::dem ALIAS graincal_dem)
target_include_directories(graincal_dem PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(graincal_dem PUBLIC graincal::lib graincal::formats OpenMP::OpenMP_CXX Eigen3::Eigen
  SuiteSparse::CHOLMOD)  # linear response (gmax/): supernodal Cholesky; the target comes with Ceres
