# graincal::dem — the engine; calls lib/laws kernels with double.
file(GLOB_RECURSE DEM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(graincal_dem STATIC ${DEM_SOURCES})
add_library(graincal::dem ALIAS graincal_dem)
target_include_directories(graincal_dem PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(graincal_dem PUBLIC graincal::lib graincal::formats OpenMP::OpenMP_CXX Eigen3::Eigen
  SuiteSparse::CHOLMOD)  # linear response (gmax/): supernodal Cholesky; the target comes with Ceres
# CHOLMOD's supernodal factorisation spends its time in dgemm/dsyrk/dtrsm. Ceres' exported
# targets put Debian's generic single-threaded ATLAS BLAS first on the link line; OpenBLAS
# (threaded, tuned kernels) linked ahead of it takes those symbols: 13k-sphere factorisation
# 9.4 → 5.2 s CPU on one thread (tests/bench/bench_gmax). Without OpenBLAS the link is as before.
find_library(GRAINCAL_OPENBLAS NAMES openblas libopenblas.so.0)
if(GRAINCAL_OPENBLAS)
  target_link_options(graincal_dem INTERFACE "LINKER:--push-state,--no-as-needed,${GRAINCAL_OPENBLAS},--pop-state")
endif()
# The force loop (system_forces.cpp): sqrt without errno and selects that may evaluate both
# sides, so the pair loop if-converts and vectorises. Neither of these two changes a result.
# -ffp-contract=off: GCC contracts a*b+c into an FMA by default (C++ too) wherever the target
# has FMA, which the AVX-512 path does and the AVX2 and SSE2 paths do not; without it the
# paths would differ in the last bits (EngineSettings::force_loop_isa promises the same bits).
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/system_forces.cpp PROPERTIES
  COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math;-ffp-contract=off")
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/system.cpp PROPERTIES  # the kicks (same reason)
  COMPILE_OPTIONS "-ffp-contract=off")
