# One test executable per test file; each test file mirrors the unit it tests.
# Tests find their data in tests/data (GRAINCAL_TEST_DATA_DIR), the foreign records in
# the shared folder beside the clone (GRAINCAL_SHARED_DIR, optional) and the tool through GRAINCAL_EXE.
#
# Labels (ctest -L / -LE), one group per file from its folder unless the table says more:
#   unit     tests/formats, tests/lib: a unit against an analytic or independent reference
#   physics  tests/dem and the statistical lib tests: families of seeds, false-alarm rates
#   cli      tests/tools: the graincal program end to end
#   peer     runs LAMMPS, LIGGGHTS, YADE or mpirun
#   corpus   the real records in the shared folder's data/foreign (test suites named Corpus*)
#   slow     more than ~20 s on 2 cores; left out of ./tools/check --quick
get_filename_component(GRAINCAL_BESIDE_CLONE "${PROJECT_SOURCE_DIR}" DIRECTORY)
set(GRAINCAL_SHARED_DIR "${GRAINCAL_BESIDE_CLONE}/shared" CACHE PATH "The shared/ folder beside the project (optional)")
set(GRAINCAL_TEST_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/data")

set(GRAINCAL_PHYSICS_TESTS
  test_diagnosis test_diagnosis_tangential test_fit_coverage test_fit_robust
  test_virtual_apparatus test_gmax_calibration test_pipeline_rough_hertz
  test_pipeline_asperity_reversibility test_pipeline_sample_gmax test_diagnosis_false_alarms)
set(GRAINCAL_PEER_TESTS test_export_engines test_gmax_cross_engine test_lammps_writer)
set(GRAINCAL_SLOW_TESTS
  test_diagnosis_tangential test_sample_preparation test_linear_response test_strain_probe
  test_gmax_cross_engine test_export_engines test_pipeline_cli test_gmax_cli test_dem_cli
  test_gmax_calibration test_pipeline_sample_gmax test_fit_coverage test_isotropic_compression
  test_pipeline_points_target test_diagnosis_false_alarms)

function(graincal_test_labels name src out)
  get_filename_component(dir ${src} DIRECTORY)
  get_filename_component(area ${dir} NAME)
  if(area STREQUAL "tools")
    set(labels cli)
  elseif(area STREQUAL "dem" OR name IN_LIST GRAINCAL_PHYSICS_TESTS)
    set(labels physics)
  else()
    set(labels unit)
  endif()
  if(name IN_LIST GRAINCAL_PEER_TESTS)
    list(APPEND labels peer)
  endif()
  if(name IN_LIST GRAINCAL_SLOW_TESTS)
    list(APPEND labels slow)
  endif()
  set(${out} ${labels} PARENT_SCOPE)
endfunction()


# Labels are set by a small CTest script included after the discovered tests: the list of
# names gtest_discover_tests leaves in TEST_LIST gets them in one set_tests_properties
# (a list passed through its PROPERTIES would lose its separators).
function(graincal_discover target filter labels group)
  set(list_var ${target}_${group}_TESTS)
  gtest_discover_tests(${target} TEST_FILTER "${filter}" TEST_LIST ${list_var}
    DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
  set(script "${CMAKE_CURRENT_BINARY_DIR}/${target}_${group}_labels.cmake")
  file(WRITE ${script} "if(${list_var})\n  set_tests_properties(\${${list_var}} PROPERTIES LABELS \"${labels}\")\nendif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${script})
endfunction()

file(GLOB_RECURSE TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
list(FILTER TEST_SOURCES EXCLUDE REGEX ".*/bench/.*")
foreach(src ${TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE graincal::dem graincal::lib graincal::formats GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    GRAINCAL_SHARED_DIR="${GRAINCAL_SHARED_DIR}"
    GRAINCAL_TEST_DATA_DIR="${GRAINCAL_TEST_DATA_DIR}"
    GRAINCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    GRAINCAL_EXE="$<TARGET_FILE:graincal>")
  graincal_test_labels(${name} ${src} labels)
  file(READ ${src} text)
  if(text MATCHES "TEST(_F|_P)?\\(Corpus")
    graincal_discover(${name} "-Corpus*" "${labels}" own)
    graincal_discover(${name} "Corpus*" "corpus" corpus)
  else()
    graincal_discover(${name} "*" "${labels}" own)
  endif()
endforeach()
