# One test executable per test file; each test file mirrors the unit it tests.
# Tests find ../shared through GRAINCAL_SHARED_DIR and the tool through GRAINCAL_EXE.
set(GRAINCAL_SHARED_DIR "${PROJECT_SOURCE_DIR}/../shared" CACHE PATH "The shared/ folder beside the project")
file(GLOB_RECURSE TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
list(FILTER TEST_SOURCES EXCLUDE REGEX ".*/bench/.*")
foreach(src ${TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE graincal::dem graincal::lib graincal::formats GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    GRAINCAL_SHARED_DIR="${GRAINCAL_SHARED_DIR}"
    GRAINCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    GRAINCAL_EXE="$<TARGET_FILE:graincal>")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
endforeach()
